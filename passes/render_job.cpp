#include "passes/render_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

#include "core/distributed.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "core/math.h"
#include "core/rng.h"
#include "passes/balanced_rounds.h"
#include "passes/caustic_caches.h"
#include "passes/light_groups.h"
#include "passes/round_error.h"
#include "passes/render_schedule.h"
#include "passes/scene_pilot.h"

namespace caustica {

namespace {

bool interrupted(const RenderControl& control) {
    return control.interrupt && control.interrupt->load();
}

// The counters of one round's caches.
RenderCounters cache_counters(const CausticCaches& c) {
    RenderCounters r;
    r.shoot = c.shoot;
    r.index_seconds = c.index_seconds;
    r.photon_map_bytes = c.photon_map_bytes();
    r.illum_map_bytes = c.illum_map_bytes();
    if (c.illum_maps) {
        r.illum_stats = c.illum_maps->stats();
        r.illummap_seconds = c.illum_maps->stats().build_seconds;
    }
    // Motion blur: the first slice's maps stand for all; the builds' times add up.
    if (!c.time_slices.empty() && c.time_slices.front().illum_maps) {
        r.illum_stats = c.time_slices.front().illum_maps->stats();
        r.illummap_seconds = 0.0;
        for (const CausticCaches& s : c.time_slices) {
            if (s.illum_maps) r.illummap_seconds += s.illum_maps->stats().build_seconds;
        }
        r.illum_stats->build_seconds = r.illummap_seconds;
    }
    return r;
}

void log_caches(const CausticCaches& c) {
    if (c.shoot.paths_emitted > 0) {
        log_info("shoot: " + std::to_string(c.shoot.paths_emitted) + " paths, " +
                 std::to_string(c.shoot.photons_stored) + " photons stored in " +
                 std::to_string(c.shoot.seconds) + " s");
    }
    if (!c.time_slices.empty()) {
        // Motion blur: the first slice of the shutter's caches, for all.
        log_info("motion blur: " + std::to_string(c.time_slices.size()) +
                 " slices of the shutter, each with caches of its own; the first slice's:");
        log_caches(c.time_slices.front());
        return;
    }
    if (c.illum_maps && c.illum_maps->stats().charts > 0) log_info(c.illum_maps->summary());
    if (c.photon_map && c.photon_map->size() > 0) {
        log_info("photon map: " + std::to_string(c.photon_map->size()) + " photons, " +
                 std::to_string(c.photon_map->memory_bytes() / (1 << 20)) +
                 " MiB, kd-tree built in " + std::to_string(c.index_seconds) + " s");
    }
}

// Said before the shooting pass, which may take minutes, so that its start
// is visible (and an interrupt can be aimed at it).
void log_shooting_start(const Scene& scene, const PassConfig& config) {
    if (wants_photons(config) && scene.has_specular_shape()) {
        log_info("shoot: tracing " + std::to_string(config.shoot.photons) + " photon paths");
    }
}

// The caches, or nullopt (r marked interrupted) when an interrupt stopped
// the shooting pass or a build.
std::optional<CausticCaches> build_caches(RenderResult& r, const Scene& scene,
                                          const PassConfig& config, uint64_t seed, bool first,
                                          const CacheControl& control) {
    try {
        if (first) log_shooting_start(scene, config);
        return build_caustic_caches(scene, config, seed, first, control);
    } catch (const Interrupted& e) {
        r.interrupted = true;
        r.interrupted_during = e.during();
        return std::nullopt;
    }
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
    c.illummap.refine_texels(s);
    return c;
}

// The schedule of a render: one round of gather.spp sample passes (or
// passes until the deadline), or, progressive, caustic.iterations rounds
// (or rounds until the deadline) of caustic.iteration_spp passes.
Schedule schedule_of(const PassConfig& config, bool timed) {
    Schedule s;
    if (config.caustic.progressive) {
        const CausticConfig& cc = config.caustic;
        s.next = repeated_rounds(timed ? 0 : cc.iterations, cc.iteration_spp);
        s.unit = ProgressUnit::Rounds;
        s.planned = cc.iterations;
    } else {
        s.next = repeated_rounds(1, timed ? RoundPlan::kUntilDeadline : config.gather.spp);
        s.planned = config.gather.spp;
    }
    return s;
}

// The rounds of one render, plain or progressive, as the render schedule
// runs them: each round's caches and gathering pass, and what the result
// records of them.
class RoundRenderer {
public:
    RoundRenderer(RenderResult& r, const Scene& scene, const PassConfig& config, uint64_t seed,
                  const RenderControl& control, const RenderPlan* plan)
        : r_(r), scene_(scene), config_(config), seed_(seed), control_(control), plan_(plan),
          start_(std::chrono::steady_clock::now()) {
        if (balanced()) {
            tracker_.emplace(r.film.width(), r.film.height());
            if (r.film.total_samples() == 0) {
                r.film.track_remainder_max();
                r.film.track_caustic_squares();
            }
        }
    }

