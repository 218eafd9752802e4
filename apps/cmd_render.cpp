// `caustica render`: load a scene and its pass configuration, run the passes,
// write the layers, previews and statistics.
#include <tbb/global_control.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <optional>

#include "apps/commands.h"
#include "apps/progress.h"
#include "apps/render_output.h"
#include "core/log.h"
#include "core/scene_loader.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/pass_config.h"
#include "passes/shooting_pass.h"

namespace caustica {

namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void on_sigint(int) { g_interrupted = true; }

struct RenderOptions {
    std::string scene;
    std::string passes;
    std::vector<std::string> overrides;
    std::string out_dir = "out";
    int threads = 0;
    uint64_t seed = 1;
    double time_limit = 0.0;
    bool quiet = false;
};

// passes.toml beside scene.toml, when --passes is not given.
std::optional<std::string> find_passes_file(const RenderOptions& o) {
    if (!o.passes.empty()) return o.passes;
    const auto beside = std::filesystem::path(o.scene).parent_path() / "passes.toml";
    if (std::filesystem::exists(beside)) return beside.string();
    return std::nullopt;
}

// The light caches the pass configuration asks for: the shooting pass and
// the photon map, skipped with a notice when the scene has no specular shape.
struct CausticCaches {
    CausticSetup setup;
    ShootStats shoot;
    double index_seconds = 0.0;
    std::unique_ptr<PhotonMap> photon_map;
    std::unique_ptr<IlluminationMaps> illum_maps;
};

CausticCaches build_caustic_caches(const Scene& scene, const PassConfig& config, uint64_t seed,
                                   bool quiet) {
    CausticCaches c;
    c.setup.estimator = config.caustic.estimator;
    c.setup.lookup_all = config.caustic.lookup_all;
    c.setup.path_depth_budget = config.caustic.path_depth_budget;
    if (config.caustic.path_depth_budget && config.caustic.compares(CausticEstimator::IllumMap)) {
        log_warning("caustic.depth_budget = \"path\" holds for the photon map only: the "
                    "caustic_illummap layer uses every photon (shoot.max_depth bounces)");
    }
    c.setup.compare_photon_map = config.caustic.compares(CausticEstimator::PhotonMap);
    c.setup.compare_illum_map = config.caustic.compares(CausticEstimator::IllumMap);
    c.setup.compare_path_traced = config.caustic.compares(CausticEstimator::PathTraced);
    c.setup.photon_map_config = config.photonmap;
    if (!config.caustic.needs_photons()) return c;
    // Without photons the maps are empty: every lookup gives zero, and the
    // requested layers are still written.
    auto no_maps = [&c, &config] {
        if (config.caustic.needs_illum_maps()) {
            c.illum_maps = std::make_unique<IlluminationMaps>();
            c.setup.illum_maps = c.illum_maps.get();
        }
        if (config.caustic.needs_photon_map()) {
            c.photon_map = std::make_unique<PhotonMap>(PhotonList{});
            c.setup.photon_map = c.photon_map.get();
        }
    };
    if (!scene.has_specular_shape()) {
        log_info("no specular shape in the scene: skipping the shooting pass (no caustics)");
        no_maps();
        return c;
    }
    const ShootingPass shoot(scene, config.shoot, seed);
    const PhotonList photons = shoot.run(&c.shoot);
    ProgressReporter("shoot", quiet)
        .finish(c.shoot.seconds, std::to_string(c.shoot.paths_emitted) + " paths, " +
                                     std::to_string(c.shoot.photons_stored) + " photons stored");
    if (photons.photons.empty()) {
        log_warning("the shooting pass stored no photon: no caustic reaches a diffuse surface");
        no_maps();
        return c;
    }
    if (config.caustic.needs_illum_maps()) {
        c.illum_maps = std::make_unique<IlluminationMaps>(scene, photons, config.illummap);
        c.setup.illum_maps = c.illum_maps.get();
        log_info(c.illum_maps->summary());
    }
    if (!config.caustic.needs_photon_map()) return c;
    c.photon_map = std::make_unique<PhotonMap>(photons);
    c.photon_map->build_occupancy(2.0f * config.photonmap.max_radius);
    c.index_seconds = c.photon_map->build_seconds();
    c.setup.photon_map = c.photon_map.get();
    log_info("photon map: " + std::to_string(c.photon_map->size()) + " photons, " +
             std::to_string(c.photon_map->memory_bytes() / (1 << 20)) + " MiB, kd-tree built in " +
             std::to_string(c.index_seconds) + " s");
    return c;
}

void run_render(const RenderOptions& o) {
    if (o.quiet) set_log_level(LogLevel::Warning);
    const auto t0 = std::chrono::steady_clock::now();
    const PassConfig config = PassConfig::load(find_passes_file(o), o.overrides);
    const Scene scene = load_scene(o.scene);
    const double load_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log_info("loaded " + scene.summary() + " in " + std::to_string(load_seconds) + " s");

    std::optional<tbb::global_control> threads;
    if (o.threads > 0) {
        threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    }
    const int thread_count = static_cast<int>(
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));

