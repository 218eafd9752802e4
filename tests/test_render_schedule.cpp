// The render schedule (passes/render_schedule.h) with stand-in work: the
// rounds a policy plans, the sample indices running on across rounds, the
// progress unit, and the stops for an interrupt (during a pass or a round's
// caches). No clock: the deadline is covered by the renders' own tests.
#include <gtest/gtest.h>

#include <atomic>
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
        w.sample_pass = [this, stop_at_index, stop_index](int index) {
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