    RoundWork work() {
        RoundWork w;
        w.prepare = [this](const RoundPlan& round) { return prepare(round); };
        w.sample_pass = [this](int index, std::optional<PassCut> cut_at) {
            return sample_pass(index, cut_at);
        };
        w.finish = [this](const RoundPlan& round) { finish(round); };
        return w;
    }

    // The schedule of the render: balanced rounds when the plan says so,
    // else schedule_of(config).
    Schedule schedule() {
        if (!balanced()) return schedule_of(config_, control_.time_limit_seconds > 0.0);
        Schedule s;
        s.next = [this](const ScheduleState& state) { return next_balanced(state); };
        s.policy_keeps_deadline = true;
        s.fraction = [this](double elapsed) { return fraction_done(elapsed); };
        return s;
    }

private:
    bool balanced() const { return plan_ && plan_->rounds; }

    // Of the time limit, or, with a target error alone, of the way from the
    // first estimate down to the target on a log scale (the error falls
    // about as 1 / time, so this is about the fraction of the time too).
    double fraction_done(double elapsed) const {
        const double limit = control_.time_limit_seconds;
        double f = limit > 0.0 ? elapsed / limit : 0.0;
        const double target = control_.target_error;
        if (target > 0.0 && first_estimate_ > target && estimate_.valid) {
            const double e = control_.target_caustic_layer ? estimate_.caustic_layer_relmse : estimate_.relmse;
            f = std::max(f, std::log(first_estimate_ / std::max(e, 1e-300)) / std::log(first_estimate_ / target));
        }
        return f;
    }
    bool progressive() const { return config_.caustic.progressive; }
    double since_start() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    }

    // Round i's caches and gathering pass. Progressive: a fresh shooting
    // pass (its own seed) and maps at the radius factor s = r_i / r_1.
    bool prepare(const RoundPlan& round) {
        round_samples_ = 0;
        if (round.reuse_caches && gather_) return true;
        const double t0 = since_start();
        const int i = round.index;
        gather_.reset();
        caches_.reset();  // the last round's maps go before the next are built
        const float s = progressive() ? static_cast<float>(round_radius_scale(i)) : 1.0f;
        PassConfig round_config = progressive() ? iteration_config(config_, s) : config_;
        if (round.photons > 0) {
            round_config.shoot.photons = round.photons;
            // The adaptive splat radius, sqrt(k / (pi rho)), shrinks as
            // sqrt(1 / N) by itself: a round of more photons than the first
            // gathers k N / N_1 of them, so that its radius is the one the
            // photons traced so far give it (s), not less.
            if (first_photons_ > 0.0) {
                round_config.illummap.adaptive_k =
                    round_adaptive_k(config_.illummap.adaptive_k,
                                     static_cast<double>(round.photons), first_photons_);
            }
        }
        last_adaptive_k_ = config_.caustic.selects(CausticEstimator::IllumMap)
                               ? round_config.illummap.adaptive_k
                               : 0;
        const uint64_t round_seed =
            progressive() ? hash_values(seed_, static_cast<uint64_t>(i)) : seed_;
        caches_ = build_caches(r_, scene_, round_config, round_seed, i == 1, cache_control(i));
        if (!caches_) return false;
        if (i == 1) log_caches(*caches_);
        const ShootStats& shot = caches_->shoot;
        if (shot.paths_emitted < shot.paths_planned && shot.paths_emitted > 0 &&
            !(plan_ && plan_->decided.photons)) {
            log_warning("the time limit stopped the shooting pass after " +
                        std::to_string(shot.paths_emitted) + " of the " +
                        std::to_string(shot.paths_planned) + " photon paths set (shoot.photons)");
        }
        r_.accumulate(cache_counters(*caches_));
        CausticSetup setup = caches_->setup;
        if (progressive()) set_radii(setup, i, s);
        gather_.emplace(scene_, config_.gather, setup, seed_, config_.output.layers);
        r_.final_radius_scale = s;
        const double photons = static_cast<double>(shot.paths_emitted);
        if (i == 1) first_photons_ = photons;
        photons_before_ += photons;
        last_photons_ = photons;
        // Across ranks the slowest rank's times size the next round on
        // every rank (passes/render_schedule.cpp).
        last_photon_seconds_ = dist::slowest(since_start() - t0);
        photon_seconds_ += last_photon_seconds_;
        return true;
    }

