#include "passes/render_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "core/image_metrics.h"
#include "core/log.h"
#include "core/rng.h"
#include "passes/caustic_caches.h"

namespace caustica {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

bool interrupted(const RenderControl& control) {
    return control.interrupt && control.interrupt->load();
}

void add_shoot_stats(ShootStats& into, const ShootStats& s) {
    into.seconds += s.seconds;
    into.paths_emitted += s.paths_emitted;
    into.photons_stored += s.photons_stored;
    into.paths_specular += s.paths_specular;
    into.rays += s.rays;
}

// The counters of one iteration's caches, added to the result.
void add_cache_stats(RenderResult& r, const CausticCaches& c) {
    add_shoot_stats(r.shoot, c.shoot);
    r.index_seconds += c.index_seconds;
    r.photon_map_bytes = std::max(r.photon_map_bytes, c.photon_map_bytes());
    r.illum_map_bytes = std::max(r.illum_map_bytes, c.illum_map_bytes());
    if (c.illum_maps) {
        r.illum_stats = c.illum_maps->stats();
        r.illummap_seconds += c.illum_maps->stats().build_seconds;
    }
}

void log_caches(const CausticCaches& c) {
    if (c.shoot.paths_emitted > 0) {
        log_info("shoot: " + std::to_string(c.shoot.paths_emitted) + " paths, " +
                 std::to_string(c.shoot.photons_stored) + " photons stored in " +
                 std::to_string(c.shoot.seconds) + " s");
    }
    if (c.illum_maps && c.illum_maps->stats().charts > 0) log_info(c.illum_maps->summary());
    if (c.photon_map && c.photon_map->size() > 0) {
        log_info("photon map: " + std::to_string(c.photon_map->size()) + " photons, " +
                 std::to_string(c.photon_map->memory_bytes() / (1 << 20)) +
                 " MiB, kd-tree built in " + std::to_string(c.index_seconds) + " s");
    }
}

RenderResult render_plain(const Scene& scene, const PassConfig& config, uint64_t seed,
                          const RenderControl& control) {
    const auto start = Clock::now();
    RenderResult r(Film(scene.camera.width, scene.camera.height, config.output.layers));
    const CausticCaches caches = build_caustic_caches(scene, config, seed);
    log_caches(caches);
    add_cache_stats(r, caches);
    r.extra_layers = caches.setup.extra_layers();
    r.iterations = 1;
    RenderControl gather_control = control;
    if (control.time_limit_seconds > 0.0) {
        // The budget covers every pass: the gathering pass gets what is left.
        gather_control.time_limit_seconds =
            std::max(1e-3, control.time_limit_seconds - seconds_since(start));
    }
    const GatheringPass gather(scene, config.gather, caches.setup, seed, config.output.layers);
    r.gather = gather.render(r.film, gather_control);
    return r;
}

// The first iteration's radii: each pixel's mean k-NN radius (or the
// configured initial radius), pixels without a lookup taking the median.
struct ProgressiveRadii {
    std::vector<float> first;  // per pixel
    float deep = 0.0f;         // later diffuse vertices

    void start(const Film& film, const CausticConfig& c, float max_radius) {
        const int w = film.width(), h = film.height();
        first.assign(static_cast<size_t>(w) * h, c.initial_radius);
        if (c.initial_radius > 0.0f) {
            deep = c.initial_radius;
            return;
        }
        std::vector<float> found;
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const float r = film.mean_radius(x, y);
                first[static_cast<size_t>(y) * w + x] = r;
                if (r > 0.0f) found.push_back(r);
            }
        }
        deep = max_radius;
        if (!found.empty()) {
            std::nth_element(found.begin(), found.begin() + found.size() / 2, found.end());
            deep = found[found.size() / 2];
        }
        for (float& r : first) {
            if (!(r > 0.0f)) r = deep;
        }
    }
    std::vector<float> scaled(float s) const {
        std::vector<float> out(first.size());
        for (size_t i = 0; i < first.size(); ++i) out[i] = first[i] * s;
        return out;
    }
};

// The pass configuration of iteration i: the illumination maps' footprints
// shrunk by s = r_i / r_1, their texels refined by 1 / s.
PassConfig iteration_config(const PassConfig& config, float s) {
    PassConfig c = config;
    c.illummap.radius_scale = s;
    c.illummap.splat_radius = config.illummap.splat_radius * s;
    c.illummap.texels_per_unit = std::min(1e6f, config.illummap.texels_per_unit / s);
    return c;
}

