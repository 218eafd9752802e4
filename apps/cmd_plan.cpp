// `caustica plan`: runs the pilot on a scene and prints the render plan the
// planner makes from it (passes/render_plan.h) as a table, one row per
// choice with its reason.
#include <cstdio>
#include <memory>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/config_options.h"
#include "core/log.h"
#include "core/io/scene_loader.h"
#include "core/process_load.h"
#include "passes/render_plan.h"

#include <tbb/global_control.h>

namespace caustica {

namespace {

struct PlanOptions {
    ConfigOptions config;
    double time_limit = 0.0;
    double scale = 1.0;
    uint64_t seed = 1;
    int threads = 0;
};

void run_plan(const PlanOptions& o) {
    const PassConfig config = o.config.resolve();
    Scene scene = load_scene(o.config.scene);
    scene.camera.scale_resolution(o.scale);
    std::optional<tbb::global_control> threads;
    if (o.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    // The keys the render would plan: those left "auto" (an explicit value
    // shows as "set in the configuration").
    // On a loaded machine, the pilot's timings as long as a render's would
    // take them (core/process_load.h).
    const RenderPlan plan = plan_scene(scene, config, o.seed, o.time_limit, plan_freedom(config, o.time_limit), 0.0,
                                       planning_slowdown());
    for (const std::string& w : plan.warnings) log_warning(w);
    char limit[64] = "";
    if (o.time_limit > 0.0) std::snprintf(limit, sizeof limit, ", %.4g s", o.time_limit);
    std::printf("plan for %s (%dx%d%s), pilot: %llu photon paths at %.3g M paths/s, %.3g s\n",
                scene.name.c_str(), scene.camera.width, scene.camera.height, limit,
                static_cast<unsigned long long>(plan.pilot_paths), plan.pilot_paths_per_second / 1e6,
                plan.pilot_seconds);
    std::fputs(plan.table().c_str(), stdout);
}

}  // namespace

void add_plan_command(CLI::App& app) {
    auto o = std::make_shared<PlanOptions>();
    CLI::App* cmd = app.add_subcommand(
        "plan",
        "Run the pilot on SCENE (a few photon paths from every light, a coarse grid of camera\n"
        "rays) and print the plan made from it: whether to shoot photons and from which\n"
        "lights, which caustic estimator, how many photon paths, how fine the illumination\n"
        "maps' texels on each receiver, each with its reason (docs/planner.md).");
    cmd->add_option("scene", o->config.scene, "scene file (scene.toml, .pbrt, .gltf or .glb)")
        ->required()
        ->check(cli::regular_file("scene file"));
    add_config_options(cmd, o->config);
    cmd->add_option("--time-limit", o->time_limit, "plan for a render of SECONDS")
        ->check(cli::time_limit())
        ->type_name("SECONDS");
    cmd->add_option("--scale", o->scale, "plan for the scene's resolution times S")
        ->check(cli::number_in(1e-3, 16.0))
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "random seed of the pilot")
        ->transform(cli::seed_value())
        ->capture_default_str();
    cmd->add_option("--threads", o->threads, cli::kThreadsHelp)
        ->transform(cli::thread_count())
        ->capture_default_str();
    cmd->callback([o] { run_plan(*o); });
}

}  // namespace caustica
