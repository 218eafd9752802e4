// Environment and distant (sun) lights (core/lights.h): the environment
// map's sampling against its own density, its power against the image's
// integral, the furnace, a plane lit by an environment image and a sun
// against their irradiance, the photons' flux through a glass slab against
// Fresnel, the sun's caustic through a glass sphere at the paraxial focus,
// and the loader's refusals.
//
// Error bounds come from the estimators' own noise (kSigmas standard errors;
// test_shooting_pass.cpp and test_util.h say why that is conservative).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/io/image_io.h"
#include "core/lights.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;
using testing::TempDir;

constexpr double kSigmas = 4.5;
constexpr double kPiD = 3.14159265358979323846;

PhotonList shoot(const Scene& scene, uint64_t photons, bool target = true, uint64_t seed = 1) {
    ShootingConfig config;
    config.photons = photons;
    config.target_specular = target;
    return ShootingPass(scene, config, seed).run(nullptr);
}

struct Flux {
    double phi[3] = {0, 0, 0};  // stored power per channel, W
    double se[3] = {0, 0, 0};   // its standard error
};

// Stored flux on one surface, with its standard error (path i contributes
// N Phi_i, the stored flux is their mean).
Flux stored_flux(const PhotonList& list, uint32_t surface) {
    Flux f;
    const double n = static_cast<double>(list.paths_emitted);
    double sum2[3] = {0, 0, 0};
    for (const Photon& p : list.photons) {
        if (p.surface != surface) continue;
        for (int c = 0; c < 3; ++c) {
            f.phi[c] += p.power[c];
            sum2[c] += double(p.power[c]) * p.power[c];
        }
    }
    for (int c = 0; c < 3; ++c) {
        f.se[c] = n > 1 ? std::sqrt(std::max(0.0, (n * sum2[c] - f.phi[c] * f.phi[c]) / (n - 1))) : 0.0;
    }
    return f;
}


// ---------------------------------------------------------------- the map

// A random image with black texels, some bright ones and a bright pole row.
EnvironmentMap random_map(int w, int h, uint64_t seed) {
    Rng rng(seed);
    std::vector<Color> t(size_t(w) * h);
    for (size_t i = 0; i < t.size(); ++i) {
        const float u = rng.uniform();
        t[i] = u < 0.2f ? Color(0.0f) : Color(rng.uniform(), rng.uniform(), rng.uniform()) * (u > 0.95f ? 50.0f : 1.0f);
    }
    for (int x = 0; x < w; ++x) t[size_t(x)] = Color(5.0f);
    return EnvironmentMap(w, h, std::move(t));
}

TEST(EnvironmentMap, DensityIntegratesToOneAndPowerIsTheImageIntegral) {
    const EnvironmentMap m = random_map(24, 12, 3);
    double total = 0.0, omega = 0.0;
    double integral[3] = {0, 0, 0};
    for (int y = 0; y < m.height; ++y) {
        for (int x = 0; x < m.width; ++x) {
            // The texel's centre direction, by the definition in lights.h.
            const double th = kPiD * (y + 0.5) / m.height, ph = 2 * kPiD * ((x + 0.5) / m.width - 0.5);
            const Vec3 d(std::sin(th) * std::sin(ph), std::cos(th), -std::sin(th) * std::cos(ph));
            ASSERT_EQ(m.texel_of(d), size_t(y) * m.width + x);
            const double o = 2 * kPiD / m.width * (std::cos(kPiD * y / m.height) - std::cos(kPiD * (y + 1) / m.height));
            total += m.pdf(d) * o;
            omega += o;
            for (int k = 0; k < 3; ++k) integral[k] += m.texels[size_t(y) * m.width + x][k] * o;
            // Zero density exactly where the texel is black.
            EXPECT_EQ(m.pdf(d) > 0.0f, m.texels[size_t(y) * m.width + x].luminance() > 0.0f);
        }
    }
    EXPECT_NEAR(total, 1.0, 1e-5);
    EXPECT_NEAR(omega, 4 * kPiD, 1e-5);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(m.integral[k], integral[k], 1e-5 * integral[k]);

    // A constant image: 4 pi over the sphere, pi over an upward plane.
    const EnvironmentMap c(16, 8, std::vector<Color>(16 * 8, Color(1.0f)));
    EXPECT_NEAR(c.integral.r, 4 * kPiD, 1e-5);
    EXPECT_NEAR(c.upper_irradiance.g, kPiD, 1e-5);

    // A light's power: pi R^2 times the integral (the disk facing each direction).
    EnvironmentLight l;
    l.map = std::make_shared<const EnvironmentMap>(m);
    l.L = Color(2.0f);
    l.world = BoundingSphere{Vec3(1, 2, 3), 1.5f};
    const Color p = light_power(Light(l), {});
    EXPECT_NEAR(p.g, kPiD * 1.5 * 1.5 * 2.0 * integral[1], 1e-5 * p.g);
}

