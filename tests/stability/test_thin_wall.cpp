// Stability case 5 (docs/stability.md): a thin wall lit on one side, no
// caustic on the other.
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/render_job.h"
#include "passes/shooting_pass.h"
#include "tests/stability/stability_util.h"

namespace caustica::stability {
namespace {

constexpr uint32_t kFloor = 0, kWall = 1;

// No photon behind the wall, and light on the wall and at its foot (which
// the test needs).
void check_photons_stay_in_front(const PhotonList& photons) {
    double on_wall = 0.0, on_floor_near = 0.0;
    size_t behind = 0;
    for (const Photon& p : photons.photons) {
        behind += p.position.x > 0.0f;
        if (p.surface == kWall) on_wall += p.power.luminance();
        if (p.surface == kFloor && p.position.x > -0.1f) on_floor_near += p.power.luminance();
    }
    std::printf(
        "photons: %zu stored, %zu behind the wall; flux on the wall's lit face %.4f W, on "
        "the floor within 0.1 in front of it %.4f W\n",
        photons.photons.size(), behind, on_wall, on_floor_near);
    EXPECT_EQ(behind, 0u) << "no photon can reach x > 0";
    ASSERT_GT(on_wall, 0.0);
    ASSERT_GT(on_floor_near, 0.0) << "the test needs light at the wall's foot";
}

// The wall's two faces at the same points: (u, v) runs from (0, 0, -1)
// along z (u, 2 long) and up (v, 1.5 long).
void check_dark_face(const PhotonMap& map, const IlluminationMaps& maps,
                     const PhotonMapConfig& pm) {
    PhotonQuery query;
    double lit_pm = 0.0, lit_im = 0.0, dark_pm = 0.0, dark_im = 0.0;
    for (int j = 1; j < 15; ++j) {
        for (int i = 1; i < 20; ++i) {
            const Vec3 p(0.0f, 0.1f * j, -1.0f + 0.1f * i);
            const Vec2 uv(0.05f * i, j / 15.0f);
            lit_pm += map.estimate_irradiance(p, Vec3(-1, 0, 0), pm, query).luminance();
            dark_pm += map.estimate_irradiance(p, Vec3(1, 0, 0), pm, query).luminance();
            lit_im += maps.irradiance(kWall, 0, uv, SurfaceSide::Front).luminance();
            dark_im += maps.irradiance(kWall, 0, uv, SurfaceSide::Back).luminance();
        }
    }
    std::printf(
        "wall, summed over 266 points: lit face photon map %.4f, illum map %.4f; dark face "
        "%.17g, %.17g\n",
        lit_pm, lit_im, dark_pm, dark_im);
    EXPECT_GT(lit_pm, 0.0);
    EXPECT_GT(lit_im, 0.0);
    EXPECT_EQ(dark_pm, 0.0);
    EXPECT_EQ(dark_im, 0.0);
}

// The render from behind the wall, which fills the view: both maps'
// caustic layers are exactly zero (one bounce: the wall's face itself).
void check_render_from_behind(const Scene& scene) {
    PassConfig config = pass_config({"shoot.photons=200000", "gather.max_depth=1",
                                     "caustic.compare=[illummap]", "photonmap.max_radius=0.1",
                                     "illummap.texels_per_unit=128", "illummap.splat_radius=0.05"});
    config.gather.spp = 4;
    const RenderResult r = render_scene(scene, config, 21, RenderControl{});
    double rendered = 0.0;
    for (int y = 0; y < r.film.height(); ++y) {
        for (int x = 0; x < r.film.width(); ++x) {
            rendered += r.film.mean(PathClass::Caustic, x, y).luminance() +
                        r.film.mean(caustic_layer(CausticEstimator::IllumMap), x, y).luminance();
        }
    }
    std::printf("rendered caustic of the dark face (both maps): %.17g\n", rendered);
    EXPECT_EQ(rendered, 0.0);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
}

// The floor in front of the wall (x = -d) and behind it (x = +d), along
// the caustic's axis z = 0: the same surface facing the same way on
// both sides, so a kernel centred behind the wall reaches under it to
// the photons in front (the blur at any edge of a caustic, here where
// an occluder makes the edge). It ends where the kernel does: at
// max_radius for the photon map, and for the illumination maps at the
// footprint plus the bilinear lookup's one texel.
void check_floor_behind_the_wall(const PhotonMap& map, const IlluminationMaps& maps,
                                 const PhotonMapConfig& pm, const IllumMapConfig& im) {
    PhotonQuery query;
    std::printf("distance d | photon map at -d, +d (radius) | illum map at -d, +d\n");
    const float texel = 1.0f / im.texels_per_unit;
    double front_band = 0.0, leak_pm = 0.0, leak_im = 0.0;  // integrals over d in [0, 0.1]
    constexpr int kSteps = 200;
    for (int i = 0; i <= kSteps + 40; ++i) {
        const float d = 0.1f * (i + 0.5f) / kSteps;
        float r_back = 0.0f;
        const double pm_front =
            map.estimate_irradiance(Vec3(-d, 0, 0), Vec3(0, 1, 0), pm, query).luminance();
        const double pm_back =
            map.estimate_irradiance(Vec3(d, 0, 0), Vec3(0, 1, 0), pm, query, &r_back).luminance();
        const double im_front =
            maps.irradiance(kFloor, 0, Vec2(0.5f, (2.0f - d) / 4.0f), SurfaceSide::Front)
                .luminance();
        const double im_back =
            maps.irradiance(kFloor, 0, Vec2(0.5f, (2.0f + d) / 4.0f), SurfaceSide::Front)
                .luminance();
        if (i < kSteps) {
            front_band += pm_front / kSteps;
            leak_pm += pm_back / kSteps;
            leak_im += im_back / kSteps;
        }
        if (i % 20 == 0) {
            std::printf("%10.4f | %.4f, %.4f (%.3f) | %.4f, %.4f\n", d, pm_front, pm_back, r_back,
                        im_front, im_back);
        }
        if (d >= pm.max_radius) {
            EXPECT_EQ(pm_back, 0.0) << "d = " << d;
        }
        if (d >= im.splat_radius + texel) {
            EXPECT_EQ(im_back, 0.0) << "d = " << d;
        }
    }
    std::printf(
        "within 0.1 behind the wall the floor reads, on average, %.1f%% (photon map) and "
        "%.1f%% (illum map) of the floor within 0.1 in front of it\n",
        100.0 * leak_pm / front_band, 100.0 * leak_im / front_band);
}

TEST(Stability, ThinWallDoesNotLeak) {
    const Scene scene = load_test_scene("thin_wall");
    ShootingConfig shoot;
    shoot.photons = 200'000;
    const PhotonList photons = ShootingPass(scene, shoot, 21).run(nullptr);
    check_photons_stay_in_front(photons);
    if (HasFatalFailure()) return;

    const PhotonMap map(photons);
    PhotonMapConfig pm;
    pm.k = 64;
    pm.max_radius = 0.1f;
    IllumMapConfig im;
    im.texels_per_unit = 128.0f;
    im.splat_radius = 0.05f;
    const IlluminationMaps maps(scene, photons, im);
    EXPECT_FALSE(maps.has_map(kWall, SurfaceSide::Back));
    EXPECT_FALSE(maps.has_map(kFloor, SurfaceSide::Back));

    check_dark_face(map, maps, pm);
    check_render_from_behind(scene);
    check_floor_behind_the_wall(map, maps, pm, im);
}

}  // namespace
}  // namespace caustica::stability
