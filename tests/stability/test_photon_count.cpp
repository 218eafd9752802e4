// Stability case 3 (docs/stability.md): photons per estimate
// (photonmap.k), noise against blur, on the mirrored point light's caustic.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mapping/photon_map.h"
#include "passes/render_job.h"
#include "tests/stability/noise_blur_sweep.h"
#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {
namespace {

using testing::RunningStats;

constexpr int kSeeds = 16;

// The photon maps' estimates at the query points for one k, printed and
// checked against the truth.
SweepStats photons_per_estimate(const std::vector<PhotonMap>& maps, const QueryPoints& q,
                                const std::vector<double>& truth, PhotonMapConfig pm, int k,
                                int largest_k) {
    const std::vector<Vec2> all = q.all();
    pm.k = k;
    SeedTable est(kSeeds);
    RunningStats edge_radius;
    int at_max = 0;
    for (int s = 0; s < kSeeds; ++s) {
        PhotonQuery query;
        for (const Vec2& p : all) {
            float r = 0.0f;
            est[s].push_back(
                maps[s]
                    .estimate_irradiance(Vec3(p.x, 0.0f, p.y), Vec3(0, 1, 0), pm, query, &r)
                    .luminance());
            if (p == q.edge) {
                edge_radius.add(r);
                at_max += r == pm.max_radius;
            }
        }
    }
    const SweepStats st = sweep_stats(est, truth);
    std::printf(
        "%5d | %10.4g +- %-9.2g | %10.4g | %+8.4f +- %.4f | %+8.4f +- %.4f | %.4f, "
        "%d of %d\n",
        k, st.rel_var, st.rel_var_se, k > 2 ? (4.0 / 3.0) / (k - 2) : INFINITY, st.bias, st.bias_se,
        st.edge_bias, st.edge_bias_se, edge_radius.mean, at_max, kSeeds);
    EXPECT_TRUE(st.finite) << "k = " << k;
    if (k == 1) {
        // The k-th photon sits on the kernel's edge, where every kernel
        // is 0: k - 1 = 0 photons carry the estimate (photon_map.h), so
        // the estimate is exactly 0, never NaN.
        for (const auto& row : est) {
            for (double v : row) EXPECT_EQ(v, 0.0);
        }
    }
    if (k == largest_k) {
        EXPECT_EQ(at_max, kSeeds) << "with too many photons asked for, r = max_radius";
    }
    return st;
}

// From k = 3 on (k = 2 has an infinite variance: E[1/G^2] diverges for
// a Gamma(2) count), the variance falls with k and the edge's bias
// grows, each step judged by its own noise, and both trends are large
// against it over the whole sweep.
void check_trends_in_k(const std::vector<SweepStats>& stats, const std::vector<int>& ks) {
    for (size_t j = 3; j < ks.size(); ++j) {
        const SweepStats &a = stats[j - 1], &b = stats[j];
        EXPECT_LT(b.rel_var, a.rel_var + kSigmas * std::hypot(a.rel_var_se, b.rel_var_se))
            << "k " << ks[j - 1] << " -> " << ks[j];
        EXPECT_LT(b.edge_bias, a.edge_bias + kSigmas * std::hypot(a.edge_bias_se, b.edge_bias_se))
            << "k " << ks[j - 1] << " -> " << ks[j];
        // Quasi-random photons do at least as well as Poisson ones.
        EXPECT_LT(a.rel_var, (4.0 / 3.0) / (ks[j - 1] - 2) + kSigmas * a.rel_var_se);
    }
    const SweepStats &few = stats[3], &many = stats.back();  // k = 8 and the largest
    EXPECT_GT(few.rel_var - many.rel_var, kSigmas * std::hypot(few.rel_var_se, many.rel_var_se));
    EXPECT_GT(few.edge_bias - many.edge_bias,
              kSigmas * std::hypot(few.edge_bias_se, many.edge_bias_se));
    EXPECT_LT(many.edge_bias, -0.1) << "r = max_radius reaches 0.22 past the mirror's foot";
    EXPECT_NEAR(few.edge_bias, 0.0, kSigmas * few.edge_bias_se) << "k = 8: unbiased at the edge";
}

// The caustic layer summed over the image.
double caustic_sum(const Film& film) {
    double caustic = 0.0;
    for (int y = 0; y < film.height(); ++y) {
        for (int x = 0; x < film.width(); ++x)
            caustic += film.mean(PathClass::Caustic, x, y).luminance();
    }
    return caustic;
}

// A render with k = 1: a black, finite caustic, and one warning that
// says why.
void check_render_with_one_photon(const Scene& scene) {
    PassConfig config = pass_config(
        {"caustic.estimator=photonmap", "photonmap.k=1", "shoot.photons=20000", "gather.max_depth=1"});
    config.gather.spp = 4;
    ::testing::internal::CaptureStderr();
    const RenderResult r = render_scene(scene, config, 1, RenderControl{});
    const std::string log = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(count_lines(log, "warning:"), 1) << log;
    EXPECT_NE(log.find("photonmap.k = 1"), std::string::npos) << log;
    EXPECT_TRUE(film_is_finite(r.film));
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    const double caustic = caustic_sum(r.film);
    EXPECT_EQ(caustic, 0.0);
    config.photonmap.k = 8;
    const RenderResult lit = render_scene(scene, config, 1, RenderControl{});
    const double lit_caustic = caustic_sum(lit.film);
    EXPECT_GT(lit_caustic, 0.0) << "the same render with k = 8 sees the caustic";
}

TEST(Stability, PhotonsPerEstimateNoiseAgainstBlur) {
    const Scene scene = load_test_scene("mirror_point");
    const std::vector<PhotonList> lists = mirror_photons(scene, kSeeds, 100'000);
    std::vector<PhotonMap> maps;
    for (const PhotonList& l : lists) maps.emplace_back(l);
    const QueryPoints q;
    const std::vector<double> truth = mirror_truth(q);

    const std::vector<int> ks = {1, 2, 3, 8, 32, 128, 512, 2048};
    PhotonMapConfig pm;
    pm.max_radius = 0.3f;
    std::vector<SweepStats> stats;
    std::printf("photons stored per map: %zu of 100000 paths; max_radius %.2f\n",
                lists[0].photons.size(), pm.max_radius);
    std::printf(
        "    k | relative variance (interior) | Poisson (4/3)/(k-2) | relative bias "
        "interior | relative bias at the edge | edge radius, at max_radius\n");
    for (const int k : ks) stats.push_back(photons_per_estimate(maps, q, truth, pm, k, ks.back()));
    check_trends_in_k(stats, ks);
    check_render_with_one_photon(scene);
}

}  // namespace
}  // namespace caustica::stability
