// Tests of mapping/photon_map and mapping/kernels: the kernels' normalisation,
// the FLANN queries against brute force, the compact storage (memory and
// decoding accuracy), the density estimate against a known irradiance with
// a tolerance from the photon count, thin walls and corners, the BSDF in the
// estimate, and the [photonmap] configuration. Every random stream has a
// fixed seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "mapping/kernels.h"
#include "mapping/photon_map.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

const KernelType kAllKernels[] = {KernelType::Uniform, KernelType::Cone, KernelType::Epanechnikov,
                                  KernelType::Biweight};

// Relative variance of the kernel's weight over the uniform disc (see
// mapping/photon_map.h): E[(K pi r^2)^2] - 1.
double kernel_weight_variance(KernelType k) {
    switch (k) {
        case KernelType::Uniform: return 0.0;
        case KernelType::Cone: return 0.5;
        case KernelType::Epanechnikov: return 1.0 / 3.0;
        case KernelType::Biweight: return 0.8;
    }
    return 1.0;
}

// ------------------------------------------------------------------ kernels

// Midpoint rule on a Cartesian grid over the disc's bounding square: a 2D
// integral that does not assume radial symmetry.
TEST(KernelTest, IntegratesToOneOverItsDisc) {
    for (KernelType k : kAllKernels) {
        for (float r : {0.01f, 1.0f, 7.5f}) {
            const int n = 1500;
            const double h = 2.0 * r / n;
            double sum = 0.0;
            for (int i = 0; i < n; ++i) {
                for (int j = 0; j < n; ++j) {
                    const double x = -r + (i + 0.5) * h, y = -r + (j + 0.5) * h;
                    sum += kernel_weight(k, static_cast<float>(std::sqrt(x * x + y * y)), r);
                }
            }
            EXPECT_NEAR(sum * h * h, 1.0, 2e-3) << kernel_name(k) << " r=" << r;
        }
    }
}

TEST(KernelTest, IsZeroOnAndBeyondTheBoundary) {
    for (KernelType k : kAllKernels) {
        EXPECT_EQ(kernel_weight(k, 1.0f, 1.0f), 0.0f) << kernel_name(k);
        EXPECT_EQ(kernel_weight(k, 2.0f, 1.0f), 0.0f) << kernel_name(k);
        EXPECT_GT(kernel_weight(k, 0.0f, 1.0f), 0.0f) << kernel_name(k);
    }
}

TEST(KernelTest, NamesRoundTrip) {
    for (KernelType k : kAllKernels) {
        KernelType parsed = KernelType::Uniform;
        ASSERT_TRUE(parse_kernel(kernel_name(k), &parsed));
        EXPECT_EQ(parsed, k);
    }
    KernelType unused;
    EXPECT_FALSE(parse_kernel("gaussian", &unused));
}

// ----------------------------------------------------------------- helpers

Vec3 random_unit(Rng& rng) { return sample_uniform_sphere(rng.uniform2()); }

// A direction in the hemisphere around n, cosine-distributed.
Vec3 random_hemisphere(Rng& rng, const Vec3& n) {
    return Frame(n).to_world(sample_cosine_hemisphere(rng.uniform2()));
}

// `count` photons uniform on the rectangle o + [0, a] u + [0, b] v, arriving
// on the side of n (the rectangle's normal), each of power `phi`.
void add_rectangle(PhotonList& list, Rng& rng, int count, const Vec3& o, const Vec3& u, float a,
                   const Vec3& v, float b, const Vec3& n, const Color& phi) {
    for (int i = 0; i < count; ++i) {
        Photon p;
        p.position = o + u * (a * rng.uniform()) + v * (b * rng.uniform());
        p.normal = n;
        p.wi = random_hemisphere(rng, n);
        p.power = phi;
        list.photons.push_back(p);
    }
}