    // r_i / r_1 of round i: progressive_radius_scale at the round's place
    // in the photon paths traced, 1 + (paths before it) / (the first
    // round's), which is i when the rounds are equal.
    double round_radius_scale(int i) const {
        if (!balanced() || i == 1 || !(first_photons_ > 0.0)) {
            return progressive_radius_scale(i, config_.caustic.alpha);
        }
        return progressive_radius_scale(1.0 + photons_before_ / first_photons_, config_.caustic.alpha);
    }

    GatherStats sample_pass(int index, std::optional<PassCut> cut_at) {
        const double t0 = since_start();
        GatherStats g = gather_->render_pass(r_.film, index, control_.interrupt, cut_at);
        round_samples_ += g.samples;
        last_pass_seconds_ = dist::slowest(since_start() - t0);
        gather_seconds_ += last_pass_seconds_;
        ++passes_done_;
        return g;
    }

    // Round i's shooting: the plan's lights; under a time limit, a
    // deadline: the limit itself for balanced rounds (each sized to the
    // time left), in the first round of a plain render kExplicitShootShare
    // of it (the time limit is kept whatever the count); and its progress.
    CacheControl cache_control(int i) const {
        constexpr double kExplicitShootShare = 0.5;
        CacheControl c;
        c.interrupt = control_.interrupt;
        // The lights by caustic flux go with the photon count the plan chose.
        if (plan_ && plan_->decided.photons) c.light_weights = plan_->light_weights;
        const double limit = control_.time_limit_seconds;
        if (limit > 0.0 && (!progressive() || balanced())) {
            const double share = balanced() ? 1.0 : kExplicitShootShare;
            c.shoot_deadline = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                            std::chrono::duration<double>(share * limit));
        }
        if (i == 1 && control_.shoot_progress) {
            // The fraction as the gathering pass reports it: of the time
            // limit (one ETA for the whole render), else of the paths.
            const auto start = start_;
            const auto report = control_.shoot_progress;
            c.shoot_progress = [start, report, limit](uint64_t done, uint64_t planned, double) {
                const double elapsed =
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                const double frac = limit > 0.0   ? elapsed / limit
                                    : planned > 0 ? static_cast<double>(done) / planned
                                                  : 1.0;
                report(done, planned, elapsed, std::min(frac, 1.0));
            };
        }
        return c;
    }

    // Progressive photon mapping's fixed radii, from the first round's
    // (or the configured initial) radii scaled by s.
    void set_radii(CausticSetup& setup, int i, float s) {
        const CausticConfig& cc = config_.caustic;
        if (i == 1 && cc.initial_radius <= 0.0f) return;  // k nearest, measured in round 1
        if (i == 1) radii_.start(r_.film, cc, config_.photonmap.max_radius);
        pixel_radius_ = radii_.scaled(s);
        setup.pixel_radius = &pixel_radius_;
        setup.deep_radius = radii_.deep * s;
    }