// The equal-area square: every texel the same solid angle, the mapping and
// its inverse each other's, the density a probability, samples by it.
TEST(EnvironmentMap, EqualAreaMappingRoundTripsAndSamplesItsDensity) {
    Rng rng(17);
    for (int i = 0; i < 20000; ++i) {
        const Vec3 d = sample_uniform_sphere(Vec2(rng.uniform(), rng.uniform()));
        const Vec3 back = EnvironmentMap::equal_area_direction(EnvironmentMap::equal_area_square(d));
        ASSERT_LT(glm::length(back - d), 2e-5f) << d.x << " " << d.y << " " << d.z;
    }
    // Equal areas: uniform square points are uniform directions (the
    // fraction in the upper hemisphere and in a polar cap).
    int upper = 0, cap = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const Vec3 d = EnvironmentMap::equal_area_direction(Vec2(rng.uniform(), rng.uniform()));
        upper += d.z > 0.0f;
        cap += d.z > 0.9f;
    }
    EXPECT_NEAR(upper, n * 0.5, kSigmas * std::sqrt(n * 0.25));
    EXPECT_NEAR(cap, n * 0.05, kSigmas * std::sqrt(n * 0.05 * 0.95));

    const EnvironmentMap base = random_map(16, 16, 9);
    const EnvironmentMap m(16, 16, base.texels, EnvironmentMap::Mapping::EqualArea);
    double total = 0.0, integral = 0.0;
    for (int y = 0; y < 16; ++y) {
        for (int x = 0; x < 16; ++x) {
            const Vec3 d = EnvironmentMap::equal_area_direction(Vec2((x + 0.5f) / 16, (y + 0.5f) / 16));
            ASSERT_EQ(m.texel_of(d), size_t(y) * 16 + x);
            total += m.pdf(d) * 4 * kPiD / 256;
            integral += m.texels[size_t(y) * 16 + x].g * 4 * kPiD / 256;
        }
    }
    EXPECT_NEAR(total, 1.0, 1e-5);
    EXPECT_NEAR(m.integral.g, integral, 1e-5 * integral);
    std::vector<int> count(256, 0);
    const int samples = 300000;
    for (int i = 0; i < samples; ++i) {
        float pdf = 0.0f;
        Color L;
        const auto d = m.sample(Vec2(rng.uniform(), rng.uniform()), &pdf, &L);
        ASSERT_TRUE(d);
        const size_t t = m.texel_of(*d);
        ASSERT_EQ(L, m.texels[t]);
        ASSERT_NEAR(pdf, m.pdf(*d), 1e-4f * pdf);
        ++count[t];
    }
    for (int t = 0; t < 256; ++t) {
        const Vec3 d = EnvironmentMap::equal_area_direction(Vec2((t % 16 + 0.5f) / 16, (t / 16 + 0.5f) / 16));
        const double p = m.pdf(d) * 4 * kPiD / 256;
        EXPECT_NEAR(count[t], samples * p, kSigmas * std::sqrt(samples * p * (1 - p)) + 1.0) << "texel " << t;
    }
}