std::vector<PhotonNeighbor> brute_force(const PhotonMap& map, const Vec3& q, size_t k,
                                        float radius) {
    std::vector<PhotonNeighbor> all;
    for (size_t i = 0; i < map.size(); ++i) {
        const Vec3 x = map.position(i);
        const float dx = q.x - x.x, dy = q.y - x.y, dz = q.z - x.z;
        const float d2 = dx * dx + dy * dy + dz * dz;
        if (d2 < radius * radius) all.push_back({static_cast<uint32_t>(i), d2});
    }
    std::sort(all.begin(), all.end(), [](const PhotonNeighbor& a, const PhotonNeighbor& b) {
        return a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index);
    });
    if (all.size() > k) all.resize(k);
    return all;
}

void expect_same(std::span<const PhotonNeighbor> got, const std::vector<PhotonNeighbor>& want,
                 const std::string& what) {
    ASSERT_EQ(got.size(), want.size()) << what;
    for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_EQ(got[i].index, want[i].index) << what << " rank " << i;
        EXPECT_FLOAT_EQ(got[i].d2, want[i].d2) << what << " rank " << i;
    }
}

PhotonList random_cloud(int n, uint64_t seed, bool on_planes) {
    Rng rng(seed);
    PhotonList list;
    if (on_planes) {
        const int per = n / 3;
        add_rectangle(list, rng, per, {0, 0, 0}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, 1}, Color(1));
        add_rectangle(list, rng, per, {0, 0, 0}, {0, 1, 0}, 1, {0, 0, 1}, 1, {1, 0, 0}, Color(1));
        add_rectangle(list, rng, n - 2 * per, {0, 0, 0.5f}, glm::normalize(Vec3(1, 0, 1)), 1,
                      {0, 1, 0}, 1, glm::normalize(Vec3(-1, 0, 1)), Color(1));
    } else {
        for (int i = 0; i < n; ++i) {
            Photon p;
            p.position = {rng.uniform(), rng.uniform(), rng.uniform()};
            p.normal = random_unit(rng);
            p.wi = random_unit(rng);
            p.power = Color(1);
            list.photons.push_back(p);
        }
    }
    return list;
}

// ------------------------------------------------------------------ queries

TEST(PhotonMapTest, KnnEqualsBruteForce) {
    for (const bool planes : {false, true}) {
        for (const int leaf : {1, 12, 64}) {
            const PhotonMap map(random_cloud(3000, 11 + leaf, planes), leaf);
            ASSERT_EQ(map.size(), 3000u);
            Rng rng(5);
            PhotonQuery scratch(4);  // smaller than k: the scratch must grow
            for (int q = 0; q < 40; ++q) {
                const Vec3 p(rng.uniform() * 1.2f - 0.1f, rng.uniform() * 1.2f - 0.1f,
                             rng.uniform() * 1.2f - 0.1f);
                for (const int k : {1, 16, 64, 256, 3000, 5000}) {
                    for (const float radius : {0.05f, 0.2f, 10.0f}) {
                        char what[128];
                        std::snprintf(what, sizeof what, "planes=%d leaf=%d q=%d k=%d r=%g", planes,
                                      leaf, q, k, radius);
                        expect_same(map.knn(p, k, radius, scratch),
                                    brute_force(map, p, static_cast<size_t>(k), radius), what);
                    }
                }
            }
        }
    }
}

TEST(PhotonMapTest, RadiusSearchEqualsBruteForce) {
    for (const bool planes : {false, true}) {
        const PhotonMap map(random_cloud(4000, 21, planes));
        Rng rng(6);
        PhotonQuery scratch;
        for (int q = 0; q < 60; ++q) {
            const Vec3 p(rng.uniform(), rng.uniform(), rng.uniform());
            for (const float radius : {0.01f, 0.1f, 0.3f, 2.0f}) {
                char what[96];
                std::snprintf(what, sizeof what, "planes=%d q=%d r=%g", planes, q, radius);
                expect_same(map.within_radius(p, radius, scratch),
                            brute_force(map, p, map.size(), radius), what);
            }
        }
    }
}

