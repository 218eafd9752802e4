// The shooting pass (docs/style.md, points 13 and 14): stored caustic flux against
// analytic values (a spot light through a glass slab, a point light in a
// mirror), targeted against untargeted emission, the targeting mixture's
// sampler against its pdf, determinism across thread counts, and what must
// never be stored.
//
// Error bounds come from the photons themselves: path i contributes
// X_i = N Phi_i (Phi_i the power it stored, 0 if none), the stored flux is
// S = mean(X), and its standard error is sqrt((N sum Phi_i^2 - S^2) / (N - 1)).
// That is the independent-sample error; the Sobol' streams are at least as
// good, so kSigmas standard errors is a conservative bound.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cstdio>
#include <cstring>

#include "core/error.h"
#include "passes/shooting_pass.h"
#include "tests/chi2.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;

constexpr double kSigmas = 4.5;

double sq(double x) { return x * x; }

struct Flux {
    double phi[3] = {0, 0, 0};  // stored power per channel, W
    double se[3] = {0, 0, 0};   // its standard error
};

// Stored flux on one surface (surface < 0: all), with its standard error.
Flux stored_flux(const PhotonList& list, int surface = -1) {
    Flux f;
    const double n = static_cast<double>(list.paths_emitted);
    double sum2[3] = {0, 0, 0};
    for (const Photon& p : list.photons) {
        if (surface >= 0 && p.surface != static_cast<uint32_t>(surface)) continue;
        for (int c = 0; c < 3; ++c) {
            f.phi[c] += p.power[c];
            sum2[c] += static_cast<double>(p.power[c]) * p.power[c];
        }
    }
    for (int c = 0; c < 3; ++c) {
        f.se[c] =
            n > 1 ? std::sqrt(std::max(0.0, (n * sum2[c] - f.phi[c] * f.phi[c]) / (n - 1))) : 0.0;
    }
    return f;
}

PhotonList shoot(const Scene& scene, uint64_t photons, bool target, uint64_t seed = 1,
                 ShootStats* stats = nullptr, int rr_depth = 4) {
    ShootingConfig config;
    config.photons = photons;
    config.target_specular = target;
    config.rr_depth = rr_depth;
    return ShootingPass(scene, config, seed).run(stats);
}

const char* kHeader = R"(
    [camera]
    position = [0, 1, 6]
    look_at = [0, 1, 0]
    fov_y = 40
    resolution = [4, 4]
    [materials.white]
    type = "diffuse"
    albedo = 0.5
)";

using testing::box;
using testing::quad;
using testing::vec;

// The same box as a Wavefront OBJ with per-face vertex normals, so that the
// mesh path (interpolated shading normals) is traced.
std::string box_obj(const Vec3& lo, const Vec3& hi) {
    std::string obj;
    char line[128];
    for (int i = 0; i < 8; ++i) {
        std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", (i & 1) ? hi.x : lo.x,
                      (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z);
        obj += line;
    }
    obj += "vn 0 1 0\nvn 0 -1 0\nvn 1 0 0\nvn -1 0 0\nvn 0 0 1\nvn 0 0 -1\n";
    // Corners as in box(), 1-based vertex index = 1 + x + 2 y + 4 z.
    const int faces[6][4][3] = {
        {{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}}, {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}},
        {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}}, {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}},
        {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}, {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}};
    for (int f = 0; f < 6; ++f) {
        obj += "f";
        for (const auto& c : faces[f]) {
            std::snprintf(line, sizeof line, " %d//%d", 1 + c[0] + 2 * c[1] + 4 * c[2], f + 1);
            obj += line;
        }
        obj += "\n";
    }
    return obj;
}

// A large diffuse floor at y = 0 facing up.
std::string floor_quad(float half) {
    return quad("white", Vec3(-half, 0, -half), Vec3(-half, 0, half), Vec3(half, 0, half),
                Vec3(half, 0, -half));
}

// ---------------------------------------------------------------- slab

using testing::fresnel;
using testing::simpson;
using testing::slab_transmittance;
using testing::smoothstep_d;

struct SlabCase {
    const char* name;
    Color absorption;
    int rr_depth;
    bool mesh;  // the slab as an OBJ triangle mesh instead of six quads
};

void PrintTo(const SlabCase& c, std::ostream* os) { *os << c.name; }

class SlabFlux : public ::testing::TestWithParam<SlabCase> {};