TEST(EnvironmentMap, SamplesFollowTheirDensity) {
    const EnvironmentMap m = random_map(24, 12, 5);
    const int n = 400000;
    std::vector<int> count(m.texels.size(), 0);
    Rng rng(11);
    for (int i = 0; i < n; ++i) {
        float pdf = 0.0f;
        Color L;
        const auto d = m.sample(Vec2(rng.uniform(), rng.uniform()), &pdf, &L);
        ASSERT_TRUE(d);
        ASSERT_NEAR(glm::length(*d), 1.0f, 1e-5f);
        const size_t t = m.texel_of(*d);
        // What sample() reports is what lookup and pdf give for its direction.
        ASSERT_EQ(L, m.texels[t]);
        ASSERT_NEAR(pdf, m.pdf(*d), 1e-4f * pdf);
        ++count[t];
    }
    for (int y = 0; y < m.height; ++y) {
        for (int x = 0; x < m.width; ++x) {
            const size_t t = size_t(y) * m.width + x;
            const double o = 2 * kPiD / m.width * (std::cos(kPiD * y / m.height) - std::cos(kPiD * (y + 1) / m.height));
            const double th = kPiD * (y + 0.5) / m.height, ph = 2 * kPiD * ((x + 0.5) / m.width - 0.5);
            const Vec3 d(std::sin(th) * std::sin(ph), std::cos(th), -std::sin(th) * std::cos(ph));
            const double p = m.pdf(d) * o;  // the texel's probability
            const double sd = std::sqrt(n * p * (1 - p));
            EXPECT_NEAR(count[t], n * p, kSigmas * sd + 1.0) << "texel " << x << ", " << y;
        }
    }
}

// ---------------------------------------------------------------- rendering

// The furnace: a white Lambertian sphere under a constant white
// environment sees nothing but the environment (it is convex), so it
// reflects L = 1 at every point, as the environment seen past it is 1.
TEST(EnvironmentLight, FurnaceSphereIsOne) {
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0, 0, 4]
        look_at = [0, 0, 0]
        fov_y = 30
        resolution = [32, 32]
        [materials.white]
        type = "diffuse"
        albedo = 1.0
        [[shapes]]
        type = "sphere"
        material = "white"
        center = [0, 0, 0]
        radius = 0.8
        [[lights]]
        type = "environment"
        radiance = [1, 1, 1]
    )");
    for (const bool spectral : {false, true}) {
        GatherConfig config;
        config.spectral = spectral;
        for (int ch = 0; ch < 3; ++ch) {
            // The sphere's middle (it covers pixels 7..24) and the edge of the image.
            const auto inside = testing::estimate_region(scene, config, 10, 10, 22, 22, 64, 7, ch);
            EXPECT_NEAR(inside.total.mean, 1.0, kSigmas * inside.total.standard_error() + 1e-6)
                << (spectral ? "spectral" : "RGB") << " channel " << ch;
            const auto outside = testing::estimate_region(scene, config, 0, 0, 32, 2, 4, 7, ch);
            EXPECT_NEAR(outside.total.mean, 1.0, 1e-6) << "the environment seen directly";
            std::printf("[ furnace %s ch %d ] %.5f +- %.5f\n", spectral ? "spectral" : "RGB", ch,
                        inside.total.mean, inside.total.standard_error());
        }
    }
}

// An upward white quad under an environment image (a bright patch by the
// sun's side, a dim sky, a black lower half) and a sun at 30 degrees:
// L = (E_env + E_sun sin 30) / pi, E_env the image's upper irradiance.
// Next-event estimation and BSDF sampling meet through MIS at the patch.
TEST(EnvironmentLight, PlaneUnderImageAndSunMatchesIrradiance) {
    TempDir dir;
    testing::write_exr_image(dir, "sky.exr", 64, 32, [](int x, int y) {
        if (y >= 16) return Color(0.0f);
        if (y >= 5 && y < 8 && x >= 40 && x < 44) return Color(40.0f, 30.0f, 20.0f);
        return Color(0.2f, 0.3f, 0.5f);
    });
    const std::string text = R"(
        [camera]
        position = [0, 2, 0.001]
        look_at = [0, 0, 0]
        fov_y = 20
        resolution = [16, 16]
        [materials.white]
        type = "diffuse"
        albedo = 1.0
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-5, 0, -5], [-5, 0, 5], [5, 0, 5], [5, 0, -5]]
        [[lights]]
        type = "environment"
        file = "sky.exr"
        rotate = 30
        [[lights]]
        type = "sun"
        elevation = 30
        azimuth = 120
        angular_diameter = 0.53
        irradiance = [2, 1, 0.5]
    )";
    const Scene scene = scene_from_string(text, dir.path().string());
    const auto& env = std::get<EnvironmentLight>(scene.lights[0]);
    const auto& sun = std::get<DistantLight>(scene.lights[1]);
    GatherConfig config;
    config.max_depth = 1;
    for (int ch = 0; ch < 3; ++ch) {
        // The sun's disc: E cos theta over it, theta <= 0.265 degrees off 30.
        const double expected = (env.map->upper_irradiance[ch] + sun.irradiance()[ch] * 0.5) / kPiD;
        const auto r = testing::estimate_region(scene, config, 0, 0, 16, 16, 256, 3, ch);
        EXPECT_NEAR(r.total.mean, expected, kSigmas * r.total.standard_error())
            << "channel " << ch << ": ratio " << r.total.mean / expected;
        std::printf("[ plane ch %d ] %.5f expected %.5f +- %.5f\n", ch, r.total.mean, expected,
                    r.total.standard_error());
    }
}