TEST(PhotonMapTest, OccupancyHasNoFalseNegativesAndSkipsEmptySpace) {
    const PhotonList list = random_cloud(20000, 4, true);
    PhotonMap with(list), without(list);
    const float r = 0.05f;
    with.build_occupancy(2.0f * r);
    // Every photon's own neighbourhood is occupied.
    for (size_t i = 0; i < with.size(); ++i) {
        const Vec3 jitter(0.7f * r, -0.6f * r, 0.3f * r);
        ASSERT_TRUE(with.may_have_photons_near(with.position(i) + jitter, r)) << i;
    }
    // Far from the cloud, nothing.
    int skipped = 0;
    Rng rng(9);
    for (int i = 0; i < 1000; ++i) {
        const Vec3 far = Vec3(10.0f) + 5.0f * Vec3(rng.uniform(), rng.uniform(), rng.uniform());
        skipped += !with.may_have_photons_near(far, r);
    }
    EXPECT_GT(skipped, 990) << "hash collisions are rare";
    // Estimates are the same with and without the table.
    PhotonMapConfig c;
    c.max_radius = r;
    PhotonQuery qa, qb;
    for (int i = 0; i < 500; ++i) {
        const Vec3 p = 2.0f * Vec3(rng.uniform(), rng.uniform(), rng.uniform()) - Vec3(1.0f);
        EXPECT_EQ(with.estimate_irradiance(p, Vec3(0, 1, 0), c, qa).r,
                  without.estimate_irradiance(p, Vec3(0, 1, 0), c, qb).r);
    }
}

TEST(PhotonMapTest, EmptyMapAnswersEverything) {
    const PhotonMap map(PhotonList{});
    PhotonQuery scratch;
    EXPECT_EQ(map.size(), 0u);
    EXPECT_TRUE(map.knn({0, 0, 0}, 8, 1.0f, scratch).empty());
    EXPECT_TRUE(map.within_radius({0, 0, 0}, 1.0f, scratch).empty());
    PhotonMapConfig c;
    float r = 0.0f;
    EXPECT_TRUE(map.estimate_irradiance({0, 0, 0}, {0, 0, 1}, c, scratch, &r).is_black());
    EXPECT_EQ(r, c.max_radius);
    EXPECT_GT(map.memory_bytes(), 0u);
}

// ----------------------------------------------------------------- storage

TEST(PhotonMapTest, MemoryPerPhotonIsAtMost48Bytes) {
    const PhotonMap map(random_cloud(100000, 3, true));
    const double per_photon = static_cast<double>(map.memory_bytes()) / map.size();
    std::printf(
        "photon map: %.2f bytes per photon (10^5 photons, index included), built in %.3f s\n",
        per_photon, map.build_seconds());
    EXPECT_LE(per_photon, 48.0);
    EXPECT_GE(per_photon, 26.0 + 12.0);  // the arrays and FLANN's per-point vectors alone
    EXPECT_GT(map.build_seconds(), 0.0);
}

