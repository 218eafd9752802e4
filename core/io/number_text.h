// Numbers as text that reads back exactly: for printing resolved
// configurations (passes/pass_config.cpp) and the values of messages.
#pragma once

#include <string>

namespace caustica {

// The shortest text that reads back as the same float, always a TOML float
// ("256.0", not "256"), for printing resolved configurations.
std::string toml_float(float v);
std::string toml_double(double v);

}  // namespace caustica
