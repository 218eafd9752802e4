// The film (passes/film.h): per-pixel accumulation of the path classes and
// the diagnostic layers, written into a layered image.
#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"
#include "passes/film.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;

DiagnosticSet all_diagnostics() {
    DiagnosticSet d;
    for (const Diagnostic x : kDiagnostics) d.add(x);
    return d;
}

// The variance layer is the unbiased sample variance of the combined
// radiance, per channel; merging two films equals adding their samples to one.
// The largest remainder sample per pixel and channel (emission, direct and
// indirect, not the caustic), and its merge: the larger of the two films'.
// A film that does not track it makes the merge drop it.
TEST(FilmDiagnostics, TheRemainderMaximumIgnoresTheCausticAndMerges) {
    Film a(2, 1), b(2, 1), untracked(2, 1);
    a.track_remainder_max();
    b.track_remainder_max();
    auto sample = [](float direct, float emission, float caustic) {
        PathContributions c;
        c.add(PathClass::Direct, Color(direct, 0.0f, 1.0f));
        c.add(PathClass::Emission, Color(emission, 0.0f, 0.0f));
        c.add(PathClass::Caustic, Color(caustic));
        return c;
    };
    a.add_sample(0, 0, sample(1.0f, 0.5f, 50.0f));
    a.add_sample(0, 0, sample(3.0f, 0.0f, 0.0f));
    b.add_sample(0, 0, sample(2.0f, 2.0f, 90.0f));
    a.merge(b);
    const PixelBuffer<float>& m = a.remainder_max();
    ASSERT_EQ(m.size(), 6u);
    EXPECT_EQ(m[0], 4.0f);  // b's 2 + 2, above a's 3 and 1.5; the caustic not counted
    EXPECT_EQ(m[1], 0.0f);
    EXPECT_EQ(m[2], 1.0f);
    EXPECT_TRUE(untracked.remainder_max().empty());
    a.merge(untracked);
    EXPECT_TRUE(a.remainder_max().empty());
}

TEST(FilmDiagnostics, VarianceAndMergeAreExact) {
    Film one(2, 1, all_diagnostics()), a(2, 1, all_diagnostics()), b(2, 1, all_diagnostics());
    Rng rng(5);
    RunningStats stats[3];
    for (int i = 0; i < 40; ++i) {
        PathContributions c;
        c.add(PathClass::Direct, Color(rng.uniform(), 2.0f * rng.uniform(), 0.5f));
        c.add(PathClass::Caustic, Color(rng.uniform() < 0.1f ? 8.0f : 0.0f, 0.0f, 0.0f));
        c.diag.radius = i % 2 ? 0.0f : 0.01f * i;
        c.diag.albedo = Color(0.25f);
        const Color L = c.total();
        for (int ch = 0; ch < 3; ++ch) stats[ch].add(L[ch]);
        one.add_sample(1, 0, c);
        (i < 15 ? a : b).add_sample(1, 0, c);
    }
    a.merge(b);
    const LayeredImage image = one.to_image(), merged = a.to_image();
    const ImageLayer* variance = image.find("variance");
    ASSERT_TRUE(variance);
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_NEAR(variance->rgb[3 + ch], stats[ch].variance(),
                    1e-5 * (1.0 + stats[ch].variance()));
        EXPECT_EQ(variance->rgb[ch], 0.0f) << "a pixel without samples has no variance";
    }
    // Radius: the mean over the samples that looked the map up (even i > 0:
    // 0.01 i, mean 0.2; i = 0 reports 0, no lookup).
    EXPECT_NEAR(image.find("radius")->rgb[3], 0.2, 1e-6);
    EXPECT_FLOAT_EQ(image.find("albedo")->rgb[4], 0.25f);
    ASSERT_EQ(image.layers.size(), merged.layers.size());
    for (size_t l = 0; l < image.layers.size(); ++l) {
        EXPECT_EQ(image.layers[l].name, merged.layers[l].name);
        for (size_t i = 0; i < image.layers[l].rgb.size(); ++i) {
            EXPECT_NEAR(image.layers[l].rgb[i], merged.layers[l].rgb[i],
                        1e-5 * (1.0 + std::abs(image.layers[l].rgb[i])))
                << image.layers[l].name;
        }
    }
}

}  // namespace
}  // namespace caustica