    void finish(const RoundPlan& round) {
        if (progressive() && round.index == 1 && config_.caustic.initial_radius <= 0.0f) {
            if (dist::active()) {
                // Every rank's radii from the whole image.
                Film whole = r_.film;
                whole.sum_across_ranks();
                radii_.start(whole, config_.caustic, config_.photonmap.max_radius);
            } else {
                radii_.start(r_.film, config_.caustic, config_.photonmap.max_radius);
            }
        }
        if (!tracker_) return;
        // A round the deadline cut before its first tile has no samples to
        // measure: it is not a round of the estimate.
        uint64_t samples = round_samples_;
        dist::allreduce_sum(&samples, 1);
        if (samples == 0) return;
        // Across ranks the estimate is the whole image's on every rank, so
        // that each sizes the next round alike.
        std::optional<Film> whole;
        if (dist::active()) {
            whole.emplace(r_.film);
            whole->sum_across_ranks();
        }
        const Film& film = whole ? *whole : r_.film;
        // A round without photons has no caustic: any weight will do.
        tracker_->add_round(film, std::max(last_photons_, 1.0), round.reuse_caches,
                            progressive() ? r_.final_radius_scale : 1.0);
        const ErrorEstimate e = tracker_->estimate(film);
        RoundRecord rec;
        rec.round = round.index;
        rec.continued = round.reuse_caches;
        rec.seconds = since_start();
        rec.photon_paths = round.reuse_caches ? 0 : static_cast<uint64_t>(last_photons_);
        rec.total_photon_paths = static_cast<uint64_t>(photons_before_);
        rec.passes = passes_done_;
        rec.photon_share = last_share_;
        rec.adaptive_k = round.reuse_caches ? 0 : last_adaptive_k_;
        rec.photon_seconds = round.reuse_caches ? 0.0 : last_photon_seconds_;
        rec.estimated = e.valid;
        rec.estimated_relmse = e.relmse;
        rec.estimated_caustic = e.caustic;
        rec.estimated_remainder = e.remainder;
        rec.estimated_caustic_layer = e.caustic_layer_relmse;
        rec.estimated_bias = e.caustic_bias;
        rec.estimated_camera = e.caustic_camera;
        estimate_ = e;
        if (e.valid && first_estimate_ == 0.0) {
            first_estimate_ = control_.target_caustic_layer ? e.caustic_layer_relmse : e.relmse;
        }
        r_.rounds.push_back(rec);
        if (control_.round_done) control_.round_done(rec, film);
    }

    // The next balanced round (passes/balanced_rounds.h); the first as the
    // plan sized it.
    std::optional<RoundPlan> next_balanced(const ScheduleState& state) {
        if (state.rounds == 0) {
            return RoundPlan{1, 0, std::max(1, plan_->first_passes), plan_->photons, false};
        }
        BalanceInputs in;
        in.time_limit = control_.time_limit_seconds;
        in.elapsed = state.elapsed;
        in.target_error = control_.target_error;
        in.target_caustic_layer = control_.target_caustic_layer;
        in.estimate = estimate_;
        in.rounds = state.rounds;
        in.photon_seconds = photon_seconds_;
        in.gather_seconds = gather_seconds_;
        in.last_photon_seconds = last_photon_seconds_;
        in.last_photons = last_photons_;
        in.last_pass_seconds = last_pass_seconds_;
        in.max_photons = static_cast<double>(ShootingConfig::kMaxPhotons);
        in.fixed_photons = config_.caustic.needs(CausticCache::PhotonMap);
        // Towards a target no round has fewer photons than the first. The
        // small rounds near the target had 16384, and the illumination
        // maps' adaptive k (prepare) fell to 1 in them; with k kept
        // instead, such rounds filled the estimate's 8 stored rounds and
        // their caches' noise kept it wandering about the target
        // (crystal-spot: 26 rounds of one pass, its estimate 1.0 to 1.4
        // times the target).
        if (control_.target_error > 0.0) in.min_photons = first_photons_;
        in.alpha = config_.caustic.alpha;
        in.last_share = last_share_;
        const RoundChoice c = next_balanced_round(in);
        last_share_ = c.photon_share;
        if (c.kind == RoundChoice::Stop) {
            r_.stopped_because = c.why;
            return std::nullopt;
        }
        RoundPlan p{state.rounds + 1, state.next_pass, c.passes, c.photons,
                    c.kind == RoundChoice::Continue};
        if (c.passes < 0) p.passes = RoundPlan::kUntilDeadline;
        return p;
    }