// A spot light straight down through a glass slab (a closed box) onto a large
// floor: the flux stored on the floor is the spot's power weighted by the
// slab's transmittance, integrated over the spot's directions,
//   Phi = 2 pi I integral over cos_outer..1 of smoothstep(cos) T(cos) dcos.
// Photons reflected back up hit nothing and are lost.
TEST_P(SlabFlux, MatchesAnalyticTransmittance) {
    const SlabCase& c = GetParam();
    const double eta = 1.5, thickness = 0.3, intensity = 4.0;
    const double outer = 20.0, falloff = 10.0;  // half-angle and smooth edge, degrees
    char spot[512];
    std::snprintf(spot, sizeof spot, R"(
        [materials.glass]
        type = "dielectric"
        ior = %g
        absorption = [%g, %g, %g]
        [[lights]]
        type = "spot"
        position = [0, 2, 0]
        direction = [0, -1, 0]
        intensity = %g
        cone_angle = %g
        falloff = %g
    )",
                  eta, c.absorption.r, c.absorption.g, c.absorption.b, intensity, 2.0 * outer,
                  falloff);
    const Vec3 lo(-1, 1, -1), hi(1, 1.3f, 1);
    testing::TempDir dir;
    const std::string slab =
        c.mesh ? (dir.write("slab.obj", box_obj(lo, hi)),
                  "[[shapes]]\ntype = \"mesh\"\nmaterial = \"glass\"\nfile = \"slab.obj\"\n")
               : box("glass", lo, hi);
    const Scene scene = scene_from_string(std::string(kHeader) + spot + slab + floor_quad(10.0f),
                                          dir.path().string());
    const int floor_index = c.mesh ? 1 : 6;
    if (c.mesh) {
        ASSERT_FALSE(std::get<MeshGeometry>(scene.shapes[0].geometry).normals.empty())
            << "the mesh keeps its vertex normals";
    }
    for (int i = 0; i < (c.mesh ? 0 : 6); ++i) {  // the box's quads face outward
        const auto& q = std::get<QuadGeometry>(scene.shapes[i].geometry);
        const Vec3 centre = 0.25f * (q.v[0] + q.v[1] + q.v[2] + q.v[3]);
        ASSERT_GT(glm::dot(q.normal(), centre - Vec3(0, 1.15f, 0)), 0.0f) << "face " << i;
    }

    const double cos_outer = std::cos(outer * kPi / 180.0);
    const double cos_inner = std::cos((outer - falloff) * kPi / 180.0);
    const double power = light_power(scene.lights[0], scene.shapes).average();
    for (const bool target : {false, true}) {
        ShootStats stats;
        const PhotonList list = shoot(scene, 200000, target, 3, &stats, c.rr_depth);
        EXPECT_EQ(stats.paths_emitted, 200000u);
        EXPECT_EQ(stats.photons_stored, list.photons.size());
        const Flux f = stored_flux(list, floor_index);
        EXPECT_EQ(stored_flux(list).phi[0], f.phi[0]) << "photons only land on the floor";
        for (int ch = 0; ch < 3; ++ch) {
            const double sigma = c.absorption[ch];
            const auto integrand = [&](double mu) {
                return smoothstep_d(cos_outer, cos_inner, mu) *
                       slab_transmittance(mu, eta, sigma, thickness);
            };
            const double expected = 2.0 * kPi * intensity *
                                    (simpson(integrand, cos_outer, cos_inner, 2000) +
                                     simpson(integrand, cos_inner, 1.0, 2000));
            EXPECT_NEAR(f.phi[ch], expected, kSigmas * f.se[ch])
                << c.name << (target ? " targeted" : " untargeted") << ", channel " << ch
                << ": ratio " << f.phi[ch] / expected << ", standard error " << f.se[ch] / expected
                << " of the expected value";
            std::printf(
                "[ slab %-10s %-10s ch %d ] stored / expected = %.5f +- %.5f "
                "(expected %.5f of the power)\n",
                c.name, target ? "targeted" : "untargeted", ch, f.phi[ch] / expected,
                f.se[ch] / expected, expected / power);
        }
    }
}

INSTANTIATE_TEST_SUITE_P(Shooting, SlabFlux,
                         ::testing::Values(SlabCase{"coloured", Color(0.0f, 0.5f, 2.0f), 4, false},
                                           SlabCase{"grey_rr", Color(1.5f), 1, false},
                                           SlabCase{"mesh", Color(0.0f, 0.5f, 2.0f), 4, true}),
                         [](const ::testing::TestParamInfo<SlabCase>& p) {
                             return std::string(p.param.name);
                         });

// ---------------------------------------------------------------- mirror

// Solid angle of the rectangle [u0, u1] x [v0, v1] in a plane at distance d,
// coordinates relative to the foot of the perpendicular: inclusion-exclusion
// over corner rectangles, each atan(u v / (d sqrt(d^2 + u^2 + v^2))).
double rectangle_solid_angle(double d, double u0, double u1, double v0, double v1) {
    const auto g = [d](double u, double v) {
        return std::atan(u * v / (d * std::sqrt(d * d + u * u + v * v)));
    };
    return g(u1, v1) - g(u0, v1) - g(u1, v0) + g(u0, v0);
}

