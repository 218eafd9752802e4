// The gathering pass (passes/gathering_pass.h) as a whole: the same image
// for any thread count, layers that add up to the combined image, a render
// that stops at a time limit (its last pass cut between tiles) or after an
// interrupt, and a pass in dither sweeps.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <vector>

#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;

// A small Cornell-like scene with glass, used for the structural checks.
const char* kSmallGlassScene = R"(
    [camera]
    position = [0.0, 1.0, 3.6]
    look_at = [0.0, 1.0, 0.0]
    fov_y = 38.0
    resolution = [24, 20]
    [materials.white]
    type = "diffuse"
    albedo = 0.75
    [materials.glass]
    type = "dielectric"
    ior = 1.5
    [[shapes]]
    type = "quad"
    material = "white"
    vertices = [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]
    [[shapes]]
    type = "quad"
    material = "white"
    vertices = [[-1, 0, -1], [-1, 2, -1], [1, 2, -1], [1, 0, -1]]
    [[shapes]]
    type = "sphere"
    material = "glass"
    center = [0.35, 0.4, 0.15]
    radius = 0.4
    [[lights]]
    type = "sphere"
    center = [-0.3, 1.7, -0.1]
    radius = 0.3
    radiance = 20.0
)";

LayeredImage render_with_threads(const Scene& scene, int threads, int spp) {
    GatherConfig config;
    config.spp = spp;
    config.tile_size = 4;
    Film film(scene.camera.width, scene.camera.height);
    tbb::task_arena arena(threads);
    arena.execute(
        [&] { GatheringPass(scene, config, CausticSetup{}, 3).render(film, RenderControl{}); });
    return film.to_image();
}

TEST(GatheringPass, BitIdenticalForAnyThreadCount) {
    const Scene scene = scene_from_string(kSmallGlassScene);
    const LayeredImage one = render_with_threads(scene, 1, 4);
    const LayeredImage two = render_with_threads(scene, 2, 4);
    ASSERT_EQ(one.layers.size(), two.layers.size());
    for (size_t l = 0; l < one.layers.size(); ++l) {
        EXPECT_EQ(one.layers[l].rgb, two.layers[l].rgb) << "layer " << one.layers[l].name;
    }
}

TEST(GatheringPass, LayersSumToCombinedAndHoldNoNaN) {
    const Scene scene = scene_from_string(kSmallGlassScene);
    const LayeredImage image = render_with_threads(scene, 2, 64);
    ASSERT_EQ(image.layers.size(), 5u);
    const auto& combined = image.layers[0].rgb;
    double caustic_sum = 0.0;
    for (size_t i = 0; i < combined.size(); ++i) {
        float sum = 0.0f;
        for (size_t l = 1; l < image.layers.size(); ++l) {
            ASSERT_TRUE(std::isfinite(image.layers[l].rgb[i]));
            ASSERT_GE(image.layers[l].rgb[i], 0.0f);
            sum += image.layers[l].rgb[i];
        }
        EXPECT_NEAR(combined[i], sum, 1e-5f * std::max(1.0f, sum));
    }
    for (float v : image.find("caustic")->rgb) caustic_sum += v;
    EXPECT_GT(caustic_sum, 0.0) << "path tracing finds the caustic under a large light";
    double emission_sum = 0.0;
    for (float v : image.find("emission")->rgb) emission_sum += v;
    EXPECT_GT(emission_sum, 0.0) << "the light is in view";
}

// Whole passes, then at most one cut at the deadline between tiles: every
// pixel holds the whole passes' samples or one more.
TEST(GatheringPass, TimeLimitStopsAtTheDeadlineBetweenTiles) {
    const Scene scene = scene_from_string(kSmallGlassScene);
    GatherConfig config;
    config.spp = 1;  // ignored under a time limit
    config.tile_size = 4;
    Film film(scene.camera.width, scene.camera.height);
    RenderControl control;
    control.time_limit_seconds = 0.3;
    const GatherStats stats = GatheringPass(scene, config, CausticSetup{}, 1).render(film, control);
    EXPECT_GT(stats.passes, 1);
    const uint64_t whole = static_cast<uint64_t>(stats.passes) * 24 * 20;
    ASSERT_GE(stats.samples, whole);
    EXPECT_LT(stats.samples, whole + 24 * 20);
    // A partial pass is a cut one (a cut may also land before its first tile).
    if (stats.samples > whole) {
        EXPECT_TRUE(stats.cut);
    }
    uint64_t film_samples = 0;
    for (int y = 0; y < 20; ++y) {
        for (int x = 0; x < 24; ++x) {
            const uint32_t m = film.samples(x, y);
            EXPECT_TRUE(m == uint32_t(stats.passes) || m == uint32_t(stats.passes) + 1) << x << " " << y;
            film_samples += m;
        }
    }
    EXPECT_EQ(film_samples, stats.samples);
}

