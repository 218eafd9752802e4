// Stability case 2 (docs/stability.md): a tiny light behind glass. Path
// tracing's variance grows as 1 / r^2, the maps' does not.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "passes/gathering_pass.h"
#include "passes/render_job.h"
#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {
namespace {

using testing::RunningStats;

// Sums of powers of one layer's luminance over camera samples.
struct Moments {
    double n = 0.0, s1 = 0.0, s2 = 0.0, s4 = 0.0;
    void add(double x) {
        n += 1.0;
        s1 += x;
        s2 += x * x;
        s4 += x * x * x * x;
    }
    void merge(const Moments& o) {
        n += o.n;
        s1 += o.s1;
        s2 += o.s2;
        s4 += o.s4;
    }
    double mean() const { return s1 / n; }
    double m2() const { return s2 / n; }  // second moment E[X^2]
    double variance() const { return (s2 - s1 * s1 / n) / (n - 1.0); }
    double se_mean() const { return std::sqrt(variance() / n); }
    double se_m2() const { return std::sqrt(std::max(0.0, s4 / n - sq(m2())) / n); }
};

// Moments of the caustic layer over every pixel and `spp` samples each.
Moments caustic_moments(const Scene& scene, const GatherConfig& config, const CausticSetup& setup,
                        int spp, uint64_t seed) {
    const GatheringPass pass(scene, config, setup, seed);
    const int w = scene.camera.width, h = scene.camera.height;
    std::vector<Moments> rows(static_cast<size_t>(h));
    tbb::parallel_for(0, h, [&](int y) {
        GatherScratch scratch;
        for (int x = 0; x < w; ++x) {
            for (int s = 0; s < spp; ++s) {
                const PathContributions c =
                    pass.sample_pixel(x, y, static_cast<uint32_t>(s), scratch);
                rows[y].add(c.L[static_cast<int>(PathClass::Caustic)].luminance());
            }
        }
    });
    Moments m;
    for (const Moments& r : rows) m.merge(r);  // in row order: deterministic
    return m;
}

// Variance of each pixel's caustic between independent renders (seeds),
// averaged over the image, with a standard error from the spread of 4 x 4
// blocks of pixels (blocks are wider than any kernel, so nearly
// independent).
struct PixelVariance {
    double mean = 0.0;  // of a pixel's value (W / (sr m^2))^2
    double se = 0.0;
    double image_mean = 0.0;  // the layer's mean over pixels and seeds
};

PixelVariance pixel_variance(const std::vector<Film>& films, PathClass layer) {
    const int w = films[0].width(), h = films[0].height();
    const double n = static_cast<double>(films.size());
    constexpr int kBlock = 4;
    std::vector<RunningStats> blocks((w / kBlock) * (h / kBlock));
    PixelVariance out;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            RunningStats s;
            for (const Film& f : films) s.add(f.mean(layer, x, y).luminance());
            out.image_mean += s.mean / (w * h);
            blocks[(y / kBlock) * (w / kBlock) + x / kBlock].add(s.m2 / (n - 1.0));
        }
    }
    RunningStats over_blocks;
    for (const RunningStats& b : blocks) over_blocks.add(b.mean);
    out.mean = over_blocks.mean;
    out.se = over_blocks.standard_error();
    return out;
}

const std::vector<double> kRadii = {0.1, 0.03, 0.01};
// Path-traced samples per pixel, for about the same number of hits of
// the light at each radius (the hit probability falls as r^2).
const std::vector<int> kPathTracedSpp = {128, 1024, 4096};
constexpr int kMapSpp = 4, kSeeds = 4;

struct Row {
    Moments pt;
    PixelVariance pm, im;
};

// Path tracing and both maps with the light of radius kRadii[i].
Row measure_radius(size_t i) {
    char radius[64];
    std::snprintf(radius, sizeof radius, "radius = %g", kRadii[i]);
    const Scene scene = load_test_scene("tiny_light", {{"radius = 0.1", radius}});
    Row row;
    // Brute force: floor, slab (twice, and once more each way for the
    // first internal reflection), light; no roulette before that.
    GatherConfig pt;
    pt.max_depth = 5;
    pt.rr_depth = 8;
    row.pt = caustic_moments(scene, pt, CausticSetup{}, kPathTracedSpp[i], 3 + i);
    // The maps, over independent seeds (photons and camera samples).
    std::vector<Film> films;
    for (int s = 0; s < kSeeds; ++s) {
        PassConfig c =
            pass_config({"shoot.photons=100000", "gather.max_depth=1", "caustic.lookup_depth=first",
                         "caustic.compare=[illummap]", "photonmap.k=64", "photonmap.max_radius=0.2",
                         "illummap.texels_per_unit=64", "illummap.splat_radius=0.05"});
        c.gather.spp = kMapSpp;
        RenderResult r = render_scene(scene, c, 100 + 7 * s + 1000 * i, RenderControl{});
        EXPECT_EQ(r.gather.nonfinite_samples, 0u);
        EXPECT_TRUE(film_is_finite(r.film));
        films.push_back(std::move(r.film));
    }
    row.pm = pixel_variance(films, PathClass::Caustic);
    row.im = pixel_variance(films, caustic_layer(CausticEstimator::IllumMap));
    return row;
}

