// IES LM-63 photometric files (LM-63-1986, -1991, -1995, -2002; type C
// photometry), read into the profile of core/goniometric.h.
#pragma once

#include <string>

#include "core/goniometric.h"

namespace caustica {

// The largest candela value a luminaire may have, in its file or scaled:
// no luminaire comes near it (the brightest searchlights reach about 10^9
// cd); larger values, summed in float over a table, would overflow.
constexpr double kMaxIesCandela = 1e15;

// Parses an LM-63 file; throws InputError naming the file and line.
IesProfile load_ies(const std::string& path);
IesProfile parse_ies(const std::string& text, const std::string& file_name);

}  // namespace caustica
