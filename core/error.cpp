#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace caustica {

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
