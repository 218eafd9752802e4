// `caustica render`: load a scene and its pass configuration, run the passes,
// write the layers, previews and statistics.
#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <memory>
#include <atomic>
#include <optional>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/config_options.h"
#include "apps/image_metrics.h"
#include "apps/interrupt_signals.h"
#include "apps/progress.h"
#include "apps/render_output.h"
#include "apps/render_stats.h"
#include "apps/time_limit_watchdog.h"
#include "apps/version.h"
#include "core/distributed.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/number_text.h"
#include "core/io/scene_loader.h"
#include "core/process_load.h"
#include "core/log.h"
#include "passes/light_groups.h"
#include "passes/caustic_caches.h"
#include "passes/pass_config.h"
#include "passes/render_job.h"
#include "passes/scene_pilot.h"

namespace caustica {

namespace {

struct RenderOptions {
    ConfigOptions config;
    std::string out_dir = "out";
    int threads = 0;
    uint64_t seed = 1;
    double time_limit = 0.0;
    double scale = 1.0;
    bool quiet = false;
    std::string target_error;  // "E" or "caustic:E"; "" none
    std::string reference;     // EXR logged against after every balanced round
    double mask_emitters = -1.0;  // >= 0: pixels the reference shows brighter are left out
};

// --target-error: "E" (the whole image's relMSE) or "caustic:E" (the
// caustic layer's), E a finite number > 0.
struct TargetError {
    double value = 0.0;
    bool caustic_layer = false;
};

std::optional<TargetError> parse_target_error(const std::string& text) {
    TargetError t;
    std::string number = text;
    if (text.rfind("caustic:", 0) == 0) {
        t.caustic_layer = true;
        number = text.substr(8);
    }
    char* end = nullptr;
    t.value = std::strtod(number.c_str(), &end);
    if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(t.value) ||
        !(t.value > 0.0)) {
        return std::nullopt;
    }
    return t;
}

// The reference a render logs its error against after every balanced round.
struct RoundReference {
    ImageLayer combined;
    std::optional<ImageLayer> caustic;
    CompareDomain domain;
};

RoundReference load_round_reference(const std::string& path, const Camera& camera,
                                    double mask_emitters) {
    const LayeredImage ref = read_image(path);
    if (ref.width != camera.width || ref.height != camera.height) {
        throw InputError(path, 0, "", "the reference is " + std::to_string(ref.width) + "x" +
                                          std::to_string(ref.height) + ", the render " +
                                          std::to_string(camera.width) + "x" + std::to_string(camera.height));
    }
    const ImageLayer* combined = ref.find("");
    if (!combined) throw InputError(path, 0, "", "no R,G,B layer");
    RoundReference r{*combined, std::nullopt, CompareDomain::whole(ref.width, ref.height)};
    if (const ImageLayer* c = ref.find("caustic")) r.caustic = *c;
    if (mask_emitters >= 0.0) r.domain.excluded = emitter_mask(*combined, ref.width, ref.height, mask_emitters);
    return r;
}

std::string gibibytes(uint64_t bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f GiB", static_cast<double>(bytes) / double(1ull << 30));
    return text;
}

// Refuses, before any pass runs, a resolution whose film and image buffers
// cannot fit in physical memory (they would fail with bad_alloc after the
// shooting pass, or push the machine into swap).
size_t light_group_count(const Scene& scene, const PassConfig& config) {
    return resolve_light_groups(scene, config.output.light_groups).count();
}

void check_buffers_fit(const RenderOptions& o, const Scene& scene, const PassConfig& config) {
    const Camera& camera = scene.camera;
    const uint64_t need =
        render_buffer_bytes(camera.width, camera.height, config, light_group_count(scene, config));
    // The ranks of a render across processes on this machine each hold a
    // film (core/distributed.h).
    const uint64_t have = physical_memory_bytes() / static_cast<uint64_t>(dist::local_size());
    if (have == 0 || need <= have) return;
    const int line = scene_key_line(o.config.scene, "camera.resolution");
    std::string size = std::to_string(camera.width) + "x" + std::to_string(camera.height);
    if (o.scale != 1.0) size += " (after --scale " + toml_double(o.scale) + ")";
    throw InputError(o.config.scene, line, "camera.resolution",
                     size + " needs about " + gibibytes(need) +
                         " for the film and image buffers of the layers configured, more than "
                         "the " + gibibytes(have) +
                         " of physical memory" + (dist::active() ? std::string(" (this rank's share)") : std::string()) +
                         "; lower the resolution or use --scale");
}

// What writing the EXR and the previews is expected to take, so that a
// time limit covers it: measured here at about 0.3 us per pixel and layer
// with PNG previews (compression dominates), a third of that for the EXR
// alone, plus a fixed 50 ms (files, fsync, renames).
// The layers the EXR holds: those written, and the noise estimate's.
int exr_layer_count(const Scene& scene, const PassConfig& config) {
    return written_layer_count(config, light_group_count(scene, config)) + (config.output.noise_estimate ? 1 : 0);
}

// How many times slower than its own CPU time the process has run since it
// started (MPI's start left out): 3 where it had a third of a core. The
// writes' rates above are an idle machine's; on a loaded one they take
// this many times longer (a 2 s render on a third of a core spent 0.6 s
// writing 0.2 s of files, and ended at 2.8 s). Waiting for the disk counts
// as load too; at most 4, so that a cold start's reads do not refuse a
// limit that only a loaded machine could not keep.
double process_seconds(const std::string& stat = "/proc/self/stat");

double slowdown() {
    // This process's own age (not the launcher's, nor another rank's
    // load: the command's `spent` holds those).
    double wall = process_seconds();
    if (wall < 0.02) return 1.0;
    double cpu = process_cpu_seconds();
    // MPI's start waits for the other ranks and the launcher, which is no
    // load: left out (under mpirun a rank otherwise planned as on a loaded
    // machine, and wrote its limit off).
    wall -= dist::init_seconds();
    cpu -= dist::init_cpu_seconds();
    if (wall < 0.02) return 1.0;
    return cpu > 0.0 ? std::clamp(wall / cpu, 1.0, 4.0) : 1.0;
}

// The slowdown the plan and the first pass's estimate take, across ranks the
// slowest's: the main thread's wait for a core (core/process_load.h: a cold
// disk, a launcher or another rank is no load on the pilot's timings).
double pilot_slowdown() { return dist::slowest(planning_slowdown()); }

double expected_write_seconds(const Scene& scene, const PassConfig& config, double slow = 1.0) {
    const Camera& camera = scene.camera;
    const double layers = exr_layer_count(scene, config);
    const double pixels = static_cast<double>(camera.width) * camera.height;
    return slow * (0.05 + 3e-7 * pixels * layers * (config.output.png ? 1.2 : 0.4));
}

double launcher_seconds();

// What the command has spent so far, start-up included (`t0`: the start of
// run_render); across ranks the slowest rank's, so that every rank plans
// and refuses with one figure.
double seconds_spent(std::chrono::steady_clock::time_point t0) {
    return dist::slowest(std::max({process_seconds(), launcher_seconds(),
                                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}));
}

// A time limit that the outputs' writing, with every pixel's first camera
// sample, would overrun cannot be kept: refused before anything is
// rendered or written (exit status 2). The deadline cuts a sample pass
// between tiles only once every pixel has a sample (each half's, with the
// noise estimate). A 3840 x 3840 render at --time-limit 20 otherwise took
// 46 s: a shooting round and one sample pass, whatever the limit, then
// 21 s of writes. The pass is estimated from the camera pilot's grid,
// timed before any cache exists (the planner's pilot times it again: a
// few milliseconds on the shipped scenes).
void check_time_limit_covers_writes(const RenderOptions& o, const Scene& scene,
                                    const PassConfig& config, double spent) {
    if (!(o.time_limit > 0.0)) return;
    const Camera& camera = scene.camera;
    const double slow = dist::slowest(slowdown());
    const double write = expected_write_seconds(scene, config, slow);
    char text[800];
    // What start-up and loading the scene took counts too: on a loaded
    // machine a 2 s limit found 1.2 s of it spent here, and the first
    // sample and the writes took the render to 3.8 s.
    char spent_text[160] = "";
    if (spent >= 0.05) {
        std::snprintf(spent_text, sizeof spent_text, ", after the %.3g s that starting and loading the scene took",
                      spent);
    }
    if (spent + write >= o.time_limit) {
        std::snprintf(text, sizeof text,
                      "%s s cannot be kept at %dx%d: writing the EXR%s of its %d layers is expected "
                      "to take about %.3g s by itself%s; give a longer limit, a lower resolution "
                      "(--scale) or fewer outputs (output.png = false, output.layers)",
                      toml_double(o.time_limit).c_str(), camera.width, camera.height,
                      config.output.png ? " and the PNG previews" : "",
                      exr_layer_count(scene, config), write, spent_text);
        throw CLI::ValidationError("--time-limit", text);
    }
    const int hardware = std::max(1, tbb::this_task_arena::max_concurrency());
    const int threads = o.threads > 0 ? std::min(o.threads, hardware) : hardware;
    const int passes = config.output.noise_estimate ? 2 : 1;
    // Across ranks each takes 1/N of the pixels' tiles; the slowest rank's
    // estimate, so that every rank refuses alike.
    // On a loaded machine, as many times longer as the main thread's work
    // takes for want of a core (pilot_slowdown, as the plan takes it).
    const double pass = pilot_slowdown() * passes *
                        dist::slowest(estimate_sample_pass_seconds(scene, config.gather, o.seed, threads)) /
                        dist::size();
    // The estimate is from a sparse grid on one thread, scaled by the
    // threads: a margin for its own noise (a loaded machine) before a
    // limit is refused for it.
    if (spent + write + 0.75 * pass < o.time_limit) return;
    std::snprintf(text, sizeof text,
                  "%s s cannot be kept at %dx%d: every pixel's first camera sample%s is expected "
                  "to take about %.3g s on %d thread(s), and writing the EXR%s of its %d "
                  "layers about %.3g s%s; give a longer limit, a lower resolution (--scale) or "
                  "fewer outputs (output.png = false, output.layers)",
                  toml_double(o.time_limit).c_str(), camera.width, camera.height,
                  passes > 1 ? " (in each half of the noise estimate)" : "", pass, threads,
                  config.output.png ? " and the PNG previews" : "", exr_layer_count(scene, config), write,
                  spent_text);
    throw CLI::ValidationError("--time-limit", text);
}

// Seconds since this process started: its start time in /proc/self/stat
// (field 22, clock ticks since boot) against CLOCK_BOOTTIME; 0 where the
// system does not say. The dynamic loader and the libraries' own start-up
// run before main, and a time limit covers them too.
double process_seconds(const std::string& stat) {
    std::FILE* f = std::fopen(stat.c_str(), "r");
    if (!f) return 0.0;
    char buf[1024];
    const size_t n = std::fread(buf, 1, sizeof buf - 1, f);
    std::fclose(f);
    buf[n] = '\0';
    const char* p = std::strrchr(buf, ')');  // the command name may hold spaces
    if (!p) return 0.0;
    ++p;
    for (int field = 3; field <= 22 && *p; ++field) {
        while (*p == ' ') ++p;
        if (field == 22) break;
        while (*p && *p != ' ') ++p;
    }
    const double ticks = static_cast<double>(std::strtoull(p, nullptr, 10));
    const long hz = ::sysconf(_SC_CLK_TCK);
    timespec now{};
    if (hz <= 0 || ::clock_gettime(CLOCK_BOOTTIME, &now) != 0) return 0.0;
    const double seconds = static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec) -
                           ticks / static_cast<double>(hz);
    return seconds > 0.0 && seconds < 1e6 ? seconds : 0.0;
}

