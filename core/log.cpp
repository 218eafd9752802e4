#include "core/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace caustica {

namespace {
std::atomic<LogLevel> g_level{LogLevel::Info};
std::mutex g_mutex;
}  // namespace

void set_log_level(LogLevel level) { g_level = level; }
LogLevel log_level() { return g_level; }

void log_info(const std::string& message) {
    if (g_level < LogLevel::Info) return;
    std::lock_guard lock(g_mutex);
    std::fprintf(stderr, "caustica: %s\n", message.c_str());
}

void log_warning(const std::string& message) {
    std::lock_guard lock(g_mutex);
    std::fprintf(stderr, "caustica: warning: %s\n", message.c_str());
}

}  // namespace caustica
