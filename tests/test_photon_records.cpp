// The stored photon records (mapping/photons.h): 32 bytes, each field's
// range and error as documented, unbiased powers, exact rescaling.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/rng.h"
#include "core/sampling.h"
#include "mapping/photons.h"
#include "test_util.h"

namespace caustica {
namespace {

double angle(const Vec3& a, const Vec3& b) {
    const glm::dvec3 da(a), db(b);
    return std::atan2(glm::length(glm::cross(da, db)), glm::dot(da, db));
}

Vec3 random_unit(Rng& rng) { return sample_uniform_sphere(rng.uniform2()); }

TEST(PhotonRecords, FieldsKeepTheirRanges) {
    static_assert(sizeof(PhotonRecord) == 32);
    PhotonRecords list;
    Photon p;
    p.position = Vec3(-1.5e6f, 3.25e-7f, std::numeric_limits<float>::max());
    p.wi = Vec3(0, 0, 1);
    p.normal = Vec3(0, -1, 0);
    p.power = Color(1.0f, 0.5f, 0.25f);
    for (const uint32_t surface : {0u, 1u, 12345u, kMaxPhotonSurface}) {
        for (const uint32_t primitive : {0u, 1u, 77u, 0xffffffffu}) {
            for (const uint16_t bounces : {uint16_t{1}, uint16_t{1024}, uint16_t{kMaxPhotonBounces}}) {
                for (const uint16_t group : {uint16_t{0}, uint16_t{64}, uint16_t{kMaxPhotonGroup}}) {
                    p.surface = surface;
                    p.primitive = primitive;
                    p.bounces = bounces;
                    p.group = group;
                    p.uv = Vec2(0.123456f, 0.987654f);
                    list.push_back(p);
                    const Photon q = list.back();
                    EXPECT_EQ(q.position, p.position);
                    EXPECT_EQ(q.surface, surface);
                    EXPECT_EQ(q.primitive, primitive);
                    EXPECT_EQ(q.bounces, bounces);
                    EXPECT_EQ(q.group, group);
                    EXPECT_EQ(q.power, p.power);  // powers of two: exact
                    EXPECT_EQ(q.wi, p.wi);        // the axes are exact
                    EXPECT_EQ(q.normal, p.normal);
                    const size_t i = list.size() - 1;
                    EXPECT_EQ(list.surface(i), surface);
                    EXPECT_EQ(list.primitive(i), primitive);
                    EXPECT_EQ(list.bounces(i), bounces);
                    EXPECT_EQ(list.group(i), group);
                    if (primitive == 0) {  // analytic shapes' uv: 16-bit unorm
                        EXPECT_NEAR(q.uv.x, p.uv.x, 0.5f / 65535.0f + 1e-7f);
                        EXPECT_NEAR(q.uv.y, p.uv.y, 0.5f / 65535.0f + 1e-7f);
                        EXPECT_EQ(list.uv(i), q.uv);
                    } else {
                        EXPECT_EQ(q.uv, Vec2(0.0f));
                    }
                }
            }
        }
    }
    // uv is clamped to [0, 1]; the corners are exact.
    p.primitive = 0;
    for (const Vec2 uv : {Vec2(0.0f), Vec2(1.0f), Vec2(-0.5f, 2.0f)}) {
        p.uv = uv;
        list.push_back(p);
        EXPECT_EQ(list.back().uv, glm::clamp(uv, Vec2(0.0f), Vec2(1.0f)));
    }
}

TEST(PhotonRecords, DirectionsWithinTheirStatedError) {
    Rng rng(11);
    PhotonRecords list;
    double wi_error = 0.0, normal_error = 0.0;
    for (int i = 0; i < 200000; ++i) {
        Photon p;
        p.position = Vec3(rng.uniform(), rng.uniform(), rng.uniform());
        p.wi = random_unit(rng);
        p.normal = random_unit(rng);
        p.power = Color(1.0f);
        list.push_back(p);
        const Photon q = list.back();
        EXPECT_NEAR(glm::length(q.wi), 1.0f, 1e-6f);
        EXPECT_NEAR(glm::length(q.normal), 1.0f, 1e-6f);
        wi_error = std::max(wi_error, angle(q.wi, p.wi));
        normal_error = std::max(normal_error, angle(q.normal, p.normal));
    }
    const double deg = kPi / 180.0;
    std::printf("largest error: wi %.4f degrees, normal %.4f degrees\n", wi_error / deg,
                normal_error / deg);
    EXPECT_LT(wi_error, 0.06 * deg);
    EXPECT_LT(normal_error, 0.24 * deg);
    // Every axis and the folds of the octahedron come back exactly.
    for (const Vec3 v : {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1),
                         Vec3(0, 0, -1)}) {
        for (const int bits : {kPhotonWiBits, kPhotonNormalBits, 16}) {
            EXPECT_EQ(unit_octahedral(encode_octahedral(v, bits), bits), v) << bits;
        }
    }
    // Not a direction: +z, never NaN.
    EXPECT_EQ(unit_octahedral(encode_octahedral(Vec3(NAN), 12), 12), Vec3(0, 0, 1));
    EXPECT_EQ(unit_octahedral(encode_octahedral(Vec3(0.0f), 12), 12), Vec3(0, 0, 1));
}

// Photons of one power that the mantissas cannot hold: each within a step
// of it, and on average the power itself (the rounding is at random), to
// within the mean's standard error.
TEST(PhotonRecords, PowersAreUnbiased) {
    Rng rng(12);
    for (const float value : {1.0f / 3.0f, 2.57e-6f, 7.1e-30f, 4.4e20f}) {
        const Color power(value, 0.7f * value, 0.0f);
        PhotonRecords list;
        testing::RunningStats r, g;
        for (int i = 0; i < 100000; ++i) {
            Photon p;
            p.position = Vec3(rng.uniform(), rng.uniform(), rng.uniform());
            p.power = power;
            p.surface = static_cast<uint32_t>(i % 7);
            list.push_back(p);
            const Color got = list.back().power;
            EXPECT_NEAR(got.r, power.r, power.r / 255.0f) << value;
            EXPECT_NEAR(got.g, power.g, power.r / 255.0f) << value;
            EXPECT_EQ(got.b, 0.0f);
            r.add(got.r / value);
            g.add(got.g / value);
        }
        EXPECT_NEAR(r.mean, 1.0, 4.0 * r.standard_error() + 1e-7) << value;
        EXPECT_NEAR(g.mean, 0.7, 4.0 * g.standard_error() + 1e-7) << value;
        EXPECT_GT(r.standard_error(), 0.0) << "rounded both ways";
    }
    // Equal channels stay equal; zero, negative and non-finite channels.
    PhotonRecords list;
    Photon p;
    p.power = Color(0.1f);
    list.push_back(p);
    EXPECT_EQ(list.back().power.r, list.back().power.g);
    EXPECT_EQ(list.back().power.g, list.back().power.b);
    p.power = Color(0.0f);
    list.push_back(p);
    EXPECT_TRUE(list.back().power.is_black());
    p.power = Color(-1.0f, 0.5f, 0.25f);
    list.push_back(p);
    EXPECT_EQ(list.back().power, Color(0.0f, 0.5f, 0.25f));
    p.power = Color(NAN, 1.0f, 1.0f);
    list.push_back(p);
    EXPECT_FALSE(list.back().power.is_finite()) << "still refused by the caches";
    p.power = Color(INFINITY, 1.0f, 1.0f);
    list.push_back(p);
    EXPECT_FALSE(list.back().power.is_finite());
}

// Normalising by the paths emitted rescales the unit, not the records; a
// list of another unit is re-encoded when appended, one of the same copied.
TEST(PhotonRecords, ScaleIsExactAndAppendKeepsUnits) {
    Rng rng(13);
    PhotonRecords list;
    for (int i = 0; i < 1000; ++i) {
        Photon p;
        p.position = Vec3(rng.uniform(), rng.uniform(), rng.uniform());
        p.power = Color(rng.uniform(), rng.uniform(), rng.uniform()) * 100.0f;
        list.push_back(p);
    }
    const PhotonRecords before = list;
    const double f = 1.0 / 3e6;
    list.scale_power(f);
    EXPECT_EQ(std::memcmp(list.data(), before.data(), list.size() * sizeof(PhotonRecord)), 0);
    for (size_t i = 0; i < list.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double want = static_cast<double>(before.power(i)[c]) * f;
            EXPECT_NEAR(list.power(i)[c], want, want * 1.2e-7) << i;
        }
    }
    PhotonRecords same;
    same.scale_power(f);
    same.append(list);
    EXPECT_EQ(std::memcmp(same.data(), list.data(), list.size() * sizeof(PhotonRecord)), 0);
    PhotonRecords other;  // unit 1: re-encoded, each within a step
    other.append(list);
    ASSERT_EQ(other.size(), list.size());
    for (size_t i = 0; i < list.size(); ++i) {
        const Color a = list.power(i), b = other.power(i);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(b[c], a[c], a.max_component() / 255.0f) << i;
        EXPECT_EQ(other.position(i), list.position(i));
    }
    // Iteration, update and erase_if read and write Photon values.
    size_t n = 0;
    for (const Photon& p : list) n += p.power.r > 50.0f * static_cast<float>(f);
    list.update([](Photon& p) { p.group = 3; });
    EXPECT_EQ(list.group(0), 3u);
    list.erase_if([&](const Photon& p) { return p.power.r <= 50.0f * static_cast<float>(f); });
    EXPECT_EQ(list.size(), n);
}

}  // namespace
}  // namespace caustica