void print_rows(const std::vector<Row>& rows) {
    std::printf(
        "radius | path traced: mean +- se, per-sample variance, E[X^2] r^2 (hits)   | "
        "pixel variance at %d spp: path traced, photon map, illum map (means)\n",
        kMapSpp);
    for (size_t i = 0; i < kRadii.size(); ++i) {
        const Row& r = rows[i];
        std::printf(
            "%5.2f  | %.4f +- %.4f, %9.3g, %.4g +- %.2g (%.0f) | %9.3g, %.3g +- %.2g, "
            "%.3g +- %.2g (%.4f, %.4f)\n",
            kRadii[i], r.pt.mean(), r.pt.se_mean(), r.pt.variance(), r.pt.m2() * sq(kRadii[i]),
            r.pt.se_m2() * sq(kRadii[i]), r.pt.n * r.pt.mean() * r.pt.mean() / r.pt.m2(),
            r.pt.variance() / kMapSpp, r.pm.mean, r.pm.se, r.im.mean, r.im.se, r.pm.image_mean,
            r.im.image_mean);
    }
}

// The light of radius kRadii[i] against the largest one.
void check_against_largest(const Row& big, const Row& r, size_t i) {
    const std::vector<double>& radii = kRadii;
    // Path tracing: E[X^2] r^2 is the same at every radius (the light's
    // solid angle pi r^2 / D'^2 (1 + r^2 / (4 D'^2)) departs from r^2 by
    // at most 1.3e-3 here, against a 10 % standard error).
    const double a = big.pt.m2() * sq(radii[0]), b = r.pt.m2() * sq(radii[i]);
    const double se = std::hypot(big.pt.se_m2() * sq(radii[0]), r.pt.se_m2() * sq(radii[i]));
    EXPECT_NEAR(b, a, kSigmas * se) << "radius " << radii[i];
    EXPECT_GT(r.pt.variance(), 0.5 * sq(radii[0] / radii[i]) * big.pt.variance());
    // The maps: bounded. Their photons leave the light's surface
    // whatever its size, so nothing grows as r shrinks; the light's size
    // only changes the photons' geometry (r is up to half the light's
    // height above the slab), so the variance need not be exactly the
    // same. The claim: even widened by its own noise, the ratio stays
    // within a factor 2 (path tracing's is 100).
    for (const auto& [name, v0, v] :
         {std::tuple{"photon map", big.pm, r.pm}, std::tuple{"illum map", big.im, r.im}}) {
        const double log_ratio = std::log(v.mean / v0.mean);
        const double se_log = std::hypot(v.se / v.mean, v0.se / v0.mean);
        std::printf("%s variance at radius %.2f / at %.2f: %.3f (se of the log %.3f)\n", name,
                    radii[i], radii[0], std::exp(log_ratio), se_log);
        EXPECT_LT(std::abs(log_ratio) + kSigmas * se_log, std::log(2.0))
            << name << " at radius " << radii[i] << ": variance ratio " << std::exp(log_ratio);
    }
    // Both estimate the same caustic (the maps' means against path
    // tracing's, within the path tracer's error and the maps' spread).
    EXPECT_NEAR(r.pm.image_mean, r.pt.mean(),
                kSigmas * std::hypot(r.pt.se_mean(), std::sqrt(r.pm.mean / kSeeds)));
}

TEST(Stability, TinyLightBehindGlass) {
    std::vector<Row> rows;
    for (size_t i = 0; i < kRadii.size(); ++i) rows.push_back(measure_radius(i));
    print_rows(rows);
    for (size_t i = 1; i < kRadii.size(); ++i) check_against_largest(rows[0], rows[i], i);
}

}  // namespace
}  // namespace caustica::stability