TEST(PhotonMapTest, DecodesWhatWasStored) {
    Rng rng(8);
    std::vector<Photon> input;
    for (int i = 0; i < 20000; ++i) {
        Photon p;
        p.position = {rng.uniform(), rng.uniform(), rng.uniform()};
        p.wi = random_unit(rng);
        p.normal = random_unit(rng);
        // Powers over 9 decades (the encoding keeps full precision down to
        // 2^-31 of the largest photon), with channels of different sizes.
        const float scale = std::pow(10.0f, -9.0f * rng.uniform());
        p.power = Color(rng.uniform(), rng.uniform(), rng.uniform()) * scale;
        input.push_back(p);
    }
    input[7].wi = {0, 0, -1};  // the octahedron's folded corners and edges
    input[8].normal = {0, 0, 1};
    input[9].wi = glm::normalize(Vec3(1, -1, 0));
    input[10].power = Color(0.0f);
    input[11].power = Color(1.0f, 0.5f, 0.25f);  // powers of two: exact
    input[12].power = Color(0.5f, 0.125f, 0.0f);
    PhotonList list;
    for (const Photon& p : input) list.photons.push_back(p);
    // The map keeps what the list stores, exactly: its directions' codes and
    // its powers' mantissas.
    const PhotonMap map(list);
    std::map<std::tuple<float, float, float>, size_t> by_position;
    float map_scale = 0.0f;  // the largest channel of all
    for (size_t i = 0; i < input.size(); ++i) {
        const Vec3& x = input[i].position;
        by_position[{x.x, x.y, x.z}] = i;
        map_scale = std::max(map_scale, input[i].power.max_component());
    }
    int top = 0;
    std::frexp(map_scale, &top);
    const float pow2_scale = std::ldexp(1.0f, top);
    // Angle between unit vectors, accurate for small angles.
    const auto angle = [](const Vec3& a, const Vec3& b) {
        const glm::dvec3 da(a), db(b);
        return std::atan2(glm::length(glm::cross(da, db)), glm::dot(da, db));
    };
    double max_wi = 0.0, max_normal = 0.0;
    for (size_t i = 0; i < map.size(); ++i) {
        const Vec3 x = map.position(i);
        const size_t j = by_position.at({x.x, x.y, x.z});
        const Photon& p = input[j];
        const Photon stored = list.photons[j];
        EXPECT_EQ(map.wi(i), stored.wi);
        EXPECT_EQ(map.normal(i), stored.normal);
        // Above the map's floor, 2^-31 of its scale (the least power of two
        // above the largest channel), the list's mantissas carry over.
        if (stored.power.max_component() >= pow2_scale * 0x1p-31f) {
            EXPECT_EQ(map.power(i), stored.power) << "photon " << j;
        }
        max_wi = std::max(max_wi, angle(map.wi(i), p.wi));
        max_normal = std::max(max_normal, angle(map.normal(i), p.normal));
        const Color got = map.power(i);
        const float largest = p.power.max_component();
        for (int c = 0; c < 3; ++c) {
            // Shared exponent: each channel in the list to within a step
            // (rounded at random), largest / 255; in the map to half its
            // smallest step, 2^-40 of its scale, below its floor.
            EXPECT_NEAR(got[c], p.power[c], largest * (1.001f / 255.0f) + pow2_scale * 0x1p-40f)
                << "photon " << i;
        }
    }
    // Octahedral codes of 12 and 10 bits per coordinate: at most 0.0593
    // and 0.236 degrees off, the largest errors over 2 10^7 random unit
    // vectors (mapping/photons.h).
    EXPECT_LT(max_wi, 0.06 * kPi / 180.0);
    EXPECT_LT(max_normal, 0.24 * kPi / 180.0);
    for (size_t i = 0; i < map.size(); ++i) {
        const Vec3 x = map.position(i);
        for (const int j : {11, 12}) {
            if (x == input[j].position) {
                EXPECT_EQ(map.power(i), input[j].power);
            }
        }
    }
}

// ------------------------------------------------------- density estimation

