// The stability suite (docs/stability.md; DESIGN.md, "Evaluation"): each
// method put where it is known to fail, with a scene in scenes/tests/ and a
// measured assertion. `ctest -L stability` runs exactly these tests.
//
// Tolerances come from the estimators' own noise: the per-photon-path
// standard error of a stored flux (as in test_shooting_pass.cpp), the known
// variance of a k-nearest-neighbour estimate (mapping/photon_map.h), or the
// spread over independent seeds, plus a stated bias bound. Every test prints
// the numbers it measured.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/log.h"
#include "core/mesh_check.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/render_job.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;

constexpr double kSigmas = 4.5;  // bound on |estimate - truth| in standard errors

// ------------------------------------------------------------ scene files

std::string test_scene_path(const std::string& file) {
    return testing::source_path("scenes/tests/" + file);
}

using testing::read_text;

// scenes/tests/<name>.toml, with each `from` text (which must occur exactly
// once) replaced by `to`.
Scene load_test_scene(const std::string& name,
                      const std::vector<std::pair<std::string, std::string>>& replace = {}) {
    const std::string path = test_scene_path(name + ".toml");
    std::string text = read_text(path);
    EXPECT_FALSE(text.empty()) << "cannot read " << path;
    for (const auto& [from, to] : replace) {
        const size_t at = text.find(from);
        EXPECT_NE(at, std::string::npos) << from << " not in " << path;
        EXPECT_EQ(text.find(from, at + 1), std::string::npos) << from << " twice in " << path;
        if (at != std::string::npos) text.replace(at, from.size(), to);
    }
    return load_scene_from_string(text, path, test_scene_path(""));
}

PassConfig pass_config(const std::vector<std::string>& overrides) {
    return PassConfig::load(std::nullopt, overrides);
}

// ------------------------------------------------------------ closed forms

double sq(double x) { return x * x; }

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

// ------------------------------------------------------------ measurement

struct Flux {
    double phi = 0.0;  // W (luminance)
    double se = 0.0;   // standard error
};

// Stored flux on one surface with its standard error: path i contributes
// X_i = N Phi_i (0 if it stored nothing on it), the flux is mean(X), and
// its standard error sqrt((N sum Phi_i^2 - Phi^2) / (N - 1)) (independent
// paths; the Sobol' streams are at least as good).
Flux stored_flux(const PhotonList& list, int surface = -1) {
    Flux f;
    const double n = static_cast<double>(list.paths_emitted);
    double sum2 = 0.0;
    for (const Photon& p : list.photons) {
        if (surface >= 0 && p.surface != static_cast<uint32_t>(surface)) continue;
        const double phi = p.power.luminance();
        f.phi += phi;
        sum2 += phi * phi;
    }
    f.se = n > 1 ? std::sqrt(std::max(0.0, (n * sum2 - f.phi * f.phi) / (n - 1))) : 0.0;
    return f;
}

// Lines of `text` that contain `what`.
int count_lines(const std::string& text, const std::string& what) {
    std::istringstream in(text);
    int n = 0;
    for (std::string line; std::getline(in, line);) n += line.find(what) != std::string::npos;
    return n;
}

// Every pixel of every layer of a film is finite.
bool film_is_finite(const Film& film) {
    for (int y = 0; y < film.height(); ++y) {
        for (int x = 0; x < film.width(); ++x) {
            for (int c = 0; c < kPathClassCount; ++c) {
                if (!film.mean(static_cast<PathClass>(c), x, y).is_finite()) return false;
            }
        }
    }
    return true;
}

// ============================================================ case 1
// Delta lights through glass: path tracing finds nothing, the maps find the
// transmitted flux.

struct DeltaLightCase {
    const char* name;
    const char* scene;
    uint64_t photons;
    double flux;  // analytic flux onto the floor, W
};

void PrintTo(const DeltaLightCase& c, std::ostream* os) { *os << c.name; }

constexpr double kEta = 1.5;

