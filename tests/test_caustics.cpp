// Caustics from the two passes: the shooting pass's photons through the
// photon map against closed forms, and the partition between the passes (no
// double counting, nothing missing) against brute-force path tracing.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include "mapping/illumination_map.h"
#include "passes/caustic_caches.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::estimate_region;
using testing::scene_from_string;

constexpr double kSigmas = 4.5;

// The mirrored point light (tests/test_util.h) seen obliquely.
const std::string kMirrorScene = testing::mirrored_light_scene(R"(
    position = [0, 2, 3]
    look_at = [0, 0, 0]
    fov_y = 40
    resolution = [16, 16]
)", "0.5");

using testing::mirrored_irradiance;

TEST(Caustics, PhotonMapMatchesMirroredPointLight) {
    const Scene scene = scene_from_string(kMirrorScene);
    PhotonMapConfig pm;
    pm.k = 128;
    pm.max_radius = 0.2f;
    const std::vector<Vec2> points = {Vec2(0.0f, 0.0f), Vec2(-0.5f, 0.3f), Vec2(0.5f, -0.5f),
                                      Vec2(-1.0f, 0.8f), Vec2(0.8f, 0.2f)};
    // The estimator's own noise, measured: independent photon maps (seeds)
    // give independent estimates at each point.
    constexpr int kRuns = 8;
    std::vector<testing::RunningStats> estimate(points.size());
    std::vector<double> radius(points.size(), 0.0);
    for (int run = 0; run < kRuns; ++run) {
        ShootingConfig shoot;
        shoot.photons = 200'000;
        const PhotonList photons = ShootingPass(scene, shoot, 100 + run).run(nullptr);
        ASSERT_GT(photons.photons.size(), 20000u);
        const PhotonMap map(photons);
        PhotonQuery query;
        for (size_t i = 0; i < points.size(); ++i) {
            float r = 0.0f;
            const Vec3 p(points[i].x, 0.0f, points[i].y);
            estimate[i].add(map.estimate_irradiance(p, Vec3(0, 1, 0), pm, query, &r).r);
            radius[i] = std::max(radius[i], static_cast<double>(r));
        }
        // Nothing behind the mirror: no photon reaches x > 1.
        EXPECT_EQ(map.estimate_irradiance(Vec3(2.0f, 0.0f, 0.0f), Vec3(0, 1, 0), pm, query).r, 0.0f);
    }
    for (size_t i = 0; i < points.size(); ++i) {
        const double x = points[i].x, z = points[i].y;
        const double truth = mirrored_irradiance(x, z);
        // Kernel bias to second order: Laplacian(E) E[u_x^2] / 2, and for the
        // Epanechnikov kernel on a disc of radius r, E[u_x^2] = r^2 / 6.
        const double h = 1e-3;
        const double laplacian =
            (mirrored_irradiance(x + h, z) + mirrored_irradiance(x - h, z) +
             mirrored_irradiance(x, z + h) + mirrored_irradiance(x, z - h) - 4.0 * truth) /
            (h * h);
        const double bias = std::abs(laplacian) * radius[i] * radius[i] / 12.0;
        const double se = estimate[i].standard_error();
        EXPECT_NEAR(estimate[i].mean, truth, kSigmas * se + 2.0 * bias)
            << "at (" << x << ", " << z << "): standard error " << se << ", bias bound " << bias;
        EXPECT_LT(kSigmas * se + 2.0 * bias, 0.05 * truth) << "the test must resolve 5 %";
    }
}