// A point light beside a vertical mirror whose top edge is below the light:
// every reflected ray heads down onto the floor, so the stored power is
//   Phi = I Omega_mirror R.
TEST(Shooting, PointLightInMirrorStoresIntensityTimesSolidAngleTimesReflectance) {
    const Color R(0.9f, 0.6f, 0.3f);
    const Scene scene =
        scene_from_string(std::string(kHeader) + R"(
        [materials.mirror]
        type = "mirror"
        reflectance = [0.9, 0.6, 0.3]
        [[lights]]
        type = "point"
        position = [0, 1, 0]
        intensity = 3.0
    )" + floor_quad(10.0f) +
                          quad("mirror", Vec3(0.5f, 0, -0.5f), Vec3(0.5f, 0.8f, -0.5f),
                               Vec3(0.5f, 0.8f, 0.5f), Vec3(0.5f, 0, 0.5f)));
    const double omega = rectangle_solid_angle(0.5, -1.0, -0.2, -0.5, 0.5);
    double se_untargeted = 0.0, se_targeted = 0.0;
    for (const bool target : {false, true}) {
        const PhotonList list = shoot(scene, 200000, target);
        const Flux f = stored_flux(list);
        for (int ch = 0; ch < 3; ++ch) {
            const double expected = 3.0 * omega * R[ch];
            EXPECT_NEAR(f.phi[ch], expected, kSigmas * f.se[ch])
                << (target ? "targeted" : "untargeted") << ", channel " << ch;
            std::printf("[ mirror %-10s ch %d ] stored / expected = %.5f +- %.5f\n",
                        target ? "targeted" : "untargeted", ch, f.phi[ch] / expected,
                        f.se[ch] / expected);
        }
        (target ? se_targeted : se_untargeted) = f.se[0];
        for (const Photon& p : list.photons) {
            ASSERT_EQ(p.surface, 0u) << "only the floor is diffuse";
            EXPECT_LT(p.position.x, 0.5f) << "in front of the mirror";
            EXPECT_EQ(p.normal, Vec3(0, 1, 0)) << "arrived from above";
            EXPECT_NEAR(glm::length(p.wi), 1.0f, 1e-5f);
            EXPECT_GT(glm::dot(p.wi, p.normal), 0.0f);
            EXPECT_GT(p.wi.x, 0.0f) << "wi points back toward the mirror";
            EXPECT_GE(p.uv.x, 0.0f);
            EXPECT_LE(p.uv.x, 1.0f);
            EXPECT_GE(p.uv.y, 0.0f);
            EXPECT_LE(p.uv.y, 1.0f);
        }
    }
    // From the light, the mirror fills about 44% of its bounding sphere's cone
    // and 10% of all directions: about 7 times less variance.
    const double variance_ratio = sq(se_untargeted / se_targeted);
    std::printf("[ mirror ] variance untargeted / targeted = %.1f\n", variance_ratio);
    EXPECT_GT(variance_ratio, 4.0);
}

// ---------------------------------------------------------------- targeting

struct LightCase {
    const char* name;
    const char* toml;
    bool needs_ies;
};

void PrintTo(const LightCase& c, std::ostream* os) { *os << c.name; }

std::vector<LightCase> light_cases() {
    return {
        {"point", R"(
            [[lights]]
            type = "point"
            position = [0, 2, 0]
            intensity = [2, 3, 4]
        )",
         false},
        {"spot", R"(
            [[lights]]
            type = "spot"
            position = [0, 2, 0]
            look_at = [0.3, 0, 0]
            intensity = 5
            cone_angle = 120
            falloff = 20
        )",
         false},
        {"ies", R"(
            [[lights]]
            type = "ies"
            file = "down.ies"
            position = [0, 2, 0]
            direction = [0, -1, 0]
            scale = 0.01
        )",
         true},
        {"sphere", R"(
            [[lights]]
            type = "sphere"
            center = [0, 2.2, 0]
            radius = 0.1
            radiance = 40
        )",
         false},
        {"quad_down", R"(
            [[lights]]
            type = "quad"
            vertices = [[-0.2, 2.2, -0.2], [0.2, 2.2, -0.2], [0.2, 2.2, 0.2], [-0.2, 2.2, 0.2]]
            radiance = 20
        )",
         false},
        {"disk_two_sided", R"(
            [[lights]]
            type = "disk"
            center = [0.1, 2.2, 0]
            normal = [1, 0, 0]
            radius = 0.2
            radiance = 20
            two_sided = true
        )",
         false},
    };
}

// Two glass balls, the second partly behind the first as seen from the
// lights (their cones overlap), and a mirror ball, over a diffuse floor.
const char* kBalls = R"(
    [materials.glass]
    type = "dielectric"
    ior = 1.5
    absorption = [0.2, 0.5, 1.0]
    [materials.gold]
    type = "conductor"
    metal = "gold"
    [[shapes]]
    type = "sphere"
    material = "glass"
    center = [0, 1, 0]
    radius = 0.25
    [[shapes]]
    type = "sphere"
    material = "glass"
    center = [0.15, 0.5, 0.1]
    radius = 0.2
    [[shapes]]
    type = "sphere"
    material = "gold"
    center = [-0.6, 0.3, 0.2]
    radius = 0.15
)";

