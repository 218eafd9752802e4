// The version of caustica and the git commit it was built from
// (cmake/version_info.cmake writes them at build time).
#pragma once

#include <string>

namespace caustica {

const char* caustica_version();  // "0.1.0"
const char* caustica_commit();   // "1a2b3c4d5e6f", "...-dirty", or "unknown"
// "caustica 0.1.0 (commit 1a2b3c4d5e6f)"
inline std::string caustica_version_line() {
    return std::string("caustica ") + caustica_version() + " (commit " + caustica_commit() + ")";
}

}  // namespace caustica
