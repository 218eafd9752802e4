#include "core/log.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "core/error.h"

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

std::string InputError::format(const std::string& file, int line, const std::string& key,
                               const std::string& message) {
    std::string out = file.empty() ? std::string("input") : file;
    if (line > 0) out.append(":").append(std::to_string(line));
    out.append(": ");
    if (!key.empty()) out.append(key).append(": ");
    out.append(message);
    return out;
}

void check_failed(const char* expr, const char* file, int line) {
    std::fprintf(stderr, "caustica: internal check failed: %s (%s:%d)\n", expr, file, line);
    std::abort();
}

}  // namespace caustica
