// The gathering pass's diagnostic layers and the two-halves noise estimate:
// each checked against what it claims to measure (passes/film.h,
// passes/render_job.h). The film's own variance layer and merging are in
// test_film.cpp.
#include <gtest/gtest.h>

#include <cmath>

#include "passes/render_job.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;
using testing::scene_from_string;

// The mirrored point light (tests/test_util.h) seen from above. Every
// stored photon has the same power Phi (a point light emits equal weights,
// the mirror takes 0.9 of each), so the photon density is lambda = E / Phi.
const std::string kMirrorFromAbove = testing::mirrored_light_scene(R"(
    position = [0.2, 3, 0]
    look_at = [0.2, 0, 0]
    up = [0, 0, -1]
    fov_y = 30
    resolution = [24, 24]
)", "[0.5, 0.4, 0.3]");

using testing::mirrored_irradiance;

// The floor point a pixel's centre sees.
Vec3 floor_point(const Scene& scene, int x, int y) {
    const Ray ray = scene.camera.generate_ray(Vec2(x + 0.5f, y + 0.5f), Vec2(0.5f));
    return ray.o + (-ray.o.y / ray.d.y) * ray.d;
}

// photon_density = (k - 1) / (pi r^2) estimates lambda; for photons of
// density lambda the k-th neighbour distance has E[r] = Gamma(k + 1/2) /
// (Gamma(k) sqrt(pi lambda)). Both are checked as means over the pixels
// whose floor points lie well inside the caustic, over independent renders
// (their spread gives the tolerance), plus the kernel's second-order bias
// r^2 |Laplacian lambda| / (8 lambda), bounded over those pixels.
TEST(GatherDiagnostics, PhotonDensityAndRadiusMatchTheClosedForm) {
    const Scene scene = scene_from_string(kMirrorFromAbove);
    const int k = 32;
    PassConfig config = PassConfig::load(
        std::nullopt, {"caustic.estimator=photonmap", "shoot.photons=200000", "gather.spp=2",
                       "gather.max_depth=1", "photonmap.k=32", "photonmap.max_radius=0.5",
                       "output.layers=[photon_density, radius, albedo]"});
    RunningStats density_ratio, radius_ratio;
    double bias_bound = 0.0;
    for (uint64_t seed = 1; seed <= 6; ++seed) {
        // The photons as traced (the list rounds each power at random to
        // its 9-bit mantissas, mapping/photons.h): every one of one power.
        const std::vector<Photon> photons =
            ShootingPass(scene, config.shoot, seed).exact_photons(config.shoot.photons);
        ASSERT_GT(photons.size(), 10000u);
        const float phi = photons[0].power.r;
        for (const Photon& p : photons) ASSERT_NEAR(p.power.r, phi, 1e-5f * phi);
        const RenderResult r = render_scene(scene, config, seed, RenderControl{});
        const LayeredImage image = r.film.to_image();
        const auto& density = image.find("photon_density")->rgb;
        const auto& radius = image.find("radius")->rgb;
        const auto& albedo = image.find("albedo")->rgb;
        double got_density = 0.0, want_density = 0.0, got_radius = 0.0, want_radius = 0.0;
        for (int y = 4; y < 20; ++y) {
            for (int x = 0; x < 15; ++x) {  // floor x < 0.6
                const Vec3 p = floor_point(scene, x, y);
                const size_t i = 3 * (static_cast<size_t>(y) * 24 + x);
                const double lambda = mirrored_irradiance(p.x, p.z) / phi;
                got_density += density[i];
                want_density += lambda;
                got_radius += radius[i];
                want_radius += std::exp(std::lgamma(k + 0.5) - std::lgamma(k)) / std::sqrt(kPi * lambda);
                EXPECT_FLOAT_EQ(albedo[i], 0.5f);
                EXPECT_FLOAT_EQ(albedo[i + 2], 0.3f);
                if (seed == 1) {
                    const double h = 1e-3, rr = radius[i];
                    const double lap = (mirrored_irradiance(p.x + h, p.z) + mirrored_irradiance(p.x - h, p.z) +
                                        mirrored_irradiance(p.x, p.z + h) + mirrored_irradiance(p.x, p.z - h) -
                                        4.0 * mirrored_irradiance(p.x, p.z)) / (h * h);
                    bias_bound = std::max(bias_bound, rr * rr * std::abs(lap) /
                                                          (8.0 * mirrored_irradiance(p.x, p.z)));
                }
            }
        }
        density_ratio.add(got_density / want_density);
        radius_ratio.add(got_radius / want_radius);
    }
    ASSERT_LT(bias_bound, 0.05);
    // The expectations above hold for photons of a Poisson process. The
    // shooting pass's photons are low-discrepancy, more even than that; for
    // perfectly even photons the disc through the k-th neighbour holds
    // about k - 1/2 photons' area (the k-th on its rim counts half), so
    // (k - 1) / (pi r^2) reads (k - 1) / (k - 1/2) of lambda and E[r] is
    // sqrt((k - 1/2) / (k - 1/4)) of the Poisson value. The two limits
    // bracket the measured means (k = 32: density -1.4 %, radius -0.35 %;
    // the even limits -1.6 %, -0.39 %).
    const double tol_density = 4.5 * density_ratio.standard_error() + bias_bound;
    const double tol_radius = 4.5 * radius_ratio.standard_error() + bias_bound;
    EXPECT_GT(density_ratio.mean, (k - 1.0) / (k - 0.5) - tol_density);
    EXPECT_LT(density_ratio.mean, 1.0 + tol_density);
    EXPECT_GT(radius_ratio.mean, std::sqrt((k - 0.5) / (k - 0.25)) - tol_radius);
    EXPECT_LT(radius_ratio.mean, 1.0 + tol_radius);
    std::printf("photon_density / lambda = %.4f +- %.4f, radius / E[r] = %.4f +- %.4f\n",
                density_ratio.mean, density_ratio.standard_error(), radius_ratio.mean,
                radius_ratio.standard_error());
}

