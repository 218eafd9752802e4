// The render schedule: the one loop that every render runs (plain,
// progressive, each half of a noise estimate, and so every `caustica
// render` and `caustica converge` render). A render is a sequence of rounds;
// a round builds (or grows) the light caches, then renders sample passes
// into the film. A policy says what the next round is, from what the
// schedule has measured so far; the schedule owns the clock: the deadline
// (the time limit covers every phase, caches included), the stop rule, the
// interrupt checks, the progress reports and the summed counters.
//
// The stop rule, wherever the schedule may stop (after a sample pass of a
// round that runs until the deadline, and between rounds): stop when one
// more unit (that pass, that round, timed as the last one) would end
// farther past the limit than stopping now ends before it,
//
//   elapsed + last / 2 + finish >= limit,
//
// `finish` the longest round finish so far. Once every pixel has a sample,
// the deadline (less that finish) also cuts a pass between tiles
// (PassCut), and the render ends there; the first pass always runs whole:
// a render never ends empty for lack of time.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>

#include "passes/gathering_pass.h"
#include "passes/render_control.h"

namespace caustica {

// One round: its caches, then `passes` sample passes with the sample indices
// first_pass, first_pass + 1, ... (kUntilDeadline: until the stop rule says
// stop; only under a time limit).
struct RoundPlan {
    static constexpr int kUntilDeadline = -1;
    int index = 1;  // 1-based
    int first_pass = 0;
    int passes = 0;
    uint64_t photons = 0;       // > 0: the round's photon paths (else the configuration's)
    bool reuse_caches = false;  // the last round's caches, more sample passes with them
};

// What the schedule has measured when it asks for the next round.
struct ScheduleState {
    double time_limit = 0.0;  // seconds; 0: none
    double elapsed = 0.0;     // since the render began
    int rounds = 0;           // rounds begun
    int passes = 0;           // whole sample passes done, over all rounds
    int next_pass = 0;        // the sample index after the last pass rendered
    double last_round_seconds = 0.0;  // caches and sample passes
    double last_pass_seconds = 0.0;
};

// Chooses the next round, or nullopt to end the render.
using RoundPolicy = std::function<std::optional<RoundPlan>(const ScheduleState&)>;

// `rounds` rounds (0: until the deadline) of `passes` sample passes each
// (RoundPlan::kUntilDeadline: until the deadline), the sample indices
// running on from round to round.
RoundPolicy repeated_rounds(int rounds, int passes);

// What the progress callback counts: sample passes, or rounds.
enum class ProgressUnit { Passes, Rounds };

struct Schedule {
    RoundPolicy next;
    ProgressUnit unit = ProgressUnit::Passes;
    int planned = 0;  // units the plan holds, for the progress report; 0: until the deadline
    // The policy keeps the deadline between rounds itself (it sizes each
    // round to the time left): the stop rule then applies after every pass
    // inside the rounds (a pass slower than the policy measured before
    // still ends the render at the limit), not between them.
    bool policy_keeps_deadline = false;
    // The fraction done for the progress report, from the seconds elapsed,
    // when the policy knows better than the time limit or the units planned
    // (a render to a target error); empty: those.
    std::function<double(double)> fraction;
};

// The work of a round, supplied by the render mode (passes/render_job.cpp).
struct RoundWork {
    // Builds or grows the caches of a round; false when an interrupt
    // stopped it (the render mode notes where). Empty: nothing to build.
    std::function<bool(const RoundPlan&)> prepare;
    // Renders sample pass `index` into the film and returns its counters
    // (GatheringPass::render_pass); under a time limit, once a whole pass
    // exists, no tile of it begins after cut_at->at (PassCut).
    std::function<GatherStats(int index, std::optional<PassCut> cut_at)>
        sample_pass;
    // After the round's sample passes (also when an interrupt cut them).
    std::function<void(const RoundPlan&)> finish;
};

struct ScheduleResult {
    GatherStats gather;   // summed over every sample pass; interrupted: seen at a sample pass
    int rounds = 0;       // rounds whose caches were built (reuse_caches rounds not counted)
    bool interrupted = false;  // in a round's caches (prepare) or at a sample pass
};

// Runs rounds as `schedule` chooses them until it says stop, the deadline
// (control.time_limit_seconds from now) passes or control.interrupt is set.
ScheduleResult run_schedule(const Schedule& schedule, const RoundWork& work,
                            const RenderControl& control);

}  // namespace caustica
