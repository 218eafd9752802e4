// The shipped scenes end to end through the command line: they render, their
// layers hold no NaN and add up to the combined image, and the caustic is
// where the scene puts it.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "apps/image_metrics.h"
#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunResult;
using testing::TempDir;

std::string scene_path(const std::string& name) {
    return testing::source_path("scenes/" + name + "/scene.toml");
}

const char* kCombinedLayers[] = {"emission", "direct", "indirect", "caustic"};

void expect_layers_sum_without_nan(const LayeredImage& image) {
    const ImageLayer* combined = image.find("");
    ASSERT_TRUE(combined);
    for (const char* name : kCombinedLayers) ASSERT_TRUE(image.find(name)) << name;
    for (size_t i = 0; i < combined->rgb.size(); ++i) {
        double sum = 0.0;
        for (const char* name : kCombinedLayers) {
            const float v = image.find(name)->rgb[i];
            ASSERT_TRUE(std::isfinite(v)) << name << " at " << i / 3;
            sum += v;
        }
        ASSERT_TRUE(std::isfinite(combined->rgb[i]));
        ASSERT_NEAR(combined->rgb[i], sum, 1e-5 * std::max(1.0, sum));
    }
}

// Mean luminance of a layer over a rectangle (x0 <= x < x1, rows from the top).
double region_luminance(const LayeredImage& image, const std::string& layer, const PixelRect& r) {
    const ImageLayer* l = image.find(layer);
    double sum = 0.0;
    for (int y = r.y0; y < r.y1; ++y) {
        for (int x = r.x0; x < r.x1; ++x) sum += luminance(&l->rgb[3 * (size_t(y) * image.width + x)]);
    }
    return sum / (r.width() * r.height());
}

