// The render control: a render's time limit, sample passes, interrupt flag
// and progress report, which the sample loops read.
#pragma once

#include <atomic>
#include <functional>

namespace caustica {

// How long to run and how to report, set by the command line.
struct RenderControl {
    double time_limit_seconds = 0.0;  // > 0: sample passes until the time is spent
    // The sample passes to render: indices first_pass, first_pass + 1, ...;
    // pass_count 0 means gather.spp (or, time-limited, until the time is spent).
    int first_pass = 0;
    int pass_count = 0;
    const std::atomic<bool>* interrupt = nullptr;
    // Called after each sample pass with (passes done, planned passes or 0
    // when time-limited, elapsed seconds, fraction done in [0, 1]).
    std::function<void(int, int, double, double)> progress;
};

}  // namespace caustica
