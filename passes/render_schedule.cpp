#include "passes/render_schedule.h"

#include <algorithm>
#include <chrono>

#include "core/distributed.h"

namespace caustica {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

// The schedule's clock, counters and stop decisions for one run. Across
// ranks (core/distributed.h) every figure a decision reads is the slowest
// rank's, and a pass the deadline cut on any rank is cut on all, so that
// every rank runs the same rounds and passes, and each collective has all
// of them.
class Scheduler {
public:
    Scheduler(const Schedule& schedule, const RoundWork& work, const RenderControl& control)
        : schedule_(schedule), work_(work), control_(control), start_(Clock::now()) {
        state_.time_limit = std::max(0.0, control.time_limit_seconds);
    }

    ScheduleResult run() {
        while (const std::optional<RoundPlan> round = schedule_.next(measured())) {
            const auto round_start = Clock::now();
            ++state_.rounds;
            if (work_.prepare && !work_.prepare(*round)) {
                result_.interrupted = true;
                break;
            }
            if (!round->reuse_caches) ++result_.rounds;
            const bool go_on = run_passes(*round);
            if (work_.finish) {
                const auto finish_start = Clock::now();
                work_.finish(*round);
                // A round's finish (the error estimate, a reference's
                // comparison) grows with the image: a 3840 x 3840 round's
                // took 4 s. The longest so far is kept back from the passes.
                finish_reserve_ =
                    std::max(finish_reserve_, dist::slowest(seconds_between(finish_start, Clock::now())));
            }
            state_.last_round_seconds = dist::slowest(seconds_between(round_start, Clock::now()));
            round_seconds_ += state_.last_round_seconds;
            if (!go_on || stop_for_interrupt()) break;
            report(ProgressUnit::Rounds, state_.rounds);
            if (!schedule_.policy_keeps_deadline && past_deadline(state_.last_round_seconds)) break;
        }
        result_.gather.passes = state_.passes;
        return result_;
    }

private:
    bool timed() const { return state_.time_limit > 0.0; }
    bool interrupt_set() const { return control_.interrupt && control_.interrupt->load(); }

    const ScheduleState& measured() {
        state_.elapsed = dist::slowest(seconds_between(start_, Clock::now()));
        return state_;
    }

    // The stop rule for a unit of work that took `last` seconds (then the
    // round's finish).
    bool past_deadline(double last) {
        return timed() && measured().elapsed + 0.5 * last + finish_reserve_ >= state_.time_limit;
    }

    bool stop_for_interrupt() {
        if (!interrupt_set()) return false;
        result_.interrupted = true;
        result_.gather.interrupted = true;
        return true;
    }

    void report(ProgressUnit unit, int done) {
        if (unit != schedule_.unit || !control_.progress) return;
        const double elapsed = seconds_between(start_, Clock::now());  // this rank's: a report only
        const int planned = timed() ? 0 : schedule_.planned;
        // Units counted against their plan: the fraction of the whole
        // render, the rest being the units left at the rate of those done,
        // so that the report's ETA is theirs (the pilot and the shooting
        // before them are not).
        const double spent = unit == ProgressUnit::Passes ? pass_seconds_ : round_seconds_;
        const double left = done > 0 ? spent / done * std::max(0, planned - done) : 0.0;
        const double fraction = schedule_.fraction ? std::clamp(schedule_.fraction(elapsed), 0.0, 1.0)
                                : timed() ? std::min(1.0, elapsed / state_.time_limit)
                                : planned > 0 ? (done >= planned ? 1.0 : elapsed / (elapsed + left))
                                              : 0.0;
        control_.progress(done, planned, elapsed, fraction);
    }

    // The round's sample passes; false when the render ends with them (an
    // interrupt).
    bool run_passes(const RoundPlan& round) {
        const bool until_deadline = round.passes == RoundPlan::kUntilDeadline;
        for (int k = 0; until_deadline || k < round.passes; ++k) {
            if (stop_for_interrupt()) return false;
            const auto pass_start = Clock::now();
            // Once every pixel has a sample, the deadline may cut a pass
            // between tiles: a pass longer than the time a limit leaves (a
            // large image's) then ends at the limit, not half a pass past it.
            std::optional<PassCut> cut_at;
            if (timed() && state_.passes > 0) {
                const double at = std::max(0.0, state_.time_limit - finish_reserve_);
                cut_at = PassCut{start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(at)),
                                 // A pass a quarter slower than the last would reach it.
                                 measured().elapsed + 1.25 * state_.last_pass_seconds >= at};
            }
            GatherStats pass = work_.sample_pass(round.first_pass + k, cut_at);
            if (dist::active()) pass.cut = dist::any_rank(pass.cut);
            state_.last_pass_seconds = dist::slowest(seconds_between(pass_start, Clock::now()));
            pass_seconds_ += state_.last_pass_seconds;
            state_.next_pass = round.first_pass + k + 1;
            result_.gather.accumulate(pass);
            // An interrupt during the pass (or right after it) leaves it
            // partial: not counted as a whole pass; so does the deadline.
            if (stop_for_interrupt()) return false;
            if (pass.cut) return false;  // the render ends at the cut
            ++state_.passes;
            report(ProgressUnit::Passes, state_.passes);
            // A policy that keeps the deadline sized the round from what it
            // measured before; a pass slower than that still stops it here.
            if ((until_deadline || schedule_.policy_keeps_deadline) &&
                past_deadline(state_.last_pass_seconds)) {
                break;
            }
        }
        return true;
    }

    const Schedule& schedule_;
    const RoundWork& work_;
    const RenderControl& control_;
    const Clock::time_point start_;
    ScheduleState state_;
    ScheduleResult result_;
    double finish_reserve_ = 0.0;  // seconds: the longest round finish so far
    double pass_seconds_ = 0.0, round_seconds_ = 0.0;  // the time the passes and rounds took
};

}  // namespace

RoundPolicy repeated_rounds(int rounds, int passes) {
    return [rounds, passes](const ScheduleState& s) -> std::optional<RoundPlan> {
        if (rounds > 0 && s.rounds >= rounds) return std::nullopt;
        return RoundPlan{s.rounds + 1, s.next_pass, passes};
    };
}

ScheduleResult run_schedule(const Schedule& schedule, const RoundWork& work,
                            const RenderControl& control) {
    return Scheduler(schedule, work, control).run();
}

}  // namespace caustica
