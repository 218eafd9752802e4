// End-to-end tests of the gathering pass on scenes with known answers
// (docs/style.md, point 14): each compares an estimate with the analytic value
// within a bound derived from the estimator's own noise. The pass's
// structural checks (threads, layers, stopping) are in test_gathering_pass.cpp.
#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::estimate_region;
using testing::scene_from_string;

constexpr double kSigmas = 4.5;  // per-test bound on |estimate - truth| in standard errors

// Inside a closed diffuse sphere of radius R and albedo rho with a point light
// of intensity I at its centre, every wall point receives I / R^2 directly
// and pi L from the (uniformly bright) rest of the wall, so
//   L = rho / pi (I / R^2 + pi L)  =>  L = rho I / (pi R^2 (1 - rho)),
// and the direct part is rho I / (pi R^2). With rho = 0.5, I = pi, R = 1: L = 1.
TEST(AnalyticScenes, FurnaceSphereWithPointLight) {
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0.0, 0.0, 0.5]
        look_at = [0.0, 0.0, -1.0]
        fov_y = 60.0
        resolution = [8, 8]
        [materials.wall]
        type = "diffuse"
        albedo = 0.5
        [[shapes]]
        type = "sphere"
        material = "wall"
        center = [0, 0, 0]
        radius = 1.0
        [[lights]]
        type = "point"
        position = [0, 0, 0]
        intensity = 3.14159265358979
    )");
    GatherConfig config;
    config.max_depth = 64;  // truncation error 0.5^64
    const auto est = estimate_region(scene, config, 0, 0, 8, 8, 256);
    const auto& direct = est.per_class[static_cast<int>(PathClass::Direct)];
    EXPECT_NEAR(direct.mean, 0.5, 1e-4) << "direct light is exact: no sampling noise";
    EXPECT_NEAR(est.total.mean, 1.0, kSigmas * est.total.standard_error())
        << "standard error " << est.total.standard_error();
    EXPECT_LT(est.total.standard_error(), 0.01);
}

// A diffuse floor under a sphere light of radius r and radiance L: a point
// that sees the whole sphere above its horizon receives
//   E = pi L (r / d)^2 cos(theta)  (= pi L sin^2(alpha) straight below),
// d the distance to the centre and theta the angle to the normal, so the
// floor's radiance is rho L r^2 cos(theta) / d^2. The camera is placed so
// that it sees only the floor, never the light.
struct SphereLightCase {
    float floor_y;   // height of the floor (large values test ray offsets far from the origin)
    float above;     // height of the light's centre above the floor
    float radius;
};

class IrradianceUnderSphereLight : public ::testing::TestWithParam<SphereLightCase> {};

TEST_P(IrradianceUnderSphereLight, MatchesClosedForm) {
    const auto [y0, h, r] = GetParam();
    char toml[1024];
    std::snprintf(toml, sizeof toml, R"(
        [camera]
        position = [0.0, %g, %g]
        look_at = [0.0, %g, 0.0]
        fov_y = 30.0
        resolution = [24, 24]
        [materials.floor]
        type = "diffuse"
        albedo = 0.8
        [[shapes]]
        type = "quad"
        material = "floor"
        vertices = [[-10, %g, -10], [-10, %g, 10], [10, %g, 10], [10, %g, -10]]
        [[lights]]
        type = "sphere"
        center = [0.0, %g, 0.0]
        radius = %g
        radiance = 10.0
    )", y0 + 0.6f * h, 1.5f * h, y0, y0, y0, y0, y0, y0 + h, r);
    const Scene scene = scene_from_string(toml);
    GatherConfig config;
    config.max_depth = 1;
    const int res = 24;
    // Analytic pixel averages over a 6 x 6 grid of film positions per pixel,
    // for pixels that see the floor and not the light.
    double truth = 0.0;
    const Vec3 c(0.0f, y0 + h, 0.0f);
    for (int y = 0; y < res; ++y) {
        for (int x = 0; x < res; ++x) {
            truth += testing::pixel_average_on_plane(scene.camera, x, y, 6, y0, [&](const Vec3& p) {
                const double d2 = glm::dot(c - p, c - p);
                return 0.8 * 10.0 * r * r * ((c.y - p.y) / std::sqrt(d2)) / d2;
            });
        }
    }
    truth /= res * res;
    const auto est = estimate_region(scene, config, 0, 0, res, res, 32);
    EXPECT_NEAR(est.total.mean, truth, kSigmas * est.total.standard_error() + 1e-4 * truth)
        << "standard error " << est.total.standard_error();
    EXPECT_EQ(est.per_class[static_cast<int>(PathClass::Emission)].mean, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Cases, IrradianceUnderSphereLight,
                         ::testing::Values(SphereLightCase{0.0f, 1.0f, 0.25f},
                                           SphereLightCase{50.0f, 0.2f, 0.05f},
                                           SphereLightCase{-3.0f, 0.05f, 0.02f}));

// The same closed form for several sphere lights of very different
// radiance at once: next-event estimation samples every light when there
// are at most GatheringPass::kEveryLightLimit of them, one by power beyond;
// both, with the MIS weights of BSDF-sampled hits, must add up to the sum.
class IrradianceUnderSeveralLights : public ::testing::TestWithParam<int> {};

TEST_P(IrradianceUnderSeveralLights, AddUpToTheSumOfClosedForms) {
    const int lights = GetParam();
    std::string toml = R"(
        [camera]
        position = [0.0, 0.6, 1.5]
        look_at = [0.0, 0.0, 0.0]
        fov_y = 30.0
        resolution = [16, 16]
        [materials.floor]
        type = "diffuse"
        albedo = 0.8
        [[shapes]]
        type = "quad"
        material = "floor"
        vertices = [[-10, 0, -10], [-10, 0, 10], [10, 0, 10], [10, 0, -10]]
    )";
    struct Sphere {
        Vec3 c;
        float r, L;
    };
    std::vector<Sphere> spheres;
    for (int i = 0; i < lights; ++i) {
        // A faint large light close above the floor, which gives most of the
        // irradiance but holds a few percent of the power (so that sampling
        // by power would pick it rarely), and small bright lights far away.
        const float angle = 2.0f * kPi * i / lights;
        const Sphere s = i == 0 ? Sphere{Vec3(1.0f, 0.5f, 0.3f), 0.3f, 1.0f}
                                : Sphere{Vec3(3.0f * std::cos(angle), 2.0f, -1.0f + 3.0f * std::sin(angle)),
                                         0.03f, 500.0f};
        spheres.push_back(s);
        char light[256];
        std::snprintf(light, sizeof light,
                      "[[lights]]\ntype = \"sphere\"\ncenter = [%.9g, %.9g, %.9g]\n"
                      "radius = %.9g\nradiance = %.9g\n",
                      s.c.x, s.c.y, s.c.z, s.r, s.L);
        toml += light;
    }
    const Scene scene = scene_from_string(toml);
    GatherConfig config;
    config.max_depth = 1;
    const int res = 16;
    double truth = 0.0;
    for (int y = 0; y < res; ++y) {
        for (int x = 0; x < res; ++x) {
            truth += testing::pixel_average_on_plane(scene.camera, x, y, 6, 0.0f, [&](const Vec3& p) {
                double L = 0.0;
                for (const Sphere& s : spheres) {
                    const double d2 = glm::dot(s.c - p, s.c - p);
                    L += 0.8 * s.L * s.r * s.r * ((s.c.y - p.y) / std::sqrt(d2)) / d2;
                }
                return L;
            });
        }
    }
    truth /= res * res;
    const auto est = estimate_region(scene, config, 0, 0, res, res, 64);
    EXPECT_NEAR(est.total.mean, truth, kSigmas * est.total.standard_error() + 1e-4 * truth)
        << lights << " lights; standard error " << est.total.standard_error();
    EXPECT_EQ(est.per_class[static_cast<int>(PathClass::Emission)].mean, 0.0) << "no light in view";
}