// ---------------------------------------------------------------- photons

// A camera the photon tests do not use, a white Lambertian and a glass of
// index 1.5.
const char* kWhiteAndGlass = R"(
        [camera]
        position = [0, 3, 0.01]
        look_at = [0, 0, 0]
        fov_y = 30
        resolution = [4, 4]
        [materials.white]
        type = "diffuse"
        albedo = 1.0
        [materials.glass]
        type = "dielectric"
        ior = 1.5
)";

// A large thin glass slab over a floor, lit straight down by a sun
// (parallel, or the 0.53 degree disc) or by an environment image that is
// black but for its top rows: the flux the floor receives through the slab
// is A E T(cos) (T the slab's transmittance with its inner reflections),
// integrated over the environment's lit directions. The slab is 20 x 20 x
// 0.02, so that light leaving by its sides is below the noise.
TEST(InfiniteLightPhotons, SlabFluxMatchesFresnel) {
    TempDir dir;
    const int w = 64, h = 32, lit_rows = 2;
    testing::write_exr_image(dir, "zenith.exr", w, h, [&](int x, int y) {
        return y < lit_rows ? Color(1.0f + 0.5f * std::sin(x * 0.3f), 0.7f, 0.3f) : Color(0.0f);
    });
    const double eta = 1.5, thickness = 0.02, half = 10.0;
    const std::string common = std::string(kWhiteAndGlass) + testing::box("glass", Vec3(-half, 1, -half), Vec3(half, 1 + thickness, half)) +
                               testing::quad("white", Vec3(-100, 0, -100), Vec3(-100, 0, 100),
                                             Vec3(100, 0, 100), Vec3(100, 0, -100));
    const double area = 4 * half * half;
    struct Case {
        const char* name;
        std::string light;
    };
    const Case cases[] = {
        {"parallel sun", "[[lights]]\ntype = \"sun\"\ndirection = [0, -1, 0]\nangular_diameter = 0\nirradiance = [1, 2, 3]\n"},
        {"sun disc", "[[lights]]\ntype = \"sun\"\ndirection = [0, -1, 0]\nirradiance = [1, 2, 3]\n"},
        {"environment", "[[lights]]\ntype = \"environment\"\nfile = \"zenith.exr\"\nrotate = 45\n"},
    };
    for (const Case& c : cases) {
        const Scene scene = scene_from_string(common + c.light, dir.path().string());
        double expected[3];
        if (const auto* sun = std::get_if<DistantLight>(&scene.lights[0])) {
            for (int k = 0; k < 3; ++k) expected[k] = area * sun->irradiance()[k] * testing::slab_transmittance(1.0, eta, 0.0, thickness);
        } else {
            // Sum over the lit texels of L integral over the texel of cos T(cos) domega.
            const auto& env = std::get<EnvironmentLight>(scene.lights[0]);
            for (int k = 0; k < 3; ++k) {
                double sum = 0.0;
                for (int y = 0; y < lit_rows; ++y) {
                    const double row = testing::simpson(
                        [&](double mu) { return mu * testing::slab_transmittance(mu, eta, 0.0, thickness); },
                        std::cos(kPiD * (y + 1) / h), std::cos(kPiD * y / h), 200);
                    for (int x = 0; x < w; ++x) sum += env.map->texels[size_t(y) * w + x][k] * row * 2 * kPiD / w;
                }
                expected[k] = area * sum;
            }
        }
        for (const bool target : {false, true}) {
            const PhotonList list = shoot(scene, 200000, target, 5);
            const Flux f = stored_flux(list, 6);  // the floor, after the box's six quads
            for (int k = 0; k < 3; ++k) {
                EXPECT_NEAR(f.phi[k], expected[k], kSigmas * f.se[k] + 1e-4 * expected[k])
                    << c.name << (target ? " targeted" : " untargeted") << " channel " << k
                    << ": ratio " << f.phi[k] / expected[k];
                std::printf("[ slab %-12s %-10s ch %d ] stored / expected = %.5f +- %.5f\n", c.name,
                            target ? "targeted" : "untargeted", k, f.phi[k] / expected[k], f.se[k] / expected[k]);
            }
        }
    }
}

