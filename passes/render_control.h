// The render control: a render's time limit, interrupt flag and progress
// report, which the render schedule (passes/render_schedule.h) reads.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

namespace caustica {

class Film;

// What a render in balanced rounds (passes/balanced_rounds.h) reports after
// each round.
struct RoundRecord {
    int round = 0;                 // 1-based
    bool continued = false;        // with the last round's caches
    double seconds = 0.0;          // since the render began, at the round's end
    uint64_t photon_paths = 0;     // the round's own
    uint64_t total_photon_paths = 0;
    int passes = 0;                // sample passes so far
    double photon_share = 0.0;     // the share of the time the round aimed at (0: none yet)
    int adaptive_k = 0;            // its illumination maps' photons per footprint (0: none)
    double photon_seconds = 0.0;   // its shooting pass and cache builds (0: continued)
    bool estimated = false;        // the estimate below exists (two rounds or more)
    double estimated_relmse = 0.0;
    double estimated_caustic = 0.0;    // its caustic part (noise and bias)
    double estimated_bias = 0.0;       // the caustic's bias, of estimated_caustic
    double estimated_camera = 0.0;     // the caustic's camera noise (falls with samples), of it
    double estimated_remainder = 0.0;  // its path-traced part
    double estimated_caustic_layer = 0.0;  // the caustic layer's own relMSE
};

// How long to run and how to report, set by the command line.
struct RenderControl {
    double time_limit_seconds = 0.0;  // > 0: the budget of every phase, caches included
    // How many times slower than its own CPU time the process has run (1:
    // an idle machine); under a time limit the plan takes the pilot's
    // timings this many times longer (plan_scene).
    double slowdown = 1.0;
    const std::atomic<bool>* interrupt = nullptr;
    // Called after each sample pass (each iteration when progressive) with
    // (passes or iterations done, planned ones or 0 when time-limited,
    // seconds since the render began, fraction of the whole render done in
    // [0, 1]: of the time limit, or of the time the planned passes will
    // have taken at the rate of those done).
    std::function<void(int, int, double, double)> progress;
    // Called during the shooting pass of the first round, a few times a
    // second, with (paths traced, paths planned, seconds since the render
    // began, fraction done in [0, 1]).
    std::function<void(uint64_t, uint64_t, double, double)> shoot_progress;
    // Called once the render's rounds begin (after the plan and its check
    // of the time left): from then on its own deadlines keep the limit.
    std::function<void()> rounds_begin;
    // Called with each line of the plan when the planner decided a key.
    std::function<void(const std::string&)> plan_line;
    // > 0: a render in balanced rounds stops when its error estimate falls
    // below this relative MSE (of the whole image, or of the caustic layer),
    // the time limit (if any) still a cap.
    double target_error = 0.0;
    bool target_caustic_layer = false;
    // Called after each balanced round with its record and the film.
    std::function<void(const RoundRecord&, const Film&)> round_done;
};

}  // namespace caustica