// Across ranks, seconds since this rank's parent started (on the machine
// mpirun runs on, mpirun itself): the launcher's start-up is the command's
// time too. 0 for one process, and when the parent started more than 5 s
// before this process (a shell that inherited MPI's variables, a
// persistent daemon: not a launch of this render).
double launcher_seconds() {
    if (!dist::active()) return 0.0;
    const double parent = process_seconds("/proc/" + std::to_string(::getppid()) + "/stat");
    return parent <= process_seconds() + 5.0 ? parent : 0.0;
}

std::string join_seeds(const std::vector<uint64_t>& seeds) {
    std::string out;
    for (const uint64_t s : seeds) out += (out.empty() ? "" : ",") + std::to_string(s);
    return out;
}


void report(const RenderResult& r, const Camera& camera, bool progressive, bool noise_estimate) {
    if (r.gather.nonfinite_samples > 0) {
        log_warning(std::to_string(r.gather.nonfinite_samples) +
                    " camera samples had a NaN or infinite value and were dropped");
    }
    if (r.interrupted) {
        // A build interrupted between progressive iterations cuts no pass short.
        const bool partial_pass = last_pass_partial(r, camera);
        log_warning("interrupted during " + r.interrupted_during + ": writing the " +
                    std::to_string(r.gather.passes) + " whole sample passes done so far" +
                    (partial_pass ? " (and a partial one)" : ""));
        if (noise_estimate && !r.noise) {
            log_warning("no noise estimate: the render holds its first half (seed " +
                        join_seeds(r.seeds) + ") only");
        }
    }
    if (progressive) {
        log_info("progressive: " + std::to_string(r.iterations) + " iterations, radius now " +
                 std::to_string(r.final_radius_scale) + " of the first");
    }
    if (r.noise) {
        log_info("noise: relative MSE between the halves " +
                 std::to_string(r.noise->halves_relmse) + ", of their average about " +
                 std::to_string(r.noise->estimated_relmse));
    }
}

