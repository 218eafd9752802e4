// Goniometric lights from an intensity image (`type = "goniometric"`,
// core/lights.h; pbrt-v4's goniometric light): the intensity toward a
// direction is the texel the light's frame maps it to, the power is the
// image's integral, photons are drawn by it with an unbiased weight, the
// keys' errors, and the pbrt importer's frame (y and z swapped under the
// CTM) against pbrt-v4's formula written out here.
#include <gtest/gtest.h>

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "core/error.h"
#include "core/io/scene_loader.h"
#include "core/lights.h"
#include "core/rng.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;
using testing::TempDir;

constexpr double kSigmas = 4.5;

const char* kHead = R"(
    [camera]
    position = [0, 0, 4]
    look_at = [0, 0, 0]
    fov_y = 30
    resolution = [4, 4]
    [[lights]]
)";

// A coloured 16 x 16 image: black quarter, a bright texel, smooth elsewhere.
Color texel(int x, int y) {
    if (x < 4 && y < 8) return Color(0.0f);
    if (x == 11 && y == 3) return Color(40.0f, 20.0f, 10.0f);
    return Color(0.5f + 0.05f * x, 0.2f + 0.03f * y, 0.7f);
}

Vec3 random_direction(Rng& rng) {
    const float z = 1.0f - 2.0f * rng.uniform(), phi = 2.0f * kPi * rng.uniform();
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return Vec3(r * std::cos(phi), r * std::sin(phi), z);
}

TEST(GoniometricImage, IntensityPowerAndPhotons) {
    TempDir dir;
    testing::write_exr_image(dir, "beam.exr", 16, 16, texel);
    for (const std::string mapping : {"equal-area", "equirectangular"}) {
        const Scene s = scene_from_string(std::string(kHead) + "type = \"goniometric\"\nfile = \"beam.exr\"\n"
                                          "mapping = \"" + mapping + "\"\nposition = [0, 1, 0]\nintensity = [2, 3, 4]\n"
                                          "transform = { rotate = [30, 1, 1, 0] }\n",
                                          dir.path().string());
        const auto& g = std::get<GoniometricLight>(s.lights[0]);
        ASSERT_TRUE(g.map);
        EXPECT_TRUE(g.map_coloured);
        EXPECT_TRUE(emits_varying_rgb(s.lights[0]));
        // The intensity toward w is the texel of the map's frame's direction.
        Rng rng(7);
        for (int i = 0; i < 200; ++i) {
            const Vec3 w = random_direction(rng);
            const Color expected = Color(2, 3, 4) * g.map->lookup(g.frame.to_local(w));
            const Color got = delta_intensity(s.lights[0], w);
            EXPECT_NEAR(got.r, expected.r, 1e-5f * (1 + expected.r));
            EXPECT_NEAR(got.b, expected.b, 1e-5f * (1 + expected.b));
            // Next-event estimation from a point 2 away along -w: I / d^2.
            const Vec3 ref = g.position + 2.0f * w;
            const auto li = sample_li(s.lights[0], s.shapes, ref, 0.5f, Vec2(0.5f));
            ASSERT_TRUE(li);
            EXPECT_NEAR(li->Li.g, expected.g / 4.0f, 1e-5f * (1 + expected.g));
        }
        // The power is I times the image's integral over the sphere...
        const Color power = light_power(s.lights[0], s.shapes);
        EXPECT_NEAR(power.g, 3.0f * g.map->integral.g, 1e-4f * power.g);
        // ... and the photons' weights estimate it without bias.
        testing::RunningStats stats[3];
        for (int i = 0; i < 20000; ++i) {
            const auto e = sample_le(s.lights[0], s.shapes, rng.uniform(), Vec2(rng.uniform(), rng.uniform()),
                                     Vec2(rng.uniform(), rng.uniform()));
            for (int c = 0; c < 3; ++c) stats[c].add(e ? e->weight[c] : 0.0);
            if (e) {
                // Never a photon toward a black texel.
                EXPECT_FALSE(g.map->lookup(g.frame.to_local(e->direction)).is_black());
            }
        }
        for (int c = 0; c < 3; ++c) {
            EXPECT_NEAR(stats[c].mean, power[c], kSigmas * stats[c].standard_error() + 1e-6 * power[c])
                << mapping << " channel " << c;
        }
    }
}

