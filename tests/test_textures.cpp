// Image textures (core/texture.h, core/io/texture_store.h): exact texel
// values at their centres, the coarsest level's average, sRGB decoding,
// wrapping and orientation; textured materials in a render against the
// closed form of an upward plane under a constant environment, in RGB and
// spectral rendering; and the loader's refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/io/image_io.h"
#include "core/io/texture_store.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;
using testing::TempDir;

constexpr double kSigmas = 4.5;


Color quadrant(int x, int y) {
    // Top-left red, top-right green, bottom-left blue, bottom-right grey.
    if (y < 2) return x < 2 ? Color(0.8f, 0.1f, 0.1f) : Color(0.1f, 0.7f, 0.2f);
    return x < 2 ? Color(0.1f, 0.2f, 0.9f) : Color(0.5f);
}

TEST(TextureStore, TexelsAverageWrapAndOrientation) {
    TempDir dir;
    const std::string path = testing::write_exr_image(dir, "q.exr", 4, 4, quadrant);
    TextureStore store;
    const uint32_t t = store.add(path, TextureStore::Encoding::Auto, TextureStore::Wrap::Repeat);
    EXPECT_EQ(store.add(path, TextureStore::Encoding::Auto, TextureStore::Wrap::Repeat), t) << "added once";
    const auto near = [](const Color& a, const Color& b) {
        return std::abs(a.r - b.r) < 1e-5f && std::abs(a.g - b.g) < 1e-5f && std::abs(a.b - b.b) < 1e-5f;
    };
    // Texel centres (v = 0 the bottom row): exact.
    EXPECT_TRUE(near(store.lookup(t, Vec2(0.125f, 0.875f), 0.0f), quadrant(0, 0))) << "top left";
    EXPECT_TRUE(near(store.lookup(t, Vec2(0.875f, 0.875f), 0.0f), quadrant(3, 0))) << "top right";
    EXPECT_TRUE(near(store.lookup(t, Vec2(0.125f, 0.125f), 0.0f), quadrant(0, 3))) << "bottom left";
    EXPECT_TRUE(near(store.lookup(t, Vec2(0.375f, 0.375f), 0.0f), quadrant(1, 2)));
    // Repeat: one period further is the same texel.
    EXPECT_TRUE(near(store.lookup(t, Vec2(1.125f, -0.125f), 0.0f), quadrant(0, 0)));
    // A footprint as wide as the image: the average of the four colours.
    Color avg(0.0f);
    for (int i = 0; i < 4; ++i) avg += quadrant(i % 2 * 2, i / 2 * 2) * 0.25f;
    const Color wide = store.lookup(t, Vec2(0.5f), 4.0f);
    EXPECT_NEAR(wide.g, avg.g, 1e-4f);
    EXPECT_NEAR(wide.b, avg.b, 1e-4f);

    // Clamp: beyond the edge is the edge.
    const uint32_t c = store.add(path, TextureStore::Encoding::Auto, TextureStore::Wrap::Clamp);
    EXPECT_NE(c, t);
    EXPECT_TRUE(near(store.lookup(c, Vec2(1.5f, 1.5f), 0.0f), quadrant(3, 0)));
}

TEST(TextureStore, EightBitImagesAreSrgbDecoded) {
    TempDir dir;
    // An 8-bit PNG of one grey value 128: linear ((128/255 + 0.055) / 1.055)^2.4.
    write_png_rgb8(dir.file("g.png"), 2, 2, std::vector<uint8_t>(12, 128));
    TextureStore store;
    const uint32_t t = store.add(dir.file("g.png"), TextureStore::Encoding::Auto, TextureStore::Wrap::Repeat);
    const double expected = std::pow((128.0 / 255.0 + 0.055) / 1.055, 2.4);
    EXPECT_NEAR(store.lookup(t, Vec2(0.5f), 0.0f).g, expected, 1e-4);
    const uint32_t raw = store.add(dir.file("g.png"), TextureStore::Encoding::Linear, TextureStore::Wrap::Repeat);
    EXPECT_NEAR(store.lookup(raw, Vec2(0.5f), 0.0f).g, 128.0 / 255.0, 1e-4);
}

