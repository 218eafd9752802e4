#include "core/io/rgbe.h"

#include <cmath>
#include <string_view>

#include "core/error.h"

namespace caustica {

namespace {

constexpr size_t kMaxHeaderBytes = size_t(1) << 16;
constexpr int kMaxSide = 1 << 24;

[[noreturn]] void malformed(const std::string& path, const std::string& what) {
    throw InputError(path, 0, "", "not a readable Radiance HDR image: " + what);
}

// A positive decimal integer of at most 9 digits at s[at], advancing `at`.
std::optional<int> read_side(std::string_view s, size_t& at) {
    const size_t start = at;
    int64_t v = 0;
    while (at < s.size() && s[at] >= '0' && s[at] <= '9' && at - start < 9) v = v * 10 + (s[at++] - '0');
    if (at == start || (at < s.size() && s[at] >= '0' && s[at] <= '9')) return std::nullopt;
    return static_cast<int>(v);
}

void to_float(const unsigned char* rgbe, float* out) {
    if (rgbe[3] == 0) {
        out[0] = out[1] = out[2] = 0.0f;
        return;
    }
    const float f = static_cast<float>(std::ldexp(1.0, int(rgbe[3]) - (128 + 8)));
    for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(rgbe[k]) * f;
}

}  // namespace

bool looks_like_rgbe(std::span<const unsigned char> bytes) {
    return bytes.size() >= 2 && bytes[0] == '#' && bytes[1] == '?';
}

std::optional<RgbeImage> decode_rgbe(const std::string& path, std::span<const unsigned char> bytes,
                                     uint64_t max_bytes) {
    if (!looks_like_rgbe(bytes)) malformed(path, "it does not begin with \"#?\"");
    const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    // The header: lines up to an empty one.
    size_t at = 0;
    bool first = true;
    for (;;) {
        const size_t end = text.find('\n', at);
        if (end == std::string_view::npos || end > kMaxHeaderBytes) {
            malformed(path, "its header has no end (an empty line) in its first 64 KiB");
        }
        const std::string_view line = text.substr(at, end - at);
        at = end + 1;
        if (first) {
            first = false;
            continue;  // "#?RADIANCE", "#?RGBE", or another program's name
        }
        if (line.empty()) break;
        if (line.starts_with("FORMAT=")) {
            const std::string_view format = line.substr(7);
            if (format == "32-bit_rle_xyze") return std::nullopt;  // XYZ pixels: the image module's
            if (format != "32-bit_rle_rgbe") malformed(path, "unknown FORMAT \"" + std::string(format.substr(0, 64)) + "\"");
        }
    }
    // The resolution line: "-Y H +X W" (rows from the top, left to right).
    const size_t end = text.find('\n', at);
    if (end == std::string_view::npos) malformed(path, "no resolution line after its header");
    const std::string_view res = text.substr(at, end - at);
    if (!res.starts_with("-Y ")) {
        if (res.starts_with("+Y ") || res.starts_with("-X ") || res.starts_with("+X ")) return std::nullopt;
        malformed(path, "its resolution line is not \"-Y HEIGHT +X WIDTH\"");
    }
    size_t p = 3;
    const std::optional<int> h = read_side(res, p);
    if (!h || !res.substr(p).starts_with(" ")) malformed(path, "its resolution line is not \"-Y HEIGHT +X WIDTH\"");
    ++p;
    if (res.substr(p).starts_with("-X ")) return std::nullopt;  // mirrored: the image module's
    if (!res.substr(p).starts_with("+X ")) malformed(path, "its resolution line is not \"-Y HEIGHT +X WIDTH\"");
    p += 3;
    const std::optional<int> w = read_side(res, p);
    if (!w || p != res.size()) malformed(path, "its resolution line is not \"-Y HEIGHT +X WIDTH\"");
    if (*w < 1 || *h < 1 || *w > kMaxSide || *h > kMaxSide) {
        malformed(path, "it declares an image of " + std::to_string(*w) + " x " + std::to_string(*h) + " pixels");
    }
    const uint64_t floats = uint64_t(*w) * uint64_t(*h) * 3;
    if (floats * sizeof(float) > max_bytes) {
        throw InputError(path, 0, "",
                         "the image's declared size (" + std::to_string(*w) + " x " + std::to_string(*h) +
                             ") needs " + std::to_string(floats * sizeof(float) >> 20) +
                             " MiB to read, more than an input may take (" + std::to_string(max_bytes >> 20) + " MiB)");
    }
    at = end + 1;
    // The fewest bytes the rows can take (runs of 127 in every plane, or
    // flat pixels where a row cannot be run-length encoded): a file that
    // declares more rows than it can hold is refused before its pixels
    // are allocated (a 30-byte file declaring 4096 x 4096 took 192 MB).
    const uint64_t wide = uint64_t(*w);
    const uint64_t least_row = wide >= 8 && wide <= 0x7fff ? 4 + 4 * 2 * ((wide + 126) / 127) : 4 * wide;
    if (uint64_t(bytes.size() - at) / least_row < uint64_t(*h)) {
        malformed(path, "its " + std::to_string(bytes.size() - at) + " bytes of pixels cannot hold " +
                            std::to_string(*h) + " rows of " + std::to_string(*w));
    }

    RgbeImage image;
    image.width = *w;
    image.height = *h;
    image.rgb.resize(floats);
    const size_t width = size_t(*w);
    std::vector<unsigned char> line(width * 4);  // one scanline's RGBE, pixel by pixel
    std::vector<unsigned char> planes(width * 4);
    const auto truncated = [&](int row) {
        malformed(path, "its pixels end at row " + std::to_string(row) + " of " + std::to_string(*h));
    };
    for (int row = 0; row < *h; ++row) {
        const bool rle = width >= 8 && width <= 0x7fff && at + 4 <= bytes.size() && bytes[at] == 2 &&
                         bytes[at + 1] == 2 && (bytes[at + 2] & 0x80) == 0;
        if (!rle) {
            if (bytes.size() - at < width * 4) truncated(row);
            std::copy(bytes.begin() + std::ptrdiff_t(at), bytes.begin() + std::ptrdiff_t(at + width * 4), line.begin());
            at += width * 4;
        } else {
            const size_t declared = (size_t(bytes[at + 2]) << 8) | bytes[at + 3];
            if (declared != width) {
                malformed(path, "row " + std::to_string(row) + " declares " + std::to_string(declared) +
                                    " pixels, the image " + std::to_string(width));
            }
            at += 4;
            // Four planes (R, G, B, E), each in runs and literal spans.
            for (size_t c = 0; c < 4; ++c) {
                unsigned char* plane = planes.data() + c * width;
                size_t filled = 0;
                while (filled < width) {
                    if (at >= bytes.size()) truncated(row);
                    const size_t count = bytes[at++];
                    if (count > 128) {
                        const size_t run = count - 128;
                        if (run > width - filled) malformed(path, "a run of row " + std::to_string(row) + " overflows it");
                        if (at >= bytes.size()) truncated(row);
                        std::fill(plane + filled, plane + filled + run, bytes[at++]);
                        filled += run;
                    } else {
                        if (count == 0 || count > width - filled) {
                            malformed(path, "a span of row " + std::to_string(row) + " is empty or overflows it");
                        }
                        if (bytes.size() - at < count) truncated(row);
                        std::copy(bytes.begin() + std::ptrdiff_t(at), bytes.begin() + std::ptrdiff_t(at + count),
                                  plane + filled);
                        at += count;
                        filled += count;
                    }
                }
            }
            for (size_t x = 0; x < width; ++x) {
                for (size_t c = 0; c < 4; ++c) line[x * 4 + c] = planes[c * width + x];
            }
        }
        float* out = image.rgb.data() + size_t(row) * width * 3;
        for (size_t x = 0; x < width; ++x) to_float(line.data() + x * 4, out + x * 3);
    }
    return image;
}

}  // namespace caustica