// A parallel sun straight down onto a glass sphere (radius R = 0.3, n =
// 1.5, centre c at y = 1). A ray at height b from the axis refracts in and
// out (two bounces) and leaves, by the ball's symmetry, along a line at
// distance b from c at the angle 2 (i - r) to the axis (sin i = b / R =
// n sin r), so it crosses the axis at b / sin(2 (i - r)) from c: the
// paraxial focal distance f = n R / (2 (n - 1)) = 0.45 as b -> 0, nearer
// further out (spherical aberration). Every two-bounce photon's line (its
// position and direction on the floor) must pass within 2 micrometres of
// that point, and the rays nearest the axis cross it at f.
TEST(SunLight, CausticThroughSphereFocusesAtTheParaxialFocus) {
    const double R = 0.3, n = 1.5, f = n * R / (2 * (n - 1));
    const Scene scene = scene_from_string(std::string(kWhiteAndGlass) + R"(
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-3, 0.3, -3], [-3, 0.3, 3], [3, 0.3, 3], [3, 0.3, -3]]
        [[shapes]]
        type = "sphere"
        material = "glass"
        center = [0, 1, 0]
        radius = 0.3
        [[lights]]
        type = "sun"
        direction = [0, -1, 0]
        angular_diameter = 0
        irradiance = 1.0
    )");
    // The photons as traced: the list's directions are 12-bit octahedral
    // codes (mapping/photons.h), good to 1e-3 rad, not to float precision.
    ShootingConfig config;
    config.photons = 200000;
    const std::vector<Photon> photons = ShootingPass(scene, config, 1).exact_photons(config.photons);
    const DVec3 c(0, 1, 0);
    double worst = 0.0, paraxial_sum = 0.0;
    int checked = 0, paraxial = 0;
    for (const Photon& p : photons) {
        if (p.surface != 0 || p.bounces != 2) continue;
        const DVec3 x(p.position), w(p.wi);
        const double b = glm::length(glm::cross(c - x, w));
        if (b < 1e-3 || b > 0.99 * R) continue;  // the axis itself; grazing rays
        const double i = std::asin(b / R), r = std::asin(b / (n * R));
        const double predicted = b / std::sin(2 * (i - r));
        // Where the line x + s w meets the axis (x = z = 0).
        const double s = std::abs(w.x) > std::abs(w.z) ? -x.x / w.x : -x.z / w.z;
        const double crossing = c.y - (x.y + s * w.y);
        // How far the line passes from the predicted crossing point (the
        // crossing's own error grows as 1 / b near the axis, in float).
        worst = std::max(worst, std::abs(crossing - predicted) * std::sin(2 * (i - r)));
        ++checked;
        if (b < 0.01) {
            paraxial_sum += crossing;
            ++paraxial;
        }
    }
    ASSERT_GT(checked, 50000);
    ASSERT_GT(paraxial, 50);
    EXPECT_LT(worst, 2e-6) << "every two-bounce photon on its refracted line (m)";
    // Within b < 0.01 = R / 30 the aberration shortens the focus by at most
    // f - predicted(0.01) = 0.00045.
    const double mean = paraxial_sum / paraxial;
    EXPECT_NEAR(mean, f, 6e-4) << paraxial << " rays within 0.01 of the axis";
    std::printf("[ sun focus ] %d lines, worst miss %.2e m; %d paraxial cross at %.5f (f = %.5f)\n", checked, worst,
                paraxial, mean, f);
}

