// The render schedule (passes/render_schedule.h) with stand-in work: the
// rounds a policy plans, the sample indices running on across rounds, the
// progress unit, the stops for an interrupt (during a pass or a round's
// caches) and for a pass the deadline cut. The deadline's timing
// is covered by the renders' own tests.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <optional>
#include <thread>
#include <vector>

#include "passes/render_schedule.h"

namespace caustica {
namespace {

struct Recorder {
    std::vector<int> rounds, indices, progress;
    RoundWork work(std::atomic<bool>* stop_at_index = nullptr, int stop_index = -1) {
        RoundWork w;
        w.prepare = [this](const RoundPlan& r) {
            rounds.push_back(r.index);
            return true;
        };
        w.sample_pass = [this, stop_at_index, stop_index](int index, auto) {
            indices.push_back(index);
            if (stop_at_index && index == stop_index) *stop_at_index = true;
            GatherStats s;
            s.samples = 10;
            return s;
        };
        return w;
    }
    RenderControl control(const std::atomic<bool>* interrupt = nullptr) {
        RenderControl c;
        c.interrupt = interrupt;
        c.progress = [this](int done, int, double, double) { progress.push_back(done); };
        return c;
    }
};

TEST(RenderSchedule, RoundsOfPassesWithRunningSampleIndices) {
    Recorder rec;
    const Schedule schedule{repeated_rounds(3, 2), ProgressUnit::Rounds, 3, false, {}};
    const ScheduleResult r = run_schedule(schedule, rec.work(), rec.control());
    EXPECT_EQ(rec.rounds, (std::vector<int>{1, 2, 3}));
    EXPECT_EQ(rec.indices, (std::vector<int>{0, 1, 2, 3, 4, 5}));
    EXPECT_EQ(rec.progress, (std::vector<int>{1, 2, 3}));
    EXPECT_EQ(r.rounds, 3);
    EXPECT_EQ(r.gather.passes, 6);
    EXPECT_EQ(r.gather.samples, 60u);
    EXPECT_FALSE(r.interrupted);
}

TEST(RenderSchedule, ProgressByPassesInOneRound) {
    Recorder rec;
    const Schedule schedule{repeated_rounds(1, 4), ProgressUnit::Passes, 4, false, {}};
    run_schedule(schedule, rec.work(), rec.control());
    EXPECT_EQ(rec.progress, (std::vector<int>{1, 2, 3, 4}));
}

// Passes counted against their plan report the fraction of the whole
// render: the time before them (the shooting, in a round's caches) is not
// theirs, so the ETA it implies is the passes left at the rate of those
// done, not the whole elapsed time scaled.
TEST(RenderSchedule, TheEtaOfCountedPassesLeavesOutTheCaches) {
    RoundWork w;
    w.prepare = [](const RoundPlan&) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        return true;
    };
    w.sample_pass = [](int, auto) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return GatherStats{};
    };
    std::vector<double> eta, fraction;
    double first_elapsed = 0.0;
    RenderControl c;
    c.progress = [&](int done, int planned, double elapsed, double f) {
        EXPECT_EQ(planned, 4);
        if (done == 1) first_elapsed = elapsed;
        fraction.push_back(f);
        eta.push_back(f > 0.0 ? elapsed * (1.0 - f) / f : -1.0);
    };
    run_schedule(Schedule{repeated_rounds(1, 4), ProgressUnit::Passes, 4, false, {}}, w, c);
    ASSERT_EQ(eta.size(), 4u);
    EXPECT_GE(first_elapsed, 0.1);
    // Three passes of about 1 ms left, not three times the 100 ms before.
    EXPECT_GT(fraction[0], 0.25);
    EXPECT_LT(eta[0], 0.5 * first_elapsed);
    EXPECT_GT(eta[0], 0.0);
    EXPECT_EQ(fraction.back(), 1.0);
}

// An interrupt during a pass leaves it partial: its samples are kept, it is
// not a whole pass, and no later pass or round begins.
TEST(RenderSchedule, AnInterruptEndsTheRenderAtThePass) {
    Recorder rec;
    std::atomic<bool> stop{false};
    const Schedule schedule{repeated_rounds(3, 2), ProgressUnit::Passes, 6, false, {}};
    const ScheduleResult r = run_schedule(schedule, rec.work(&stop, 2), rec.control(&stop));
    EXPECT_EQ(rec.indices, (std::vector<int>{0, 1, 2}));
    EXPECT_EQ(rec.rounds, (std::vector<int>{1, 2}));
    EXPECT_EQ(r.gather.passes, 2);
    EXPECT_EQ(r.gather.samples, 30u);
    EXPECT_TRUE(r.interrupted);
    EXPECT_TRUE(r.gather.interrupted);
    EXPECT_EQ(rec.progress, (std::vector<int>{1, 2}));
}

