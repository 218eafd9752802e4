#include "apps/time_limit_watchdog.h"

#include <cstdio>
#include <cstdlib>

#include "core/io/scene_loader.h"

namespace caustica {

namespace {

TimeLimitWatchdog::Clock::time_point from_now(double seconds) {
    return TimeLimitWatchdog::Clock::now() + std::chrono::duration_cast<TimeLimitWatchdog::Clock::duration>(
                                                 std::chrono::duration<double>(seconds));
}

}  // namespace

TimeLimitWatchdog::TimeLimitWatchdog(Clock::time_point start, double seconds_left, std::string limit_text)
    : start_(start), deadline_(from_now(seconds_left)), limit_text_(std::move(limit_text)), thread_([this] { run(); }) {}

TimeLimitWatchdog::~TimeLimitWatchdog() {
    disarm();
    thread_.join();
}

void TimeLimitWatchdog::set_phase(const char* phase) { phase_.store(phase); }

void TimeLimitWatchdog::tighten(double seconds_left) {
    const Clock::time_point deadline = from_now(seconds_left);
    std::lock_guard lock(mutex_);
    if (deadline < deadline_) deadline_ = deadline;
    wake_.notify_all();
}

void TimeLimitWatchdog::disarm() {
    std::lock_guard lock(mutex_);
    armed_ = false;
    wake_.notify_all();
}

void TimeLimitWatchdog::run() {
    std::unique_lock lock(mutex_);
    while (armed_) {
        const Clock::time_point deadline = deadline_;
        if (wake_.wait_until(lock, deadline) == std::cv_status::timeout && armed_ && deadline == deadline_) break;
    }
    if (!armed_) return;
    // Nothing is written yet (the outputs come after the samples), so the
    // process ends here: the import or the pilot under way cannot be
    // stopped where it stands, and its result would come too late.
    const double spent = std::chrono::duration<double>(Clock::now() - start_).count();
    std::fprintf(stderr,
                 "caustica: error: command line: --time-limit: %s s cannot be kept: %.3g s have passed %s, before "
                 "any camera sample, and what is left cannot hold the samples and the writes; give a longer limit\n",
                 limit_text_.c_str(), spent, phase_.load());
    std::fflush(stderr);
    remove_import_temporaries();
    std::_Exit(2);
}

}  // namespace caustica