    RenderResult& r_;
    const Scene& scene_;
    const PassConfig& config_;
    const uint64_t seed_;
    const RenderControl& control_;
    const RenderPlan* plan_;  // null: nothing planned
    std::chrono::steady_clock::time_point start_;
    std::optional<CausticCaches> caches_;
    std::optional<GatheringPass> gather_;  // reads caches_ and pixel_radius_
    ProgressiveRadii radii_;
    std::vector<float> pixel_radius_;
    // Balanced rounds: what they measured.
    std::optional<RoundErrorTracker> tracker_;
    ErrorEstimate estimate_;
    double first_estimate_ = 0.0;  // the first valid estimate (of what the target measures)
    double first_photons_ = 0.0, photons_before_ = 0.0, last_photons_ = 0.0;
    double photon_seconds_ = 0.0, last_photon_seconds_ = 0.0;
    double gather_seconds_ = 0.0, last_pass_seconds_ = 0.0;
    double last_share_ = 0.0;
    int last_adaptive_k_ = 0;  // the last round's illumination maps' (0: none)
    int passes_done_ = 0;  // sample passes begun
    uint64_t round_samples_ = 0;  // camera samples of the round so far
};

// The film of a render with `config`: its diagnostic and comparison layers
// and its light groups.
Film film_for(const Scene& scene, const PassConfig& config) {
    EstimatorSet compared;
    for (const CausticEstimator e : kCausticEstimators) compared[e] = config.caustic.compares(e);
    return Film(scene.camera.width, scene.camera.height, config.output.layers, compared,
                resolve_light_groups(scene, config.output.light_groups).names);
}

RenderResult render_once(const Scene& scene, const PassConfig& config, uint64_t seed,
                         const RenderControl& control, const RenderPlan* plan) {
    RenderResult r(film_for(scene, config));
    r.seeds = {seed};
    RoundRenderer rounds(r, scene, config, seed, control, plan);
    ScheduleResult done = run_schedule(rounds.schedule(), rounds.work(), control);
    if (dist::active()) {
        // Across ranks: the whole image in every rank's film, and the
        // gathering pass's counts summed.
        r.film.sum_across_ranks();
        uint64_t counts[4] = {done.gather.samples, done.gather.rays, done.gather.shadow_rays,
                              done.gather.nonfinite_samples};
        dist::allreduce_sum(counts, 4);
        done.gather.samples = counts[0];
        done.gather.rays = counts[1];
        done.gather.shadow_rays = counts[2];
        done.gather.nonfinite_samples = counts[3];
    }
    RenderCounters gathered;
    gathered.gather = done.gather;
    gathered.iterations = done.rounds;
    r.accumulate(gathered);
    if (done.gather.interrupted && !r.interrupted) {
        r.interrupted = true;
        r.interrupted_during = "the gathering pass";
    }
    // Balanced rounds the deadline ended (a round's passes cut at it, or
    // no round begun after it) stop for the time limit: the schedule
    // asked for no other reason.
    if (plan && plan->rounds && r.stopped_because.empty() && !r.interrupted && control.time_limit_seconds > 0.0) {
        r.stopped_because = "the time limit";
    }
    return r;
}