PreviewOptions preview_options(const OutputConfig& output) {
    PreviewOptions p;
    p.png = output.png;
    p.exposure = std::exp2(output.exposure);
    for (const Diagnostic d : kDiagnostics) {
        if (d != Diagnostic::Albedo && d != Diagnostic::Normal) p.self_scaled.insert(diagnostic_name(d));
    }
    p.self_scaled.insert("noise");
    p.all_self_scaled = output.auto_exposure;
    // Albedo and normal previews show their values as they are.
    p.unscaled = {diagnostic_name(Diagnostic::Albedo), diagnostic_name(Diagnostic::Normal)};
    return p;
}

// The target error and the per-round log: one line per balanced round
// (its estimate, and its error against the reference when there is one).
void set_round_reports(const RenderOptions& o, const std::optional<RoundReference>& reference,
                       RenderControl& control, std::vector<std::pair<double, double>>& measured) {
    if (!o.target_error.empty()) {
        const TargetError t = *parse_target_error(o.target_error);
        control.target_error = t.value;
        control.target_caustic_layer = t.caustic_layer;
    }
    control.round_done = [&o, &reference, &measured](const RoundRecord& rec, const Film& film) {
        char line[256];
        std::snprintf(line, sizeof line, "round %d%s: %.2f s, %d spp, %.3g M photon paths",
                      rec.round, rec.continued ? " (last caches)" : "", rec.seconds, rec.passes,
                      static_cast<double>(rec.total_photon_paths) / 1e6);
        std::string text = line;
        if (rec.estimated) {
            std::snprintf(line, sizeof line,
                          ", estimated relMSE %.4g (caustic %.3g of which bias %.3g and camera noise "
                          "%.3g, path traced %.3g)",
                          rec.estimated_relmse, rec.estimated_caustic, rec.estimated_bias,
                          rec.estimated_camera, rec.estimated_remainder);
            text += line;
        }
        if (reference) {
            const CompareDomain& all = reference->domain;
            const double e = compare_layers(film.combined_layer(), reference->combined, all).relmse;
            double ec = -1.0;
            if (reference->caustic) {
                const LayeredImage img = film.to_image();
                if (const ImageLayer* c = img.find("caustic")) ec = compare_layers(*c, *reference->caustic, all).relmse;
            }
            measured.emplace_back(e, ec);
            std::snprintf(line, sizeof line, ", measured %.4g", e);
            text += line;
            if (ec >= 0.0) {
                std::snprintf(line, sizeof line, " (caustic layer %.4g)", ec);
                text += line;
            }
        }
        if (!o.quiet) log_info(text);
    };
}