// A textured white-lit plane: a Lambertian upward quad under a constant
// environment of radiance 1 reflects L = albedo(uv) exactly where its
// texture is uniform (the quarters of `quadrant`, seen from straight above,
// one bounce). In spectral rendering the texel's smooth spectrum
// (rgb_reflectance_at) brings the colour back within the basis fits' error.
TEST(TexturedMaterial, PlaneUnderAConstantEnvironmentReflectsItsTexels) {
    TempDir dir;
    testing::write_exr_image(dir, "q.exr", 4, 4, quadrant);
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0, 4, 0]
        look_at = [0, 0, 0]
        up = [0, 0, -1]
        fov_y = 20
        resolution = [40, 40]
        [materials.tex]
        type = "diffuse"
        albedo = { texture = "q.exr", wrap = "clamp" }
        [[shapes]]
        type = "quad"
        material = "tex"
        vertices = [[-0.5, 0, 0.5], [0.5, 0, 0.5], [0.5, 0, -0.5], [-0.5, 0, -0.5]]
        [[lights]]
        type = "environment"
        radiance = [1, 1, 1]
    )",
                                          dir.path().string());
    // The quad spans pixels 8..31 (half-width 0.5 at 4 m, fov 20): its
    // quarters, away from the texel edges.
    struct Region {
        int x0, y0;
        Color expected;
    };
    // Image top is -z; the quad's uv runs from v0 (-0.5, 0.5): u along +x, v along -z.
    const Region regions[] = {{11, 11, quadrant(0, 0)}, {24, 11, quadrant(3, 0)}, {11, 24, quadrant(0, 3)},
                              {24, 24, quadrant(3, 3)}};
    for (const bool spectral : {false, true}) {
        GatherConfig config;
        config.max_depth = 1;
        config.spectral = spectral;
        for (const Region& r : regions) {
            for (int ch = 0; ch < 3; ++ch) {
                const auto e = testing::estimate_region(scene, config, r.x0, r.y0, r.x0 + 4, r.y0 + 4, 32, 5, ch);
                // RGB: exact but for noise; spectral: the basis's round trip too.
                const double tol = kSigmas * e.total.standard_error() + (spectral ? 1e-3 : 1e-4);
                EXPECT_NEAR(e.total.mean, r.expected[ch], tol)
                    << (spectral ? "spectral" : "RGB") << " region " << r.x0 << "," << r.y0 << " channel " << ch;
                std::printf("[ texture %s %d,%d ch %d ] %.4f expected %.4f +- %.4f\n", spectral ? "spectral" : "RGB",
                            r.x0, r.y0, ch, e.total.mean, r.expected[ch], e.total.standard_error());
            }
        }
    }
}

// The spectra of RGB reflectances: within [0, 1], and their colour under
// D65 back to the RGB they came from within the basis fits' error (3e-4
// measured; 1e-3 allowed).
TEST(TexturedMaterial, SmitsSpectraStayInRangeAndRoundTrip) {
    double worst = 0.0;
    for (const Color c : {Color(0.5f), Color(0.8f, 0.1f, 0.1f), Color(0.1f, 0.7f, 0.2f), Color(0.1f, 0.2f, 0.9f),
                          Color(0.9f, 0.9f, 0.2f), Color(1.0f), Color(0.0f), Color(0.3f, 0.6f, 0.9f)}) {
        // The RGB of the spectrum under D65, relative to D65's: 1 nm sums over 360-830 nm.
        double rgb[3] = {0, 0, 0}, white[3] = {0, 0, 0};
        const auto d65 = *cie_illuminant("D65");
        for (int l = 360; l <= 830; l += 3) {
            PathWavelengths w;
            w.lambda = {float(l), float(l + 1), float(l + 2)};
            const Color s = rgb_reflectance_at(c, w);
            for (int i = 0; i < 3; ++i) {
                ASSERT_GE(s[i], 0.0f);
                ASSERT_LE(s[i], 1.0f);
                const double lam = l + i;
                const Color e = xyz_to_rgb(Color(float(cie_xyz_bar(lam)[0]), float(cie_xyz_bar(lam)[1]), float(cie_xyz_bar(lam)[2])));
                for (int k = 0; k < 3; ++k) {
                    rgb[k] += d65(lam) * s[i] * e[k];
                    white[k] += d65(lam) * e[k];
                }
            }
        }
        for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(rgb[k] / white[k] - c[k]));
    }
    std::printf("[ smits ] worst round-trip error %.4f\n", worst);
    EXPECT_LT(worst, 1e-3);
}