TEST(GoniometricImage, KeysAndErrors) {
    TempDir dir;
    testing::write_exr_image(dir, "beam.exr", 16, 16, texel);
    testing::write_exr_image(dir, "grey.exr", 16, 8, [](int x, int) { return Color(0.1f * x); });
    testing::write_exr_image(dir, "black.exr", 8, 8, [](int, int) { return Color(0.0f); });
    const auto load = [&](const std::string& light) { return scene_from_string(kHead + light, dir.path().string()); };
    const auto error_of = [&](const std::string& light) -> std::string {
        try {
            load(light);
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    };
    const std::string base = "type = \"goniometric\"\nposition = [0, 1, 0]\n";
    // Power: the intensity multiplier is power over the image's integral.
    {
        const Scene s = load(base + "file = \"grey.exr\"\npower = 10\n");
        const auto& g = std::get<GoniometricLight>(s.lights[0]);
        EXPECT_FALSE(g.map_coloured);
        EXPECT_FALSE(emits_varying_rgb(s.lights[0]));
        EXPECT_NEAR(light_power(s.lights[0], s.shapes).g, 10.0f, 1e-4f);
    }
    // Monochrome: each texel the average of its channels.
    {
        const Scene s = load(base + "file = \"beam.exr\"\nmapping = \"equal-area\"\nmonochrome = true\n");
        const auto& g = std::get<GoniometricLight>(s.lights[0]);
        EXPECT_FALSE(g.map_coloured);
        const Color c = g.map->texels[3 * 16 + 11];
        EXPECT_FLOAT_EQ(c.r, 70.0f / 3.0f);
        EXPECT_FLOAT_EQ(c.b, 70.0f / 3.0f);
        // A grey image takes a spectrum.
        load(base + "file = \"beam.exr\"\nmonochrome = true\ntemperature = 3000\npower = 1\n");
    }
    EXPECT_NE(error_of(base).find("file"), std::string::npos);
    EXPECT_NE(error_of(base + "file = \"none.exr\"\n").find("intensity image not found"), std::string::npos);
    EXPECT_NE(error_of(base + "file = \"black.exr\"\n").find("is black"), std::string::npos);
    EXPECT_NE(error_of(base + "file = \"grey.exr\"\nmapping = \"equal-area\"\n").find("equal-area map is square"),
              std::string::npos);
    EXPECT_NE(error_of(base + "file = \"beam.exr\"\ntemperature = 3000\npower = 1\n").find("coloured"), std::string::npos);
    EXPECT_NE(error_of(base + "file = \"beam.exr\"\npower = 1\nintensity = 2\n").find("exactly one"), std::string::npos);
    EXPECT_NE(error_of(base + "file = \"beam.exr\"\nrotate = 3\ntransform = { rotate = [30, 0, 1, 0] }\n").find("not both"),
              std::string::npos);
    EXPECT_NE(error_of(base + "file = \"beam.exr\"\ntransform = { scale = [1, 2, 1] }\n").find("rotation only"),
              std::string::npos);
    EXPECT_NE(error_of(base + "file = \"beam.exr\"\nmapping = \"octahedral\"\n").find("mapping"), std::string::npos);
}

// pbrt-v4: LightSource "goniometric" under a CTM C looks up the square at
// EqualAreaSphereToSquare(swap_yz(C^-1 w)); its "power" divides by the
// image's integral (4 pi times its mean, every texel the same solid angle).
TEST(GoniometricImage, PbrtFrameAndPower) {
    TempDir dir;
    testing::write_exr_image(dir, "beam.exr", 16, 16, texel);
    const std::string text = R"(
LookAt 0 1 4  0 1 0  0 1 0
Camera "perspective" "float fov" 40
Film "rgb" "integer xresolution" 8 "integer yresolution" 8
WorldBegin
AttributeBegin
Translate 0 2 0
Rotate 40 1 0.5 0
LightSource "goniometric" "string filename" "beam.exr" "rgb I" [2 2 2]
AttributeEnd
AttributeBegin
Translate 1 0 0
Rotate -70 0 0 1
LightSource "goniometric" "string filename" "beam.exr" "float power" 50
AttributeEnd
Shape "sphere" "float radius" 0.1
)";
    const std::string path = dir.write("scene.pbrt", text);
    const Scene s = load_scene(path);
    ASSERT_EQ(s.lights.size(), 2u);
    const glm::mat4 c0 = glm::rotate(glm::translate(glm::mat4(1.0f), Vec3(0, 2, 0)), radians(40.0f),
                                     glm::normalize(Vec3(1, 0.5f, 0)));
    const auto& g = std::get<GoniometricLight>(s.lights[0]);
    EXPECT_NEAR(glm::distance(g.position, Vec3(0, 2, 0)), 0.0f, 1e-5f);
    Rng rng(3);
    const auto pbrt_value = [&](const glm::mat4& ctm, const Vec3& w) {
        const Vec3 l = glm::transpose(glm::mat3(ctm)) * w;
        const Vec2 st = EnvironmentMap::equal_area_square(Vec3(l.x, l.z, l.y));
        const int x = std::min(15, int(st.x * 16)), y = std::min(15, int(st.y * 16));
        const Color t = texel(x, y);
        return (t.r + t.g + t.b) / 3.0f;  // pbrt-v4 averages R, G, B
    };
    for (int i = 0; i < 500; ++i) {
        const Vec3 w = random_direction(rng);
        const float expected = 2.0f * pbrt_value(c0, w);
        EXPECT_NEAR(delta_intensity(s.lights[0], w).g, expected, 1e-4f * (1 + expected)) << i;
    }
    // "power" 50: pbrt-v4's scale makes the image's integral 50 (RGB units).
    EXPECT_NEAR(light_power(s.lights[1], s.shapes).luminance(), 50.0f, 5e-3f);
    const glm::mat4 c1 = glm::rotate(glm::translate(glm::mat4(1.0f), Vec3(1, 0, 0)), radians(-70.0f), Vec3(0, 0, 1));
    const auto& g1 = std::get<GoniometricLight>(s.lights[1]);
    const float unit = delta_intensity(s.lights[1], Vec3(0, 1, 0)).g / pbrt_value(c1, Vec3(0, 1, 0));
    for (int i = 0; i < 100; ++i) {
        const Vec3 w = random_direction(rng);
        EXPECT_NEAR(delta_intensity(s.lights[1], w).g, unit * pbrt_value(c1, w), 1e-4f * unit * 40.0f) << i;
    }
    EXPECT_NEAR(glm::distance(g1.position, Vec3(1, 0, 0)), 0.0f, 1e-5f);
}

}  // namespace
}  // namespace caustica