Scene balls_scene(const LightCase& c, const testing::TempDir& dir) {
    if (c.needs_ies) {
        // Axially symmetric, 1000 cd from 0 to 90 degrees, nothing upward.
        dir.write("down.ies",
                  "IESNA:LM-63-2002\n[TEST] test\nTILT=NONE\n"
                  "1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n1000 1000 1000\n");
    }
    return scene_from_string(std::string(kHeader) + kBalls + floor_quad(20.0f) + c.toml,
                             dir.path().string());
}

// Targeted and untargeted emission's stored flux, each channel within
// kSigmas of their combined standard error (and not zero).
void expect_same_flux(const Flux& on, const Flux& off, const std::string& what) {
    for (int ch = 0; ch < 3; ++ch) {
        const double combined = std::sqrt(sq(off.se[ch]) + sq(on.se[ch]));
        EXPECT_GT(on.phi[ch], 0.0) << what;
        EXPECT_NEAR(on.phi[ch], off.phi[ch], kSigmas * combined)
            << what << ", channel " << ch << ": targeted / untargeted = " << on.phi[ch] / off.phi[ch];
    }
}

class TargetingByLight : public ::testing::TestWithParam<LightCase> {};

// Targeted and untargeted emission store the same flux within their combined
// error, and targeting has a much smaller error for the same paths.
TEST_P(TargetingByLight, SameFluxLowerVariance) {
    const LightCase& c = GetParam();
    testing::TempDir dir;
    const Scene scene = balls_scene(c, dir);
    const uint64_t n = 300000;
    ShootStats s_off, s_on;
    const Flux off = stored_flux(shoot(scene, n, false, 5, &s_off));
    const Flux on = stored_flux(shoot(scene, n, true, 6, &s_on));
    expect_same_flux(on, off, c.name);
    const double variance_ratio = sq(off.se[1] / on.se[1]);
    std::printf(
        "[ targeting %-14s ] targeted / untargeted flux = %.4f +- %.4f, variance "
        "untargeted / targeted = %.1f, paths reaching a specular surface %.2f%% -> "
        "%.2f%%\n",
        c.name, on.phi[1] / off.phi[1],
        std::sqrt(sq(off.se[1] / off.phi[1]) + sq(on.se[1] / on.phi[1])), variance_ratio,
        100.0 * s_off.paths_specular / n, 100.0 * s_on.paths_specular / n);
    EXPECT_GT(variance_ratio, 4.0) << c.name;
    EXPECT_GT(s_on.paths_specular, 4 * s_off.paths_specular) << c.name;
}

INSTANTIATE_TEST_SUITE_P(Shooting, TargetingByLight, ::testing::ValuesIn(light_cases()),
                         [](const ::testing::TestParamInfo<LightCase>& p) {
                             return std::string(p.param.name);
                         });

TEST(Shooting, TargetSpheresBoundTheirShapes) {
    const Scene scene = scene_from_string(std::string(kHeader) + kBalls + R"(
        [[shapes]]
        type = "quad"
        material = "glass"
        vertices = [[0, 0, 0], [1, 0, 0], [1, 0, 2], [0, 0, 2]]
        [[shapes]]
        type = "cylinder"
        material = "gold"
        base = [0, 0, 0]
        axis = [0, 1, 0]
        radius = 0.5
        height = 2
    )" + floor_quad(5.0f) + R"(
        [[lights]]
        type = "point"
        position = [0, 3, 0]
        intensity = 1
    )");
    const auto targets = specular_bounding_spheres(scene);
    ASSERT_EQ(targets.size(), 5u) << "the floor is not a target";
    EXPECT_NEAR(targets[0].radius, 0.25f, 1e-3f);
    EXPECT_NEAR(targets[3].radius, std::sqrt(1.25f), 1e-3f);
    EXPECT_NEAR(targets[4].radius, std::sqrt(1.25f), 1e-3f);
    // Every point of every specular shape lies inside its sphere.
    for (size_t i = 0; i < targets.size(); ++i) {
        Rng rng(i);
        for (int k = 0; k < 200; ++k) {
            const AreaSample a =
                sample_area(scene.shapes[i].geometry, rng.uniform(), rng.uniform2());
            EXPECT_LE(glm::length(a.p - targets[i].center), targets[i].radius) << "shape " << i;
        }
    }
}

// The targeting mixture samples what its pdf says (chi-square, Šidák-
// corrected over the cases), including overlapping cones, a point inside a
// bounding sphere, and cones clipped or dropped by the emission cone.
struct ConeCase {
    const char* name;
    std::vector<BoundingSphere> spheres;
    Vec3 p;
    DirectionCone emission;
};