INSTANTIATE_TEST_SUITE_P(Lights, IrradianceUnderSeveralLights,
                         ::testing::Values(2, 5, static_cast<int>(GatheringPass::kEveryLightLimit) + 3));

// A diffuse floor lit by a point light, seen directly and in a plane mirror of
// reflectance R: each pixel's value is (R if through the mirror) * rho / pi *
// I cos(theta) / d^2 at the floor point its ray reaches. Direct lighting only
// (max_depth 2: the mirror bounce and the floor).
TEST(AnalyticScenes, PointLitFloorSeenInPlaneMirror) {
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0.0, 1.0, 1.0]
        look_at = [0.0, 0.2, -1.0]
        fov_y = 20.0
        resolution = [16, 16]
        [materials.floor]
        type = "diffuse"
        albedo = 0.7
        [materials.mirror]
        type = "mirror"
        reflectance = 0.8
        [[shapes]]
        type = "quad"
        material = "floor"
        vertices = [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]]
        [[shapes]]
        type = "quad"
        material = "mirror"
        vertices = [[-2, 0, -1], [2, 0, -1], [2, 2, -1], [-2, 2, -1]]
        [[lights]]
        type = "point"
        position = [0.0, 1.0, 0.0]
        intensity = 2.0
    )");
    GatherConfig config;
    config.max_depth = 2;
    const int res = 16;
    const Vec3 light(0.0f, 1.0f, 0.0f);
    double truth = 0.0;
    int through_mirror = 0;
    for (int y = 0; y < res; ++y) {
        for (int x = 0; x < res; ++x) {
            for (int j = 0; j < 6; ++j) {
                for (int i = 0; i < 6; ++i) {
                    const Ray r = scene.camera.generate_ray(
                        Vec2(x + (i + 0.5f) / 6.0f, y + (j + 0.5f) / 6.0f), Vec2(0.5f));
                    Vec3 o = r.o, d = r.d;
                    double scale = 1.0;
                    const float t_floor = -o.y / d.y, t_mirror = (-1.0f - o.z) / d.z;
                    if (t_mirror > 0 && t_mirror < t_floor) {
                        o = o + t_mirror * d;
                        d.z = -d.z;
                        scale = 0.8;
                        ++through_mirror;
                    }
                    ASSERT_LT(d.y, 0.0f);
                    const Vec3 p = o + (-o.y / d.y) * d;
                    // The floor ends at |x|, |z| = 3; the light is inside the
                    // mirror's half-space, so nothing shadows the floor.
                    ASSERT_LT(std::abs(p.z), 3.0f);
                    const double d2 = glm::dot(light - p, light - p);
                    truth += scale * 0.7 / kPi * 2.0 * (light.y / std::sqrt(d2)) / d2;
                }
            }
        }
    }
    ASSERT_GT(through_mirror, res * res * 36 / 4) << "the test must look through the mirror";
    truth /= res * res * 36.0;
    const auto est = estimate_region(scene, config, 0, 0, res, res, 16);
    EXPECT_NEAR(est.total.mean, truth, kSigmas * est.total.standard_error() + 2e-4 * truth);
    EXPECT_NEAR(est.per_class[static_cast<int>(PathClass::Direct)].mean, est.total.mean, 1e-9);
}

}  // namespace
}  // namespace caustica