// The same caustic from the illumination maps: the floor quad's (u, v) runs
// from v0 = (-3, 0, -3) along z (u) and along x (v); its front side faces up.
TEST(Caustics, IlluminationMapMatchesMirroredPointLight) {
    const Scene scene = scene_from_string(kMirrorScene);
    IllumMapConfig im;
    im.texels_per_unit = 128.0f;
    im.splat_radius = 0.1f;
    const std::vector<Vec2> points = {Vec2(0.0f, 0.0f), Vec2(-0.5f, 0.3f), Vec2(0.5f, -0.5f),
                                      Vec2(-1.0f, 0.8f), Vec2(0.8f, 0.2f)};
    constexpr int kRuns = 8;
    std::vector<testing::RunningStats> estimate(points.size());
    for (int run = 0; run < kRuns; ++run) {
        ShootingConfig shoot;
        shoot.photons = 200'000;
        const PhotonList photons = ShootingPass(scene, shoot, 200 + run).run(nullptr);
        const IlluminationMaps maps(scene, photons, im);
        EXPECT_FALSE(maps.has_map(1, SurfaceSide::Front)) << "no photon is stored on the mirror";
        EXPECT_FALSE(maps.has_map(0, SurfaceSide::Back)) << "nor under the floor";
        for (size_t i = 0; i < points.size(); ++i) {
            const Vec2 uv((points[i].y + 3.0f) / 6.0f, (points[i].x + 3.0f) / 6.0f);
            estimate[i].add(maps.irradiance(0, 0, uv, SurfaceSide::Front).r);
        }
    }
    for (size_t i = 0; i < points.size(); ++i) {
        const double x = points[i].x, z = points[i].y;
        const double truth = mirrored_irradiance(x, z);
        // Kernel bias to second order, Laplacian(E) r^2 / 12 (Epanechnikov, as
        // for the photon map); bilinear texel interpolation adds at most
        // h^2 / 8 of the second derivatives, h = 1 / 128: below 1e-4 relative.
        const double h = 1e-3;
        const double laplacian =
            (mirrored_irradiance(x + h, z) + mirrored_irradiance(x - h, z) +
             mirrored_irradiance(x, z + h) + mirrored_irradiance(x, z - h) - 4.0 * truth) /
            (h * h);
        const double bias = std::abs(laplacian) * (im.splat_radius * im.splat_radius / 12.0 +
                                                   1.0 / (8.0 * 128.0 * 128.0));
        const double se = estimate[i].standard_error();
        EXPECT_NEAR(estimate[i].mean, truth, kSigmas * se + 2.0 * bias)
            << "at (" << x << ", " << z << "): standard error " << se << ", bias bound " << bias;
        EXPECT_LT(kSigmas * se + 2.0 * bias, 0.05 * truth) << "the test must resolve 5 %";
    }
}

// A glass sphere on a diffuse floor under a large quad light: brute-force path
// tracing converges here, so its caustic and the maps' must agree on the same
// camera paths, and the other layers are the same paths' anyway. The maps are
// looked up at the first diffuse vertex only: photon paths are not limited by
// the camera path's remaining depth budget, so at deep vertices (with a small
// max_depth) the maps rightly hold light that the truncated path tracer cannot
// reach (measured: +15 % at max_depth 6 with lookups everywhere, +3 % at 40).
const char* kLargeLightScene = R"(
    [camera]
    position = [0, 1.3, 1.3]
    look_at = [0, 0, 0]
    fov_y = 40
    resolution = [16, 16]
    [materials.floor]
    type = "diffuse"
    albedo = 0.7
    [materials.glass]
    type = "dielectric"
    ior = 1.5
    [[shapes]]
    type = "quad"
    material = "floor"
    vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
    [[shapes]]
    type = "sphere"
    material = "glass"
    center = [0, 0.3, 0]
    radius = 0.3
    [[lights]]
    type = "quad"
    vertices = [[-0.6, 1.5, -0.6], [0.6, 1.5, -0.6], [0.6, 1.5, 0.6], [-0.6, 1.5, 0.6]]
    radiance = 4.0
)";

TEST(Caustics, PhotonMapAndPathTracingPartitionTheSamePaths) {
    const Scene scene = scene_from_string(kLargeLightScene);
    ShootingConfig shoot;
    shoot.photons = 2'000'000;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(nullptr);
    const PhotonMap map(photons);
    CausticSetup setup;
    setup.estimator = CausticEstimator::PhotonMap;
    setup.compare[CausticEstimator::PathTraced] = true;
    setup.photon_map = &map;
    setup.photon_map_config.k = 64;
    setup.photon_map_config.max_radius = 0.03f;
    setup.lookup_all = false;
    GatherConfig config;
    const auto est = estimate_region(scene, config, 0, 0, 16, 16, 512, 9, -1, setup);
    const double pm = est.of(PathClass::Caustic).mean;
    const double pt = est.of(caustic_layer(CausticEstimator::PathTraced)).mean;
    ASSERT_GT(pm, 0.0);
    // Paired per-sample difference: its standard error covers both
    // estimators' noise. The kernel-bias bound: blurring by r <= 0.03 moves
    // caustic energy within the floor, which the image covers with a wide
    // margin, so its bias on the image mean is second order, (r / w)^2 for a
    // caustic of width w ~ 0.3: 1 %.
    const double se = est.caustic_minus_path_traced.standard_error();
    EXPECT_NEAR(pm, pt, kSigmas * se + 0.01 * pt)
        << "photon map " << pm << ", path traced " << pt << ", standard error " << se;
    EXPECT_LT(se, 0.1 * pt) << "the comparison must have resolving power";
}

