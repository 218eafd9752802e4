// Luminaires (docs/style.md, point 13): each light's power against an independent
// numeric integral, emitted photon weight equal to that power, and sample_li
// densities consistent with pdf_li.
#include <gtest/gtest.h>

#include "core/photometry.h"
#include "core/rng.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;
using testing::TempDir;

constexpr double kSigmas = 4.5;

const char* kCamera = R"(
    [camera]
    position = [0, 0, 5]
    look_at = [0, 0, 0]
    fov_y = 40
    resolution = [4, 4]
    [materials.black]
    type = "diffuse"
    albedo = 0
)";

Scene scene_with(const std::string& lights, const std::string& base_dir = ".") {
    return testing::scene_from_string(std::string(kCamera) + lights, base_dir);
}

// Phi = closed integral of irradiance over a sphere of radius R enclosing the
// light, each irradiance estimated with sample_li (no occlusion: the scene
// holds only the light).
RunningStats power_through_enclosing_sphere(const Scene& scene, const Vec3& centre, float R,
                                            int n) {
    Rng rng(11);
    RunningStats phi;
    const float area = 4.0f * kPi * R * R;
    for (int i = 0; i < n; ++i) {
        const Vec3 n_out = sample_uniform_sphere(rng.uniform2());
        const Vec3 x = centre + R * n_out;
        const auto ls = sample_li(scene.lights[0], scene.shapes, x, rng.uniform(), rng.uniform2());
        double e = 0.0;
        if (ls && ls->pdf > 0.0f) {
            e = ls->Li.average() * std::max(0.0f, glm::dot(ls->wi, -n_out)) / ls->pdf;
        }
        phi.add(e * area);
    }
    return phi;
}

RunningStats photon_weight(const Scene& scene, int n) {
    Rng rng(5);
    RunningStats w;
    for (int i = 0; i < n; ++i) {
        const auto s = sample_le(scene.lights[0], scene.shapes, rng.uniform(), rng.uniform2(),
                                 rng.uniform2());
        w.add(s ? s->weight.average() : 0.0);
    }
    return w;
}

void check_area_light(const Scene& scene, const Vec3& centre, double expected_power) {
    const double power = light_power(scene.lights[0], scene.shapes).average();
    EXPECT_NEAR(power, expected_power, 1e-4 * expected_power);
    const RunningStats phi = power_through_enclosing_sphere(scene, centre, 3.0f, 200000);
    EXPECT_NEAR(phi.mean, power, kSigmas * phi.standard_error())
        << "standard error " << phi.standard_error();
    const RunningStats w = photon_weight(scene, 100000);
    EXPECT_NEAR(w.mean, power, kSigmas * w.standard_error() + 1e-5 * power);
    // sample_li's density equals pdf_li at the sampled point.
    Rng rng(3);
    for (int i = 0; i < 1000; ++i) {
        const Vec3 ref = centre + 2.0f * sample_uniform_sphere(rng.uniform2());
        const auto ls = sample_li(scene.lights[0], scene.shapes, ref, rng.uniform(), rng.uniform2());
        ASSERT_TRUE(ls);
        const float pdf = pdf_li(scene.lights[0], scene.shapes, ref, ls->p_light, ls->n_light);
        ASSERT_NEAR(ls->pdf, pdf, 2e-3f * pdf);
    }
}

TEST(Lights, SphereLightPower) {
    const Scene s = scene_with(R"(
        [[lights]]
        type = "sphere"
        center = [0.2, 0.1, 0]
        radius = 0.3
        radiance = 5.0
    )");
    // Phi = L pi (4 pi r^2).
    check_area_light(s, Vec3(0.2f, 0.1f, 0.0f), 5.0 * kPi * 4.0 * kPi * 0.09);
}

TEST(Lights, QuadLightPowerOneAndTwoSided) {
    const std::string quad = R"(
        [[lights]]
        type = "quad"
        vertices = [[-0.5, 0, -0.25], [-0.5, 0, 0.25], [0.5, 0, 0.25], [0.5, 0, -0.25]]
    )";
    check_area_light(scene_with(quad + "radiance = 2.0\n"), Vec3(0.0f),
                     2.0 * kPi * 0.5);
    check_area_light(scene_with(quad + "radiance = 2.0\ntwo_sided = true\n"),
                     Vec3(0.0f), 2.0 * 2.0 * kPi * 0.5);
}

TEST(Lights, DiskLightFromPower) {
    const Scene s = scene_with(R"(
        [[lights]]
        type = "disk"
        center = [0, 0.5, 0]
        normal = [0, -1, 1]
        radius = 0.4
        power = 7.0
    )");
    check_area_light(s, Vec3(0.0f, 0.5f, 0.0f), 7.0);
}