std::vector<ConeCase> cone_cases() {
    return {
        {"overlapping", {{Vec3(0, 0, 2), 0.8f}, {Vec3(0.5f, 0.2f, 2.5f), 1.0f}}, Vec3(0.0f), {}},
        {"inside_one",
         {{Vec3(0.1f, 0, 0), 0.5f}, {Vec3(0, 2, 0), 1.2f}, {Vec3(-2, -1, 0), 1.0f}},
         Vec3(0.0f),
         {}},
        {"hemisphere_clip",
         {{Vec3(0, 0, -2), 1.0f}, {Vec3(2, 0, 0.5f), 1.5f}, {Vec3(0.2f, 0, 0), 0.5f}},
         Vec3(0.0f),
         {Vec3(0, 0, 1), 0.0f}},
        {"spot_clip",
         {{Vec3(0, 0, 1), 3.0f}, {Vec3(0, 3, 1), 1.0f}},
         Vec3(0.0f),
         {glm::normalize(Vec3(0, 0.3f, 1)), 0.8f}},
    };
}

TEST(Shooting, TargetConesChiSquare) {
    const auto cases = cone_cases();
    for (const ConeCase& c : cases) {
        TargetCones cones;
        cones.build(c.spheres, c.p, c.emission);
        ASSERT_FALSE(cones.empty()) << c.name;
        stats::Chi2Options options;
        options.sample_count = 200000;
        // The pdf steps at every cone's edge; Simpson's rule converges only
        // linearly there, so the cells need many sub-intervals.
        options.integration_steps = 128;
        options.num_tests = static_cast<int>(cases.size());
        int pdf_mismatches = 0;  // sampled pdf != pdf(w): only where w is on a cone's edge
        const auto sampler = [&](Rng& rng) -> std::optional<Vec3> {
            float pdf = 0.0f;
            const float uc = rng.uniform();
            const Vec3 w = cones.sample(uc, rng.uniform2(), &pdf);
            pdf_mismatches += pdf != cones.pdf(w);
            return w;
        };
        const auto pdf = [&](const Vec3& w) { return cones.pdf(w); };
        const stats::Chi2Result r = stats::chi2_test(sampler, pdf, options);
        EXPECT_TRUE(r.passed) << c.name << ": " << r.message;
        EXPECT_NEAR(r.pdf_integral, 1.0, 2e-3) << c.name;
        EXPECT_LE(pdf_mismatches, options.sample_count / 100000) << c.name;
        std::printf("[ cones %-15s ] %s\n", c.name, r.message.c_str());
        if (std::string(c.name) == "overlapping") {
            // Negative control: a density that counts overlapping cones once
            // is wrong, and the test sees it.
            double total_solid_angle = 0.0;
            for (const BoundingSphere& b : c.spheres) {
                const double sin2 = sq(b.radius) / glm::dot(b.center - c.p, b.center - c.p);
                total_solid_angle += 2.0 * kPi * (1.0 - std::sqrt(1.0 - sin2));
            }
            const auto once = [&](const Vec3& w) {
                return cones.pdf(w) > 0.0f ? static_cast<float>(1.0 / total_solid_angle) : 0.0f;
            };
            EXPECT_FALSE(stats::chi2_test(sampler, once, options).passed);
        }
    }
    // A sphere behind a one-sided emitter gets no cone at all.
    TargetCones cones;
    const BoundingSphere behind{Vec3(0, 0, -2), 1.0f};
    cones.build(std::span(&behind, 1), Vec3(0.0f), DirectionCone{Vec3(0, 0, 1), 0.0f});
    EXPECT_TRUE(cones.empty());
}

// ------------------------------------------------------- many targets

// Random small spheres in a box: a chandelier's drops.
std::vector<BoundingSphere> random_spheres(size_t n, uint64_t seed) {
    Rng rng(seed);
    std::vector<BoundingSphere> out;
    for (size_t i = 0; i < n; ++i) {
        const Vec2 a = rng.uniform2();
        const float b = rng.uniform();
        out.push_back({Vec3(-1.0f + 2.0f * a.x, 0.5f + 0.5f * b, -1.0f + 2.0f * a.y), 0.01f + 0.04f * rng.uniform()});
    }
    return out;
}