// With caustic.depth_budget = "path" the photon map keeps every caustic path
// within max_depth scattering events, as the path tracer does, so the two
// agree with lookups at every diffuse vertex even where max_depth truncates.
// Here max_depth is 3: the floor seen directly takes photons of up to two
// bounces (through the sphere), the floor seen through the sphere (three
// events) none. Without the budget the map holds the deeper paths too
// (measured: +17 %), and the test must be able to see that difference.
TEST(Caustics, PathDepthBudgetMatchesTheTruncatedPathTracer) {
    const Scene scene = scene_from_string(kLargeLightScene);
    ShootingConfig shoot;
    shoot.photons = 2'000'000;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(nullptr);
    const PhotonMap map(photons);
    CausticSetup setup;
    setup.estimator = CausticEstimator::PhotonMap;
    setup.compare[CausticEstimator::PathTraced] = true;
    setup.photon_map = &map;
    setup.photon_map_config.k = 64;
    setup.photon_map_config.max_radius = 0.03f;
    setup.lookup_all = true;
    GatherConfig config;
    config.max_depth = 3;
    double mean[2], se[2], pt[2];
    for (const bool budget : {false, true}) {
        setup.path_depth_budget = budget;
        const auto est = estimate_region(scene, config, 0, 0, 16, 16, 1024, 9, -1, setup);
        mean[budget] = est.of(PathClass::Caustic).mean;
        pt[budget] = est.of(caustic_layer(CausticEstimator::PathTraced)).mean;
        se[budget] = est.caustic_minus_path_traced.standard_error();
    }
    std::printf("max_depth %d: photon map %.5g with the path's budget, %.5g without; path traced "
                "%.5g (standard error of the paired difference %.2g)\n",
                config.max_depth, mean[1], mean[0], pt[1], se[1]);
    ASSERT_GT(mean[1], 0.0);
    // Paired standard error and the 1 % kernel-bias bound of
    // PhotonMapAndPathTracingPartitionTheSamePaths.
    EXPECT_NEAR(mean[1], pt[1], kSigmas * se[1] + 0.01 * pt[1])
        << "photon map with the path's budget " << mean[1] << ", path traced " << pt[1]
        << ", standard error " << se[1];
    EXPECT_GT(mean[0] - pt[0], kSigmas * se[0] + 0.01 * pt[0])
        << "without the budget the map holds deeper paths: " << mean[0] << " vs " << pt[0];
    EXPECT_LT(se[1], 0.1 * pt[1]) << "the comparison must have resolving power";
}

// The illumination maps hold the Lambertian part of a caustic only; on a
// Phong floor the path tracer keeps the glossy lobe's share at that vertex,
// so the two still partition the same paths.
class IllumMapPartition : public ::testing::TestWithParam<const char*> {};

TEST_P(IllumMapPartition, AgreesWithPathTracingOnTheSamePaths) {
    std::string text = kLargeLightScene;
    const std::string diffuse = "type = \"diffuse\"\n    albedo = 0.7";
    text.replace(text.find(diffuse), diffuse.size(), GetParam());
    const Scene scene = scene_from_string(text);
    ShootingConfig shoot;
    shoot.photons = 2'000'000;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(nullptr);
    IllumMapConfig im;
    im.splat_radius = 0.03f;
    im.texels_per_unit = 128.0f;
    const IlluminationMaps maps(scene, photons, im);
    CausticSetup setup;
    setup.estimator = CausticEstimator::IllumMap;
    setup.compare[CausticEstimator::PathTraced] = true;
    setup.illum_maps = &maps;
    setup.lookup_all = false;
    GatherConfig config;
    const auto est = estimate_region(scene, config, 0, 0, 16, 16, 512, 9, -1, setup);
    const double im_mean = est.of(PathClass::Caustic).mean;
    const double pt = est.of(caustic_layer(CausticEstimator::PathTraced)).mean;
    ASSERT_GT(im_mean, 0.0);
    // As for the photon map: paired standard error plus a 1 % kernel-bias
    // bound (r = 0.03 on a caustic of width ~0.3).
    const double se = est.caustic_minus_path_traced.standard_error();
    EXPECT_NEAR(im_mean, pt, kSigmas * se + 0.01 * pt)
        << "illumination maps " << im_mean << ", path traced " << pt << ", standard error " << se;
    EXPECT_LT(se, 0.1 * pt);
}