// A textured emitter: a downward quad 1 above a white floor, its radiance a
// two-texel ramp (0 then 2, clamped), which bilinear filtering makes
// L(u) = 2 clamp(2u - 1/2, 0, 1) along the quad's u (x + 1/2). The floor's
// radiance at (x, 0, z) is albedo / pi times E = integral of L(u) / r^4 over
// the quad (cos at both ends 1 / r): next-event estimation and the
// emitter's hits (one bounce), against a 2D Simpson rule per pixel.
TEST(TexturedEmitter, FloorIrradianceMatchesTheTexturedIntegral) {
    TempDir dir;
    testing::write_exr_image(dir, "ramp.exr", 2, 1, [](int x, int) { return Color(x ? 1.0f : 0.0f); });
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0, 0.9, 0.0001]
        look_at = [0, 0, 0]
        fov_y = 60
        resolution = [24, 24]
        [materials.white]
        type = "diffuse"
        albedo = 0.5
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]]
        [[lights]]
        type = "quad"
        vertices = [[-0.5, 1, -0.5], [0.5, 1, -0.5], [0.5, 1, 0.5], [-0.5, 1, 0.5]]
        radiance = { texture = "ramp.exr", scale = 2, wrap = "clamp" }
    )",
                                          dir.path().string());
    const auto L = [](double u) { return 2.0 * std::clamp(2.0 * u - 0.5, 0.0, 1.0); };
    const auto radiance_at = [&](const Vec3& p) {
        const auto row = [&](double ez) {
            return testing::simpson(
                [&](double ex) {
                    const double r2 = (ex - p.x) * (ex - p.x) + 1.0 + (ez - p.z) * (ez - p.z);
                    return L(ex + 0.5) / (r2 * r2);
                },
                -0.5, 0.5, 60);
        };
        return 0.5 / kPi * testing::simpson(row, -0.5, 0.5, 60);
    };
    for (const bool spectral : {false, true}) {
        GatherConfig config;
        config.max_depth = 1;
        config.spectral = spectral;
        for (const int x0 : {2, 10, 18}) {
            const auto e = testing::estimate_region(scene, config, x0, 10, x0 + 4, 14, 512, 3, 1);
            double expected = 0.0;
            for (int y = 10; y < 14; ++y) {
                for (int x = x0; x < x0 + 4; ++x) expected += testing::pixel_average_on_plane(scene.camera, x, y, 3, 0.0f, radiance_at);
            }
            expected /= 16.0;
            EXPECT_NEAR(e.total.mean, expected, kSigmas * e.total.standard_error() + 2e-3 * expected)
                << (spectral ? "spectral" : "RGB") << " pixels from x = " << x0;
            std::printf("[ textured emitter %s x %d ] %.5f expected %.5f +- %.5f\n", spectral ? "spectral" : "RGB", x0,
                        e.total.mean, expected, e.total.standard_error());
        }
    }
    // Its power: the texture's average (1/2) times 2, times pi A.
    EXPECT_NEAR(light_power(scene.lights[0], scene.shapes).g, kPi * 1.0f, 1e-4f);
}

TEST(TexturedMaterial, LoaderRefusals) {
    TempDir dir;
    testing::write_exr_image(dir, "q.exr", 4, 4, quadrant);
    testing::write_exr_image(dir, "nan.exr", 2, 2, [](int x, int) { return x ? Color(NAN) : Color(0.5f); });
    const auto error_of = [&](const std::string& albedo) -> std::string {
        try {
            scene_from_string("[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y = 30\nresolution = [4, 4]\n"
                              "[materials.m]\ntype = \"diffuse\"\nalbedo = " + albedo + "\n",
                              dir.path().string());
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    };
    const struct {
        const char* albedo;
        const char* needle;
    } cases[] = {
        {"{ texture = \"none.png\" }", "materials.m.albedo.texture: texture file not found"},
        {"{ texture = \"q.exr\", scale = 1.5 }", "must not exceed 1"},
        {"{ texture = \"q.exr\", uv_scale = [0, 1] }", "uv_scale"},
        {"{ texture = \"q.exr\", wrap = \"tile\" }", "wrap"},
        {"{ texture = \"q.exr\", colour = 1 }", "colour"},
        {"{ texture = \"nan.exr\" }", "pixel (1, 0) is not finite"},
        {"{ scale = 0.5 }", "texture"},
    };
    for (const auto& c : cases) {
        const std::string e = error_of(c.albedo);
        EXPECT_NE(e.find(c.needle), std::string::npos) << c.albedo << "\n gave: " << e;
    }
}

}  // namespace
}  // namespace caustica