// Returns the exit status: 0, or InterruptSignals::kExitStatus after an
// interrupt (with what the render had written, or nothing when it had no
// sample yet).
int run_render(const RenderOptions& o) {
    if (o.quiet) set_log_level(LogLevel::Warning);
    const auto t0 = std::chrono::steady_clock::now();
    const PassConfig config = o.config.resolve();
    if (!o.target_error.empty() && !config.shoot.photons_auto) {
        throw InputError("command line", 0, "--target-error",
                         "needs shoot.photons = \"auto\" (the render in balanced rounds "
                         "estimates its own error); the configuration sets shoot.photons = " +
                             std::to_string(config.shoot.photons));
    }
    // A time limit that loading or planning alone overruns is refused when
    // too little of it is left, not after (a 1.2 M-triangle glTF took 7.7 s
    // to load under --time-limit 3). One process only: across ranks a rank
    // that ended alone would leave the others in a collective.
    std::optional<TimeLimitWatchdog> watchdog;
    if (o.time_limit > 0.0 && !dist::active()) {
        watchdog.emplace(t0, o.time_limit - seconds_spent(t0), toml_double(o.time_limit));
        watchdog->set_phase("while loading the scene");
    }
    // A refusal thrown here disarms the watchdog where it is thrown, not
    // once the scene (possibly gigabytes) has been freed on the way out:
    // the watchdog's message would replace the more exact one.
    const auto disarming = [&watchdog](auto&& step) -> decltype(auto) {
        try {
            return step();
        } catch (...) {
            if (watchdog) watchdog->disarm();
            throw;
        }
    };
    Scene scene = disarming([&] { return load_scene(o.config.scene); });
    scene.camera.scale_resolution(o.scale);
    disarming([&] {
        check_buffers_fit(o, scene, config);
        if (o.time_limit > 0.0) check_time_limit_covers_writes(o, scene, config, seconds_spent(t0));
    });
    if (watchdog) {
        // Rounds begun later than the writes allow cannot end in time.
        const double spent = seconds_spent(t0);
        const double write = expected_write_seconds(scene, config, slowdown());
        watchdog->tighten(o.time_limit - spent - write);
        watchdog->set_phase("while planning the render");
    }
    disarming([&] { check_receivers(scene, config); });  // a receiver named is in the scene, before the folder
    const double load_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log_info("loaded " + scene.summary() + " in " + std::to_string(load_seconds) + " s");
    std::optional<RoundReference> reference;
    if (!o.reference.empty()) {
        reference = disarming([&] { return load_round_reference(o.reference, scene.camera, o.mask_emitters); });
    }
    if (dist::root()) disarming([&] { prepare_output_folder(o.out_dir, scene.name); });

    std::optional<tbb::global_control> threads;
    if (o.threads > 0) {
        threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    }
    const int thread_count = static_cast<int>(
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));

    // Installed until the outputs are written: an interrupt during the
    // writes lets them finish (a second one ends the process, leaving only
    // a temporary, which the next render into the folder removes).
    // Across ranks a signal is not caught: each rank would stop at its own
    // point and leave the others waiting in a collective, so Ctrl-C (mpirun
    // passes SIGTERM on) ends every rank at once, writing nothing.
    std::optional<InterruptSignals> caught;
    if (!dist::active()) caught.emplace();
    static const std::atomic<bool> never{false};
    ProgressReporter progress(config.caustic.progressive ? "render" : "gather", o.quiet);
    RenderControl control;
    if (o.time_limit > 0.0) {
        // The limit covers the whole command: what loading took, and what
        // writing the files will take, are not the passes'.
        // Across ranks, the slowest rank's: every rank plans with one limit.
        const double spent = seconds_spent(t0);
        const double slow = dist::slowest(slowdown());
        control.time_limit_seconds = std::max(
            1e-3, o.time_limit - spent - expected_write_seconds(scene, config, slow) -
                      dist::slowest(dist::init_seconds()));
        // The plan takes the pilot's timings as long as the process's work
        // takes on a shared core (a time-shared core gives a pilot of
        // milliseconds whole).
        control.slowdown = pilot_slowdown();
        if (control.slowdown > 1.0) {
            char text[200];
            std::snprintf(text, sizeof text,
                          "a loaded machine: the process waits for a core, its work taking about %.2g times "
                          "its CPU time; the plan takes the pilot's timings that many times longer",
                          control.slowdown);
            log_info(text);
        }
    }
    control.interrupt = caught ? caught->flag() : &never;
    const char* unit = config.caustic.progressive ? "iteration " : "pass ";
    // The shooting pass's own progress, closed when the gathering's begins.
    ProgressReporter shooting("shoot", o.quiet);
    bool shooting_open = false;
    double shooting_elapsed = 0.0;
    std::string shooting_detail;
    const auto close_shooting = [&] {
        if (shooting_open) shooting.finish(shooting_elapsed, shooting_detail);
        shooting_open = false;
    };
    control.shoot_progress = [&](uint64_t done, uint64_t planned, double elapsed, double frac) {
        shooting_open = true;
        shooting_elapsed = elapsed;
        shooting_detail = std::to_string(done) + " photon paths";
        shooting.update(frac, elapsed,
                        std::to_string(done) + (planned > 0 && o.time_limit <= 0.0
                                                    ? "/" + std::to_string(planned)
                                                    : std::string()) +
                            " paths");
    };
    control.progress = [&](int done, int planned, double elapsed, double frac) {
        close_shooting();
        progress.update(frac, elapsed,
                        unit + std::to_string(done) +
                            (planned > 0 ? "/" + std::to_string(planned) : std::string()));
    };
    control.plan_line = [](const std::string& line) { log_info("plan: " + line); };
    control.rounds_begin = [&watchdog] {
        if (watchdog) watchdog->disarm();
    };
    std::vector<std::pair<double, double>> measured;  // per round: relMSE, caustic layer's (-1: none)
    set_round_reports(o, reference, control, measured);
    const RenderResult r = disarming([&] { return render_scene(scene, config, o.seed, control); });
    close_shooting();
    if (r.interrupted && r.gather.samples == 0) {
        log_warning(std::string(caught->signal_name()) + " during " + r.interrupted_during +
                    ", before any camera sample: nothing written (earlier files in " +
                    o.out_dir + " are left as they were)");
        return InterruptSignals::kExitStatus;
    }
    const double rays_per_second = r.gather.seconds > 0.0 ? r.gather.rays / r.gather.seconds : 0.0;
    std::string done = std::to_string(r.gather.passes) + " spp";
    if (r.gather.cut) done += " and part of one more, cut at the deadline";
    progress.finish(r.gather.seconds,
                    done + ", " + std::to_string(static_cast<uint64_t>(rays_per_second)) + " rays/s");
    const PassConfig& rendered = r.config;  // the plan's choices laid in
    report(r, scene.camera, rendered.caustic.progressive, rendered.output.noise_estimate);
    if (!dist::root()) return 0;  // rank 0 writes the outputs

    nlohmann::json stats = render_stats({o.config.scene, o.seed, o.time_limit, load_seconds, thread_count}, scene,
                                        rendered, r, measured);
    stats["total_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    LayeredImage image = r.film.to_image();
    if (r.noise) image.layers.push_back({"noise", r.noise->half_difference});
    std::map<std::string, std::string> attributes = {
        {"caustica:config", rendered.to_toml()},
        {"caustica:config_source", rendered.source},
        {"caustica:scene", o.config.scene},
        {"caustica:seeds", join_seeds(r.seeds)},
        {"caustica:version", caustica_version_line()},
        // The estimator the "caustic" layer is made by (compare's
        // --layer caustic_<estimator> finds it there).
        {"caustica:caustic_estimator",
         rendered.caustic.receivers.empty() ? std::string(estimator_name(rendered.caustic.estimator)) : "mixed"},
        {"caustica:spp", std::to_string(r.gather.passes)},
        {"caustica:photons", std::to_string(r.shoot.paths_emitted)},
        {"caustica:render_seconds", std::to_string(stats["total_seconds"].get<double>())}};
    if (r.interrupted) attributes["caustica:interrupted"] = r.interrupted_during;
    const RenderOutputs out = write_render_outputs(o.out_dir, scene.name, image, stats, attributes,
                                                   preview_options(rendered.output));
    log_info("wrote " + out.exr + ", " + std::to_string(out.pngs.size()) + " previews, " +
             out.stats);
    return caught && caught->interrupted() ? InterruptSignals::kExitStatus : 0;
}

}  // namespace

