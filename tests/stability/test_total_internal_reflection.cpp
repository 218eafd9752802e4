// Stability case 7 (docs/stability.md): total internal reflection, a light
// inside glass, grazing incidence. No hang (both passes stop at their depth
// limits), no NaN, no energy gain.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "core/lights.h"
#include "passes/render_job.h"
#include "passes/shooting_pass.h"
#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {
namespace {

using testing::fresnel;
using testing::simpson;

// Rays traced per path are bounded by the depth limit: one ray per
// specular bounce plus the last, in the shooting pass; at most one
// intersection and one shadow ray per vertex in the gathering pass.
void expect_bounded(const ShootStats& s, int max_depth) {
    EXPECT_LE(s.rays, s.paths_emitted * static_cast<uint64_t>(max_depth + 1));
}

// The light 0.9 R from the centre of a glass ball (index 1.5).
constexpr double kBallEta = 1.5, kLightOverRadius = 0.9;

// Stored / emitted for the depth limit D: a chord meets the sphere at the
// same angle at both ends, so a direction either is trapped forever or
// leaves with the Fresnel series.
double ball_escape_fraction(int D) {
    const double eta = kBallEta, d_over_R = kLightOverRadius;
    const auto f = [&](double mu) {
        const double sin_theta = d_over_R * std::sqrt(std::max(0.0, 1.0 - mu * mu));
        const double R = fresnel(std::sqrt(1.0 - sin_theta * sin_theta), 1.0 / eta);
        return 1.0 - std::pow(R, D);
    };
    // The integrand is 0 beyond the critical angle (|mu| < mu_c) and
    // symmetric in mu: 1/2 the integral over [-1, 1] is that over [mu_c, 1].
    const double mu_c = std::sqrt(1.0 - sq(1.0 / eta / d_over_R));
    return simpson(f, mu_c, 1.0, 4000);
}

struct BallCase {
    double radius;
    int max_depth;
    uint64_t photons;
};

// The shooting pass in a ball of the given radius against the closed form.
void check_light_in_ball(const BallCase& c) {
    const double Phi = 4.0 * kPi;
    char radius[64], light[96];
    std::snprintf(radius, sizeof radius, "radius = %.9g", c.radius);
    std::snprintf(light, sizeof light, "position = [%.9g, 1, 0]", kLightOverRadius * c.radius);
    const Scene scene = load_test_scene(
        "light_in_glass", {{"radius = 0.5", radius}, {"position = [0.45, 1, 0]", light}});
    ShootingConfig shoot;
    shoot.photons = c.photons;
    shoot.max_depth = c.max_depth;
    ShootStats stats;
    const PhotonList list = ShootingPass(scene, shoot, 3).run(&stats);
    const Flux stored = stored_flux(list);
    const double truth = ball_escape_fraction(c.max_depth) * Phi;
    std::printf(
        "ball radius %5.3f, max_depth %4d: stored / emitted %.5f +- %.5f, closed form "
        "%.5f; %.1f rays per path (bound %d)\n",
        c.radius, c.max_depth, stored.phi / Phi, stored.se / Phi, truth / Phi,
        double(stats.rays) / stats.paths_emitted, c.max_depth + 1);
    EXPECT_NEAR(stored.phi, truth, kSigmas * stored.se)
        << "radius " << c.radius << ", max_depth " << c.max_depth;
    EXPECT_LE(stored.phi, Phi);
    expect_bounded(stats, c.max_depth);
    for (const Photon& p : list.photons) ASSERT_TRUE(p.power.is_finite() && is_finite(p.position));
}

// The camera inside the ball too: camera paths are trapped like the
// photons, and end at gather.max_depth.
// (0.4, 1.2, 0.1) is 0.92 R from the centre, looking along -z: most
// camera rays there are trapped by total internal reflection.
void check_camera_in_ball() {
    const Scene scene = load_test_scene("light_in_glass");
    const Scene inside =
        load_test_scene("light_in_glass", {{"position = [0, 1, 2.5]", "position = [0.4, 1.2, 0.1]"},
                                           {"look_at = [0, 1, 0]", "look_at = [0.4, 1.2, -1]"},
                                           {"fov_y = 30", "fov_y = 60"}});
    for (const Scene* s : {&scene, &inside}) {
        PassConfig config =
            pass_config({"shoot.photons=20000", "gather.max_depth=1024",
                         "caustic.compare=[illummap,pathtraced]", "illummap.texels_per_unit=16"});
        config.gather.spp = 2;
        const RenderResult r = render_scene(*s, config, 3, RenderControl{});
        std::printf(
            "camera %s the ball, gather.max_depth 1024: %.1f rays per camera sample "
            "(bound %d), %.3f s\n",
            s == &scene ? "outside" : "inside", double(r.gather.rays) / r.gather.samples, 2 * 1025,
            r.gather.seconds);
        EXPECT_LE(r.gather.rays, r.gather.samples * 2 * 1025);
        EXPECT_EQ(r.gather.nonfinite_samples, 0u);
        EXPECT_TRUE(film_is_finite(r.film));
    }
}

TEST(Stability, LightInsideGlassBall) {
    // The closed form does not depend on the ball's size, nor should the
    // renderer: a 1 cm and a 2 mm ball (gems in a scene in metres) at the
    // same place, 1 from the origin.
    for (const BallCase& c :
         {BallCase{0.5, 16, 100'000}, BallCase{0.5, 1024, 2'000}, BallCase{0.01, 64, 20'000},
          BallCase{0.002, 16, 100'000}, BallCase{0.002, 1024, 2'000}}) {
        check_light_in_ball(c);
        if (HasFatalFailure()) return;
    }
    check_camera_in_ball();
}

TEST(Stability, TotalInternalReflectionInBlock) {
    const Scene scene = load_test_scene("tir_block");
    const double Phi = 4.0 * kPi;
    const double escape = 3.0 * (1.0 - std::sqrt(1.0 - 1.0 / (1.5 * 1.5)));
    for (const auto& [D, photons] : {std::pair{16, 200'000}, std::pair{1024, 4'000}}) {
        ShootingConfig shoot;
        shoot.photons = static_cast<uint64_t>(photons);
        shoot.max_depth = D;
        ShootStats stats;
        const PhotonList list = ShootingPass(scene, shoot, 4).run(&stats);
        const Flux stored = stored_flux(list);
        std::printf(
            "max_depth %4d: stored / emitted %.5f +- %.5f, at most %.5f can escape; %.1f "
            "rays per path (bound %d)\n",
            D, stored.phi / Phi, stored.se / Phi, escape, double(stats.rays) / stats.paths_emitted,
            D + 1);
        EXPECT_LT(stored.phi, escape * Phi + kSigmas * stored.se);
        EXPECT_GT(stored.phi, 0.5 * escape * Phi);
        expect_bounded(stats, D);
        for (const Photon& p : list.photons)
            ASSERT_TRUE(p.power.is_finite() && is_finite(p.position));
    }
    PassConfig config =
        pass_config({"shoot.photons=20000", "gather.max_depth=1024",
                     "caustic.compare=[illummap,pathtraced]", "illummap.texels_per_unit=16"});
    config.gather.spp = 2;
    const RenderResult r = render_scene(scene, config, 4, RenderControl{});
    EXPECT_LE(r.gather.rays, r.gather.samples * 2 * 1025);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
}

constexpr int kGrazingDepth = 16;  // shoot.max_depth

// The flux onto the floor under a spot light of intensity 20 and 2 degrees
// half-angle along a, 0.05 above a slab's top face: the Fresnel series of
// the slab truncated at the depth limit, over the cone's directions.
double grazing_closed_form(const Vec3& a) {
    const double I = 20.0, eta = 1.5, psi_max = 2.0 * kPi / 180.0;
    // d = cos(psi) a + sin(psi) (cos(phi) w + sin(phi) z), w = (-a_y, a_x, 0).
    const auto T = [&](double mu) {
        const double R = fresnel(mu, eta);
        double sum = 0.0;
        for (int m = 0; m <= (kGrazingDepth - 2) / 2; ++m) sum += std::pow(R, 2 * m);
        return sq(1.0 - R) * sum;
    };
    const auto integrand = [&](double psi, double phi) {
        const double dx = std::cos(psi) * a.x - std::sin(psi) * std::cos(phi) * a.y;
        const double dy = std::cos(psi) * a.y + std::sin(psi) * std::cos(phi) * a.x;
        const double dz = std::sin(psi) * std::sin(phi);
        if (!(dy < 0.0)) return 0.0;
        const double t = 0.05 / -dy;  // to the top face, 0.05 below the light
        if (-2.0 + t * dx > 50.0 || std::abs(t * dz) > 50.0) return 0.0;
        return T(-dy) * std::sin(psi);
    };
    return I * simpson(
                   [&](double psi) {
                       return simpson([&](double phi) { return integrand(psi, phi); }, 0.0,
                                      2.0 * kPi, 1600);
                   },
                   0.0, psi_max, 800);
}

TEST(Stability, GrazingIncidenceOnSlab) {
    const Scene scene = load_test_scene("grazing_slab");
    constexpr int kDepth = kGrazingDepth;
    const double expected = grazing_closed_form(glm::normalize(Vec3(2.0f, -0.05f, 0.0f)));
    ShootingConfig shoot;
    shoot.photons = 400'000;
    shoot.max_depth = kDepth;
    ShootStats stats;
    const PhotonList list = ShootingPass(scene, shoot, 6).run(&stats);
    const Flux stored = stored_flux(list, 0);
    const double power = light_power(scene.lights[0], scene.shapes).average();
    std::printf(
        "grazing: floor flux %.6f +- %.6f W, closed form %.6f (ratio %.4f) of %.4f W "
        "emitted; %zu photons\n",
        stored.phi, stored.se, expected, stored.phi / expected, power, list.photons.size());
    EXPECT_NEAR(stored.phi, expected, kSigmas * stored.se);
    EXPECT_LT(stored.se, 0.02 * expected);
    EXPECT_EQ(stored_flux(list).phi, stored.phi) << "photons land on the floor only";
    expect_bounded(stats, kDepth);
    for (const Photon& p : list.photons) ASSERT_TRUE(p.power.is_finite() && is_finite(p.position));

    PassConfig config =
        pass_config({"shoot.photons=100000", "caustic.compare=[illummap,pathtraced]",
                     "illummap.texels_per_unit=16"});
    config.gather.spp = 4;
    const RenderResult r = render_scene(scene, config, 6, RenderControl{});
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
}

}  // namespace
}  // namespace caustica::stability
