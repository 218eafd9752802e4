// gzip-compressed input (RFC 1952), decompressed in memory: the one file
// that reads through zlib in core/io. Used for meshes given as .ply.gz, as
// pbrt-v4 reads them.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace caustica {

// Whether `bytes` begin as a gzip file does (its two magic bytes).
bool is_gzip(std::string_view bytes);

// The decompressed contents of the gzip file `bytes` (one member or
// several, concatenated). Throws InputError(path, 0, "", ...) for a file that
// is not gzip, is corrupt or ends early, and before the output grows beyond
// `max_bytes` (naming the limit), so a small file that inflates without
// bound is refused.
std::string gunzip(const std::string& path, std::string_view bytes, uint64_t max_bytes);

}  // namespace caustica