// The disks along d that hold x, found by descending the tree, are those a
// loop over every sphere finds; every leaf lies under exactly one node of a
// cut, which has at most the nodes asked for.
TEST(Shooting, TargetTreeFindsEveryCoveringDiskAndCutsCoverEveryLeafOnce) {
    const std::vector<BoundingSphere> spheres = random_spheres(700, 3);
    const TargetTree tree(spheres);
    ASSERT_EQ(tree.size(), spheres.size());
    Rng rng(8);
    int hits = 0;
    for (int i = 0; i < 20000; ++i) {
        const Vec3 d = sample_uniform_sphere(rng.uniform2());
        // Points on the spheres' disks half the time, anywhere near them otherwise.
        Vec3 x;
        if (i % 2 == 0) {
            const BoundingSphere& s = spheres[static_cast<size_t>(rng.uniform() * spheres.size()) % spheres.size()];
            const Frame f(d);
            const Vec2 q = sample_uniform_disk_concentric(rng.uniform2()) * s.radius;
            x = s.center + f.s * q.x + f.t * q.y;
        } else {
            const Vec2 a = rng.uniform2();
            x = Vec3(-1.2f + 2.4f * a.x, 0.3f + rng.uniform(), -1.2f + 2.4f * a.y);
        }
        int brute = 0;
        for (const BoundingSphere& s : spheres) {
            const Vec3 q = x - s.center;
            const Vec3 perpendicular = q - d * glm::dot(q, d);
            brute += glm::dot(perpendicular, perpendicular) <= s.radius * s.radius * 1.0001f;
        }
        ASSERT_EQ(tree.covering(x, d), brute) << "sample " << i;
        hits += brute;
    }
    EXPECT_GT(hits, 10000);
    for (const Vec3 from : {Vec3(0, 2, 0), Vec3(0, 0.7f, 0), Vec3(3, 0.5f, 1)}) {
        const std::vector<uint32_t> cut = tree.cut(from, TargetCones::kMaxCones);
        ASSERT_FALSE(cut.empty());
        EXPECT_LE(cut.size(), TargetCones::kMaxCones);
        std::vector<int> under(spheres.size(), 0);
        std::vector<uint32_t> stack(cut.begin(), cut.end());
        while (!stack.empty()) {
            const TargetTree::Node& n = tree.nodes()[stack.back()];
            stack.pop_back();
            if (n.right == TargetTree::kLeaf) {
                ++under[n.left];
                continue;
            }
            // A node's sphere holds its children's.
            for (const uint32_t c : {n.left, n.right}) {
                const BoundingSphere& cs = tree.nodes()[c].sphere;
                EXPECT_LE(glm::length(cs.center - n.sphere.center) + cs.radius, n.sphere.radius * 1.00001f);
                stack.push_back(c);
            }
        }
        for (size_t k = 0; k < spheres.size(); ++k) ASSERT_EQ(under[k], 1) << "leaf " << k;
    }
    EXPECT_TRUE(TargetTree(random_spheres(TargetCones::kMaxCones, 1)).cut(Vec3(0), TargetCones::kMaxCones).empty());
    // A spot's cut: every leaf its emission cone reaches lies under a node
    // of the cut, and every node of the cut is reached.
    const Vec3 from(0, 2, 0);
    const DirectionCone spot{glm::normalize(Vec3(0.4f, -1.0f, 0.2f)), std::cos(radians(20.0f))};
    const std::vector<uint32_t> cut = tree.cut(from, TargetCones::kMaxCones, spot);
    std::vector<int> under(spheres.size(), 0);
    std::vector<uint32_t> stack;
    for (const uint32_t n : cut) {
        TargetCones::Cone cone;
        EXPECT_TRUE(TargetCones::cone_toward(tree.nodes()[n].sphere, from, spot, &cone));
        stack.push_back(n);
    }
    while (!stack.empty()) {
        const TargetTree::Node& n = tree.nodes()[stack.back()];
        stack.pop_back();
        if (n.right == TargetTree::kLeaf) {
            ++under[n.left];
        } else {
            stack.push_back(n.left);
            stack.push_back(n.right);
        }
    }
    int reached = 0;
    for (size_t k = 0; k < spheres.size(); ++k) {
        TargetCones::Cone cone;
        if (!TargetCones::cone_toward(spheres[k], from, spot, &cone)) continue;
        ++reached;
        EXPECT_EQ(under[k], 1) << "leaf " << k;
    }
    EXPECT_GT(reached, 10);
    EXPECT_LT(reached, int(spheres.size()) / 2);
}

// The cones of a cut, from points near the one it was made from (an area
// light's), are a density over the sphere of directions (chi-square), and
// every direction toward a sphere lies in one of them.
TEST(Shooting, CutConesAreADensityThatCoversEveryTarget) {
    const std::vector<BoundingSphere> spheres = random_spheres(500, 5);
    const TargetTree tree(spheres);
    const std::vector<uint32_t> cut = tree.cut(Vec3(0, 1.6f, 0), TargetCones::kMaxCones);
    ASSERT_FALSE(cut.empty());
    const std::pair<Vec3, DirectionCone> cases[] = {
        {Vec3(0, 1.6f, 0), DirectionCone{Vec3(0, 0, 1), -1.0f}},        // from where the cut was made
        {Vec3(0.2f, 1.6f, -0.1f), DirectionCone{Vec3(0, -1, 0), 0.0f}},  // another point of a downward emitter
        {Vec3(0, 0.8f, 0), DirectionCone{Vec3(0, 0, 1), -1.0f}},        // among the targets
    };
    for (const auto& [p, emission] : cases) {
        {
            TargetCones cones;
            cones.build(tree, cut, p, emission);
            ASSERT_FALSE(cones.empty());
            EXPECT_LE(cones.size(), TargetCones::kMaxCones);
            Rng rng(2);
            for (const BoundingSphere& s : spheres) {
                // A direction toward a point of the sphere, inside the emission cone.
                const Vec3 w = glm::normalize(s.center + s.radius * 0.99f * sample_uniform_sphere(rng.uniform2()) - p);
                if (glm::dot(w, emission.axis) < emission.cos_max) continue;
                EXPECT_GT(cones.pdf(w), 0.0f);
            }
            stats::Chi2Options options;
            options.sample_count = 100000;
            options.integration_steps = 48;
            options.num_tests = 3;
            const auto sampler = [&](Rng& r) -> std::optional<Vec3> {
                float pdf = 0.0f;
                const float uc = r.uniform();
                return cones.sample(uc, r.uniform2(), &pdf);
            };
            const auto pdf = [&](const Vec3& w) { return cones.pdf(w); };
            const stats::Chi2Result r = stats::chi2_test(sampler, pdf, options);
            EXPECT_TRUE(r.passed) << r.message;
            EXPECT_NEAR(r.pdf_integral, 1.0, 2e-3);
            std::printf("[ cut cones ] %s\n", r.message.c_str());
        }
    }
}