// The two halves' combined images: relMSE between them (each against their
// average, (a - b)^2 / (m^2 + 0.01)) and |a - b| / 2 per channel. When the
// second half was cut short (`cut_short`), pixel p holds n_a and n_b
// samples: the merged pixel is the n-weighted mean, whose squared error
// (a - b)^2 n_a n_b / (n_a + n_b)^2 estimates (1/4 of the squared
// difference when n_a = n_b).
NoiseEstimate halves_noise(const Film& a, const Film& b, bool cut_short) {
    const ImageLayer la = a.combined_layer(), lb = b.combined_layer();
    NoiseEstimate noise;
    noise.half_difference.resize(la.rgb.size());
    double sum = 0.0, estimated = 0.0;
    const int w = a.width();
    for (size_t i = 0; i < la.rgb.size(); ++i) {
        const size_t pixel = i / 3;
        const int x = static_cast<int>(pixel % static_cast<size_t>(w));
        const int y = static_cast<int>(pixel / static_cast<size_t>(w));
        const double na = a.samples(x, y), nb = b.samples(x, y);
        const double d = static_cast<double>(la.rgb[i]) - lb.rgb[i];
        if (!cut_short || na == nb) {
            const double m = 0.5 * (static_cast<double>(la.rgb[i]) + lb.rgb[i]);
            const double e = relative_squared_error(d, m);
            sum += e;
            estimated += e / 4.0;
            noise.half_difference[i] = static_cast<float>(0.5 * std::abs(d));
            continue;
        }
        // A pixel one half never reached (0 samples) carries no estimate.
        const double share = na > 0.0 && nb > 0.0 ? na * nb / ((na + nb) * (na + nb)) : 0.0;
        const double m = (na * la.rgb[i] + nb * lb.rgb[i]) / std::max(1.0, na + nb);
        const double e = relative_squared_error(d, m);
        sum += e;
        estimated += e * share;
        noise.half_difference[i] = static_cast<float>(std::sqrt(share) * std::abs(d));
    }
    const double count = static_cast<double>(la.rgb.size());
    noise.halves_relmse = la.rgb.empty() ? 0.0 : sum / count;
    noise.estimated_relmse = la.rgb.empty() ? 0.0 : estimated / count;
    return noise;
}

RenderResult render_halves(const Scene& scene, const PassConfig& config, uint64_t seed,
                           const RenderControl& control, const RenderPlan* plan) {
    PassConfig half = config;
    half.gather.spp = (config.gather.spp + 1) / 2;
    half.caustic.iterations = (config.caustic.iterations + 1) / 2;
    RenderControl half_control = control;
    half_control.time_limit_seconds = control.time_limit_seconds / 2.0;
    // Each half shoots and gathers on its own: its log lines follow these.
    log_info("noise estimate: the first half (seed " + std::to_string(seed) + ")");
    RenderResult a = render_once(scene, half, seed, half_control, plan);
    if (interrupted(control)) {
        // No second half: the result is the first half alone, without a
        // noise estimate.
        if (!a.interrupted) {
            a.interrupted = true;
            a.interrupted_during = "the first half of the noise estimate";
        }
        return a;
    }
    log_info("noise estimate: the second half (seed " + std::to_string(seed + 1) + ")");
    RenderResult b = render_once(scene, half, seed + 1, half_control, plan);
    if (b.interrupted && b.gather.samples == 0) {
        // Interrupted before the second half took a sample.
        a.interrupted = true;
        a.interrupted_during = b.interrupted_during;
        // Its caches' counters (the time they took) count; its iterations
        // and passes, which took no sample, do not.
        RenderCounters caches = b;
        caches.gather = GatherStats{};
        caches.iterations = 0;
        a.accumulate(caches);
        return a;
    }
    // The deadline may have cut either half's last pass: pixels then hold
    // unequal counts too.
    NoiseEstimate noise = halves_noise(a.film, b.film, b.interrupted || a.gather.cut || b.gather.cut);
    noise.half_samples[0] = a.film.total_samples();
    noise.half_samples[1] = b.film.total_samples();
    a.film.merge(b.film);
    a.accumulate(b);
    a.noise = std::move(noise);
    a.seeds.push_back(seed + 1);
    if (b.interrupted) {
        a.interrupted = true;
        a.interrupted_during = b.interrupted_during + " (second half of the noise estimate)";
    }
    return a;
}

}  // namespace

void RenderCounters::accumulate(const RenderCounters& later) {
    gather.accumulate(later.gather);
    shoot.seconds += later.shoot.seconds;
    shoot.paths_emitted += later.shoot.paths_emitted;
    shoot.photons_stored += later.shoot.photons_stored;
    shoot.paths_specular += later.shoot.paths_specular;
    shoot.rays += later.shoot.rays;
    index_seconds += later.index_seconds;
    illummap_seconds += later.illummap_seconds;
    photon_map_bytes = std::max(photon_map_bytes, later.photon_map_bytes);
    illum_map_bytes = std::max(illum_map_bytes, later.illum_map_bytes);
    if (later.illum_stats) illum_stats = later.illum_stats;
    iterations += later.iterations;
}

