// The time limit's last guard: a render given --time-limit that has not
// begun its camera samples when too little of the limit is left for them
// and its writes (a scene that takes longer to load, or a pilot that takes
// longer to plan, than the limit allows) is refused then, within the
// limit, instead of when loading or planning ends. The checks before and
// after the plan (cmd_render.cpp, passes/render_job.cpp) refuse what they
// can foresee; this one catches what they cannot, since a file's import
// or a pilot cannot be cut short where it stands.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace caustica {

class TimeLimitWatchdog {
public:
    using Clock = std::chrono::steady_clock;
    // Refuses `seconds_left` from now (exit status 2, the message naming
    // --time-limit and `limit_text`, the limit as given, and the time since
    // `start`) unless disarmed.
    TimeLimitWatchdog(Clock::time_point start, double seconds_left, std::string limit_text);
    ~TimeLimitWatchdog();  // disarms
    TimeLimitWatchdog(const TimeLimitWatchdog&) = delete;
    TimeLimitWatchdog& operator=(const TimeLimitWatchdog&) = delete;

    // What the render is doing, for the message ("while loading the scene").
    void set_phase(const char* phase);
    // An earlier deadline, `seconds_left` from now (once the writes' time is known).
    void tighten(double seconds_left);
    // The camera samples begin: the render's own deadlines keep the limit now.
    void disarm();

private:
    void run();
    const Clock::time_point start_;
    Clock::time_point deadline_;
    const std::string limit_text_;
    std::atomic<const char*> phase_{"while starting"};
    std::mutex mutex_;
    std::condition_variable wake_;
    bool armed_ = true;
    std::thread thread_;
};

}  // namespace caustica