// Photons uniform on the unit square z = 0, total power Phi_total, so that
// E = Phi_total / 1 m^2 everywhere. Queries on a grid whose spacing exceeds
// twice the search radius, so that the estimates are nearly independent.
// The k-NN estimate is unbiased (see mapping/photon_map.h) with relative
// standard error sqrt((1 + s_K^2) / (k - 2)) ~ 1/sqrt(k); the mean of M
// queries must be within 4 standard errors of the truth, and the spread of
// the queries must match the predicted standard error to 25% (the sample
// spread of M = 256 queries is itself good to ~5%; 400k photons on the square
// are binomial, not Poisson, which lowers the spread slightly).
TEST(PhotonMapTest, UniformIrradianceWithinCountTolerance) {
    const int n = 400000;
    const Color phi_total(2.0f, 1.0f, 0.5f);
    Rng rng(1);
    PhotonList list;
    add_rectangle(list, rng, n, {0, 0, 0}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, 1}, phi_total / n);
    const PhotonMap map(list);
    for (KernelType kernel : kAllKernels) {
        for (const int k : {16, 64, 256}) {
            PhotonMapConfig c;
            c.kernel = kernel;
            c.k = k;
            c.max_radius = 0.2f;
            PhotonQuery scratch;
            testing::RunningStats ratio, hue;
            float r = 0.0f;
            const int grid = 16;
            for (int i = 0; i < grid; ++i) {
                for (int j = 0; j < grid; ++j) {
                    const Vec3 p(0.2f + 0.6f * (i + 0.5f) / grid, 0.2f + 0.6f * (j + 0.5f) / grid,
                                 0.0f);
                    const Color E = map.estimate_irradiance(p, {0, 0, 1}, c, scratch, &r);
                    ASSERT_LT(2.0f * r, 0.6f / grid) << "discs overlap";
                    ratio.add(E.r / phi_total.r);
                    // Each photon's mantissas are rounded at random
                    // (mapping/photons.h): red's to 1/256 of it, green's,
                    // half as large, to 1/128, so any estimate's g / r is
                    // within 0.5 (1/128 + 1/256) of 0.5, and on average 0.5.
                    EXPECT_NEAR(E.g / E.r, 0.5f, 0.5f * (1.0f / 128 + 1.0f / 256));
                    hue.add(E.g / E.r);
                }
            }
            EXPECT_NEAR(hue.mean, 0.5, 4.0 * hue.standard_error() + 1e-7) << "green is unbiased";
            const double rel_se = std::sqrt((1.0 + kernel_weight_variance(kernel)) / (k - 2));
            std::printf(
                "%-12s k=%3d: mean E / E_true %.4f (+- %.4f), spread %.4f (predicted %.4f)\n",
                kernel_name(kernel), k, ratio.mean,
                rel_se / std::sqrt(static_cast<double>(ratio.n)), std::sqrt(ratio.variance()),
                rel_se);
            EXPECT_NEAR(ratio.mean, 1.0, 4.0 * rel_se / std::sqrt(static_cast<double>(ratio.n)))
                << kernel_name(kernel) << " k=" << k;
            EXPECT_NEAR(std::sqrt(ratio.variance()) / rel_se, 1.0, 0.25)
                << kernel_name(kernel) << " k=" << k;
        }
    }
}

TEST(PhotonMapTest, DiffuseRadianceIsAlbedoOverPiTimesIrradiance) {
    Rng rng(2);
    PhotonList list;
    add_rectangle(list, rng, 50000, {0, 0, 0}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, 1},
                  Color(1e-5f, 2e-5f, 3e-5f));
    const PhotonMap map(list);
    const Material white = DiffuseBsdf{Color(0.75f, 0.5f, 0.25f)};
    PhotonMapConfig c;
    PhotonQuery scratch;
    const Frame shading(Vec3(0, 0, 1));
    for (int q = 0; q < 50; ++q) {
        const Vec3 p(0.1f + 0.8f * rng.uniform(), 0.1f + 0.8f * rng.uniform(), 0.0f);
        const Vec3 wo_local = sample_cosine_hemisphere(rng.uniform2());
        float r_l = 0.0f, r_e = 0.0f;
        const Color L =
            map.estimate_radiance(p, {0, 0, 1}, shading, wo_local, white, c, scratch, &r_l);
        const Color E = map.estimate_irradiance(p, {0, 0, 1}, c, scratch, &r_e);
        EXPECT_EQ(r_l, r_e);
        ASSERT_GT(E.r, 0.0f);
        for (int ch = 0; ch < 3; ++ch) {
            EXPECT_NEAR(L[ch], std::get<DiffuseBsdf>(white).albedo[ch] * kInvPi * E[ch],
                        1e-5f * E[ch]);
        }
    }
}