// r_i^2 / r_1^2 = prod_{j=1}^{i-1} (j + alpha) / (j + 1)
//              = Gamma(i + alpha) / (Gamma(1 + alpha) Gamma(i + 1)).
// k N / N_1, but never below a quarter of k (a radius at most twice the
// one the paths so far give): at k N / N_1 alone a round of 2 % of the
// first's paths gathered 2 photons per footprint, noise that the film,
// which weighs the rounds' caustics by their samples, let through (the
// tumbler's caustic layer at --time-limit 15 doubled its error once its
// texels were fine enough not to hide it). A floor of k itself blurred the
// small rounds of crystal-spot's sharp lines instead (docs/planner.md).
int round_adaptive_k(int k, double round_paths, double first_paths) {
    double n = k;
    if (first_paths > 0.0) n = std::max(k * round_paths / first_paths, std::ceil(k / 4.0));
    return static_cast<int>(std::clamp(std::round(n), 1.0, double(IllumMapConfig::kMaxAdaptiveK)));
}

double progressive_radius_scale(double iteration, double alpha) {
    const double i = iteration;
    return std::exp(0.5 * (std::lgamma(i + alpha) - std::lgamma(1.0 + alpha) - std::lgamma(i + 1.0)));
}

int written_layer_count(const PassConfig& config, size_t light_groups) {
    int layers = 1 + kCombinedClassCount + 2 * static_cast<int>(light_groups);
    for (const CausticEstimator e : kCausticEstimators) layers += config.caustic.compares(e) ? 1 : 0;
    for (const Diagnostic d : kDiagnostics) layers += config.output.layers.has(d) ? 1 : 0;
    return layers;
}

uint64_t render_buffer_bytes(int width, int height, const PassConfig& config, size_t light_groups) {
    const uint64_t pixels = uint64_t(std::max(width, 0)) * uint64_t(std::max(height, 0));
    const DiagnosticSet& d = config.output.layers;
    // Film: per pixel a sample count, an RGB double sum per path class, the
    // radius sum and count, and the diagnostics' sums.
    uint64_t film = 4 + kPathClassCount * 24 + 8 + 4 + 4;  // ... and the hit count (alpha)
    film += 2 * 24 * uint64_t(light_groups);  // each group's share and caustic
    if (d.has(Diagnostic::Albedo)) film += 24;
    if (d.has(Diagnostic::IllumTexels)) film += 24;
    if (d.has(Diagnostic::Variance)) film += 24;
    if (d.has(Diagnostic::PhotonDensity)) film += 8;
    if (d.has(Diagnostic::Normal)) film += 24;
    if (d.has(Diagnostic::Depth)) film += 8;
    // Written layers, 3 floats each, and one more layer's worth for a
    // preview's percentile copy; the alpha, one float.
    const uint64_t layers = static_cast<uint64_t>(written_layer_count(config, light_groups)) + 1;
    uint64_t per_pixel = film + layers * 12 + 4;
    if (config.caustic.progressive) per_pixel += 8;  // the per-pixel radii
    // Across ranks, a summed copy of the film where the whole image is
    // read: each balanced round's error, the first progressive round's radii.
    if (dist::active()) per_pixel += film;
    if (config.output.noise_estimate) {
        // Two films at once, then both halves' images and the noise layer.
        per_pixel += film + 2 * (1 + kCombinedClassCount) * 12 + 2 * 12;
    }
    return pixels * per_pixel;
}