    g_interrupted = false;
    const auto previous = std::signal(SIGINT, on_sigint);
    const auto t_passes = std::chrono::steady_clock::now();
    const CausticCaches caches = build_caustic_caches(scene, config, o.seed, o.quiet);
    Film film(scene.camera.width, scene.camera.height);
    const GatheringPass gather(scene, config.gather, caches.setup, o.seed);
    ProgressReporter progress("gather", o.quiet);
    RenderControl control;
    if (o.time_limit > 0.0) {
        // The budget covers every pass: the gathering pass gets what is left.
        const double spent =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_passes).count();
        control.time_limit_seconds = std::max(1e-3, o.time_limit - spent);
    }
    control.interrupt = &g_interrupted;
    control.progress = [&](int done, int planned, double elapsed, double frac) {
        progress.update(frac, elapsed,
                        planned > 0 ? "pass " + std::to_string(done) + "/" + std::to_string(planned)
                                    : "pass " + std::to_string(done));
    };
    const GatherStats gs = gather.render(film, control);
    std::signal(SIGINT, previous);
    const double rays_per_second = gs.seconds > 0.0 ? gs.rays / gs.seconds : 0.0;
    progress.finish(gs.seconds, std::to_string(gs.passes) + " spp, " +
                                    std::to_string(static_cast<uint64_t>(rays_per_second)) +
                                    " rays/s");
    if (gs.nonfinite_samples > 0) {
        log_warning(std::to_string(gs.nonfinite_samples) +
                    " camera samples had a NaN or infinite value and were dropped");
    }
    if (gs.interrupted) log_warning("interrupted: writing the " + std::to_string(gs.passes) +
                                    " whole sample passes done so far (and a partial one)");

    const std::string config_toml = config.to_toml();
    nlohmann::json stats;
    stats["scene"] = o.scene;
    stats["name"] = scene.name;
    stats["resolution"] = {scene.camera.width, scene.camera.height};
    stats["seed"] = o.seed;
    stats["threads"] = thread_count;
    stats["time_limit_seconds"] = o.time_limit;
    stats["interrupted"] = gs.interrupted;
    stats["passes"]["load"]["seconds"] = load_seconds;
    stats["passes"]["gather"]["seconds"] = gs.seconds;
    stats["passes"]["shoot"]["seconds"] = caches.shoot.seconds;
    stats["passes"]["build_index"]["seconds"] = caches.index_seconds;
    stats["photons"]["emitted"] = caches.shoot.paths_emitted;
    stats["photons"]["stored"] = caches.shoot.photons_stored;
    stats["memory"]["photon_map_bytes"] = caches.photon_map ? caches.photon_map->memory_bytes() : 0;
    stats["memory"]["illumination_map_bytes"] = caches.illum_maps ? caches.illum_maps->memory_bytes() : 0;
    if (caches.illum_maps) {
        const IllumMapStats& is = caches.illum_maps->stats();
        stats["illummap"]["surfaces"] = is.surfaces;
        stats["illummap"]["charts"] = is.charts;
        stats["illummap"]["texels"] = is.texels;
        stats["passes"]["illummap"]["seconds"] = is.build_seconds;
    }
    stats["caustic"]["estimator"] = estimator_name(caches.setup.estimator);
    stats["gather"]["spp"] = gs.passes;
    stats["gather"]["samples"] = gs.samples;
    stats["rays"]["traced"] = gs.rays;
    stats["rays"]["shadow"] = gs.shadow_rays;
    stats["rays"]["per_second"] = rays_per_second;
    stats["gather"]["nonfinite_samples"] = gs.nonfinite_samples;
    stats["config"] = toml_text_to_json(config_toml);
    stats["config_toml"] = config_toml;
    stats["total_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    const RenderOutputs out = write_render_outputs(
        o.out_dir, scene.name, film.to_image(caches.setup.extra_layers()), stats,
        {{"caustica:config", config_toml}, {"caustica:scene", o.scene}});
    log_info("wrote " + out.exr + ", " + std::to_string(out.pngs.size()) + " previews, " +
             out.stats);
}

}  // namespace

void add_render_command(CLI::App& app) {
    auto o = std::make_shared<RenderOptions>();
    CLI::App* cmd = app.add_subcommand(
        "render",
        "Render a scene: writes OUT/NAME.exr (combined R,G,B plus one <layer>.R/G/B per partial\n"
        "solution: emission, direct, indirect, caustic, and caustic_<estimator> for each\n"
        "estimator in caustic.compare), OUT/NAME.<layer>.png previews and\n"
        "OUT/NAME.stats.json. NAME is the scene's folder for scene.toml, else the file's stem.");
    cmd->add_option("scene", o->scene, "scene file (scene.toml)")->required()->check(CLI::ExistingFile);
    cmd->add_option("--passes", o->passes,
                    "pass configuration (default: passes.toml beside the scene, else defaults)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--set", o->overrides,
                    "override a pass configuration key, e.g. --set gather.spp=16 (repeatable)")
        ->type_name("SECTION.KEY=VALUE");
    cmd->add_option("--out", o->out_dir, "output folder (created if missing)")->capture_default_str();
    cmd->add_option("--threads", o->threads, "worker threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber)->capture_default_str();
    cmd->add_option("--seed", o->seed, "random seed; the same seed gives the same image")
        ->capture_default_str();
    cmd->add_option("--time-limit", o->time_limit,
                    "budget for all passes: after shooting and map builds, whole sample passes\n"
                    "until SECONDS are spent (overrides gather.spp)")
        ->check(CLI::NonNegativeNumber)->type_name("SECONDS");
    cmd->add_flag("--quiet", o->quiet, "only warnings and errors on stderr");
    cmd->callback([o] { run_render(*o); });
}

}  // namespace caustica
