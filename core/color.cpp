#include "core/color.h"

#include <cstdio>

namespace caustica {

std::string Color::to_string() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "[%g, %g, %g]", r, g, b);
    return buf;
}

}  // namespace caustica