// Photons all arrive from one direction wi0: the Phong radiance is f(wo, wi0)
// times the irradiance, and much larger toward the mirror direction of wi0.
TEST(PhotonMapTest, PhongRadianceDependsOnDirection) {
    const Vec3 wi0 = glm::normalize(Vec3(0.5f, 0.0f, 1.0f));
    Rng rng(3);
    PhotonList list;
    add_rectangle(list, rng, 50000, {0, 0, 0}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, 1}, Color(1e-5f));
    list.photons.update([&](Photon& p) { p.wi = wi0; });
    const PhotonMap map(list);
    const Material satin = PhongBsdf{Color(0.2f), Color(0.6f), 30.0f};
    PhotonMapConfig c;
    PhotonQuery scratch;
    const Frame shading(Vec3(0, 0, 1));
    const Vec3 p(0.5f, 0.5f, 0.0f);
    const Color E = map.estimate_irradiance(p, {0, 0, 1}, c, scratch);
    const Vec3 mirror(-wi0.x, -wi0.y, wi0.z);
    const Vec3 away = glm::normalize(Vec3(0.5f, 0.3f, 1.0f));
    for (const Vec3& wo : {mirror, away, Vec3(0, 0, 1)}) {
        const Color L = map.estimate_radiance(p, {0, 0, 1}, shading, wo, satin, c, scratch);
        const Color f = bsdf_f(satin, wo, wi0, TransportMode::Radiance);
        // The stored wi is off by up to 0.0593 degrees (mapping/photons.h),
        // which moves the lobe cos^30(alpha) by up to 30 tan(alpha) times
        // that angle, alpha the angle from the mirror direction.
        const float alpha = std::acos(std::min(1.0f, glm::dot(wo, mirror)));
        const float lobe = 30.0f * std::tan(alpha) * (0.0593f * kPi / 180.0f);
        EXPECT_NEAR(L.r, f.r * E.r, (2e-3f + lobe) * f.r * E.r);
    }
    EXPECT_GT(map.estimate_radiance(p, {0, 0, 1}, shading, mirror, satin, c, scratch).r,
              10.0f * map.estimate_radiance(p, {0, 0, 1}, shading, away, satin, c, scratch).r);
}

// A two-sided wall 1e-3 thick: its two faces are 1e-3 apart with opposite
// normals, far less than the search radius. Each face sees only its photons,
// whichever of the tests (normal, or the side of wi alone) is on.
TEST(PhotonMapTest, ThinWallDoesNotLeak) {
    const float half = 0.5e-3f;
    const int n = 100000;
    const float E_top = 3.0f, E_bottom = 0.25f;
    Rng rng(4);
    PhotonList list;
    add_rectangle(list, rng, n, {0, 0, half}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, 1},
                  Color(E_top / n));
    add_rectangle(list, rng, n, {0, 0, -half}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, -1},
                  Color(E_bottom / n));
    const PhotonMap map(list);
    PhotonList top_only(list);
    top_only.photons.resize(n);
    const PhotonMap top_map(top_only);
    PhotonMapConfig normal_test;  // defaults: normal_cos = 0.8
    PhotonMapConfig side_only;
    side_only.normal_cos = -1.0f;
    side_only.plane_tolerance = 1e6f;
    const Material white = DiffuseBsdf{Color(1.0f)};
    PhotonQuery scratch;
    for (const PhotonMapConfig& c : {normal_test, side_only}) {
        testing::RunningStats top, bottom;
        for (int q = 0; q < 100; ++q) {
            const float x = 0.1f + 0.8f * rng.uniform(), y = 0.1f + 0.8f * rng.uniform();
            const Vec3 wo_local = sample_cosine_hemisphere(rng.uniform2());
            // Top face: the map with both faces gives what the top face alone gives.
            const Frame up(Vec3(0, 0, 1));
            const Color L_top =
                map.estimate_radiance({x, y, half}, {0, 0, 1}, up, wo_local, white, c, scratch);
            const Color L_alone =
                top_map.estimate_radiance({x, y, half}, {0, 0, 1}, up, wo_local, white, c, scratch);
            EXPECT_NEAR(L_top.r, L_alone.r, 1e-5f * L_alone.r);
            // Bottom face, seen from below; n_geometric given as +z, flipped toward wo.
            const Frame down(Vec3(0, 0, -1));
            const Color L_bottom =
                map.estimate_radiance({x, y, -half}, {0, 0, 1}, down, wo_local, white, c, scratch);
            top.add(L_top.r * kPi);
            bottom.add(L_bottom.r * kPi);
        }
        // Each face's own irradiance, to the count tolerance of k = 64 with
        // the Epanechnikov kernel (mean of 100 queries, whose discs may
        // overlap: 6 standard errors).
        const double tol = 6.0 * std::sqrt(4.0 / 3.0 / (c.k - 2)) / 10.0;
        EXPECT_NEAR(top.mean / E_top, 1.0, tol);
        EXPECT_NEAR(bottom.mean / E_bottom, 1.0, tol);
    }
}