INSTANTIATE_TEST_SUITE_P(
    Floors, IllumMapPartition,
    ::testing::Values("type = \"diffuse\"\n    albedo = 0.7",
                      "type = \"phong\"\n    diffuse = 0.4\n    specular = 0.5\n    exponent = 8"),
    [](const auto& param) { return param.index == 0 ? std::string("Diffuse") : std::string("Phong"); });

TEST(Caustics, MapRendersAreDeterministicAcrossThreadCounts) {
    const Scene scene = scene_from_string(kLargeLightScene);
    ShootingConfig shoot;
    shoot.photons = 100'000;
    auto render = [&](int threads) {
        tbb::task_arena arena(threads);
        LayeredImage image;
        arena.execute([&] {
            const PhotonList photons = ShootingPass(scene, shoot, 5).run(nullptr);
            const PhotonMap map(photons);
            IllumMapConfig im;
            im.texels_per_unit = 64.0f;
            const IlluminationMaps maps(scene, photons, im);
            CausticSetup setup;
            setup.estimator = CausticEstimator::PhotonMap;
            setup.compare[CausticEstimator::PathTraced] = true;
            setup.compare[CausticEstimator::IllumMap] = true;
            setup.photon_map = &map;
            setup.illum_maps = &maps;
            GatherConfig config;
            config.spp = 2;
            config.tile_size = 4;
            Film film(scene.camera.width, scene.camera.height, {}, setup.compare);
            GatheringPass(scene, config, setup, 1).render(film, RenderControl{});
            image = film.to_image();
        });
        return image;
    };
    const LayeredImage a = render(1), b = render(2);
    ASSERT_EQ(a.layers.size(), 7u);
    for (size_t l = 0; l < a.layers.size(); ++l) EXPECT_EQ(a.layers[l].rgb, b.layers[l].rgb);
}

// A large floor and a small bead both under a glass ball's caustic, with a
// point light: the floor's caustic from texels, the bead's from the photon
// map ([caustic] receivers). The bead is greyer than the floor, so that
// each camera sample's first diffuse vertex shows in its albedo.
const std::string kFloorAndBead = R"(
    [camera]
    position = [0, 0.8, 1.2]
    look_at = [0, 0.15, 0]
    fov_y = 30
    resolution = [48, 36]
    [materials.white]
    type = "diffuse"
    albedo = 0.7
    [materials.grey]
    type = "diffuse"
    albedo = 0.5
    [materials.glass]
    type = "dielectric"
    ior = 1.5
    [[shapes]]
    name = "floor"
    type = "quad"
    material = "white"
    vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
    [[shapes]]
    name = "ball"
    type = "sphere"
    material = "glass"
    center = [0, 0.6, 0]
    radius = 0.3
    [[shapes]]
    name = "bead"
    type = "sphere"
    material = "grey"
    center = [0, 0.15, 0]
    radius = 0.04
    [[lights]]
    type = "point"
    position = [0, 2.5, 0]
    intensity = 10.0
)";

