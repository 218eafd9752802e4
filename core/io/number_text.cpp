#include "core/io/number_text.h"

#include <charconv>

namespace caustica {

namespace {

template <typename T>
std::string shortest_toml_float(T v) {
    char buf[40];
    const auto end = std::to_chars(buf, buf + sizeof buf, v).ptr;
    std::string s(buf, end);
    if (s.find_first_of(".en") == std::string::npos) s += ".0";
    return s;
}

}  // namespace

std::string toml_float(float v) { return shortest_toml_float(v); }
std::string toml_double(double v) { return shortest_toml_float(v); }

}  // namespace caustica
