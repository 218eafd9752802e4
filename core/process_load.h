// How much of a core the process gets: what a loaded machine does to the
// time its work takes, apart from waiting for the disk or for other
// processes (a launcher, other ranks).
#pragma once

#include <string>

namespace caustica {

// CPU seconds (user + system, every thread) the process has used so far; 0
// where the system does not say.
double process_cpu_seconds();

// How many times longer than its time on a CPU the main thread has taken
// for want of one: (time running + time runnable but waiting for a CPU) /
// time running, from the scheduler's own account (/proc/self/schedstat,
// nanoseconds), in [1, 4]. 1 where the system keeps no such account, or
// where the thread has run too little (under 50 ms) for the ratio to mean
// anything. Time blocked on a read or in a sleep is not counted: a cold
// disk is not a loaded core.
double cpu_contention(const std::string& schedstat = "/proc/self/schedstat");

// The same from the two figures, in seconds.
double cpu_contention(double running_seconds, double waiting_seconds);

// The factor a plan under a time limit takes the pilot's timings by
// (passes/scene_pilot.h, scale_pilot_timings): the contention from 1.25 up,
// else 1, so that an idle machine (about 1.0) plans as it always has.
double planning_slowdown(double contention);
inline double planning_slowdown() { return planning_slowdown(cpu_contention()); }

}  // namespace caustica
