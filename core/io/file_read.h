// Reading input files with bounds: only regular files (never a FIFO, a
// device or a directory, also behind a symlink), and never more bytes than
// the file had when it was opened or than the caller's limit. Every loader of
// user files goes through here, so no input can block a render or grow
// without bound.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace caustica {

// Text inputs (scene files, pass configurations, IES files, CSV baselines)
// are small; 64 MiB leaves room for any real one.
inline constexpr uint64_t kMaxTextInputBytes = uint64_t(64) << 20;

// The machine's physical memory in bytes (0 when the system does not say):
// inputs that declare their own size (meshes, images) are refused up front
// when they could not fit in it.
uint64_t physical_memory_bytes();

// What one such input may take: half the physical memory (16 GiB when the
// system does not say), shared by the ranks of a render across processes
// on this machine (core/distributed.h), or what set_input_memory_budget set.
uint64_t input_memory_budget();
// Sets input_memory_budget's value for this process (0: back to half the
// physical memory): the fuzz targets hold it under the fuzzer's own limit.
void set_input_memory_budget(uint64_t bytes);

// A path's extension in lower case, with its dot (".exr"); "" without one.
std::string lowercase_extension(const std::string& path);

// Throws InputError(path, 0, "", ...) unless `path` names an existing regular
// file (after following symlinks); `what` says what the file is for in the
// message ("scene file", "IES file").
void require_regular_file(const std::string& path, const std::string& what);

// The whole file, after require_regular_file, refusing files larger than
// `max_bytes` (naming both sizes) and failing cleanly when the file changes
// size while it is read.
std::string read_input_file(const std::string& path, const std::string& what,
                            uint64_t max_bytes = kMaxTextInputBytes);

}  // namespace caustica
