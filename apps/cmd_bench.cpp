// `caustica bench gather`: the gathering pass's ray throughput next to the
// bare ray engine's on the same scene and the very same rays, measured side
// by side in alternating runs. `bench shoot`: the shooting pass's rates, and
// its rays per second next to the bare engine's on the same rays.
// `bench illummap`: the illumination-map build, phase by phase, on one
// photon list.
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/config_options.h"
#include "core/embree_scene.h"
#include "core/io/scene_loader.h"
#include "core/log.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/caustic_caches.h"
#include "passes/pass_config.h"
#include "passes/render_plan.h"
#include "passes/shooting_pass.h"

namespace caustica {

namespace {

struct BenchOptions {
    std::string scene;
    std::string passes;
    std::vector<std::string> overrides;
    int repeats = 7;
    int threads = 0;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Every ray of one sample pass, in pixel order.
std::vector<RecordedRay> record_rays(const Scene& scene, const GatheringPass& pass) {
    std::vector<RecordedRay> rays;
    GatherScratch scratch;
    scratch.counters.record = &rays;
    for (int y = 0; y < scene.camera.height; ++y) {
        for (int x = 0; x < scene.camera.width; ++x) pass.sample_pixel(x, y, 0, scratch);
    }
    return rays;
}

// Rays per second of the bare engine on the recorded rays, in parallel
// blocks as the gathering pass runs its tiles. Shadow rays go through the
// occlusion query, or, with `closest_only`, through the closest-hit query
// like every other ray (rtcIntersect1 throughput on the same rays).
double replay(const EmbreeScene& rt, const std::vector<RecordedRay>& rays, bool closest_only,
              uint64_t* hits) {
    std::atomic<uint64_t> hit_count{0};
    const auto t0 = std::chrono::steady_clock::now();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 4096),
                      [&](const tbb::blocked_range<size_t>& r) {
                          uint64_t local = 0;
                          for (size_t i = r.begin(); i < r.end(); ++i) {
                              const RecordedRay& ray = rays[i];
                              local += ray.shadow && !closest_only
                                           ? rt.occluded(ray.o, ray.d, ray.tmax, ray.origin_shape, ray.time)
                                           : rt.intersect(ray.o, ray.d, ray.tmax, ray.origin_shape, ray.time)
                                                 .has_value();
                          }
                          hit_count += local;
                      });
    const double s = seconds_since(t0);
    *hits = hit_count;
    return rays.size() / s;
}

void run_bench(const BenchOptions& o) {
    set_log_level(LogLevel::Warning);
    PassConfig config = PassConfig::load(
        o.passes.empty() ? std::nullopt : std::optional<std::string>(o.passes), o.overrides);
    config.gather.spp = 1;
    const Scene scene = load_scene(o.scene);
    std::optional<tbb::global_control> threads;
    if (o.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    const GatheringPass pass(scene, config.gather, CausticSetup{}, 1);
    const std::vector<RecordedRay> rays = record_rays(scene, pass);
    std::printf("scene %s, %dx%d, one sample per pixel per run, %zu rays per run (%s)\n",
                o.scene.c_str(), scene.camera.width, scene.camera.height, rays.size(),
                "closest-hit and shadow");
    std::vector<double> gather_rate, raw_rate, closest_rate, ratio, closest_ratio;
    // One film for every run, its pages touched by an untimed pass first:
    // a render's film is fresh zero pages that its first pass maps (a
    // fresh film per run measured those page faults, 10 against 6.3 M
    // rays/s on crystal-spot), and later passes add into it.
    Film film(scene.camera.width, scene.camera.height);
    (void)pass.render(film, RenderControl{});
    for (int i = 0; i < o.repeats; ++i) {
        const GatherStats gs = pass.render(film, RenderControl{});
        uint64_t hits = 0;
        const double raw = replay(*scene.rt, rays, false, &hits);
        const double closest = replay(*scene.rt, rays, true, &hits);
        gather_rate.push_back(gs.rays / gs.seconds);
        raw_rate.push_back(raw);
        closest_rate.push_back(closest);
        ratio.push_back(gather_rate.back() / raw);
        closest_ratio.push_back(gather_rate.back() / closest);
    }
    std::printf("%-32s %14s %14s %14s\n", "", "min", "median", "max");
    auto row = [](const char* name, std::vector<double> v, double scale) {
        std::sort(v.begin(), v.end());
        std::printf("%-32s %14.3f %14.3f %14.3f\n", name, v.front() * scale, median(v) * scale,
                    v.back() * scale);
    };
    std::printf("(rays per second in millions; ratios per alternating pair)\n");
    row("gathering pass", gather_rate, 1e-6);
    row("bare: closest + occlusion", raw_rate, 1e-6);
    row("bare: closest-hit only", closest_rate, 1e-6);
    row("ratio gathering / bare", ratio, 1.0);
    row("ratio gathering / closest-only", closest_ratio, 1.0);
}

struct ShootBenchOptions {
    std::string scene;
    std::vector<std::string> overrides;
    int repeats = 5;
    int threads = 0;
};

void run_shoot_bench(const ShootBenchOptions& o) {
    set_log_level(LogLevel::Warning);
    const PassConfig config = PassConfig::load(std::nullopt, o.overrides);
    const Scene scene = load_scene(o.scene);
    std::optional<tbb::global_control> threads;
    if (o.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    const ShootingPass shoot(scene, config.shoot, 1);
    // The very rays of a run's paths (its first 10^6), for the bare engine
    // (the photon paths trace closest-hit rays only).
    const uint64_t recorded_paths = std::min<uint64_t>(config.shoot.photons, 1'000'000);
    const std::vector<RecordedRay> rays = shoot.record_rays(recorded_paths);
    std::vector<double> paths_rate, stored_rate, build, ray_rate, bare_rate, ratio;
    uint64_t stored = 0, emitted = 0;
    size_t bytes = 0;
    for (int i = 0; i < o.repeats; ++i) {
        ShootStats stats;
        const PhotonList photons = shoot.run(&stats);
        paths_rate.push_back(stats.paths_emitted / stats.seconds);
        stored_rate.push_back(stats.photons_stored / stats.seconds);
        if (!rays.empty()) {
            uint64_t hits = 0;
            ray_rate.push_back(stats.rays / stats.seconds);
            bare_rate.push_back(replay(*scene.rt, rays, true, &hits));
            ratio.push_back(ray_rate.back() / bare_rate.back());
        }
        stored = stats.photons_stored;
        emitted = stats.paths_emitted;
        if (!photons.photons.empty()) {
            const PhotonMap map(photons);
            build.push_back(map.build_seconds());
            bytes = map.memory_bytes();
        }
    }
    std::printf("scene %s: %llu photon paths per run, %llu photons stored (targeting %s); the bare "
                "engine traces the %zu rays of the first %llu paths (one per photon bounce)\n",
                o.scene.c_str(), static_cast<unsigned long long>(emitted),
                static_cast<unsigned long long>(stored),
                config.shoot.target_specular ? "on" : "off", rays.size(),
                static_cast<unsigned long long>(recorded_paths));
    std::printf("%-32s %14s %14s %14s\n", "", "min", "median", "max");
    auto row = [](const char* name, std::vector<double> v, double scale) {
        if (v.empty()) return;
        std::sort(v.begin(), v.end());
        std::printf("%-32s %14.3f %14.3f %14.3f\n", name, v.front() * scale, median(v) * scale,
                    v.back() * scale);
    };
    row("photon paths (M/s)", paths_rate, 1e-6);
    row("photons stored (M/s)", stored_rate, 1e-6);
    row("shooting rays (M/s)", ray_rate, 1e-6);
    row("bare: the same rays (M/s)", bare_rate, 1e-6);
    row("ratio shooting / bare", ratio, 1.0);
    row("kd-tree build (s)", build, 1.0);
    if (stored > 0) {
        std::printf("photon list: %zu records of %zu bytes (%.1f MB)\n", stored, sizeof(PhotonRecord),
                    static_cast<double>(stored * sizeof(PhotonRecord)) * 1e-6);
        std::printf("photon map memory: %zu bytes, %.1f bytes per photon\n", bytes,
                    static_cast<double>(bytes) / static_cast<double>(stored));
    }
}

struct IllumBenchOptions {
    ConfigOptions config;
    int repeats = 5;
    int threads = 0;
    double time_limit = 0.0;  // plan the "auto" keys for a render of this many seconds (0: none)
    bool fine_only = false;   // every footprint into the texels themselves, no coarse lattices
};

// CPU time (user + system) of the whole process, in seconds.
double process_cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The densities of the shapes whose own differs from texels_per_unit, as
// " (floor 690, wall 120)"; "" when none does.
std::string receiver_densities(const Scene& scene, const IllumMapConfig& c) {
    const std::vector<float> by_shape = texels_by_shape(scene, c);
    std::string out;
    char value[32];
    for (uint32_t shape = 0; shape < by_shape.size(); ++shape) {
        if (by_shape[shape] == c.texels_per_unit) continue;
        std::snprintf(value, sizeof value, " %g", double(by_shape[shape]));
        out += (out.empty() ? " (" : ", ") + receiver_name(scene, shape) + value;
    }
    return out.empty() ? out : out + ")";
}

// The configuration the maps are built with: the keys left "auto" as the
// planner decides them for a render (its first round, under a time limit),
// so that a shipped scene is benchmarked as it renders; the plan's photon
// paths, texel density and estimator are printed.
PassConfig planned_bench_config(const Scene& scene, const PassConfig& config, double time_limit) {
    const PlanFreedom free = plan_freedom(config, time_limit);
    if (!free.any()) return config;
    const RenderPlan plan = plan_scene(scene, config, 1, time_limit, free);
    for (const std::string& w : plan.warnings) log_warning(w);
    const PassConfig planned = plan.apply(config);
    char limit[64] = "";
    if (time_limit > 0.0) std::snprintf(limit, sizeof limit, " (first round of %.4g s)", time_limit);
    const CausticEstimator e = planned.caustic.estimator;
    std::map<std::string, CausticEstimator> last;  // receivers with an estimator of their own
    for (const CausticConfig::Receiver& r : planned.caustic.receivers) last[r.name] = r.estimator;
    std::string own;
    for (const auto& [name, estimator] : last) {
        own += (own.empty() ? " (" : ", ") + name + ": " + estimator_name(estimator);
    }
    if (!own.empty()) own += ")";
    std::printf("planned%s: %llu photon paths, texels_per_unit %g%s, estimator %s%s%s\n", limit,
                static_cast<unsigned long long>(planned.shoot.photons),
                double(planned.illummap.texels_per_unit),
                receiver_densities(scene, planned.illummap).c_str(), estimator_name(e), own.c_str(),
                planned.caustic.needs(CausticCache::IllumMaps) ? ""
                : !planned.caustic.needs_photons()
                    ? " (the render would shoot no photons: these are the configuration's)"
                    : " (the render would build no illumination maps; built here all the same)");
    return planned;
}

void run_illummap_bench(const IllumBenchOptions& o) {
    set_log_level(LogLevel::Warning);
    const Scene scene = load_scene(o.config.scene);
    std::optional<tbb::global_control> threads;
    if (o.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    PassConfig config = planned_bench_config(scene, o.config.resolve(), o.time_limit);
    config.illummap.coarse_levels = !o.fine_only;
    const ShootingPass shoot(scene, config.shoot, 1);
    ShootStats ss;
    const PhotonList shot = shoot.run(&ss);
    // As a render builds them: from the photons of the receivers with texels.
    const std::optional<PhotonList> own =
        config.caustic.needs(CausticCache::IllumMaps)
            ? photons_read_by(scene, config, CausticCache::IllumMaps, shot)
            : std::nullopt;
    const PhotonList& photons = own ? *own : shot;
    const std::string on_texels =
        own ? " (" + std::to_string(photons.photons.size()) + " on the receivers with texels)" : "";
    std::printf("scene %s: %llu photon paths, %zu photons stored%s in %.2f s; texels_per_unit %g%s, "
                "adaptive_k %d, splat_radius %g, kernel %s\n",
                o.config.scene.c_str(), static_cast<unsigned long long>(ss.paths_emitted),
                shot.photons.size(), on_texels.c_str(), ss.seconds, double(config.illummap.texels_per_unit),
                receiver_densities(scene, config.illummap).c_str(),
                config.illummap.adaptive_k, double(config.illummap.splat_radius),
                kernel_name(config.illummap.kernel));
    if (photons.photons.empty()) {
        std::printf("no photon on a receiver with texels: nothing to build\n");
        return;
    }
    std::vector<double> wall, cpu, group, radius, charts, normalise, deposit, finish;
    IllumMapStats last;
    for (int i = 0; i < o.repeats; ++i) {
        const double cpu0 = process_cpu_seconds();
        const IlluminationMaps maps(scene, photons, config.illummap);
        cpu.push_back(process_cpu_seconds() - cpu0);
        last = maps.stats();
        wall.push_back(last.build_seconds);
        group.push_back(last.phases.group);
        radius.push_back(last.phases.radius);
        charts.push_back(last.phases.charts);
        normalise.push_back(last.phases.normalise);
        deposit.push_back(last.phases.deposit);
        finish.push_back(last.phases.finish);
    }
    const double splatted = static_cast<double>(last.photons_splatted);
    std::printf("%llu photons splatted, %llu dropped; %u surface sides, %u charts, %llu texels, "
                "%.1f MiB; %.1f texel visits per photon\n",
                static_cast<unsigned long long>(last.photons_splatted),
                static_cast<unsigned long long>(last.photons_dropped), last.surfaces, last.charts,
                static_cast<unsigned long long>(last.texels),
                static_cast<double>(last.memory_bytes) / (1024.0 * 1024.0),
                splatted > 0 ? static_cast<double>(last.texel_visits) / splatted : 0.0);
    std::printf("%-32s %14s %14s %14s\n", "", "min", "median", "max");
    auto row = [](const char* name, std::vector<double> v, double scale) {
        std::sort(v.begin(), v.end());
        std::printf("%-32s %14.3f %14.3f %14.3f\n", name, v.front() * scale, median(v) * scale,
                    v.back() * scale);
    };
    std::vector<double> rate;
    for (double w : wall) rate.push_back(splatted / w);
    row("build, wall (s)", wall, 1.0);
    row("build, CPU user+sys (s)", cpu, 1.0);
    row("photons splatted (M/s, wall)", rate, 1e-6);
    row("  group by surface (s)", group, 1.0);
    row("  radius: density (s)", radius, 1.0);
    row("  charts, texel allocation (s)", charts, 1.0);
    row("  normalisation, mesh sides (s)", normalise, 1.0);
    row("  deposit splat (s)", deposit, 1.0);
    row("  totals, tables (s)", finish, 1.0);
}

}  // namespace

void add_bench_command(CLI::App& app) {
    CLI::App* bench = app.add_subcommand("bench", "Benchmarks (medians over alternating runs)");
    bench->require_subcommand(1);
    auto o = std::make_shared<BenchOptions>();
    CLI::App* gather = bench->add_subcommand(
        "gather",
        "Rays per second of the gathering pass (one sample per pixel, all its closest-hit and\n"
        "shadow rays) next to the bare ray engine tracing exactly the same rays, and the ratio");
    gather->add_option("scene", o->scene, "scene file")
        ->required()
        ->check(cli::regular_file("scene file"));
    gather->add_option("--passes", o->passes, "pass configuration")
        ->check(cli::regular_file("pass configuration file"));
    gather->add_option("--set", o->overrides, "override a pass configuration key")
        ->type_name("SECTION.KEY=VALUE")
        ->check(cli::config_override());
    gather->add_option("--repeats", o->repeats, "alternating runs of each, 1 to 1000")
        ->transform(cli::integer_in(1, 1000))->capture_default_str();
    gather->add_option("--threads", o->threads, cli::kThreadsHelp)->transform(cli::thread_count());
    gather->callback([o] { run_bench(*o); });

    auto so = std::make_shared<ShootBenchOptions>();
    CLI::App* shoot = bench->add_subcommand(
        "shoot", "Photon paths and stored photons per second of the shooting pass, its rays per\n"
                 "second next to the bare ray engine tracing exactly the same rays (one per photon\n"
                 "bounce) and the ratio, and the photon map's kd-tree build time and memory");
    shoot->add_option("scene", so->scene, "scene file")
        ->required()
        ->check(cli::regular_file("scene file"));
    shoot->add_option("--set", so->overrides, "override a pass configuration key, e.g. shoot.photons=2000000")
        ->type_name("SECTION.KEY=VALUE")
        ->check(cli::config_override());
    shoot->add_option("--repeats", so->repeats, "runs, 1 to 1000")
        ->transform(cli::integer_in(1, 1000))->capture_default_str();
    shoot->add_option("--threads", so->threads, cli::kThreadsHelp)->transform(cli::thread_count());
    shoot->callback([so] { run_shoot_bench(*so); });

    auto io = std::make_shared<IllumBenchOptions>();
    CLI::App* illummap = bench->add_subcommand(
        "illummap",
        "The illumination-map build: shoots the scene's photons once, builds the maps\n"
        "--repeats times and prints the build's wall and CPU time, photons splatted per second,\n"
        "texels, memory, texel visits per photon and the time of each phase");
    illummap->add_option("scene", io->config.scene, "scene file")
        ->required()
        ->check(cli::regular_file("scene file"));
    add_config_options(illummap, io->config);
    illummap->add_option("--repeats", io->repeats, "builds, 1 to 1000")
        ->transform(cli::integer_in(1, 1000))->capture_default_str();
    illummap->add_option("--threads", io->threads, cli::kThreadsHelp)
        ->transform(cli::thread_count());
    illummap->add_option("--time-limit", io->time_limit,
                         "keys left \"auto\" (shoot.photons, illummap.texels_per_unit, ...) as the planner\n"
                         "decides them for a render of SECONDS: its first round's photon paths and texels\n"
                         "(without it: for a render with no time limit)")
        ->check(cli::time_limit())
        ->type_name("SECONDS");
    illummap->add_flag("--fine-only", io->fine_only,
                       "splat every footprint into the texels themselves, without the coarse\n"
                       "lattices that take the wide ones (to compare their speed and maps)");
    illummap->callback([io] { run_illummap_bench(*io); });
}

}  // namespace caustica