// A pass given a deadline already past renders no tile and says so; one
// whose deadline is far renders them all.
TEST(GatheringPass, APassBeginsNoTileAfterItsDeadline) {
    const Scene scene = scene_from_string(kSmallGlassScene);
    const GatheringPass pass(scene, GatherConfig{}, CausticSetup{}, 1);
    Film film(scene.camera.width, scene.camera.height);
    const auto now = std::chrono::steady_clock::now();
    const GatherStats past = pass.render_pass(film, 0, nullptr, PassCut{now - std::chrono::seconds(1), true});
    EXPECT_TRUE(past.cut);
    EXPECT_EQ(past.samples, 0u);
    EXPECT_EQ(film.total_samples(), 0u);
    const GatherStats far = pass.render_pass(film, 0, nullptr, PassCut{now + std::chrono::hours(1), false});
    EXPECT_FALSE(far.cut);
    EXPECT_EQ(far.samples, 24u * 20u);
}

// The dither sweeps: each 4 x 4 block of pixels holds each sweep once, and
// a whole pass in sweeps is the same image, bit for bit, as one without.
TEST(GatheringPass, APassInDitherSweepsIsTheSamePass) {
    for (int by = 0; by < 8; by += 4) {
        for (int bx = 0; bx < 8; bx += 4) {
            std::vector<int> seen(kPassSweeps, 0);
            for (int y = by; y < by + 4; ++y)
                for (int x = bx; x < bx + 4; ++x) ++seen[pass_sweep_of(x, y)];
            EXPECT_EQ(seen, std::vector<int>(kPassSweeps, 1));
        }
    }
    // The first 4 sweeps: one pixel in each 2 x 2 block.
    for (int y = 0; y < 4; y += 2) {
        for (int x = 0; x < 4; x += 2) {
            int first = 0;
            for (int j = y; j < y + 2; ++j)
                for (int i = x; i < x + 2; ++i) first += pass_sweep_of(i, j) < 4 ? 1 : 0;
            EXPECT_EQ(first, 1) << x << " " << y;
        }
    }
    const Scene scene = scene_from_string(kSmallGlassScene);
    const GatheringPass pass(scene, GatherConfig{}, CausticSetup{}, 5);
    Film plain(scene.camera.width, scene.camera.height), swept(scene.camera.width, scene.camera.height);
    const auto far = std::chrono::steady_clock::now() + std::chrono::hours(1);
    for (int index = 0; index < 3; ++index) {
        (void)pass.render_pass(plain, index, nullptr);
        (void)pass.render_pass(swept, index, nullptr, PassCut{far, true});
    }
    const LayeredImage a = plain.to_image(), b = swept.to_image();
    ASSERT_EQ(a.layers.size(), b.layers.size());
    for (size_t l = 0; l < a.layers.size(); ++l) EXPECT_EQ(a.layers[l].rgb, b.layers[l].rgb) << a.layers[l].name;
}

TEST(GatheringPass, InterruptStopsEarly) {
    const Scene scene = scene_from_string(kSmallGlassScene);
    GatherConfig config;
    config.spp = 1000;
    Film film(scene.camera.width, scene.camera.height);
    std::atomic<bool> stop{false};
    RenderControl control;
    control.interrupt = &stop;
    control.progress = [&](int done, int, double, double) {
        if (done == 2) stop = true;
    };
    const GatherStats stats = GatheringPass(scene, config, CausticSetup{}, 1).render(film, control);
    EXPECT_EQ(stats.passes, 2);
    EXPECT_TRUE(stats.interrupted);
}

}  // namespace
}  // namespace caustica
