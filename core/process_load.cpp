#include "core/process_load.h"

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>

namespace caustica {

double process_cpu_seconds() {
    rusage u{};
    if (::getrusage(RUSAGE_SELF, &u) != 0) return 0.0;
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double cpu_contention(double running_seconds, double waiting_seconds) {
    if (!(running_seconds >= 0.05) || !(waiting_seconds >= 0.0)) return 1.0;
    return std::clamp((running_seconds + waiting_seconds) / running_seconds, 1.0, 4.0);
}

double planning_slowdown(double contention) { return contention >= 1.25 ? contention : 1.0; }

double cpu_contention(const std::string& schedstat) {
    std::FILE* f = std::fopen(schedstat.c_str(), "r");
    if (!f) return 1.0;
    unsigned long long running = 0, waiting = 0;
    const int read = std::fscanf(f, "%llu %llu", &running, &waiting);
    std::fclose(f);
    if (read != 2) return 1.0;
    return cpu_contention(1e-9 * static_cast<double>(running), 1e-9 * static_cast<double>(waiting));
}

}  // namespace caustica