TEST(Lights, MeshLightFromLumens) {
    TempDir dir;
    // A unit tetrahedron-like closed mesh.
    dir.write("tet.obj",
              "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
              "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
    const Scene s = scene_with(R"(
        [materials.emissive]
        type = "diffuse"
        albedo = 0.2
        [[shapes]]
        type = "mesh"
        file = "tet.obj"
        material = "emissive"
        emitter = { lumens = 1366.0, color = [1, 1, 1] }
    )",
                               dir.path().string());
    // 1366 lm of white light is 2 W per channel (core/photometry.h).
    check_area_light(s, Vec3(0.25f), 2.0);
}

// Phi = integral of I(w) over the sphere by the midpoint rule in (cos theta,
// phi) around the light's axis.
double integrate_intensity(const Light& light, const Frame& frame, int n_theta, int n_phi) {
    double sum = 0.0;
    for (int i = 0; i < n_theta; ++i) {
        const float cos_t = 1.0f - 2.0f * (i + 0.5f) / n_theta;
        const float sin_t = safe_sqrt(1.0f - cos_t * cos_t);
        for (int j = 0; j < n_phi; ++j) {
            const float phi = 2.0f * kPi * (j + 0.5f) / n_phi;
            const Vec3 w = frame.to_world(spherical_direction(sin_t, cos_t, phi));
            sum += delta_intensity(light, w).average();
        }
    }
    return sum * 4.0 * kPi / (static_cast<double>(n_theta) * n_phi);
}

TEST(Lights, PointLightPowerAndPhotometry) {
    const Scene s = scene_with(R"(
        [[lights]]
        type = "point"
        position = [0, 1, 0]
        lumens = 683.0
    )");
    EXPECT_NEAR(light_power(s.lights[0], s.shapes).average(), 1.0, 1e-5);
    EXPECT_NEAR(integrate_intensity(s.lights[0], Frame(), 64, 64), 1.0, 1e-5);
    const RunningStats w = photon_weight(s, 1000);
    EXPECT_NEAR(w.mean, 1.0, 1e-5);
}

TEST(Lights, SpotLightPowerMatchesIntegralOfSmoothstepProfile) {
    const Scene s = scene_with(R"(
        [[lights]]
        type = "spot"
        position = [0.55, 1.1, 0.8]
        look_at = [0.0, 0.15, 0.0]
        intensity = 6.0
        cone_angle = 25.0
        falloff = 5.0
    )");
    const auto& spot = std::get<SpotLight>(s.lights[0]);
    EXPECT_NEAR(spot.cos_outer, std::cos(radians(12.5f)), 1e-6);
    EXPECT_NEAR(spot.cos_inner, std::cos(radians(7.5f)), 1e-6);
    const double power = light_power(s.lights[0], s.shapes).average();
    // The profile only lives within 12.5 degrees: a fine grid in cos theta.
    const double numeric = integrate_intensity(s.lights[0], spot.frame, 200000, 8);
    EXPECT_NEAR(numeric, power, 1e-4 * power);
    const RunningStats w = photon_weight(s, 200000);
    EXPECT_NEAR(w.mean, power, kSigmas * w.standard_error());
    // Full intensity on the axis, zero outside the cone.
    EXPECT_FLOAT_EQ(delta_intensity(s.lights[0], spot.frame.n).average(), 6.0f);
    EXPECT_EQ(delta_intensity(s.lights[0], glm::normalize(spot.frame.n + 0.25f * spot.frame.s))
                  .average(),
              0.0f);
}

TEST(Lights, GoniometricLightPowerEqualsFileLumens) {
    TempDir dir;
    // Axially symmetric, 1000 cd from 0 to 90 degrees, nothing upward.
    dir.write("down.ies",
              "IESNA:LM-63-2002\n[TEST] test\nTILT=NONE\n"
              "1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n1000 1000 1000\n");
    const Scene s = scene_with(R"(
        [[lights]]
        type = "ies"
        file = "down.ies"
        position = [0, 1, 0]
        direction = [0, -1, 0]
    )",
                               dir.path().string());
    // 1000 cd over the lower hemisphere = 2000 pi lm = 2000 pi / 683 W.
    const double expected = 2000.0 * kPi / kLumensPerWatt;
    EXPECT_NEAR(light_power(s.lights[0], s.shapes).average(), expected, 2e-3 * expected);
    const auto& g = std::get<GoniometricLight>(s.lights[0]);
    EXPECT_NEAR(integrate_intensity(s.lights[0], g.frame, 2000, 16), expected, 2e-3 * expected);
    const RunningStats w = photon_weight(s, 100000);
    EXPECT_NEAR(w.mean, expected, kSigmas * w.standard_error() + 1e-4 * expected);
    // No power leaves upward (the sampling table may touch the horizon).
    Rng rng(1);
    for (int i = 0; i < 10000; ++i) {
        const auto e = sample_le(s.lights[0], s.shapes, rng.uniform(), rng.uniform2(), rng.uniform2());
        if (e && e->direction.y > 1e-5f) {
            EXPECT_EQ(e->weight.average(), 0.0f);
        }
    }
}

