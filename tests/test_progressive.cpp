// Progressive caustics (passes/render_job.h): the radius schedule, and the
// caustic's error against a closed form falling as iterations grow, at the
// rate the schedule predicts, for both map estimators.
#include <gtest/gtest.h>

#include <cmath>

#include "passes/render_job.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;

TEST(ProgressiveRadius, FollowsTheReductionRecursion) {
    for (const double alpha : {0.5, 2.0 / 3.0, 0.9}) {
        double r2 = 1.0;
        for (int i = 1; i <= 2000; ++i) {
            EXPECT_NEAR(progressive_radius_scale(i, alpha), std::sqrt(r2), 1e-9 * std::sqrt(r2))
                << "iteration " << i << ", alpha " << alpha;
            r2 *= (i + alpha) / (i + 1.0);
        }
        // r_i^2 ~ Gamma(i + alpha) / Gamma(i + 1) ~ i^(alpha - 1) for large i.
        const double ratio = progressive_radius_scale(4000, alpha) / progressive_radius_scale(1000, alpha);
        EXPECT_NEAR(ratio, std::pow(4.0, 0.5 * (alpha - 1.0)), 1e-3);
    }
}

// The mirrored point light (tests/test_util.h) seen from straight above.
// Its caustic ends sharply at the mirror's foot, where a fixed-k density
// estimate is biased low (half its disc is empty).
const std::string kScene = testing::mirrored_light_scene(R"(
    position = [0.2, 3, 0]
    look_at = [0.2, 0, 0]
    up = [0, 0, -1]
    fov_y = 30
    resolution = [24, 24]
)", "0.5");

// The caustic layer's exact pixel values: the reflected radiance
// albedo / pi E averaged over each pixel's footprint on the floor.
std::vector<double> exact_caustic(const Scene& scene) {
    const int w = scene.camera.width, h = scene.camera.height;
    std::vector<double> out(static_cast<size_t>(w) * h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            out[static_cast<size_t>(y) * w + x] = testing::pixel_average_on_plane(
                scene.camera, x, y, 16, 0.0f,
                [](const Vec3& p) { return 0.5 / kPi * testing::mirrored_irradiance(p.x, p.z); });
        }
    }
    return out;
}

// Relative MSE of the caustic layer (red channel) over the pixels that see
// the floor short of the mirror, averaged over `seeds` independent renders:
// over all of them, and over the interior, the columns whose floor points
// lie more than the first radius (about 0.2) from the mirror's foot.
struct CausticError {
    double all = 0.0, interior = 0.0;
};

constexpr int kInteriorColumns = 17;  // floor x < 0.73

CausticError caustic_relmse(const Scene& scene, const PassConfig& config,
                            const std::vector<double>& exact, int seeds) {
    double sum = 0.0, sum_interior = 0.0;
    int count = 0, count_interior = 0;
    for (int s = 0; s < seeds; ++s) {
        const RenderResult r = render_scene(scene, config, 1000 + 17 * s, RenderControl{});
        const int w = scene.camera.width, h = scene.camera.height;
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const double truth = exact[static_cast<size_t>(y) * w + x];
                if (!(truth > 0.0)) continue;
                const double d = r.film.mean(PathClass::Caustic, x, y).r - truth;
                const double e = d * d / (truth * truth);
                sum += e;
                ++count;
                if (x < kInteriorColumns) {
                    sum_interior += e;
                    ++count_interior;
                }
            }
        }
    }
    return {sum / count, sum_interior / count_interior};
}

// Least-squares slope of log y against log x.
double log_log_slope(const std::vector<double>& x, const std::vector<double>& y) {
    double mx = 0.0, my = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
        mx += std::log(x[i]) / x.size();
        my += std::log(y[i]) / y.size();
    }
    double sxy = 0.0, sxx = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
        sxy += (std::log(x[i]) - mx) * (std::log(y[i]) - my);
        sxx += (std::log(x[i]) - mx) * (std::log(x[i]) - mx);
    }
    return sxy / sxx;
}