// A floor z = 0 meets a wall x = 0 lit 8 times brighter (a power of two, so
// that the floor's photons are encoded exactly alike in both maps). Near the corner the
// floor's estimate must not take the wall's photons: with the normal test,
// or with the plane test alone, it stays that of the floor alone; with
// neither, it leaks (the control that shows the tests matter).
TEST(PhotonMapTest, CornerDoesNotLeak) {
    const int n = 100000;
    Rng rng(9);
    PhotonList floor_only;
    add_rectangle(floor_only, rng, n, {0, 0, 0}, {1, 0, 0}, 1, {0, 1, 0}, 1, {0, 0, 1},
                  Color(1.0f / n));
    PhotonList both(floor_only);
    add_rectangle(both, rng, n, {0, 0, 0}, {0, 1, 0}, 1, {0, 0, 1}, 1, {1, 0, 0}, Color(8.0f / n));
    const PhotonMap floor_map(floor_only), map(both);
    PhotonMapConfig normal_test;
    PhotonMapConfig plane_only;
    plane_only.normal_cos = -1.0f;
    PhotonMapConfig no_test = plane_only;
    no_test.plane_tolerance = 1e6f;
    PhotonQuery scratch;
    const Vec3 up(0, 0, 1);
    double plane_only_excess = 0.0, no_test_excess = 0.0;
    for (int q = 0; q < 50; ++q) {
        const Vec3 p(0.002f + 0.01f * rng.uniform(), 0.1f + 0.8f * rng.uniform(), 0.0f);
        const float alone = floor_map.estimate_irradiance(p, up, normal_test, scratch).r;
        EXPECT_NEAR(map.estimate_irradiance(p, up, normal_test, scratch).r, alone, 1e-5f * alone);
        const float alone_p = floor_map.estimate_irradiance(p, up, plane_only, scratch).r;
        plane_only_excess += map.estimate_irradiance(p, up, plane_only, scratch).r / alone_p - 1.0;
        const float alone_n = floor_map.estimate_irradiance(p, up, no_test, scratch).r;
        no_test_excess += map.estimate_irradiance(p, up, no_test, scratch).r / alone_n - 1.0;
    }
    std::printf("corner: mean excess over the floor alone: plane test only %.3f, no test %.3f\n",
                plane_only_excess / 50.0, no_test_excess / 50.0);
    // The plane test keeps a sliver of the wall up to plane_tolerance * r high.
    EXPECT_LT(plane_only_excess / 50.0, 0.5);
    EXPECT_GT(no_test_excess / 50.0, 1.0);
}

PhotonList coincident(int count) {
    PhotonList list;
    for (int i = 0; i < count; ++i) {
        list.photons.push_back({{0.5f, 0.5f, 0}, {0, 0, 1}, {0, 0, 1}, Color(1.0f), 0, 0, {}});
    }
    return list;
}