// A floor under a sphere light, path traced: the two halves' relative MSE,
// divided by four, predicts the average's relative MSE against an
// independent render of 64 times the samples, whose own error adds 32 / 2048
// of the average's.
TEST(NoiseEstimate, PredictsTheErrorAgainstAConvergedRender) {
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0, 2, 2]
        look_at = [0, 0, 0]
        fov_y = 40
        resolution = [24, 24]
        [materials.white]
        type = "diffuse"
        albedo = 0.7
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]
        [[lights]]
        type = "sphere"
        center = [0.3, 0.8, 0]
        radius = 0.3
        radiance = 4
    )");
    PassConfig noisy = PassConfig::load(
        std::nullopt, {"caustic.estimator=pathtraced", "gather.spp=32", "output.noise_estimate=true"});
    const RenderResult r = render_scene(scene, noisy, 11, RenderControl{});
    ASSERT_TRUE(r.noise);
    EXPECT_EQ(r.gather.passes, 32);
    PassConfig converged = PassConfig::load(std::nullopt, {"caustic.estimator=pathtraced", "gather.spp=2048"});
    const RenderResult ref = render_scene(scene, converged, 99, RenderControl{});
    const LayeredImage a = r.film.to_image(), b = ref.film.to_image();
    const auto& x = a.find("")->rgb;
    const auto& ref_rgb = b.find("")->rgb;
    RunningStats terms;
    for (size_t i = 0; i < x.size(); ++i) {
        const double d = x[i] - ref_rgb[i];
        terms.add(d * d / (static_cast<double>(ref_rgb[i]) * ref_rgb[i] + 0.01));
    }
    const double expected = r.noise->estimated_relmse * (1.0 + 32.0 / 2048.0);
    // Both figures are means over the same pixels; the halves' has about the
    // spread of the measured one.
    const double sigma = std::sqrt(2.0) * terms.standard_error();
    EXPECT_GT(r.noise->estimated_relmse, 0.0);
    EXPECT_NEAR(terms.mean, expected, 4.5 * sigma)
        << "measured " << terms.mean << " +- " << terms.standard_error() << ", predicted "
        << r.noise->estimated_relmse;
    std::printf("noise estimate: predicted %.5f, measured %.5f +- %.5f\n", expected, terms.mean,
                terms.standard_error());

    // The per-pixel layer |a - b| / 2: over the whole image its squares give
    // the same figure; over a part of it (the left half), the error there.
    const std::vector<float>& half = r.noise->half_difference;
    ASSERT_EQ(half.size(), x.size());
    double whole = 0.0;
    RunningStats predicted_left, measured_left;
    for (size_t i = 0; i < x.size(); ++i) {
        const double h = half[i];
        ASSERT_TRUE(std::isfinite(h) && h >= 0.0);
        whole += h * h / (static_cast<double>(x[i]) * x[i] + 0.01);
        if ((i / 3) % 24 >= 12) continue;
        const double r2 = static_cast<double>(ref_rgb[i]) * ref_rgb[i] + 0.01;
        const double d = x[i] - ref_rgb[i];
        predicted_left.add(h * h / r2);
        measured_left.add(d * d / r2);
    }
    EXPECT_NEAR(whole / x.size(), r.noise->estimated_relmse, 1e-6 * r.noise->estimated_relmse);
    const double sigma_left = std::hypot(measured_left.standard_error(), predicted_left.standard_error());
    EXPECT_NEAR(measured_left.mean, predicted_left.mean * (1.0 + 32.0 / 2048.0), 4.5 * sigma_left)
        << "left half: measured " << measured_left.mean << ", predicted " << predicted_left.mean;
}

}  // namespace
}  // namespace caustica