class ProgressiveCaustic : public ::testing::TestWithParam<const char*> {};

// relMSE(N) over N = 1, 2, 4, ..., 64 iterations, fitted as c N^s. Where
// the caustic is smooth the schedule predicts s = -2/3 (render_job.h): the
// interior must come within 0.25 of it. At the caustic's sharp end the bias
// of a kernel of radius r covers a band of width ~r, so there the squared
// error falls only as r ~ N^(-1/6) once bias dominates; the whole region
// must still fall at least that fast, and by half over the 64 iterations.
// Measured (4 seeds): photonmap interior -0.545, all -0.281; illummap
// interior -0.607, all -0.283.
TEST_P(ProgressiveCaustic, ErrorFallsWithIterations) {
    const Scene scene = scene_from_string(kScene);
    const std::vector<double> exact = exact_caustic(scene);
    PassConfig config = PassConfig::load(
        std::nullopt, {std::string("caustic.estimator=") + GetParam(), "caustic.progressive=true",
                       "shoot.photons=20000", "gather.max_depth=1", "photonmap.k=32",
                       "photonmap.max_radius=0.3", "illummap.texels_per_unit=32",
                       "illummap.adaptive_k=32"});
    std::vector<double> n_iterations, all, interior;
    std::string measured;
    for (int n = 1; n <= 64; n *= 2) {
        config.caustic.iterations = n;
        const CausticError e = caustic_relmse(scene, config, exact, 4);
        n_iterations.push_back(n);
        all.push_back(e.all);
        interior.push_back(e.interior);
        measured += " N=" + std::to_string(n) + ": " + std::to_string(e.all) + " / " +
                    std::to_string(e.interior);
    }
    const double slope_all = log_log_slope(n_iterations, all);
    const double slope_interior = log_log_slope(n_iterations, interior);
    RecordProperty("slope_all", std::to_string(slope_all));
    RecordProperty("slope_interior", std::to_string(slope_interior));
    std::printf("%s: relMSE all / interior:%s\n  fitted slopes: all %.3f, interior %.3f "
                "(theory: -2/3 smooth, -1/6 at the edge)\n",
                GetParam(), measured.c_str(), slope_all, slope_interior);
    EXPECT_NEAR(slope_interior, -2.0 / 3.0, 0.25) << measured;
    EXPECT_LT(slope_all, -1.0 / 6.0) << measured;
    EXPECT_LT(all.back(), 0.5 * all.front()) << measured;
}

INSTANTIATE_TEST_SUITE_P(Estimators, ProgressiveCaustic, ::testing::Values("photonmap", "illummap"),
                         [](const auto& p) { return std::string(p.param); });

// Whole iterations, but for a last one whose pass the deadline cut
// between tiles.
TEST(ProgressiveCaustic, TimeLimitEndsAfterWholeIterationsOrAtTheDeadline) {
    const Scene scene = scene_from_string(kScene);
    PassConfig config = PassConfig::load(
        std::nullopt, {"caustic.progressive=true", "shoot.photons=20000", "caustic.iterations=3"});
    RenderControl control;
    control.time_limit_seconds = 0.5;
    const RenderResult r = render_scene(scene, config, 1, control);
    EXPECT_GT(r.iterations, 3) << "the time limit overrides caustic.iterations";
    const int spp = config.caustic.iteration_spp;
    if (r.gather.cut) {
        EXPECT_GE(r.gather.passes, (r.iterations - 1) * spp);
        EXPECT_LT(r.gather.passes, r.iterations * spp);
    } else {
        EXPECT_EQ(r.gather.passes, r.iterations * spp);
    }
    EXPECT_EQ(r.shoot.paths_emitted, 20000u * static_cast<uint64_t>(r.iterations));
    EXPECT_LT(r.final_radius_scale, 1.0f);
}

}  // namespace
}  // namespace caustica