// ---------------------------------------------------------------- the loader

TEST(InfiniteLightKeys, ClearErrors) {
    TempDir dir;
    testing::write_exr_image(dir, "sky.exr", 8, 4, [](int, int) { return Color(1.0f); });
    testing::write_exr_image(dir, "nan.exr", 8, 4, [](int x, int) { return x == 3 ? Color(NAN) : Color(1.0f); });
    const std::string head = R"(
        [camera]
        position = [0, 0, 4]
        look_at = [0, 0, 0]
        fov_y = 30
        resolution = [4, 4]
        [[lights]]
    )";
    const auto error_of = [&](const std::string& light) -> std::string {
        try {
            scene_from_string(head + light, dir.path().string());
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    };
    const auto expect_error = [&](const std::string& light, const std::string& needle) {
        const std::string e = error_of(light);
        EXPECT_NE(e.find(needle), std::string::npos) << light << "\n gave: " << e;
    };
    expect_error("type = \"environment\"\n", "exactly one of file");
    expect_error("type = \"environment\"\nfile = \"sky.exr\"\nradiance = [1, 1, 1]\n", "exactly one of file");
    expect_error("type = \"environment\"\nfile = \"none.exr\"\n", "not found");
    expect_error("type = \"environment\"\nfile = \"nan.exr\"\n", "pixel (3, 0) is not finite");
    expect_error("type = \"environment\"\nradiance = [1, -1, 1]\n", "negative");
    expect_error("type = \"environment\"\nradiance = [1, 1, 1]\nscale = 2\n", "scale");
    expect_error("type = \"environment\"\nfile = \"sky.exr\"\nscale = 2\nilluminance = 5\n", "not both");
    expect_error("type = \"environment\"\nradiance = [1, 1, 1]\nspectrum = \"D65\"\n", "spectrum");
    expect_error("type = \"environment\"\nradiance = [1, 1, 1]\nrotate = 5\ncolour = 1\n", "colour");
    expect_error("type = \"environment\"\nradiance = [1, 1, 1]\n[[lights]]\ntype = \"environment\"\nradiance = [1, 1, 1]\n",
                 "at most one environment");
    expect_error("type = \"sun\"\n", "exactly one of irradiance");
    expect_error("type = \"sun\"\nirradiance = 1\nilluminance = 2\n", "exactly one of irradiance");
    expect_error("type = \"sun\"\nangular_diameter = 0\nradiance = [1, 1, 1]\n", "parallel light");
    expect_error("type = \"sun\"\nangular_diameter = 120\nirradiance = [1, 1, 1]\n", "angular_diameter");
    expect_error("type = \"sun\"\nelevation = 100\nirradiance = [1, 1, 1]\n", "elevation");
    expect_error("type = \"sun\"\nelevation = 10\ndirection = [0, -1, 0]\nirradiance = [1, 1, 1]\n", "not both");
    expect_error("type = \"sun\"\ndirection = [0, 0, 0]\nirradiance = [1, 1, 1]\n", "zero vector");
    expect_error("type = \"sun\"\nirradiance = [1, -1, 1]\n", "negative");
    expect_error("type = \"sun\"\nirradiance = 1e39\n", "3.4e38");

    // Lux: the environment's illuminance on an upward plane, the sun's on a plane facing it.
    const Scene lit = scene_from_string(head + "type = \"environment\"\nfile = \"sky.exr\"\nilluminance = 683\n"
                                               "[[lights]]\ntype = \"sun\"\nilluminance = 683\ncolor = [1, 0.5, 0.25]\n",
                                        dir.path().string());
    const auto& env = std::get<EnvironmentLight>(lit.lights[0]);
    EXPECT_NEAR((env.map->upper_irradiance * env.L).luminance(), 1.0, 1e-5);
    const auto& sun = std::get<DistantLight>(lit.lights[1]);
    EXPECT_NEAR(sun.irradiance().luminance(), 1.0, 1e-4);
    EXPECT_NEAR(sun.irradiance().g / sun.irradiance().r, 0.5, 1e-5);
    // Elevation 90 is straight down.
    EXPECT_NEAR(sun.frame.n.y, 1.0f, 1e-6f);
}

}  // namespace
}  // namespace caustica