// 150 glass drops (more targets than TargetCones::kMaxCones): targeted
// emission, through each light's cut, stores the flux untargeted emission
// stores, with a much smaller error, from a point light, a quad and the sun.
TEST(Shooting, ManyTargetsKeepTheFluxAndTheGain) {
    std::string drops = R"(
        [materials.glass]
        type = "dielectric"
        ior = 1.5
    )";
    const std::vector<BoundingSphere> spheres = random_spheres(150, 11);
    for (const BoundingSphere& s : spheres) {
        drops += "[[shapes]]\ntype = \"sphere\"\nmaterial = \"glass\"\ncenter = [" + std::to_string(s.center.x) + ", " +
                 std::to_string(s.center.y) + ", " + std::to_string(s.center.z) + "]\nradius = " +
                 std::to_string(s.radius) + "\n";
    }
    const std::pair<const char*, const char*> lights[] = {
        {"point", "[[lights]]\ntype = \"point\"\nposition = [0.1, 1.8, 0]\nintensity = 5\n"},
        {"spot", "[[lights]]\ntype = \"spot\"\nposition = [0.1, 1.8, 0]\nlook_at = [0.5, 0.7, 0.3]\n"
                 "cone_angle = 50\nintensity = 5\n"},
        {"quad", "[[lights]]\ntype = \"quad\"\nvertices = [[-0.3, 2, -0.3], [0.3, 2, -0.3], [0.3, 2, 0.3], [-0.3, 2, 0.3]]\n"
                 "radiance = 20\n"},
        {"sun", "[[lights]]\ntype = \"sun\"\nelevation = 70\nirradiance = 10\n"},
    };
    for (const auto& [name, light] : lights) {
        const Scene scene = scene_from_string(std::string(kHeader) + drops + floor_quad(20.0f) + light);
        const uint64_t n = 300000;
        ShootStats s_off, s_on;
        const Flux off = stored_flux(shoot(scene, n, false, 5, &s_off));
        const Flux on = stored_flux(shoot(scene, n, true, 6, &s_on));
        expect_same_flux(on, off, name);
        const double variance_ratio = sq(off.se[1] / on.se[1]);
        std::printf("[ many targets %-5s ] targeted / untargeted flux = %.4f, variance untargeted / targeted = %.1f\n",
                    name, on.phi[1] / off.phi[1], variance_ratio);
        // From the quad the drops fill much of the lower hemisphere, so
        // targeting gains less there (measured 2.4; 6.9 from the point light).
        EXPECT_GT(variance_ratio, 1.5) << name;
    }
}

// ---------------------------------------------------------------- determinism

TEST(Shooting, SameSeedSameListForAnyThreadCount) {
    testing::TempDir dir;
    const Scene scene = balls_scene(light_cases()[3], dir);  // sphere light
    for (const bool target : {false, true}) {
        PhotonList lists[2];
        ShootStats stats[2];
        for (int t = 0; t < 2; ++t) {
            tbb::task_arena arena(t + 1);
            arena.execute([&] { lists[t] = shoot(scene, 50000, target, 9, &stats[t]); });
        }
        ASSERT_GT(lists[0].photons.size(), 100u);
        ASSERT_EQ(lists[0].photons.size(), lists[1].photons.size());
        static_assert(sizeof(PhotonRecord) == 32, "PhotonRecord has no padding to compare");
        EXPECT_EQ(std::memcmp(lists[0].photons.data(), lists[1].photons.data(),
                              lists[0].photons.size() * sizeof(PhotonRecord)),
                  0);
        EXPECT_EQ(stats[0].rays, stats[1].rays);
        EXPECT_EQ(stats[0].paths_specular, stats[1].paths_specular);
        const PhotonList other = shoot(scene, 50000, target, 10);
        EXPECT_FALSE(other.photons.size() == lists[0].photons.size() &&
                     std::memcmp(other.photons.data(), lists[0].photons.data(),
                                 other.photons.size() * sizeof(PhotonRecord)) == 0)
            << "another seed gives other photons";
    }
}