// Each camera sample's caustic is the one its first diffuse vertex's
// receiver selects, sample for sample: the photon map's on the bead, the
// texels' on the floor, the same values a render with that estimator
// everywhere gives (lookups at the first vertex only, so that a path's
// caustic has one receiver). Everything else is the same in the three.
TEST(Caustics, EachReceiverTakesItsOwnEstimatorsLookups) {
    const Scene scene = scene_from_string(kFloorAndBead);
    ShootingConfig shoot;
    shoot.photons = 300'000;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(nullptr);
    const PhotonMap map(photons);
    IllumMapConfig im;
    im.texels_per_unit = 100.0f;
    const IlluminationMaps maps(scene, photons, im);
    CausticSetup one;
    one.photon_map = &map;
    one.illum_maps = &maps;
    one.lookup_all = false;
    CausticSetup pm = one, texels = one, mixed = one;
    pm.estimator = CausticEstimator::PhotonMap;
    texels.estimator = CausticEstimator::IllumMap;
    mixed.estimator = CausticEstimator::IllumMap;
    mixed.by_shape = {CausticEstimator::IllumMap, CausticEstimator::IllumMap, CausticEstimator::PhotonMap};
    DiagnosticSet albedo;
    albedo.add(Diagnostic::Albedo);
    const GatherConfig config;
    const GatheringPass a(scene, config, pm, 1, albedo), b(scene, config, texels, 1, albedo),
        m(scene, config, mixed, 1, albedo);
    GatherScratch sa, sb, sm;
    int bead = 0, floor = 0, differ = 0;
    for (int y = 0; y < scene.camera.height; ++y) {
        for (int x = 0; x < scene.camera.width; ++x) {
            for (uint32_t i = 0; i < 4; ++i) {
                const PathContributions ca = a.sample_pixel(x, y, i, sa), cb = b.sample_pixel(x, y, i, sb),
                                        cm = m.sample_pixel(x, y, i, sm);
                for (const PathClass c : {PathClass::Emission, PathClass::Direct, PathClass::Indirect}) {
                    ASSERT_EQ(cm.L[static_cast<int>(c)], ca.L[static_cast<int>(c)]);
                }
                const Color caustic = cm.L[static_cast<int>(PathClass::Caustic)];
                if (cm.diag.albedo == Color(0.5f)) {
                    ASSERT_EQ(caustic, ca.L[static_cast<int>(PathClass::Caustic)]) << x << " " << y;
                    bead += caustic.is_black() ? 0 : 1;
                    differ += caustic == cb.L[static_cast<int>(PathClass::Caustic)] ? 0 : 1;
                } else {
                    ASSERT_EQ(caustic, cb.L[static_cast<int>(PathClass::Caustic)]) << x << " " << y;
                    floor += caustic.is_black() ? 0 : 1;
                }
            }
        }
    }
    // Both receivers seen with a caustic, and the two estimators telling
    // the bead's apart (else the test could not see a wrong choice).
    EXPECT_GT(bead, 20);
    EXPECT_GT(floor, 200);
    EXPECT_GT(differ, bead / 2);
}

// With receivers of their own estimators, each cache holds the photons of
// the shapes that read it: the kd-tree the bead's, the texels the floor's;
// with a compared estimator's layer, every photon.
TEST(Caustics, EachCacheHoldsThePhotonsOfTheShapesThatReadIt) {
    const Scene scene = scene_from_string(kFloorAndBead);
    PassConfig config;
    config.shoot.photons = 100'000;
    config.caustic.estimator = CausticEstimator::IllumMap;
    config.caustic.receivers = {{"bead", CausticEstimator::PhotonMap, "passes.toml", 3}};
    config.illummap.texels_per_unit = 50.0f;
    const PhotonList photons = ShootingPass(scene, config.shoot, 5).run(nullptr);
    size_t on_bead = 0, on_floor = 0;
    for (const Photon& p : photons.photons) (p.surface == 2 ? on_bead : on_floor) += 1;
    ASSERT_GT(on_bead, 1000u);
    ASSERT_GT(on_floor, 1000u);
    const CausticCaches c = build_caustic_caches(scene, config, 5, false);
    ASSERT_TRUE(c.photon_map && c.illum_maps);
    EXPECT_EQ(c.photon_map->size(), on_bead);
    EXPECT_TRUE(c.illum_maps->has_map(0, SurfaceSide::Front) || c.illum_maps->has_map(0, SurfaceSide::Back));
    EXPECT_FALSE(c.illum_maps->has_map(2, SurfaceSide::Front) || c.illum_maps->has_map(2, SurfaceSide::Back));
    EXPECT_EQ(c.setup.selected(0), CausticEstimator::IllumMap);
    EXPECT_EQ(c.setup.selected(2), CausticEstimator::PhotonMap);
    config.caustic.compare = {CausticEstimator::PhotonMap};
    EXPECT_EQ(build_caustic_caches(scene, config, 5, false).photon_map->size(), photons.photons.size());
}

}  // namespace
}  // namespace caustica