void add_render_command(CLI::App& app) {
    auto o = std::make_shared<RenderOptions>();
    CLI::App* cmd = app.add_subcommand(
        "render",
        "Render a scene: writes OUT/NAME.exr (combined R,G,B and its alpha A, plus one\n"
        "<layer>.R/G/B per partial solution: emission, direct, indirect, caustic, and\n"
        "caustic_<estimator> for each estimator in caustic.compare, and the diagnostic and\n"
        "compositing layers of output.layers, one channel each for depth (Z) and the scalars),\n"
        "OUT/NAME.<layer>.png previews and OUT/NAME.stats.json. NAME is the scene's folder\n"
        "for scene.toml, else the file's stem. The pass configuration is passes.toml beside\n"
        "the scene (or --passes), then each --preset, then each --set; 'caustica config'\n"
        "prints it resolved. Ctrl-C or SIGTERM stops the render, writes what it has and\n"
        "exits with status 130 (nothing is written before the first camera sample); a\n"
        "second one ends it at once. A failed write (a full disk) keeps the earlier files\n"
        "and exits with status 1. Under mpirun (a build with Open MPI), 'mpirun -np N\n"
        "caustica render ...' is one render on N ranks, the single process's image bit for\n"
        "bit for a fixed amount of work; under --time-limit or --target-error the ranks\n"
        "plan and run their rounds alike, by the slowest rank's clock. Ctrl-C ends every\n"
        "rank at once, writing nothing (docs/scaling.md).");
    cmd->add_option("scene", o->config.scene, "scene file: scene.toml, a pbrt-v4 .pbrt (docs/pbrt.md) or a glTF 2.0 .gltf / .glb (docs/gltf.md)")
        ->required()
        ->check(cli::regular_file("scene file"));
    add_config_options(cmd, o->config);
    cmd->add_option("--out", o->out_dir, "output folder (created if missing)")
        ->capture_default_str()
        ->check(CLI::Validator([](std::string& dir) { return dir.empty() ? std::string("an empty folder name") : std::string(); },
                               ""));
    cmd->add_option("--threads", o->threads, cli::kThreadsHelp)
        ->transform(cli::thread_count())->capture_default_str();
    cmd->add_option("--seed", o->seed,
                    "random seed, 0 to 2^63-1; the same seed gives the same image")
        ->transform(cli::seed_value())->capture_default_str();
    cmd->add_option("--time-limit", o->time_limit,
                    "budget for the whole render, files written. With shoot.photons = \"auto\":\n"
                    "balanced rounds of photons and sample passes, sized by the measured error,\n"
                    "until SECONDS are spent; with a hand-set count the shooting pass stops at\n"
                    "half the budget, then sample passes until SECONDS are spent, the last one\n"
                    "cut between tiles at the deadline once every pixel has a sample\n"
                    "(overrides gather.spp; with caustic.progressive, iterations, overriding\n"
                    "caustic.iterations); refused when the writes and every pixel's first\n"
                    "sample would overrun it; at most 1e6 s (11.6 days): longer is taken for a\n"
                    "typing mistake")
        ->check(cli::time_limit())->type_name("SECONDS");
    cmd->add_option("--scale", o->scale,
                    "multiply the scene's resolution by S, keeping its framing (e.g. 0.25 for a\n"
                    "quick look); 0.001 to 16")
        ->check(cli::number_in(1e-3, 16.0))
        ->capture_default_str();
    cmd->add_option("--target-error", o->target_error,
                    "stop when the render's own estimate of its relative MSE falls to E (the whole\n"
                    "image), or with caustic:E that of the caustic layer; --time-limit, if given,\n"
                    "stays a cap. Needs shoot.photons = \"auto\" (balanced rounds, docs/planner.md)")
        ->check(CLI::Validator(
            [](std::string& v) {
                return parse_target_error(v) ? std::string()
                                             : "--target-error: '" + v + "' is not E or caustic:E with E > 0";
            },
            "E|caustic:E"))
        ->type_name("E");
    CLI::Option* reference = cmd->add_option("--reference", o->reference,
                    "a reference EXR of the same size: after every balanced round the render logs\n"
                    "its relative MSE against it (and the caustic layer's, if the reference has\n"
                    "one), and stats.json records them per round")
        ->check(cli::regular_file("reference image"));
    cmd->add_option("--mask-emitters", o->mask_emitters,
                    "with --reference: leave out pixels whose reference luminance is above T (a\n"
                    "finite T >= 0), grown by 2 pixels, as caustica converge does")
        ->check(cli::number_in(0.0, 1e30))
        ->type_name("T")
        ->needs(reference);
    cmd->add_flag("--quiet", o->quiet, "only warnings and errors on stderr");
    cmd->callback([o] {
        const int status = run_render(*o);
        if (status != 0) throw ExitStatus{status};  // an interrupt, after writing
    });
}

}  // namespace caustica