// Under a time limit the first pass runs whole (every pixel's first sample)
// and each later one is given the deadline; a pass the deadline cut ends
// the render, its samples kept, not counted as a whole pass.
TEST(RenderSchedule, TheDeadlineCutsPassesAfterTheFirst) {
    Recorder rec;
    RoundWork work = rec.work();
    std::vector<bool> given;
    const auto before = std::chrono::steady_clock::now();
    std::optional<std::chrono::steady_clock::time_point> last;
    work.sample_pass = [&](int index, std::optional<PassCut> cut_at) {
        rec.indices.push_back(index);
        given.push_back(cut_at.has_value());
        if (cut_at) last = cut_at->at;
        GatherStats s;
        s.samples = index == 2 ? 4 : 10;
        s.cut = index == 2;
        return s;
    };
    RenderControl control = rec.control();
    control.time_limit_seconds = 1000.0;  // far: only the stand-in cuts
    const Schedule schedule{repeated_rounds(3, RoundPlan::kUntilDeadline), ProgressUnit::Passes, 0,
                            false, {}};
    const ScheduleResult r = run_schedule(schedule, work, control);
    EXPECT_EQ(rec.indices, (std::vector<int>{0, 1, 2}));
    EXPECT_EQ(given, (std::vector<bool>{false, true, true}));
    ASSERT_TRUE(last.has_value());
    const double ahead = std::chrono::duration<double>(*last - before).count();
    EXPECT_GE(ahead, 1000.0);
    EXPECT_LT(ahead, 1010.0);
    EXPECT_EQ(rec.rounds, (std::vector<int>{1}));
    EXPECT_EQ(r.gather.passes, 2);
    EXPECT_EQ(r.gather.samples, 24u);
    EXPECT_TRUE(r.gather.cut);
    EXPECT_FALSE(r.interrupted);
}

// The longest round finish so far (the error estimate, a reference's
// comparison: seconds on a large image) is kept back from the deadline a
// pass is cut at.
TEST(RenderSchedule, TheCutLeavesRoomForTheRoundsFinish) {
    Recorder rec;
    RoundWork work = rec.work();
    std::vector<std::optional<std::chrono::steady_clock::time_point>> cuts;
    work.sample_pass = [&](int index, std::optional<PassCut> cut_at) {
        rec.indices.push_back(index);
        cuts.push_back(cut_at ? std::optional(cut_at->at) : std::nullopt);
        GatherStats s;
        s.samples = 10;
        return s;
    };
    work.finish = [](const RoundPlan&) { std::this_thread::sleep_for(std::chrono::milliseconds(50)); };
    RenderControl control = rec.control();
    control.time_limit_seconds = 1000.0;
    const auto before = std::chrono::steady_clock::now();
    run_schedule(Schedule{repeated_rounds(2, 1), ProgressUnit::Rounds, 2, false, {}}, work, control);
    const auto after = std::chrono::steady_clock::now();
    ASSERT_EQ(cuts.size(), 2u);
    EXPECT_FALSE(cuts[0].has_value());
    ASSERT_TRUE(cuts[1].has_value());
    // The cut is the schedule's start (after `before`) plus the limit less
    // the first round's finish (at least 50 ms).
    EXPECT_LE(std::chrono::duration<double>(*cuts[1] - before).count(), 1000.0 - 0.05 +
              std::chrono::duration<double>(after - before).count() - 0.1);
    EXPECT_GT(std::chrono::duration<double>(*cuts[1] - before).count(), 990.0);
}

TEST(RenderSchedule, AnInterruptedCacheBuildEndsTheRenderBeforeItsPasses) {
    Recorder rec;
    RoundWork work = rec.work();
    work.prepare = [](const RoundPlan& r) { return r.index < 2; };
    const Schedule schedule{repeated_rounds(3, 2), ProgressUnit::Rounds, 3, false, {}};
    const ScheduleResult r = run_schedule(schedule, work, rec.control());
    EXPECT_EQ(rec.indices, (std::vector<int>{0, 1}));
    EXPECT_EQ(r.rounds, 1);
    EXPECT_TRUE(r.interrupted);
    EXPECT_FALSE(r.gather.interrupted);
}

}  // namespace
}  // namespace caustica
