// IES LM-63 photometric files (LM-63-1986, -1991, -1995, -2002; type C
// photometry), read into the profile of core/goniometric.h.
#pragma once

#include <string>

#include "core/goniometric.h"

namespace caustica {

// Parses an LM-63 file; throws InputError naming the file and line.
IesProfile load_ies(const std::string& path);
IesProfile parse_ies(const std::string& text, const std::string& file_name);

}  // namespace caustica
