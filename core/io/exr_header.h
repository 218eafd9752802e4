// A bounded check of an OpenEXR file's headers before OpenEXR reads it.
//
// OpenEXR 3.1 trusts what a header declares: a 764-byte file whose string
// attribute declared 1.6 GB made it allocate and clear 1.6 GB before it
// found the end of the file (found by fuzz_exr; OpenImageIO, which read
// EXRs before, did the same), and a data window of 2^31 lines makes it
// allocate a table of 2^31 chunk offsets; and OpenEXR reads the types it
// knows by their own layout whatever size the file declares, so that an
// attribute of the wrong size puts it out of step with the list (the next
// "attribute" read from the middle of this one declared a 1.9 GB string).
// This parser walks the attribute lists itself, touching only the bytes the
// file has, and refuses what a file of its size cannot hold or OpenEXR
// would misread: an attribute larger than the rest of the file, a known
// type's value not exactly its declared size (a fixed-size type, a channel
// list up to its terminating null), a preview or a string vector whose inner sizes exceed their
// attribute, a channel of no pixel type or subsampled (a fuzzed ySampling
// of -1179647 made OpenEXR allocate 1.8 GB; caustica reads no subsampled
// channel anyway), more chunks than the file has room for offsets of, a
// missing or empty data window, and pixels that could not fit in the input
// memory budget (file_read.h).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace caustica {

// What one part declares.
struct ExrPartDeclared {
    int64_t width = 0, height = 0;  // the data window's
    int channels = 0;
    bool deep = false;
};

// Reads `n` bytes at `offset` into `out` (fewer only at the end of the file).
using ExrByteSource = std::function<size_t(uint64_t offset, size_t n, char* out)>;

// The parts of the file of `file_size` bytes that `read` gives; throws
// InputError(path, 0, "", what is wrong) on anything above.
std::vector<ExrPartDeclared> check_exr_headers(const std::string& path, uint64_t file_size, const ExrByteSource& read);

}  // namespace caustica