double spot_flux() {
    const double I = 4.0, cos_outer = std::cos(20.0 * kPi / 180.0),
                 cos_inner = std::cos(10.0 * kPi / 180.0);
    const auto f = [&](double mu) {
        return smoothstep_d(cos_outer, cos_inner, mu) * slab_transmittance(mu, kEta);
    };
    return 2.0 * kPi * I * (simpson(f, cos_outer, cos_inner, 2000) + simpson(f, cos_inner, 1.0, 2000));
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

class DeltaLightThroughGlass : public ::testing::TestWithParam<DeltaLightCase> {};

TEST_P(DeltaLightThroughGlass, PathTracingFindsNothingMapsFindTheFlux) {
    const DeltaLightCase& c = GetParam();
    const Scene scene = load_test_scene(c.scene);
    constexpr int kFloor = 0;
    const double albedo = 0.5;
    const uint64_t seed = 11;

    // The shooting pass: flux stored on the floor against the closed form.
    ShootingConfig shoot;
    shoot.photons = c.photons;
    const PhotonList photons = ShootingPass(scene, shoot, seed).run(nullptr);
    const Flux stored = stored_flux(photons, kFloor);
    std::printf("[ %s ] analytic flux onto the floor %.6f W; stored %.6f +- %.6f (ratio %.5f)\n",
                c.name, c.flux, stored.phi, stored.se, stored.phi / c.flux);
    EXPECT_NEAR(stored.phi, c.flux, kSigmas * stored.se);
    EXPECT_LT(stored.se, 0.01 * c.flux) << "the test must resolve 1 %";

    // The photon map holds that flux: its photons on the floor (y = 0), each
    // power rounded to within 1/512 of itself (9-bit mantissas).
    const PhotonMap map(photons);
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

    // The illumination maps hold it too: every photon deposits exactly its
    // power (mapping/illumination_map.h), to float rounding.
    IllumMapConfig im;
    im.texels_per_unit = 64.0f;
    const IlluminationMaps maps(scene, photons, im);
    const double im_phi = maps.integrated_power(kFloor, SurfaceSide::Front).luminance();
    std::printf("[ %s ] illumination map: %.6f W on the floor, %llu photons dropped\n", c.name,
                im_phi, static_cast<unsigned long long>(maps.stats().photons_dropped));
    EXPECT_EQ(maps.stats().photons_dropped, 0u);
    EXPECT_NEAR(im_phi, stored.phi, 1e-4 * stored.phi);

    // Point estimate straight below the light against E(0). The photons there
    // all carry the same power, so the k-NN estimate's relative variance is
    // at most the Poisson value (1 + 1/3) / (k - 2) (Epanechnikov kernel;
    // photon_map.h). The kernel's bias is Laplacian(E) r^2 / 12: near the
    // axis E / E(0) ~ (1 + rho^2 / D'^2)^(-3/2) with D' = 1.9 (the light's
    // image through the slab), whose Laplacian is -6 / D'^2 = -1.66 E(0).
    const double E0 = irradiance_below_slab(4.0, 2.0, 0.3, kEta);
    PhotonMapConfig pm;
    pm.k = 2048;
    pm.max_radius = 0.2f;
    PhotonQuery query;
    float r0 = 0.0f;
    const double E0_map = map.estimate_irradiance(Vec3(0.0f), Vec3(0, 1, 0), pm, query, &r0).luminance();
    const double E0_se = E0 * std::sqrt((4.0 / 3.0) / (pm.k - 2));
    std::printf("[ %s ] E(0) analytic %.5f, photon map %.5f (k = %d, r = %.4f), Poisson se %.5f\n",
                c.name, E0, E0_map, pm.k, r0, E0_se);
    const double E0_bias = 1.66 * sq(r0) / 12.0 * E0;
    EXPECT_LT(r0, pm.max_radius) << "the k-th photon sets the radius";
    EXPECT_NEAR(E0_map, E0, kSigmas * E0_se + E0_bias) << "bias bound " << E0_bias;

    // The rendered caustic layers, on the same camera paths (gather.max_depth
    // 10, deep enough for path tracing to pass the slab both ways): the
    // camera sees only the floor, each pixel the same area, so each layer
    // integrates to the flux in view. Lookups at the first vertex only, so
    // the map layers are the floor's caustic and nothing reflected back
    // onto it; nothing else reaches the image.
    const std::vector<std::string> common = {
        "shoot.photons=" + std::to_string(c.photons), "caustic.lookup_depth=first",
        "illummap.texels_per_unit=64", "output.layers=[variance]"};
    PassConfig config = pass_config(common);
    config.caustic.estimator = CausticEstimator::IllumMap;
    config.caustic.compare = {CausticEstimator::PhotonMap, CausticEstimator::PathTraced};
    config.gather.spp = 16;
    const RenderResult r = render_scene(scene, config, seed, RenderControl{});
    const Camera& cam = scene.camera;
    const double side = 2.0 * 0.9 * std::tan(0.5 * cam.fov_y * kPi / 180.0) / cam.height;
    const double to_flux = kPi / albedo * side * side;  // radiance of one pixel -> W
    double im_render = 0.0, pm_render = 0.0, var_sum = 0.0;
    const LayeredImage image = r.film.to_image(r.extra_layers);
    const ImageLayer* variance = image.find("variance");
    ASSERT_NE(variance, nullptr);
    for (int y = 0; y < cam.height; ++y) {
        for (int x = 0; x < cam.width; ++x) {
            im_render += to_flux * r.film.mean(PathClass::Caustic, x, y).luminance();
            pm_render += to_flux * r.film.mean(PathClass::CausticPhotonMap, x, y).luminance();
            const size_t i = 3 * (static_cast<size_t>(y) * cam.width + x);
            var_sum += Color(variance->rgb[i], variance->rgb[i + 1], variance->rgb[i + 2]).luminance();
            EXPECT_EQ(r.film.mean(PathClass::CausticPathTraced, x, y), Color(0.0f))
                << "pixel " << x << ", " << y;
        }
    }
    // Camera-sampling error of the image's sum, as if the samples were
    // independent (the Sobol' samples do better).
    const double camera_se = to_flux * std::sqrt(var_sum / config.gather.spp);
    std::printf("[ %s ] rendered caustic flux in view: illummap %.6f (camera se %.2g), photonmap "
                "%.6f (k-NN estimates need not integrate to the flux), pathtraced 0\n",
                c.name, im_render, camera_se, pm_render);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
    EXPECT_NEAR(im_render, im_phi, kSigmas * camera_se);
    EXPECT_NEAR(im_render, c.flux, kSigmas * std::hypot(camera_se, stored.se));
    EXPECT_GT(pm_render, 0.5 * c.flux);

    // Brute force at any sample count (gather.max_depth 10): exactly
    // nothing, in any layer.
    for (const int spp : {1, 16, 256}) {
        PassConfig pt = pass_config({"caustic.estimator=pathtraced"});
        pt.gather.spp = spp;
        const RenderResult p = render_scene(scene, pt, seed, RenderControl{});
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

INSTANTIATE_TEST_SUITE_P(Stability, DeltaLightThroughGlass,
                         ::testing::Values(DeltaLightCase{"spot", "slab_spot", 200'000, spot_flux()},
                                           DeltaLightCase{"point", "slab_point", 1'000'000,
                                                          aperture_flux()}),
                         [](const ::testing::TestParamInfo<DeltaLightCase>& p) {
                             return std::string(p.param.name);
                         });

// ============================================================ case 2
// A tiny light behind glass: path tracing's variance grows as 1 / r^2, the
// maps' does not.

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

TEST(Stability, TinyLightBehindGlass) {
    const std::vector<double> radii = {0.1, 0.03, 0.01};
    // Path-traced samples per pixel, for about the same number of hits of
    // the light at each radius (the hit probability falls as r^2).
    const std::vector<int> pt_spp = {128, 1024, 4096};
    constexpr int kMapSpp = 4, kSeeds = 4;
    struct Row {
        Moments pt;
        PixelVariance pm, im;
    };
    std::vector<Row> rows;
    for (size_t i = 0; i < radii.size(); ++i) {
        char radius[64];
        std::snprintf(radius, sizeof radius, "radius = %g", radii[i]);
        const Scene scene = load_test_scene("tiny_light", {{"radius = 0.1", radius}});
        Row row;
        // Brute force: floor, slab (twice, and once more each way for the
        // first internal reflection), light; no roulette before that.
        GatherConfig pt;
        pt.max_depth = 5;
        pt.rr_depth = 8;
        row.pt = caustic_moments(scene, pt, CausticSetup{}, pt_spp[i], 3 + i);
        // The maps, over independent seeds (photons and camera samples).
        std::vector<Film> films;
        for (int s = 0; s < kSeeds; ++s) {
            PassConfig c = pass_config({"shoot.photons=100000", "gather.max_depth=1",
                                        "caustic.lookup_depth=first", "caustic.compare=[illummap]",
                                        "photonmap.k=64", "photonmap.max_radius=0.2",
                                        "illummap.texels_per_unit=64", "illummap.splat_radius=0.05"});
            c.gather.spp = kMapSpp;
            RenderResult r = render_scene(scene, c, 100 + 7 * s + 1000 * i, RenderControl{});
            EXPECT_EQ(r.gather.nonfinite_samples, 0u);
            EXPECT_TRUE(film_is_finite(r.film));
            films.push_back(std::move(r.film));
        }
        row.pm = pixel_variance(films, PathClass::Caustic);
        row.im = pixel_variance(films, PathClass::CausticIllumMap);
        rows.push_back(row);
    }

    std::printf("radius | path traced: mean +- se, per-sample variance, E[X^2] r^2 (hits)   | "
                "pixel variance at %d spp: path traced, photon map, illum map (means)\n",
                kMapSpp);
    for (size_t i = 0; i < radii.size(); ++i) {
        const Row& r = rows[i];
        std::printf("%5.2f  | %.4f +- %.4f, %9.3g, %.4g +- %.2g (%.0f) | %9.3g, %.3g +- %.2g, "
                    "%.3g +- %.2g (%.4f, %.4f)\n",
                    radii[i], r.pt.mean(), r.pt.se_mean(), r.pt.variance(),
                    r.pt.m2() * sq(radii[i]), r.pt.se_m2() * sq(radii[i]),
                    r.pt.n * r.pt.mean() * r.pt.mean() / r.pt.m2(), r.pt.variance() / kMapSpp,
                    r.pm.mean, r.pm.se, r.im.mean, r.im.se, r.pm.image_mean, r.im.image_mean);
    }
    for (size_t i = 1; i < radii.size(); ++i) {
        const Row &big = rows[0], &r = rows[i];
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
}

// ============================================================ cases 3 and 4
// Noise against blur: photons per estimate (photonmap.k) and texel density
// (illummap.texels_per_unit), against the mirrored point light's caustic.

// scenes/tests/mirror_point.toml: E = R I / d'^3 in front of the mirror.
double mirrored_irradiance(double x, double z) {
    if (x >= 1.0) return 0.0;
    const double d2 = sq(x - 1.5) + 1.0 + sq(z);
    return 0.9 * 10.0 / (d2 * std::sqrt(d2));
}

// Where the estimates are compared with E: interior points (the nearest
// 0.4 from the mirror's foot) and one point 0.08 in front of it, where a
// kernel of radius above 0.08 reaches into the dark behind the mirror.
struct QueryPoints {
    std::vector<Vec2> interior;
    Vec2 edge{0.92f, 0.0f};
    QueryPoints() {
        for (const float x : {-0.3f, 0.0f, 0.3f, 0.6f}) {
            for (const float z : {-0.4f, 0.0f, 0.4f}) interior.emplace_back(x, z);
        }
    }
};

// Estimates at the query points, one row per independent photon set
// (seed): est[seed][point], the edge point last.
using SeedTable = std::vector<std::vector<double>>;

// The statistics of a SeedTable against the truth: relative variance
// pooled over the interior points and relative biases, with jackknife
// standard errors over the seeds (which keeps the points' correlation in).
struct SweepStats {
    double rel_var = 0.0, rel_var_se = 0.0;
    double bias = 0.0, bias_se = 0.0;            // interior, pooled, relative
    double edge_bias = 0.0, edge_bias_se = 0.0;  // relative
    bool finite = true;
};

SweepStats sweep_stats(const SeedTable& est, const std::vector<double>& truth) {
    const size_t n = est.size(), points = truth.size(), interior = points - 1;
    SweepStats s;
    for (const auto& row : est) {
        for (double v : row) s.finite = s.finite && std::isfinite(v);
    }
    // Pooled relative variance over the seeds in `use`.
    const auto rel_var = [&](size_t skip) {
        double sum = 0.0;
        for (size_t p = 0; p < interior; ++p) {
            RunningStats r;
            for (size_t i = 0; i < n; ++i) {
                if (i != skip) r.add(est[i][p] / truth[p]);
            }
            sum += r.variance();
        }
        return sum / static_cast<double>(interior);
    };
    s.rel_var = rel_var(n);
    RunningStats jack;
    for (size_t i = 0; i < n; ++i) jack.add(rel_var(i));
    s.rel_var_se = std::sqrt((n - 1.0) / n * jack.m2);
    RunningStats bias, edge;
    for (size_t i = 0; i < n; ++i) {
        double b = 0.0;
        for (size_t p = 0; p < interior; ++p) b += (est[i][p] - truth[p]) / truth[p] / interior;
        bias.add(b);
        edge.add((est[i][interior] - truth[interior]) / truth[interior]);
    }
    s.bias = bias.mean;
    s.bias_se = bias.standard_error();
    s.edge_bias = edge.mean;
    s.edge_bias_se = edge.standard_error();
    return s;
}

std::vector<PhotonList> mirror_photons(const Scene& scene, int seeds, uint64_t photons) {
    std::vector<PhotonList> out;
    for (int s = 0; s < seeds; ++s) {
        ShootingConfig shoot;
        shoot.photons = photons;
        out.push_back(ShootingPass(scene, shoot, 500 + s).run(nullptr));
    }
    return out;
}

std::vector<double> mirror_truth(const QueryPoints& q) {
    std::vector<double> t;
    for (const Vec2& p : q.interior) t.push_back(mirrored_irradiance(p.x, p.y));
    t.push_back(mirrored_irradiance(q.edge.x, q.edge.y));
    return t;
}

TEST(Stability, PhotonsPerEstimateNoiseAgainstBlur) {
    const Scene scene = load_test_scene("mirror_point");
    constexpr int kSeeds = 16;
    const std::vector<PhotonList> lists = mirror_photons(scene, kSeeds, 100'000);
    std::vector<PhotonMap> maps;
    for (const PhotonList& l : lists) maps.emplace_back(l);
    const QueryPoints q;
    const std::vector<double> truth = mirror_truth(q);
    std::vector<Vec2> all = q.interior;
    all.push_back(q.edge);

    const std::vector<int> ks = {1, 2, 3, 8, 32, 128, 512, 2048};
    PhotonMapConfig pm;
    pm.max_radius = 0.3f;
    std::vector<SweepStats> stats;
    std::printf("photons stored per map: %zu of 100000 paths; max_radius %.2f\n",
                lists[0].photons.size(), pm.max_radius);
    std::printf("    k | relative variance (interior) | Poisson (4/3)/(k-2) | relative bias "
                "interior | relative bias at the edge | edge radius, at max_radius\n");
    for (const int k : ks) {
        pm.k = k;
        SeedTable est(kSeeds);
        RunningStats edge_radius;
        int at_max = 0;
        for (int s = 0; s < kSeeds; ++s) {
            PhotonQuery query;
            for (const Vec2& p : all) {
                float r = 0.0f;
                est[s].push_back(maps[s]
                                     .estimate_irradiance(Vec3(p.x, 0.0f, p.y), Vec3(0, 1, 0), pm,
                                                          query, &r)
                                     .luminance());
                if (p == q.edge) {
                    edge_radius.add(r);
                    at_max += r == pm.max_radius;
                }
            }
        }
        const SweepStats st = sweep_stats(est, truth);
        stats.push_back(st);
        std::printf("%5d | %10.4g +- %-9.2g | %10.4g | %+8.4f +- %.4f | %+8.4f +- %.4f | %.4f, "
                    "%d of %d\n",
                    k, st.rel_var, st.rel_var_se, k > 2 ? (4.0 / 3.0) / (k - 2) : INFINITY,
                    st.bias, st.bias_se, st.edge_bias, st.edge_bias_se, edge_radius.mean, at_max,
                    kSeeds);
        EXPECT_TRUE(st.finite) << "k = " << k;
        if (k == 1) {
            // The k-th photon sits on the kernel's edge, where every kernel
            // is 0: k - 1 = 0 photons carry the estimate (photon_map.h), so
            // the estimate is exactly 0, never NaN.
            for (const auto& row : est) {
                for (double v : row) EXPECT_EQ(v, 0.0);
            }
        }
        if (k == ks.back()) {
            EXPECT_EQ(at_max, kSeeds) << "with too many photons asked for, r = max_radius";
        }
    }
    // From k = 3 on (k = 2 has an infinite variance: E[1/G^2] diverges for
    // a Gamma(2) count), the variance falls with k and the edge's bias
    // grows, each step judged by its own noise, and both trends are large
    // against it over the whole sweep.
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

    // A render with k = 1: a black, finite caustic, and one warning that
    // says why.
    PassConfig config = pass_config({"photonmap.k=1", "shoot.photons=20000", "gather.max_depth=1"});
    config.gather.spp = 4;
    ::testing::internal::CaptureStderr();
    const RenderResult r = render_scene(scene, config, 1, RenderControl{});
    const std::string log = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(count_lines(log, "warning:"), 1) << log;
    EXPECT_NE(log.find("photonmap.k = 1"), std::string::npos) << log;
    EXPECT_TRUE(film_is_finite(r.film));
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    double caustic = 0.0;
    for (int y = 0; y < r.film.height(); ++y) {
        for (int x = 0; x < r.film.width(); ++x) caustic += r.film.mean(PathClass::Caustic, x, y).luminance();
    }
    EXPECT_EQ(caustic, 0.0);
    config.photonmap.k = 8;
    const RenderResult lit = render_scene(scene, config, 1, RenderControl{});
    double lit_caustic = 0.0;
    for (int y = 0; y < lit.film.height(); ++y) {
        for (int x = 0; x < lit.film.width(); ++x) {
            lit_caustic += lit.film.mean(PathClass::Caustic, x, y).luminance();
        }
    }
    EXPECT_GT(lit_caustic, 0.0) << "the same render with k = 8 sees the caustic";
}


TEST(Stability, TexelDensityNoiseAgainstBlur) {
    const Scene scene = load_test_scene("mirror_point");
    constexpr int kSeeds = 16;
    const std::vector<PhotonList> lists = mirror_photons(scene, kSeeds, 100'000);
    const QueryPoints q;
    const std::vector<double> truth = mirror_truth(q);
    std::vector<Vec2> all = q.interior;
    all.push_back(q.edge);
    // The floor quad's (u, v) runs from (-0.5, 0, -0.75) along z (u, 1.5
    // long) and along x (v, 2 long).
    const auto uv = [](const Vec2& p) { return Vec2((p.y + 0.75f) / 1.5f, (p.x + 0.5f) / 2.0f); };

    // A fixed footprint of 0.03 (about 4 photons): every footprint spans at
    // least 1.5 texel spacings, so the texels set it up to 50 per unit.
    constexpr float kSplat = 0.03f;
    // (1024 per unit behaves as 512 does, at 0.4 s per build.)
    const std::vector<float> densities = {4, 16, 64, 256, 512};
    std::vector<SweepStats> stats;
    std::printf("texels per unit | texel, footprint | relative variance (interior) | relative bias interior | "
                "relative bias at the edge | texels, build seconds\n");
    for (const float tpu : densities) {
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
        stats.push_back(st);
        std::printf("%15g | %.4f, %.4f | %10.4g +- %-9.2g | %+8.4f +- %.4f | %+8.4f +- %.4f | %llu, %.3f\n", tpu,
                    1.0 / tpu, std::max(kSplat, 1.5f / tpu), st.rel_var, st.rel_var_se, st.bias, st.bias_se, st.edge_bias,
                    st.edge_bias_se, static_cast<unsigned long long>(texels), seconds);
        EXPECT_TRUE(st.finite) << tpu << " texels per unit";
    }
    // Coarse texels blur (bias), fine ones leave the noise of the footprint:
    // from one density to the next the variance does not fall and the bias
    // does not grow, each judged by its own noise; over the sweep both
    // changes are large against it.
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
    const SweepStats &coarse = stats.front(), &fine = stats.back(), &finer = stats[stats.size() - 2];
    EXPECT_GT(fine.rel_var - coarse.rel_var, kSigmas * std::hypot(fine.rel_var_se, coarse.rel_var_se));
    EXPECT_GT(std::abs(coarse.edge_bias) - std::abs(fine.edge_bias),
              kSigmas * std::hypot(coarse.edge_bias_se, fine.edge_bias_se));
    EXPECT_LT(coarse.edge_bias, -0.3) << "a 0.375 footprint reaches far behind the mirror";
    // Once the footprint, not the texel, is the larger, the texels no longer
    // matter: the same variance, and a bias within the noise (the kernel's
    // own, Laplacian(E) r^2 / 12, is below 1e-3 here).
    EXPECT_NEAR(fine.rel_var, finer.rel_var, kSigmas * std::hypot(fine.rel_var_se, finer.rel_var_se));
    EXPECT_NEAR(fine.bias, 0.0, kSigmas * fine.bias_se + 1e-3);
    EXPECT_NEAR(fine.edge_bias, 0.0, kSigmas * fine.edge_bias_se + 1e-3);
}

// ============================================================ case 5
// A thin wall lit on one side: no caustic on the other.

TEST(Stability, ThinWallDoesNotLeak) {
    const Scene scene = load_test_scene("thin_wall");
    constexpr uint32_t kFloor = 0, kWall = 1;
    ShootingConfig shoot;
    shoot.photons = 200'000;
    const PhotonList photons = ShootingPass(scene, shoot, 21).run(nullptr);
    double on_wall = 0.0, on_floor_near = 0.0;
    size_t behind = 0;
    for (const Photon& p : photons.photons) {
        behind += p.position.x > 0.0f;
        if (p.surface == kWall) on_wall += p.power.luminance();
        if (p.surface == kFloor && p.position.x > -0.1f) on_floor_near += p.power.luminance();
    }
    std::printf("photons: %zu stored, %zu behind the wall; flux on the wall's lit face %.4f W, on "
                "the floor within 0.1 in front of it %.4f W\n",
                photons.photons.size(), behind, on_wall, on_floor_near);
    EXPECT_EQ(behind, 0u) << "no photon can reach x > 0";
    ASSERT_GT(on_wall, 0.0);
    ASSERT_GT(on_floor_near, 0.0) << "the test needs light at the wall's foot";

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

    // The wall's two faces at the same points: (u, v) runs from (0, 0, -1)
    // along z (u, 2 long) and up (v, 1.5 long).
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
    std::printf("wall, summed over 266 points: lit face photon map %.4f, illum map %.4f; dark face "
                "%.17g, %.17g\n",
                lit_pm, lit_im, dark_pm, dark_im);
    EXPECT_GT(lit_pm, 0.0);
    EXPECT_GT(lit_im, 0.0);
    EXPECT_EQ(dark_pm, 0.0);
    EXPECT_EQ(dark_im, 0.0);

    // The render from behind the wall, which fills the view: both maps'
    // caustic layers are exactly zero (one bounce: the wall's face itself).
    PassConfig config = pass_config({"shoot.photons=200000", "gather.max_depth=1",
                                     "caustic.compare=[illummap]", "photonmap.max_radius=0.1",
                                     "illummap.texels_per_unit=128", "illummap.splat_radius=0.05"});
    config.gather.spp = 4;
    const RenderResult r = render_scene(scene, config, 21, RenderControl{});
    double rendered = 0.0;
    for (int y = 0; y < r.film.height(); ++y) {
        for (int x = 0; x < r.film.width(); ++x) {
            rendered += r.film.mean(PathClass::Caustic, x, y).luminance() +
                        r.film.mean(PathClass::CausticIllumMap, x, y).luminance();
        }
    }
    std::printf("rendered caustic of the dark face (both maps): %.17g\n", rendered);
    EXPECT_EQ(rendered, 0.0);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);

    // The floor in front of the wall (x = -d) and behind it (x = +d), along
    // the caustic's axis z = 0: the same surface facing the same way on
    // both sides, so a kernel centred behind the wall reaches under it to
    // the photons in front (the blur at any edge of a caustic, here where
    // an occluder makes the edge). It ends where the kernel does: at
    // max_radius for the photon map, and for the illumination maps at the
    // footprint plus the bilinear lookup's one texel.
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
            maps.irradiance(kFloor, 0, Vec2(0.5f, (2.0f - d) / 4.0f), SurfaceSide::Front).luminance();
        const double im_back =
            maps.irradiance(kFloor, 0, Vec2(0.5f, (2.0f + d) / 4.0f), SurfaceSide::Front).luminance();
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
    std::printf("within 0.1 behind the wall the floor reads, on average, %.1f%% (photon map) and "
                "%.1f%% (illum map) of the floor within 0.1 in front of it\n",
                100.0 * leak_pm / front_band, 100.0 * leak_im / front_band);
}

// ============================================================ case 6
// Broken glass meshes: one clear warning, finite pixels, no energy gain.

struct BrokenMeshCase {
    const char* file;
    const char* problem;  // in the warning; "" for the sound mesh
};

void PrintTo(const BrokenMeshCase& c, std::ostream* os) { *os << c.file; }

class GlassMesh : public ::testing::TestWithParam<BrokenMeshCase> {};

TEST_P(GlassMesh, OneWarningFinitePixelsNoEnergyGain) {
    const BrokenMeshCase& c = GetParam();
    ::testing::internal::CaptureStderr();
    const Scene scene =
        load_test_scene("glass_mesh", {{"file = \"glass_closed.obj\"",
                                        std::string("file = \"") + c.file + "\""}});
    const std::string log = ::testing::internal::GetCapturedStderr();
    const std::string path = test_scene_path(c.file);
    std::printf("[ %s ] loader said:\n%s", c.file, log.c_str());
    if (*c.problem == '\0') {
        EXPECT_EQ(count_lines(log, "warning:"), 0) << log;
    } else {
        EXPECT_EQ(count_lines(log, "warning:"), 1) << log;
        EXPECT_EQ(count_lines(log, "warning: " + path + ": glass mesh"), 1) << log;
        EXPECT_NE(log.find(c.problem), std::string::npos) << log;
    }

    // Energy: the light's power toward the mesh's bounding sphere bounds
    // the stored caustic flux, with the photons' standard error.
    ShootingConfig shoot;
    shoot.photons = 100'000;
    ShootStats stats;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(&stats);
    const Flux stored = stored_flux(photons);
    const BoundingSphere b = specular_bounding_spheres(scene).at(0);
    const Vec3 light(0.4f, 1.8f, 0.2f);
    const double sin2 = sq(b.radius) / glm::dot(b.center - light, b.center - light);
    const double toward = 3.0 * 2.0 * kPi * (1.0 - std::sqrt(1.0 - sin2));
    std::printf("[ %s ] stored caustic flux %.5f +- %.5f W of %.5f W sent toward the mesh; %llu "
                "rays for %llu paths\n",
                c.file, stored.phi, stored.se, toward, static_cast<unsigned long long>(stats.rays),
                static_cast<unsigned long long>(stats.paths_emitted));
    EXPECT_GT(stored.phi, 0.0);
    EXPECT_LT(stored.phi, toward + kSigmas * stored.se);
    EXPECT_LE(stats.rays, stats.paths_emitted * (shoot.max_depth + 1)) << "bounded paths";

    // The whole render, every estimator, lookups at every diffuse vertex.
    PassConfig config = pass_config(
        {"shoot.photons=50000", "caustic.compare=[illummap,pathtraced]", "illummap.texels_per_unit=64"});
    config.gather.spp = 8;
    const RenderResult r = render_scene(scene, config, 5, RenderControl{});
    EXPECT_EQ(r.gather.passes, 8);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
}

INSTANTIATE_TEST_SUITE_P(
    Stability, GlassMesh,
    ::testing::Values(BrokenMeshCase{"glass_closed.obj", ""},
                      BrokenMeshCase{"glass_open.obj", "is not closed (4 boundary edges)"},
                      BrokenMeshCase{"glass_flipped.obj", "is inside out"},
                      BrokenMeshCase{"glass_doubled.obj", "has 12 duplicated triangles"}),
    [](const ::testing::TestParamInfo<BrokenMeshCase>& p) {
        std::string name = p.param.file;
        return testing::test_name(name.substr(0, name.find('.')));
    });

// ============================================================ case 7
// Total internal reflection, a light inside glass, grazing incidence: no
// hang (both passes stop at their depth limits), no NaN, no energy gain.

// Rays traced per path are bounded by the depth limit: one ray per
// specular bounce plus the last, in the shooting pass; at most one
// intersection and one shadow ray per vertex in the gathering pass.
void expect_bounded(const ShootStats& s, int max_depth) {
    EXPECT_LE(s.rays, s.paths_emitted * static_cast<uint64_t>(max_depth + 1));
}

TEST(Stability, LightInsideGlassBall) {
    const double eta = 1.5, d_over_R = 0.9, Phi = 4.0 * kPi;
    const auto expected = [&](int D) {
        const auto f = [&](double mu) {
            const double sin_theta = d_over_R * std::sqrt(std::max(0.0, 1.0 - mu * mu));
            const double R = fresnel(std::sqrt(1.0 - sin_theta * sin_theta), 1.0 / eta);
            return 1.0 - std::pow(R, D);
        };
        // The integrand is 0 beyond the critical angle (|mu| < mu_c) and
        // symmetric in mu: 1/2 the integral over [-1, 1] is that over [mu_c, 1].
        const double mu_c = std::sqrt(1.0 - sq(1.0 / eta / d_over_R));
        return simpson(f, mu_c, 1.0, 4000);
    };
    // The closed form does not depend on the ball's size, nor should the
    // renderer: a 1 cm and a 2 mm ball (gems in a scene in metres) at the
    // same place, 1 from the origin.
    struct Case {
        double radius;
        int max_depth;
        uint64_t photons;
    };
    for (const Case& c : {Case{0.5, 16, 100'000}, Case{0.5, 1024, 2'000}, Case{0.01, 64, 20'000},
                          Case{0.002, 16, 100'000}, Case{0.002, 1024, 2'000}}) {
        char radius[64], light[96];
        std::snprintf(radius, sizeof radius, "radius = %.9g", c.radius);
        std::snprintf(light, sizeof light, "position = [%.9g, 1, 0]", d_over_R * c.radius);
        const Scene scene = load_test_scene(
            "light_in_glass", {{"radius = 0.5", radius}, {"position = [0.45, 1, 0]", light}});
        ShootingConfig shoot;
        shoot.photons = c.photons;
        shoot.max_depth = c.max_depth;
        ShootStats stats;
        const PhotonList list = ShootingPass(scene, shoot, 3).run(&stats);
        const Flux stored = stored_flux(list);
        const double truth = expected(c.max_depth) * Phi;
        std::printf("ball radius %5.3f, max_depth %4d: stored / emitted %.5f +- %.5f, closed form "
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
    const Scene scene = load_test_scene("light_in_glass");
    const Scene inside = load_test_scene(
        "light_in_glass", {{"position = [0, 1, 2.5]", "position = [0.4, 1.2, 0.1]"},
                           {"look_at = [0, 1, 0]", "look_at = [0.4, 1.2, -1]"},
                           {"fov_y = 30", "fov_y = 60"}});
    for (const Scene* s : {&scene, &inside}) {
        PassConfig config = pass_config({"shoot.photons=20000", "gather.max_depth=1024",
                                         "caustic.compare=[illummap,pathtraced]",
                                         "illummap.texels_per_unit=16"});
        config.gather.spp = 2;
        const RenderResult r = render_scene(*s, config, 3, RenderControl{});
        std::printf("camera %s the ball, gather.max_depth 1024: %.1f rays per camera sample "
                    "(bound %d), %.3f s\n",
                    s == &scene ? "outside" : "inside",
                    double(r.gather.rays) / r.gather.samples, 2 * 1025, r.gather.seconds);
        EXPECT_LE(r.gather.rays, r.gather.samples * 2 * 1025);
        EXPECT_EQ(r.gather.nonfinite_samples, 0u);
        EXPECT_TRUE(film_is_finite(r.film));
    }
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
        std::printf("max_depth %4d: stored / emitted %.5f +- %.5f, at most %.5f can escape; %.1f "
                    "rays per path (bound %d)\n",
                    D, stored.phi / Phi, stored.se / Phi, escape,
                    double(stats.rays) / stats.paths_emitted, D + 1);
        EXPECT_LT(stored.phi, escape * Phi + kSigmas * stored.se);
        EXPECT_GT(stored.phi, 0.5 * escape * Phi);
        expect_bounded(stats, D);
        for (const Photon& p : list.photons) ASSERT_TRUE(p.power.is_finite() && is_finite(p.position));
    }
    PassConfig config = pass_config({"shoot.photons=20000", "gather.max_depth=1024",
                                     "caustic.compare=[illummap,pathtraced]",
                                     "illummap.texels_per_unit=16"});
    config.gather.spp = 2;
    const RenderResult r = render_scene(scene, config, 4, RenderControl{});
    EXPECT_LE(r.gather.rays, r.gather.samples * 2 * 1025);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
}

TEST(Stability, GrazingIncidenceOnSlab) {
    const Scene scene = load_test_scene("grazing_slab");
    const double I = 20.0, eta = 1.5, psi_max = 2.0 * kPi / 180.0;
    constexpr int kDepth = 16;  // shoot.max_depth
    const Vec3 a = glm::normalize(Vec3(2.0f, -0.05f, 0.0f));
    // d = cos(psi) a + sin(psi) (cos(phi) w + sin(phi) z), w = (-a_y, a_x, 0).
    const auto T = [&](double mu) {
        const double R = fresnel(mu, eta);
        double sum = 0.0;
        for (int m = 0; m <= (kDepth - 2) / 2; ++m) sum += std::pow(R, 2 * m);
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
    const double expected =
        I * simpson([&](double psi) { return simpson([&](double phi) { return integrand(psi, phi); },
                                                     0.0, 2.0 * kPi, 1600); },
                    0.0, psi_max, 800);
    ShootingConfig shoot;
    shoot.photons = 400'000;
    shoot.max_depth = kDepth;
    ShootStats stats;
    const PhotonList list = ShootingPass(scene, shoot, 6).run(&stats);
    const Flux stored = stored_flux(list, 0);
    const double power = light_power(scene.lights[0], scene).average();
    std::printf("grazing: floor flux %.6f +- %.6f W, closed form %.6f (ratio %.4f) of %.4f W "
                "emitted; %zu photons\n",
                stored.phi, stored.se, expected, stored.phi / expected, power, list.photons.size());
    EXPECT_NEAR(stored.phi, expected, kSigmas * stored.se);
    EXPECT_LT(stored.se, 0.02 * expected);
    EXPECT_EQ(stored_flux(list).phi, stored.phi) << "photons land on the floor only";
    expect_bounded(stats, kDepth);
    for (const Photon& p : list.photons) ASSERT_TRUE(p.power.is_finite() && is_finite(p.position));

    PassConfig config = pass_config({"shoot.photons=100000", "caustic.compare=[illummap,pathtraced]",
                                     "illummap.texels_per_unit=16"});
    config.gather.spp = 4;
    const RenderResult r = render_scene(scene, config, 6, RenderControl{});
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
}


}  // namespace
}  // namespace caustica