RenderResult render_progressive(const Scene& scene, const PassConfig& config, uint64_t seed,
                                const RenderControl& control) {
    const auto start = Clock::now();
    const CausticConfig& cc = config.caustic;
    RenderResult r(Film(scene.camera.width, scene.camera.height, config.output.layers));
    const bool timed = control.time_limit_seconds > 0.0;
    ProgressiveRadii radii;
    std::vector<float> pixel_radius;
    double last_iteration = 0.0;
    for (int i = 1; timed || i <= cc.iterations; ++i) {
        const auto iteration_start = Clock::now();
        const float s = static_cast<float>(progressive_radius_scale(i, cc.alpha));
        const CausticCaches caches = build_caustic_caches(
            scene, iteration_config(config, s), hash_values(seed, static_cast<uint64_t>(i)), i == 1);
        if (i == 1) log_caches(caches);
        add_cache_stats(r, caches);
        CausticSetup setup = caches.setup;
        if (i > 1 || cc.initial_radius > 0.0f) {
            if (i == 1) radii.start(r.film, cc, config.photonmap.max_radius);
            pixel_radius = radii.scaled(s);
            setup.pixel_radius = &pixel_radius;
            setup.deep_radius = radii.deep * s;
        }
        if (i == 1) r.extra_layers = setup.extra_layers();
        RenderControl pass_control;
        pass_control.interrupt = control.interrupt;
        pass_control.first_pass = (i - 1) * cc.iteration_spp;
        pass_control.pass_count = cc.iteration_spp;
        const GatheringPass gather(scene, config.gather, setup, seed, config.output.layers);
        r.gather.accumulate(gather.render(r.film, pass_control));
        if (i == 1 && cc.initial_radius <= 0.0f) {
            radii.start(r.film, cc, config.photonmap.max_radius);
        }
        r.iterations = i;
        r.final_radius_scale = s;
        const double elapsed = seconds_since(start);
        last_iteration = seconds_since(iteration_start);
        if (interrupted(control)) break;
        if (control.progress) {
            const double frac = timed ? std::min(1.0, elapsed / control.time_limit_seconds)
                                      : static_cast<double>(i) / cc.iterations;
            control.progress(i, timed ? 0 : cc.iterations, elapsed, frac);
        }
        if (timed && elapsed + 0.5 * last_iteration >= control.time_limit_seconds) break;
    }
    return r;
}

RenderResult render_once(const Scene& scene, const PassConfig& config, uint64_t seed,
                         const RenderControl& control) {
    return config.caustic.progressive ? render_progressive(scene, config, seed, control)
                                      : render_plain(scene, config, seed, control);
}

// The two halves' combined images: relMSE between them (each against their
// average, (a - b)^2 / (m^2 + 0.01)) and |a - b| / 2 per channel.
NoiseEstimate halves_noise(const Film& a, const Film& b) {
    const LayeredImage ia = a.to_image(), ib = b.to_image();
    const ImageLayer& la = *ia.find("");
    const ImageLayer& lb = *ib.find("");
    NoiseEstimate noise;
    noise.half_difference.resize(la.rgb.size());
    double sum = 0.0;
    for (size_t i = 0; i < la.rgb.size(); ++i) {
        const double m = 0.5 * (static_cast<double>(la.rgb[i]) + lb.rgb[i]);
        const double d = static_cast<double>(la.rgb[i]) - lb.rgb[i];
        sum += relative_squared_error(d, m);
        noise.half_difference[i] = static_cast<float>(0.5 * std::abs(d));
    }
    noise.halves_relmse = la.rgb.empty() ? 0.0 : sum / static_cast<double>(la.rgb.size());
    noise.estimated_relmse = noise.halves_relmse / 4.0;
    return noise;
}

RenderResult render_halves(const Scene& scene, const PassConfig& config, uint64_t seed,
                           const RenderControl& control) {
    PassConfig half = config;
    half.gather.spp = (config.gather.spp + 1) / 2;
    half.caustic.iterations = (config.caustic.iterations + 1) / 2;
    RenderControl half_control = control;
    half_control.time_limit_seconds = control.time_limit_seconds / 2.0;
    RenderResult a = render_once(scene, half, seed, half_control);
    if (interrupted(control)) return a;
    RenderResult b = render_once(scene, half, seed + 1, half_control);
    NoiseEstimate noise = halves_noise(a.film, b.film);
    a.film.merge(b.film);
    a.gather.accumulate(b.gather);
    add_shoot_stats(a.shoot, b.shoot);
    a.index_seconds += b.index_seconds;
    a.illummap_seconds += b.illummap_seconds;
    a.photon_map_bytes = std::max(a.photon_map_bytes, b.photon_map_bytes);
    a.illum_map_bytes = std::max(a.illum_map_bytes, b.illum_map_bytes);
    a.iterations += b.iterations;
    a.noise = std::move(noise);
    return a;
}

}  // namespace

// r_i^2 / r_1^2 = prod_{j=1}^{i-1} (j + alpha) / (j + 1)
//              = Gamma(i + alpha) / (Gamma(1 + alpha) Gamma(i + 1)).
double progressive_radius_scale(int iteration, double alpha) {
    const double i = iteration;
    return std::exp(0.5 * (std::lgamma(i + alpha) - std::lgamma(1.0 + alpha) - std::lgamma(i + 1.0)));
}

RenderResult render_scene(const Scene& scene, const PassConfig& config, uint64_t seed,
                          const RenderControl& control) {
    return config.output.noise_estimate ? render_halves(scene, config, seed, control)
                                        : render_once(scene, config, seed, control);
}

}  // namespace caustica