// cornell-glass with its own passes.toml under the preview preset: the
// caustic region of ../shared/refs (the bright spot under the glass sphere)
// owes most of its light to the caustic layer.
TEST(ShippedScenes, CornellGlassRendersItsCausticUnderTheSphere) {
    TempDir dir;
    const RunResult r = testing::run_caustica("render " + scene_path("cornell-glass") + " --out " +
                                              dir.file("out") + " --preset preview --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const LayeredImage image = read_image(dir.file("out/cornell-glass.exr"));
    expect_layers_sum_without_nan(image);
    const PixelRect caustic_region{250, 344, 308, 368};
    const PixelRect beside{150, 344, 208, 368};  // the floor left of the sphere's shadow
    const double with = region_luminance(image, "", caustic_region);
    const double caustic = region_luminance(image, "caustic", caustic_region);
    std::printf("cornell-glass caustic region: combined %.3f, caustic %.3f, caustic beside %.4f\n",
                with, caustic, region_luminance(image, "caustic", beside));
    // Measured: combined 1.01, caustic 0.525 (the rectangle holds more than
    // the spot), beside it 0.009.
    EXPECT_GT(caustic, 0.3 * with) << "brighter with the caustic layer than without";
    EXPECT_LT(region_luminance(image, "caustic", beside), 0.05 * caustic);
}

// Every shipped scene at a tenth of its resolution under the preview
// preset: it renders, its layers hold no NaN and add up, and its caustic
// is where physics puts it: the caustic layer is brighter in the scene's
// caustic rectangle (fractions of the image, rows from the top) than over
// the whole image, by at least half the factor measured at this resolution
// (cornell-glass 24.8, tumbler 5.0, gem 4.0, ring-caustic 6.4 in the
// nephroid, crystal-spot 7.5 in the glass's striped shadow, crystal-cabinet
// 2.2: there the shelf and the mirror spread caustic light over the whole
// cabinet; sunlit-glass 5.9 in the bowl's focus of the sun; chandelier 2.1
// in the rosette its bowl of drops throws on the ceiling, which spread
// caustic light over the whole room; turntable 7.4 in the focus smeared
// along its arc in front of the turning glass).
struct SmokeCase {
    const char* scene;
    float x0, y0, x1, y1;  // the caustic's rectangle, fractions of width and height
    double contrast;       // caustic mean in the rectangle over the image's, at least
};

class ShippedSceneSmoke : public ::testing::TestWithParam<SmokeCase> {};

TEST_P(ShippedSceneSmoke, RendersWithItsCausticInPlace) {
    const SmokeCase& c = GetParam();
    TempDir dir;
    const RunResult r = testing::run_caustica("render " + scene_path(c.scene) + " --out " +
                                              dir.file("out") + " --preset preview --scale 0.1 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const LayeredImage image = read_image(dir.file(std::string("out/") + c.scene + ".exr"));
    expect_layers_sum_without_nan(image);
    const PixelRect rect{static_cast<int>(c.x0 * image.width), static_cast<int>(c.y0 * image.height),
                         static_cast<int>(std::ceil(c.x1 * image.width)),
                         static_cast<int>(std::ceil(c.y1 * image.height))};
    const double inside = region_luminance(image, "caustic", rect);
    const double all = region_luminance(image, "caustic", {0, 0, image.width, image.height});
    std::printf("%s: caustic %.4g in %s, %.4g over the image (x%.2f)\n", c.scene, inside,
                rect.to_string().c_str(), all, inside / all);
    EXPECT_GT(all, 0.0);
    EXPECT_GT(inside, c.contrast * all);
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, ShippedSceneSmoke,
    ::testing::Values(SmokeCase{"cornell-glass", 0.65f, 0.895f, 0.80f, 0.96f, 12.0},
                      SmokeCase{"tumbler", 0.35f, 0.68f, 0.52f, 0.80f, 2.5},
                      SmokeCase{"gem", 0.20f, 0.64f, 0.63f, 0.92f, 2.0},
                      SmokeCase{"crystal-cabinet", 0.60f, 0.37f, 0.78f, 0.45f, 1.1},
                      SmokeCase{"ring-caustic", 0.30f, 0.43f, 0.50f, 0.60f, 3.2},
                      SmokeCase{"crystal-spot", 0.25f, 0.57f, 0.43f, 0.70f, 3.7},
                      SmokeCase{"crystal-spot-lead", 0.25f, 0.57f, 0.43f, 0.70f, 3.7},
                      SmokeCase{"prism", 0.55f, 0.36f, 0.72f, 0.48f, 15.0},
                      SmokeCase{"sunlit-glass", 0.80f, 0.76f, 0.98f, 0.92f, 3.0},
                      SmokeCase{"chandelier", 0.35f, 0.0f, 0.62f, 0.12f, 1.05},
                      SmokeCase{"turntable", 0.58f, 0.50f, 0.70f, 0.70f, 3.7}),
    [](const auto& p) { return testing::test_name(p.param.scene); });

// The accuracy scripts know every shipped scene: each scene folder has an
// entry ("[name]=") in scripts/make-references.sh and scripts/make-accuracy.sh,
// and neither names a scene that is not shipped.
TEST(ShippedScenes, EveryOneHasAReferenceAndAConvergenceRecipe) {
    std::set<std::string> shipped;
    for (const auto& entry : std::filesystem::directory_iterator(testing::source_path("scenes"))) {
        if (std::filesystem::exists(entry.path() / "scene.toml")) {
            shipped.insert(entry.path().filename().string());
        }
    }
    ASSERT_GE(shipped.size(), 6u);
    for (const char* script : {"scripts/make-references.sh", "scripts/make-accuracy.sh"}) {
        const std::string text = testing::read_text(testing::source_path(script));
        std::set<std::string> named;
        for (size_t at = text.find("\n    ["); at != std::string::npos; at = text.find("\n    [", at + 1)) {
            const size_t end = text.find("]=", at);
            if (end != std::string::npos) named.insert(text.substr(at + 6, end - at - 6));
        }
        EXPECT_EQ(named, shipped) << script;
    }
}

}  // namespace
}  // namespace caustica
