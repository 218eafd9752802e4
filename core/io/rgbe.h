// Radiance RGBE images (.hdr, .pic: Ward, "Real Pixels", Graphics Gems II),
// the usual format of HDR environment maps, read without the image module
// (core/io/image_module.h), whose libraries take a third of a second to
// load: a render with an HDR sky now starts as fast as any other.
//
// Read here: the "#?RADIANCE" or "#?RGBE" header with FORMAT=32-bit_rle_rgbe
// (or none), the standard orientation "-Y H +X W" (rows top to bottom),
// scanlines flat or in the adaptive run-length encoding of Radiance 2.0.
// EXPOSURE and other header lines are kept out of the pixel values, as the
// image module does. Another orientation or XYZE pixels are left to the
// image module (decode_rgbe returns nullopt).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace caustica {

struct RgbeImage {
    int width = 0, height = 0;
    std::vector<float> rgb;  // width * height * 3, rows top to bottom
};

// Whether `bytes` begin as a Radiance file does ("#?").
bool looks_like_rgbe(std::span<const unsigned char> bytes);

// Decodes a whole file's bytes. Throws InputError naming `path` for a
// malformed or truncated file, and for one whose pixels would need more
// than `max_bytes` of floats; nullopt for a variant read by the image module.
std::optional<RgbeImage> decode_rgbe(const std::string& path, std::span<const unsigned char> bytes,
                                     uint64_t max_bytes);

}  // namespace caustica
