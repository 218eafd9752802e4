// The shipped scenes end to end through the command line: they render, their
// layers hold no NaN and add up to the combined image, and the caustic is
// where the scene puts it.
#include <gtest/gtest.h>

#include <cmath>

#include "core/image_io.h"
#include "core/image_metrics.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunResult;
using testing::TempDir;

std::string scene_path(const std::string& name) {
    return std::string(CAUSTICA_SOURCE_DIR) + "/scenes/" + name + "/scene.toml";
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

}  // namespace
}  // namespace caustica
