// Stability case 4 (docs/stability.md): illumination-map resolution
// (illummap.texels_per_unit), noise against blur, on the mirrored point
// light's caustic.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mapping/illumination_map.h"
#include "tests/stability/noise_blur_sweep.h"
#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {
namespace {

constexpr int kSeeds = 16;
// A fixed footprint of 0.03 (about 4 photons): every footprint spans at
// least 1.5 texel spacings, so the texels set it up to 50 per unit.
constexpr float kSplat = 0.03f;

// The illumination maps' estimates at the query points for one texel
// density, printed and checked to be finite.
SweepStats texel_density(const Scene& scene, const std::vector<PhotonList>& lists,
                         const QueryPoints& q, const std::vector<double>& truth, float tpu) {
    const std::vector<Vec2> all = q.all();
    // The floor quad's (u, v) runs from (-0.5, 0, -0.75) along z (u, 1.5
    // long) and along x (v, 2 long).
    const auto uv = [](const Vec2& p) { return Vec2((p.y + 0.75f) / 1.5f, (p.x + 0.5f) / 2.0f); };
    IllumMapConfig im;
    im.texels_per_unit = tpu;
    im.splat_radius = kSplat;
    SeedTable est(kSeeds);
    uint64_t texels = 0;
    double seconds = 0.0;
    for (int s = 0; s < kSeeds; ++s) {
        const IlluminationMaps maps(scene, lists[s], im);
        texels = maps.texel_count(0, SurfaceSide::Front);
        seconds += maps.stats().build_seconds / kSeeds;
        for (const Vec2& p : all) {
            est[s].push_back(maps.irradiance(0, 0, uv(p), SurfaceSide::Front).luminance());
        }
    }
    const SweepStats st = sweep_stats(est, truth);
    std::printf(
        "%15g | %.4f, %.4f | %10.4g +- %-9.2g | %+8.4f +- %.4f | %+8.4f +- %.4f | %llu, %.3f\n",
        tpu, 1.0 / tpu, std::max(kSplat, 1.5f / tpu), st.rel_var, st.rel_var_se, st.bias,
        st.bias_se, st.edge_bias, st.edge_bias_se, static_cast<unsigned long long>(texels),
        seconds);
    EXPECT_TRUE(st.finite) << tpu << " texels per unit";
    return st;
}

// Coarse texels blur (bias), fine ones leave the noise of the footprint:
// from one density to the next the variance does not fall and the bias
// does not grow, each judged by its own noise; over the sweep both
// changes are large against it.
void check_trends_in_density(const std::vector<SweepStats>& stats,
                             const std::vector<float>& densities) {
    for (size_t j = 1; j < densities.size(); ++j) {
        const SweepStats &a = stats[j - 1], &b = stats[j];
        const std::string step =
            std::to_string(densities[j - 1]) + " -> " + std::to_string(densities[j]);
        EXPECT_GT(b.rel_var, a.rel_var - kSigmas * std::hypot(a.rel_var_se, b.rel_var_se)) << step;
        EXPECT_LT(std::abs(b.bias), std::abs(a.bias) + kSigmas * std::hypot(a.bias_se, b.bias_se))
            << step;
        EXPECT_LT(std::abs(b.edge_bias),
                  std::abs(a.edge_bias) + kSigmas * std::hypot(a.edge_bias_se, b.edge_bias_se))
            << step;
    }
    const SweepStats &coarse = stats.front(), &fine = stats.back(),
                     &finer = stats[stats.size() - 2];
    EXPECT_GT(fine.rel_var - coarse.rel_var,
              kSigmas * std::hypot(fine.rel_var_se, coarse.rel_var_se));
    EXPECT_GT(std::abs(coarse.edge_bias) - std::abs(fine.edge_bias),
              kSigmas * std::hypot(coarse.edge_bias_se, fine.edge_bias_se));
    EXPECT_LT(coarse.edge_bias, -0.3) << "a 0.375 footprint reaches far behind the mirror";
    // Once the footprint, not the texel, is the larger, the texels no longer
    // matter: the same variance, and a bias within the noise (the kernel's
    // own, Laplacian(E) r^2 / 12, is below 1e-3 here).
    EXPECT_NEAR(fine.rel_var, finer.rel_var,
                kSigmas * std::hypot(fine.rel_var_se, finer.rel_var_se));
    EXPECT_NEAR(fine.bias, 0.0, kSigmas * fine.bias_se + 1e-3);
    EXPECT_NEAR(fine.edge_bias, 0.0, kSigmas * fine.edge_bias_se + 1e-3);
}

TEST(Stability, TexelDensityNoiseAgainstBlur) {
    const Scene scene = load_test_scene("mirror_point");
    const std::vector<PhotonList> lists = mirror_photons(scene, kSeeds, 100'000);
    const QueryPoints q;
    const std::vector<double> truth = mirror_truth(q);
    // (1024 per unit behaves as 512 does, at 0.4 s per build.)
    const std::vector<float> densities = {4, 16, 64, 256, 512};
    std::vector<SweepStats> stats;
    std::printf(
        "texels per unit | texel, footprint | relative variance (interior) | relative bias "
        "interior | "
        "relative bias at the edge | texels, build seconds\n");
    for (const float tpu : densities) stats.push_back(texel_density(scene, lists, q, truth, tpu));
    check_trends_in_density(stats, densities);
}

}  // namespace
}  // namespace caustica::stability
