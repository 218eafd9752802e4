// Stability case 1 (docs/stability.md): delta lights through glass. Path
// tracing finds nothing, the maps find the transmitted flux.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/render_job.h"
#include "passes/shooting_pass.h"
#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {
namespace {

using testing::fresnel;
using testing::simpson;
using testing::slab_transmittance;
using testing::smoothstep_d;

// Irradiance straight below a point light of intensity I at height D above
// a floor, through a clear slab of thickness t and index eta: the slab
// brings the light's image closer, by t (1 - 1/eta) for the direct pass and
// by t (1 - (2m + 1)/eta) after 2m internal reflections (paraxial, exact on
// the axis).
double irradiance_below_slab(double I, double D, double t, double eta) {
    const double R = fresnel(1.0, eta);
    double E = 0.0;
    for (int m = 0; m < 8; ++m) {
        E += I * sq(1.0 - R) * std::pow(R, 2 * m) / sq(D - t + (2 * m + 1) * t / eta);
    }
    return E;
}

struct DeltaLightCase {
    const char* name;
    const char* scene;
    uint64_t photons;
    double flux;  // analytic flux onto the floor, W
};

void PrintTo(const DeltaLightCase& c, std::ostream* os) { *os << c.name; }

constexpr double kEta = 1.5;
constexpr int kFloor = 0;
constexpr double kAlbedo = 0.5;  // the floor's
constexpr uint64_t kSeed = 11;

double spot_flux() {
    const double I = 4.0, cos_outer = std::cos(20.0 * kPi / 180.0),
                 cos_inner = std::cos(10.0 * kPi / 180.0);
    const auto f = [&](double mu) {
        return smoothstep_d(cos_outer, cos_inner, mu) * slab_transmittance(mu, kEta);
    };
    return 2.0 * kPi * I *
           (simpson(f, cos_outer, cos_inner, 2000) + simpson(f, cos_inner, 1.0, 2000));
}

double aperture_flux() {
    const double I = 4.0, h = 0.65, a = 0.3;
    const auto row = [&](double x) {
        return simpson(
            [&](double z) {
                const double r2 = h * h + x * x + z * z;
                const double mu = h / std::sqrt(r2);
                return I * slab_transmittance(mu, kEta) * mu / r2;
            },
            -a, a, 400);
    };
    return simpson(row, -a, a, 400);
}

// The shooting pass: flux stored on the floor against the closed form.
Flux check_stored_flux(const DeltaLightCase& c, const PhotonList& photons) {
    const Flux stored = stored_flux(photons, kFloor);
    std::printf("[ %s ] analytic flux onto the floor %.6f W; stored %.6f +- %.6f (ratio %.5f)\n",
                c.name, c.flux, stored.phi, stored.se, stored.phi / c.flux);
    EXPECT_NEAR(stored.phi, c.flux, kSigmas * stored.se);
    EXPECT_LT(stored.se, 0.01 * c.flux) << "the test must resolve 1 %";
    return stored;
}

// The photon map holds that flux: its photons on the floor (y = 0), each
// power rounded to within 1/512 of itself (9-bit mantissas).
void check_photon_map_flux(const DeltaLightCase& c, const PhotonMap& map, const Flux& stored) {
    double map_phi = 0.0, rounding = 0.0;
    for (size_t i = 0; i < map.size(); ++i) {
        if (std::abs(map.position(i).y) > 1e-4f) continue;
        map_phi += map.power(i).luminance();
        rounding += map.power(i).max_component() / 512.0;
    }
    std::printf("[ %s ] photon map: %.6f W on the floor (rounding bound %.2g)\n", c.name, map_phi,
                rounding);
    EXPECT_NEAR(map_phi, stored.phi, rounding);
    EXPECT_NEAR(map_phi, c.flux, kSigmas * stored.se + rounding);
}

// The illumination maps hold it too: every photon deposits exactly its
// power (mapping/illumination_map.h), to float rounding. Returns the flux
// they hold.
double check_illum_map_flux(const DeltaLightCase& c, const Scene& scene, const PhotonList& photons,
                            const Flux& stored) {
    IllumMapConfig im;
    im.texels_per_unit = 64.0f;
    const IlluminationMaps maps(scene, photons, im);
    const double im_phi = maps.integrated_power(kFloor, SurfaceSide::Front).luminance();
    std::printf("[ %s ] illumination map: %.6f W on the floor, %llu photons dropped\n", c.name,
                im_phi, static_cast<unsigned long long>(maps.stats().photons_dropped));
    EXPECT_EQ(maps.stats().photons_dropped, 0u);
    EXPECT_NEAR(im_phi, stored.phi, 1e-4 * stored.phi);
    return im_phi;
}

// Point estimate straight below the light against E(0). The photons there
// all carry the same power, so the k-NN estimate's relative variance is
// at most the Poisson value (1 + 1/3) / (k - 2) (Epanechnikov kernel;
// photon_map.h). The kernel's bias is Laplacian(E) r^2 / 12: near the
// axis E / E(0) ~ (1 + rho^2 / D'^2)^(-3/2) with D' = 1.9 (the light's
// image through the slab), whose Laplacian is -6 / D'^2 = -1.66 E(0).
void check_irradiance_below_light(const DeltaLightCase& c, const PhotonMap& map) {
    const double E0 = irradiance_below_slab(4.0, 2.0, 0.3, kEta);
    PhotonMapConfig pm;
    pm.k = 2048;
    pm.max_radius = 0.2f;
    PhotonQuery query;
    float r0 = 0.0f;
    const double E0_map =
        map.estimate_irradiance(Vec3(0.0f), Vec3(0, 1, 0), pm, query, &r0).luminance();
    const double E0_se = E0 * std::sqrt((4.0 / 3.0) / (pm.k - 2));
    std::printf("[ %s ] E(0) analytic %.5f, photon map %.5f (k = %d, r = %.4f), Poisson se %.5f\n",
                c.name, E0, E0_map, pm.k, r0, E0_se);
    const double E0_bias = 1.66 * sq(r0) / 12.0 * E0;
    EXPECT_LT(r0, pm.max_radius) << "the k-th photon sets the radius";
    EXPECT_NEAR(E0_map, E0, kSigmas * E0_se + E0_bias) << "bias bound " << E0_bias;
}

// The rendered caustic layers, on the same camera paths (gather.max_depth
// 10, deep enough for path tracing to pass the slab both ways): the
// camera sees only the floor, each pixel the same area, so each layer
// integrates to the flux in view. Lookups at the first vertex only, so
// the map layers are the floor's caustic and nothing reflected back
// onto it; nothing else reaches the image.
void check_rendered_flux(const DeltaLightCase& c, const Scene& scene, double im_phi,
                         const Flux& stored) {
    const std::vector<std::string> common = {
        "shoot.photons=" + std::to_string(c.photons), "caustic.lookup_depth=first",
        "illummap.texels_per_unit=64", "output.layers=[variance]"};
    PassConfig config = pass_config(common);
    config.caustic.estimator = CausticEstimator::IllumMap;
    config.caustic.compare = {CausticEstimator::PhotonMap, CausticEstimator::PathTraced};
    config.gather.spp = 16;
    const RenderResult r = render_scene(scene, config, kSeed, RenderControl{});
    const Camera& cam = scene.camera;
    const double side = 2.0 * 0.9 * std::tan(0.5 * cam.fov_y * kPi / 180.0) / cam.height;
    const double to_flux = kPi / kAlbedo * side * side;  // radiance of one pixel -> W
    double im_render = 0.0, pm_render = 0.0, var_sum = 0.0;
    const LayeredImage image = r.film.to_image();
    const ImageLayer* variance = image.find("variance");
    ASSERT_NE(variance, nullptr);
    for (int y = 0; y < cam.height; ++y) {
        for (int x = 0; x < cam.width; ++x) {
            im_render += to_flux * r.film.mean(PathClass::Caustic, x, y).luminance();
            pm_render +=
                to_flux * r.film.mean(caustic_layer(CausticEstimator::PhotonMap), x, y).luminance();
            const size_t i = 3 * (static_cast<size_t>(y) * cam.width + x);
            var_sum +=
                Color(variance->rgb[i], variance->rgb[i + 1], variance->rgb[i + 2]).luminance();
            EXPECT_EQ(r.film.mean(caustic_layer(CausticEstimator::PathTraced), x, y), Color(0.0f))
                << "pixel " << x << ", " << y;
        }
    }
    // Camera-sampling error of the image's sum, as if the samples were
    // independent (the Sobol' samples do better).
    const double camera_se = to_flux * std::sqrt(var_sum / config.gather.spp);
    std::printf(
        "[ %s ] rendered caustic flux in view: illummap %.6f (camera se %.2g), photonmap "
        "%.6f (k-NN estimates need not integrate to the flux), pathtraced 0\n",
        c.name, im_render, camera_se, pm_render);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
    EXPECT_NEAR(im_render, im_phi, kSigmas * camera_se);
    EXPECT_NEAR(im_render, c.flux, kSigmas * std::hypot(camera_se, stored.se));
    EXPECT_GT(pm_render, 0.5 * c.flux);
}

// Brute force at any sample count (gather.max_depth 10): exactly
// nothing, in any layer.
void check_path_tracing_finds_nothing(const DeltaLightCase& c, const Scene& scene) {
    const Camera& cam = scene.camera;
    for (const int spp : {1, 16, 256}) {
        PassConfig pt = pass_config({"caustic.estimator=pathtraced"});
        pt.gather.spp = spp;
        const RenderResult p = render_scene(scene, pt, kSeed, RenderControl{});
        double sum = 0.0;
        for (int y = 0; y < cam.height; ++y) {
            for (int x = 0; x < cam.width; ++x) {
                for (int k = 0; k < kCombinedClassCount; ++k) {
                    sum += p.film.mean(static_cast<PathClass>(k), x, y).luminance();
                }
            }
        }
        std::printf("[ %s ] pathtraced, %d spp: the whole image sums to %.17g\n", c.name, spp, sum);
        EXPECT_EQ(sum, 0.0) << spp << " spp";
        EXPECT_GT(p.gather.rays, p.gather.samples * 2) << "paths went on past the floor";
    }
}

class DeltaLightThroughGlass : public ::testing::TestWithParam<DeltaLightCase> {};

TEST_P(DeltaLightThroughGlass, PathTracingFindsNothingMapsFindTheFlux) {
    const DeltaLightCase& c = GetParam();
    const Scene scene = load_test_scene(c.scene);
    ShootingConfig shoot;
    shoot.photons = c.photons;
    const PhotonList photons = ShootingPass(scene, shoot, kSeed).run(nullptr);
    const Flux stored = check_stored_flux(c, photons);
    const PhotonMap map(photons);
    check_photon_map_flux(c, map, stored);
    const double im_phi = check_illum_map_flux(c, scene, photons, stored);
    check_irradiance_below_light(c, map);
    check_rendered_flux(c, scene, im_phi, stored);
    if (HasFatalFailure()) return;
    check_path_tracing_finds_nothing(c, scene);
}

INSTANTIATE_TEST_SUITE_P(
    Stability, DeltaLightThroughGlass,
    ::testing::Values(DeltaLightCase{"spot", "slab_spot", 200'000, spot_flux()},
                      DeltaLightCase{"point", "slab_point", 1'000'000, aperture_flux()}),
    [](const ::testing::TestParamInfo<DeltaLightCase>& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace caustica::stability
