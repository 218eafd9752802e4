// The render control: a render's time limit, interrupt flag and progress
// report, which the render schedule (passes/render_schedule.h) reads.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

namespace caustica {

// How long to run and how to report, set by the command line.
struct RenderControl {
    double time_limit_seconds = 0.0;  // > 0: the budget of every phase, caches included
    const std::atomic<bool>* interrupt = nullptr;
    // Called after each sample pass (each iteration when progressive) with
    // (passes or iterations done, planned ones or 0 when time-limited,
    // seconds since the render began, fraction done in [0, 1]).
    std::function<void(int, int, double, double)> progress;
    // Called during the shooting pass of the first round, a few times a
    // second, with (paths traced, paths planned, seconds since the render
    // began, fraction done in [0, 1]).
    std::function<void(uint64_t, uint64_t, double, double)> shoot_progress;
    // Called with each line of the plan when the planner decided a key.
    std::function<void(const std::string&)> plan_line;
};

}  // namespace caustica