// The stored list is the photons as traced, quantised as mapping/photons.h
// says, in path order.
TEST(Shooting, StoredListIsTheExactPhotonsQuantised) {
    testing::TempDir dir;
    const Scene scene = balls_scene(light_cases()[3], dir);
    ShootingConfig config;
    config.photons = 20000;
    const ShootingPass pass(scene, config, 5);
    PhotonList list;
    {
        tbb::task_arena arena(1);
        arena.execute([&] { list = pass.run(nullptr); });
    }
    const std::vector<Photon> exact = pass.exact_photons(config.photons);
    ASSERT_GT(exact.size(), 100u);
    ASSERT_EQ(list.photons.size(), exact.size());
    for (size_t i = 0; i < exact.size(); ++i) {
        const Photon s = list.photons[i], &e = exact[i];
        ASSERT_EQ(s.position, e.position) << i;
        EXPECT_EQ(s.surface, e.surface);
        EXPECT_EQ(s.primitive, e.primitive);
        EXPECT_EQ(s.bounces, e.bounces);
        const auto angle = [](const Vec3& a, const Vec3& b) {  // accurate for small angles
            const glm::dvec3 da(a), db(b);
            return std::atan2(glm::length(glm::cross(da, db)), glm::dot(da, db));
        };
        EXPECT_LT(angle(s.wi, e.wi), 0.06 * kPi / 180.0) << i;
        EXPECT_LT(angle(s.normal, e.normal), 0.24 * kPi / 180.0) << i;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(s.power[c], e.power[c], e.power.max_component() / 255.0f) << i;
    }
}

// ---------------------------------------------------------------- what is not stored

TEST(Shooting, NothingWithoutSpecularShapes) {
    const Scene scene = scene_from_string(std::string(kHeader) + floor_quad(5.0f) + R"(
        [[lights]]
        type = "point"
        position = [0, 1, 0]
        intensity = 1
    )");
    for (const bool target : {false, true}) {
        ShootStats stats;
        stats.rays = 99;
        const PhotonList list = shoot(scene, 10000, target, 1, &stats);
        EXPECT_TRUE(list.photons.empty());
        EXPECT_EQ(list.paths_emitted, 0u);
        EXPECT_EQ(stats.paths_emitted, 0u);
        EXPECT_EQ(stats.rays, 0u);
    }
}

// A diffuse plate between the light and the glass: every path that reaches
// the glass hit the plate first, so nothing is stored, though rays are traced.
TEST(Shooting, FirstHitOnDiffuseIsNotStored) {
    const Scene scene = scene_from_string(
        std::string(kHeader) + kBalls + floor_quad(20.0f) +
        quad("white", Vec3(-5, 1.5f, -5), Vec3(-5, 1.5f, 5), Vec3(5, 1.5f, 5), Vec3(5, 1.5f, -5)) +
        R"(
        [[lights]]
        type = "point"
        position = [0, 2, 0]
        intensity = 1
    )");
    for (const bool target : {false, true}) {
        ShootStats stats;
        const PhotonList list = shoot(scene, 20000, target, 1, &stats);
        EXPECT_TRUE(list.photons.empty());
        EXPECT_EQ(stats.paths_specular, 0u);
        EXPECT_EQ(stats.paths_emitted, 20000u);
        EXPECT_EQ(stats.rays, 20000u) << "one ray per path";
    }
}

// A one-sided emitter facing away from every specular shape sends them nothing.
TEST(Shooting, OneSidedLightFacingAwayStoresNothing) {
    const Scene scene = scene_from_string(std::string(kHeader) + kBalls + floor_quad(20.0f) + R"(
        [[lights]]
        type = "quad"
        vertices = [[-0.2, 2.2, -0.2], [-0.2, 2.2, 0.2], [0.2, 2.2, 0.2], [0.2, 2.2, -0.2]]
        radiance = 20
    )");
    for (const bool target : {false, true}) {
        ShootStats stats;
        const PhotonList list = shoot(scene, 20000, target, 1, &stats);
        EXPECT_TRUE(list.photons.empty()) << (target ? "targeted" : "untargeted");
        EXPECT_EQ(stats.paths_specular, 0u);
    }
}

// ---------------------------------------------------------------- config

TEST(Shooting, ConfigDefaultsAndValidate) {
    const ShootingConfig d;
    EXPECT_EQ(d.photons, 1000000u);
    EXPECT_TRUE(d.target_specular);
    EXPECT_EQ(d.max_depth, 16);
    EXPECT_EQ(d.rr_depth, 4);
    EXPECT_EQ(ShootingConfig::kMaxPhotons, (uint64_t{17} << 30) / 32);  // 17 GiB of 32-byte records

    ShootingConfig bad;
    bad.photons = 0;
    EXPECT_THROW(bad.validate(), InputError);
}

}  // namespace
}  // namespace caustica