// k photons at one point have no density: the estimate is black, not NaN.
TEST(PhotonMapTest, CoincidentPhotonsGiveNoNaN) {
    PhotonMapConfig c;
    const PhotonMap map(coincident(2 * c.k));
    PhotonQuery scratch;
    float r = -1.0f;
    const Color E = map.estimate_irradiance({0.5f, 0.5f, 0}, {0, 0, 1}, c, scratch, &r);
    EXPECT_TRUE(E.is_black());
    EXPECT_EQ(r, 0.0f);
}

// Fewer than k photons within max_radius: r is max_radius and all count.
TEST(PhotonMapTest, FewerThanKPhotonsUseMaxRadius) {
    PhotonMapConfig c;
    const int count = c.k / 2;
    const PhotonMap map(coincident(count));
    PhotonQuery scratch;
    float r = -1.0f;
    const Color E =
        map.estimate_irradiance({0.5f, 0.5f + 0.5f * c.max_radius, 0}, {0, 0, 1}, c, scratch, &r);
    EXPECT_EQ(r, c.max_radius);
    EXPECT_NEAR(E.r, count * kernel_weight(c.kernel, 0.5f * c.max_radius, c.max_radius),
                1e-3f * E.r);
}

// A depth budget keeps only the photons of at most max_bounces specular
// bounces, and the estimate is then that of a map holding only those: the k
// nearest are taken among them, not thinned out of all.
TEST(PhotonMapTest, BounceBudgetEstimatesFromTheShallowPhotonsOnly) {
    PhotonList all = random_cloud(30000, 6, true);
    PhotonList shallow;
    for (size_t i = 0; i < all.photons.size(); ++i) {
        Photon p = all.photons[i];
        p.bounces = static_cast<uint16_t>(1 + i % 3);  // 1, 2, 3
        all.photons.set(i, p);
        if (p.bounces <= 2) shallow.photons.push_back(p);
    }
    const PhotonMap map(all), shallow_map(shallow);
    std::map<int, size_t> counts;
    for (size_t i = 0; i < map.size(); ++i) ++counts[map.bounces(i)];
    EXPECT_EQ(counts, (std::map<int, size_t>{{1, 10000}, {2, 10000}, {3, 10000}}));
    PhotonMapConfig c;
    c.max_radius = 0.2f;
    PhotonQuery qa, qb;
    Rng rng(12);
    for (int i = 0; i < 300; ++i) {
        const Vec3 p(rng.uniform(), rng.uniform(), 0.0f);  // on the z = 0 rectangle
        float ra = 0.0f, rb = 0.0f;
        const float budget = map.estimate_irradiance(p, {0, 0, 1}, c, qa, &ra, {0.0f, 2}).r;
        const float alone = shallow_map.estimate_irradiance(p, {0, 0, 1}, c, qb, &rb).r;
        ASSERT_GT(alone, 0.0f);
        EXPECT_EQ(ra, rb) << "the same k nearest photons";
        EXPECT_NEAR(budget, alone, 1e-5f * alone);
        EXPECT_EQ(map.estimate_irradiance(p, {0, 0, 1}, c, qa, nullptr, {0.0f, 3}).r,
                  map.estimate_irradiance(p, {0, 0, 1}, c, qb).r)
            << "a budget above every photon's depth changes nothing";
        EXPECT_TRUE(map.estimate_irradiance(p, {0, 0, 1}, c, qa, nullptr, {0.0f, 0}).is_black());
    }
}

// ------------------------------------------------------------ configuration

TEST(PhotonMapConfigTest, ValidateRejectsImpossibleValues) {
    PhotonMapConfig c;
    c.validate();
    c.k = 0;
    EXPECT_THROW(c.validate(), InputError);
    c = PhotonMapConfig{};
    c.max_radius = -1.0f;
    EXPECT_THROW(c.validate(), InputError);
    c = PhotonMapConfig{};
    c.normal_cos = 2.0f;
    EXPECT_THROW(c.validate(), InputError);
    c = PhotonMapConfig{};
    c.plane_tolerance = NAN;
    EXPECT_THROW(c.validate(), InputError);
}

}  // namespace
}  // namespace caustica