namespace {

// The pilot and the plan of a render whose configuration leaves keys
// "auto"; each row said through control.plan_line.
RenderPlan plan_render(const Scene& scene, const PassConfig& config, uint64_t seed,
                       const RenderControl& control, const PlanFreedom& free) {
    RenderPlan plan =
        plan_scene(scene, config, seed, control.time_limit_seconds, free, control.target_error, control.slowdown);
    if (control.plan_line) {
        for (const PlanRow& row : plan.rows) {
            control.plan_line(row.subject + ": " + row.choice + " (" + row.reason + ")");
        }
    }
    return plan;
}

// The least a render can do once planned, every pixel's first sample
// (each half's, with the noise estimate) and, when it shoots, the fewest
// photon paths a round takes, must fit the time left (writes already
// set aside), with the margin for the pilot's own noise that the check
// before loading allows (apps/cmd_render.cpp): otherwise the limit cannot
// be kept, and the render is refused before it writes anything. On a
// loaded core a 2 s limit left 0.3 s after loading and the pilot, and the
// render took 3.8 s.
void check_time_left(const RenderPlan& plan, const PassConfig& config, double left) {
    const double passes = config.output.noise_estimate ? 2.0 : 1.0;
    const double least = passes * plan.pass_seconds + plan.least_shoot_seconds();
    if (0.75 * least <= left) return;
    char text[480];
    std::snprintf(text, sizeof text,
                  "cannot be kept: after starting, loading the scene and planning, %.3g s are left for "
                  "the passes, and every pixel's first camera sample%s is expected to take about %.3g s "
                  "and the fewest photons a round shoots %.3g s; give a longer limit or a lower "
                  "resolution (--scale)",
                  std::max(left, 0.0), passes > 1 ? " (in each half of the noise estimate)" : "",
                  passes * plan.pass_seconds, plan.least_shoot_seconds());
    throw InputError("command line", 0, "--time-limit", text);
}

}  // namespace

RenderResult render_scene(const Scene& scene, const PassConfig& config, uint64_t seed,
                          const RenderControl& control) {
    const auto start = std::chrono::steady_clock::now();
    // Across ranks one seed: each rank's share of the paths and tiles is the
    // single render's only with the same one (a rank given another rendered
    // an image that was neither seed's).
    if (dist::active() && !dist::same_on_all(seed)) {
        throw std::runtime_error("the ranks were given different seeds (--seed): every rank renders with the same one");
    }
    // A receiver named in [illummap] or [caustic] receivers that the scene
    // lacks fails now, not after the shooting pass.
    check_receivers(scene, config);
    const PlanFreedom free = plan_freedom(config, control.time_limit_seconds);
    std::optional<RenderPlan> plan;
    PassConfig rendered = config;
    RenderControl rest = control;
    if (free.any()) {
        plan = plan_render(scene, config, seed, control, free);
        for (const std::string& w : plan->warnings) log_warning(w);
        rendered = plan->apply(config);
        if (control.time_limit_seconds > 0.0) {
            // The pilot's time is the budget's too (across ranks the slowest's).
            const double left = control.time_limit_seconds -
                                dist::slowest(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
            check_time_left(*plan, config, left);
            rest.time_limit_seconds = std::max(1e-3, left);
        }
    }
    // Spectral or RGB transport, "auto" resolved for the scene: both passes
    // alike, since the caches then hold XYZ (core/spectral.h).
    const bool spectral = config.render.spectral_for(scene.has_dispersion());
    rendered.render.spectral = rendered.gather.spectral = rendered.shoot.spectral = spectral;
    rendered.render.spectral_auto = false;
    if (spectral) {
        log_info(std::string("spectral transport (") +
                 (config.render.spectral_auto ? "a dielectric of the scene disperses" : "render.spectral = true") +
                 "): three wavelengths per camera and photon path");
    }
    // Across ranks every rank planned alone, from the same scene and seed
    // and, under a time limit, the slowest rank's timings (plan_scene), so
    // the configurations are the same; checked, since the image would not be.
    if (dist::active() && !dist::same_on_all(std::hash<std::string>{}(rendered.to_toml()))) {
        throw std::runtime_error("the ranks' configurations differ (their passes files or --set, or the plans "
                                 "they made); give every rank the same, and the keys the plan chose (caustica "
                                 "plan lists them) in passes.toml or with --set");
    }
    const RenderPlan* p = plan ? &*plan : nullptr;
    if (control.rounds_begin) control.rounds_begin();
    RenderResult r = rendered.output.noise_estimate ? render_halves(scene, rendered, seed, rest, p)
                                                    : render_once(scene, rendered, seed, rest, p);
    r.plan = std::move(plan);
    r.config = rendered;
    return r;
}

}  // namespace caustica
