#include "core/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

#include "core/distributed.h"

namespace caustica {

namespace {
std::atomic<LogLevel> g_level{LogLevel::Info};
std::mutex g_mutex;
}  // namespace

void set_log_level(LogLevel level) { g_level = level; }
LogLevel log_level() { return g_level; }

// Across ranks (core/distributed.h) rank 0 speaks for all: the others
// would repeat it.
void log_info(const std::string& message) {
    if (g_level < LogLevel::Info || dist::rank() > 0) return;
    std::lock_guard lock(g_mutex);
    std::fprintf(stderr, "caustica: %s\n", message.c_str());
}

void log_warning(const std::string& message) {
    if (dist::rank() > 0) return;
    std::lock_guard lock(g_mutex);
    std::fprintf(stderr, "caustica: warning: %s\n", message.c_str());
}

}  // namespace caustica