// What a light's photometric keys refuse, at the key: a negative colour,
// a colour without a photometric value, lumens with scale, a scale past
// the IES bound; an infinite light too bright for single precision is
// reported at its own line.
TEST(Lights, PhotometricKeysAreCheckedAtTheKey) {
    TempDir dir;
    dir.write("down.ies",
              "IESNA:LM-63-2002\n[TEST] test\nTILT=NONE\n"
              "1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n1000 1000 1000\n");
    const auto error_of = [&](const std::string& lights) {
        try {
            scene_with(lights, dir.path().string());
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    const std::string ies = "[[lights]]\ntype = \"ies\"\nfile = \"down.ies\"\nposition = [0, 1, 0]\n";
    EXPECT_NE(error_of(ies + "color = [-1, 1, 1]\n").find("lights[0].color: must not be negative"), std::string::npos);
    EXPECT_NE(error_of(ies + "lumens = 500\nscale = 2\n").find("lights[0].lumens: give lumens"), std::string::npos);
    EXPECT_NE(error_of(ies + "scale = 1e13\n").find("lights[0].scale: the luminaire's peak, 1e+16 cd, exceeds 1e+15 cd"),
              std::string::npos)
        << error_of(ies + "scale = 1e13\n");
    EXPECT_EQ(error_of(ies + "scale = 1e11\n"), "");
    const std::string point = "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\n";
    EXPECT_NE(error_of(point + "candela = 100\ncolor = [1, 1, -0.5]\n").find(":14: lights[0].color: must not be negative"),
              std::string::npos)
        << error_of(point + "candela = 100\ncolor = [1, 1, -0.5]\n");
    EXPECT_NE(error_of(point + "intensity = 1\ncolor = [1, 0, 0]\n").find("lights[0].color: goes with candela or lumens"),
              std::string::npos);
    testing::write_exr_image(dir, "grey.exr", 4, 2, [](int, int) { return Color(1.0f); });
    EXPECT_NE(error_of("[[lights]]\ntype = \"goniometric\"\nfile = \"grey.exr\"\nposition = [0, 1, 0]\ncolor = [1, 0.5, 0.2]\n")
                  .find("lights[0].color: goes with candela or lumens"),
              std::string::npos);
    // One texel of 1e38: a finite integral, but not over a floor 20 wide.
    testing::write_exr_image(dir, "blinding.exr", 8, 4, [](int x, int y) { return Color(x == 3 && y == 1 ? 1e38f : 0.0f); });
    const std::string blinding = "[[shapes]]\ntype = \"quad\"\nmaterial = \"black\"\n"
                                 "vertices = [[-10, 0, -10], [-10, 0, 10], [10, 0, 10], [10, 0, -10]]\n"
                                 "[[lights]]\ntype = \"environment\"\nfile = \"blinding.exr\"\n";
    EXPECT_NE(error_of(blinding).find(":16: lights[0].file: the light's power over the scene's bounding sphere"), std::string::npos)
        << error_of(blinding);
}

// An environment image one pixel wide is the same over every longitude:
// a 1 x 1 image is a constant sky, in either mapping.
TEST(Lights, AOnePixelEnvironmentIsAConstantSky) {
    TempDir dir;
    testing::write_exr_image(dir, "sky.exr", 1, 1, [](int, int) { return Color(0.25f, 0.5f, 1.0f); });
    for (const char* mapping : {"equirectangular", "equal-area"}) {
        const Scene s = scene_with("[[lights]]\ntype = \"environment\"\nfile = \"sky.exr\"\nmapping = \"" +
                                       std::string(mapping) + "\"\n",
                                   dir.path().string());
        const auto& e = std::get<EnvironmentLight>(s.lights[0]);
        Rng rng(3);
        for (int i = 0; i < 100; ++i) {
            const Color c = e.radiance(sample_uniform_sphere(rng.uniform2()));
            EXPECT_NEAR(c.r, 0.25f, 1e-6f) << mapping;
            EXPECT_NEAR(c.g, 0.5f, 1e-6f) << mapping;
            EXPECT_NEAR(c.b, 1.0f, 1e-6f) << mapping;
        }
    }
}

TEST(Photometry, ConversionIsInOnePlace) {
    const Color c = photometric_to_radiometric(683.0f, Color(1.0f, 0.5f, 0.25f));
    EXPECT_NEAR(c.luminance(), 1.0f, 1e-6f);
    EXPECT_NEAR(radiometric_to_photometric(c), 683.0f, 1e-3f);
}

}  // namespace
}  // namespace caustica
