#include "core/io/exr_header.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/error.h"
#include "core/io/file_read.h"

namespace caustica {

namespace {

// The file's bytes from `offset` on, read through `read` a block at a time.
class Cursor {
  public:
    Cursor(const std::string& path, uint64_t file_size, const ExrByteSource& read)
        : path_(path), size_(file_size), read_(read) {}

    uint64_t position() const { return pos_; }
    uint64_t left() const { return size_ - pos_; }

    [[noreturn]] void refuse(const std::string& what) const {
        throw InputError(path_, 0, "", "not a readable OpenEXR file: " + what);
    }

    void bytes(char* out, size_t n, const char* what) {
        if (n > left()) refuse(std::string("the file ends inside ") + what);
        size_t done = 0;
        while (done < n) {
            if (pos_ < block_at_ || pos_ >= block_at_ + block_.size()) fill();
            const size_t k = std::min<uint64_t>(n - done, block_at_ + block_.size() - pos_);
            std::memcpy(out + done, block_.data() + (pos_ - block_at_), k);
            done += k;
            pos_ += k;
        }
    }
    uint32_t u32(const char* what) {
        unsigned char b[4];
        bytes(reinterpret_cast<char*>(b), 4, what);
        return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
    }
    int32_t i32(const char* what) { return static_cast<int32_t>(u32(what)); }
    uint8_t u8(const char* what) {
        char c;
        bytes(&c, 1, what);
        return static_cast<uint8_t>(c);
    }
    void skip(uint64_t n, const char* what) {
        if (n > left()) refuse(std::string("the file ends inside ") + what);
        pos_ += n;
    }
    // A null-terminated name of at most `max` characters ("" for the
    // terminating null byte of a list).
    std::string name(size_t max, const char* what) {
        std::string s;
        for (;;) {
            const char c = static_cast<char>(u8(what));
            if (c == '\0') return s;
            if (s.size() == max) refuse(std::string(what) + " is longer than " + std::to_string(max) + " characters");
            s.push_back(c);
        }
    }

  private:
    void fill() {
        constexpr size_t kBlock = 64 * 1024;
        block_at_ = pos_;
        block_.resize(std::min<uint64_t>(kBlock, left()));
        const size_t got = read_(pos_, block_.size(), block_.data());
        if (got < block_.size()) refuse("the file could not be read whole");
    }

    const std::string& path_;
    uint64_t size_;
    const ExrByteSource& read_;
    uint64_t pos_ = 0;
    uint64_t block_at_ = 0;
    std::vector<char> block_;
};

// Scanlines per chunk of each of OpenEXR's compressions (unknown ones: 1;
// OpenEXR refuses those itself, and this only words the refusal).
int64_t lines_per_chunk(uint8_t compression) {
    switch (compression) {
        case 3: case 5: return 16;                     // ZIP, PXR24
        case 4: case 6: case 7: case 8: return 32;     // PIZ, B44, B44A, DWAA
        case 9: return 256;                            // DWAB
        default: return 1;                             // NONE, RLE, ZIPS, others
    }
}

struct Part {
    ExrPartDeclared declared;
    bool has_window = false;
    bool tiled = false;
    uint32_t tile_x = 0, tile_y = 0;
    uint8_t compression = 0;
    int64_t chunk_count = -1;  // the chunkCount attribute, -1 when absent
};

// The bytes OpenEXR reads for a value of each of its fixed-size types,
// whatever size the file declares: a size that differs would put OpenEXR
// out of step with the attribute list (and read the next attribute from
// the middle of this one).
int64_t fixed_size(const std::string& type) {
    static const std::pair<const char*, int64_t> kSizes[] = {
        {"box2i", 16}, {"box2f", 16},   {"chromaticities", 32}, {"compression", 1}, {"deepImageState", 1},
        {"double", 8}, {"envmap", 1},   {"float", 4},           {"int", 4},         {"keycode", 28},
        {"lineOrder", 1}, {"m33f", 36}, {"m33d", 72},           {"m44f", 64},       {"m44d", 128},
        {"rational", 8}, {"tiledesc", 9}, {"timecode", 8},      {"v2i", 8},         {"v2f", 8},
        {"v2d", 16},   {"v3i", 12},     {"v3f", 12},            {"v3d", 24},
    };
    for (const auto& [t, n] : kSizes) {
        if (type == t) return n;
    }
    return -1;
}

// One attribute's value, `size` bytes from the cursor. OpenEXR reads the
// types it knows by their own layout, not by the declared size: each must
// take exactly its declared bytes (other types it keeps as opaque bytes).
void read_attribute(Cursor& in, const std::string& name, const std::string& type, uint64_t size, Part& part) {
    const uint64_t end = in.position() + size;
    const int64_t fixed = fixed_size(type);
    if (fixed >= 0 && int64_t(size) != fixed) {
        in.refuse("the attribute " + name + " of type " + type + " is " + std::to_string(size) + " bytes, not " +
                  std::to_string(fixed));
    }
    if ((type == "floatvector" && size % 4 != 0) || (type == "idmanifest" && size < 4)) {
        in.refuse("the attribute " + name + " of type " + type + " has an impossible size (" + std::to_string(size) + ")");
    }
    if (type == "box2i" && name == "dataWindow") {
        const int64_t x0 = in.i32("the data window"), y0 = in.i32("the data window");
        const int64_t x1 = in.i32("the data window"), y1 = in.i32("the data window");
        if (x1 < x0 || y1 < y0) in.refuse("the data window is empty");
        part.declared.width = x1 - x0 + 1;
        part.declared.height = y1 - y0 + 1;
        part.has_window = true;
    } else if (type == "chlist") {
        // Read up to its terminating empty name, as OpenEXR reads it.
        const bool channels = name == "channels";
        for (;;) {
            if (in.position() >= end) in.refuse("the channel list has no end");
            const std::string channel = in.name(255, "a channel name");
            if (channel.empty()) break;
            const uint32_t pixel_type = in.u32("a channel");  // UINT, HALF, FLOAT
            in.skip(4, "a channel");                          // pLinear, reserved
            const int32_t x_sampling = in.i32("a channel"), y_sampling = in.i32("a channel");
            if (!channels) continue;  // another list: only its layout matters
            if (pixel_type > 2) in.refuse("channel " + channel + " has no pixel type (" + std::to_string(pixel_type) + ")");
            // Subsampled channels (OpenEXR's luminance-chroma images) are not
            // read, and OpenEXR sizes its buffers by whatever they declare.
            if (x_sampling != 1 || y_sampling != 1) {
                in.refuse("channel " + channel + " is subsampled (" + std::to_string(x_sampling) + " x " +
                          std::to_string(y_sampling) + "), which is not supported");
            }
            ++part.declared.channels;
        }
        if (in.position() != end) in.refuse("the channel list " + name + " is not as long as it declares");
    } else if (type == "compression" && name == "compression") {
        part.compression = in.u8("the compression");
    } else if (type == "tiledesc" && name == "tiles") {
        part.tile_x = in.u32("the tile description");
        part.tile_y = in.u32("the tile description");
        in.skip(1, "the tile description");
        if (part.tile_x == 0 || part.tile_y == 0) in.refuse("a tile is empty");
        // OpenEXR sizes its tile buffers by the tiles, whatever the data
        // window: tiles of 16 M pixels (4096 x 4096) are far above any
        // writer's (64 x 64 is usual), and above them a 630-byte file made
        // it allocate hundreds of MB.
        if (uint64_t(part.tile_x) * part.tile_y > (uint64_t(1) << 24)) {
            in.refuse("its tiles of " + std::to_string(part.tile_x) + " x " + std::to_string(part.tile_y) +
                      " pixels are larger than 16 M pixels");
        }
        part.tiled = true;
    } else if (type == "int" && name == "chunkCount") {
        part.chunk_count = in.i32("the chunk count");
        if (part.chunk_count < 0) in.refuse("the chunk count is negative");
    } else if (type == "string" && name == "type") {
        // scanlineimage, tiledimage, deepscanline or deeptile.
        if (size > 64) in.refuse("the part's type is " + std::to_string(size) + " bytes long");
        std::string value(size, '\0');
        in.bytes(value.data(), size, "the part's type");
        part.declared.deep = value.starts_with("deep");
    } else if (type == "preview") {
        if (size < 8) in.refuse("the preview " + name + " is too short");
        const uint64_t w = in.u32("a preview"), h = in.u32("a preview");
        // w * h * 4 == size - 8, without the product overflowing.
        const uint64_t pixels = (size - 8) / 4;
        if ((size - 8) % 4 != 0 || (w == 0 ? pixels != 0 : h != pixels / w || pixels % w != 0)) {
            in.refuse("the preview " + name + " declares other pixels than it holds");
        }
    } else if (type == "stringvector") {
        while (in.position() < end) {
            const int32_t n = in.i32("a string vector");
            if (n < 0 || in.position() + uint64_t(n) > end) in.refuse("a string of " + name + " is larger than it");
            in.skip(uint64_t(n), "a string vector");
        }
    }
    if (in.position() > end) in.refuse("the attribute " + name + " is larger than it declares");
    in.skip(end - in.position(), "an attribute");
}

}  // namespace

std::vector<ExrPartDeclared> check_exr_headers(const std::string& path, uint64_t file_size, const ExrByteSource& read) {
    Cursor in(path, file_size, read);
    if (in.u32("the magic number") != 20000630u) in.refuse("no OpenEXR magic number");
    const uint32_t version = in.u32("the version");
    const bool multipart = version & 0x1000u;
    // Names of up to 255 characters whatever the long-names flag (0x400)
    // says, as OpenEXR reads them (other writers do not all set it).
    const size_t max_name = 255;
    std::vector<Part> parts;
    for (;;) {
        Part part;
        std::string name = in.name(max_name, "an attribute name");
        // Multi-part: an empty header ends the list.
        if (name.empty() && multipart && !parts.empty()) break;
        if (name.empty()) in.refuse("a header has no attribute");
        while (!name.empty()) {
            const std::string type = in.name(max_name, "an attribute type");
            const int32_t size = in.i32("an attribute size");
            if (size < 0 || uint64_t(size) > in.left()) {
                in.refuse("the attribute " + name + " declares " + std::to_string(size) + " bytes, more than the " +
                          std::to_string(in.left()) + " left in the file");
            }
            read_attribute(in, name, type, uint64_t(size), part);
            name = in.name(max_name, "an attribute name");
        }
        if (!part.has_window) in.refuse("part " + std::to_string(parts.size()) + " has no data window");
        parts.push_back(part);
        if (!multipart) break;
    }
    std::vector<ExrPartDeclared> out;
    double offset_bytes = 0.0;
    double pixel_bytes = 0.0;
    for (const Part& p : parts) {
        // Each chunk's offset is 8 bytes of the file: at least the
        // chunks of the first (or only) level must have room.
        // (In double: 2^32 x 2^32 tiles of one pixel overflow 64 bits.)
        double chunks = 0.0;
        if (p.tiled) {
            chunks = std::ceil(double(p.declared.width) / p.tile_x) * std::ceil(double(p.declared.height) / p.tile_y);
        } else {
            chunks = std::ceil(double(p.declared.height) / double(lines_per_chunk(p.compression)));
        }
        chunks = std::max(chunks, double(p.chunk_count));
        offset_bytes += 8.0 * chunks;
        if (offset_bytes > double(file_size)) {
            char text[64];
            std::snprintf(text, sizeof text, "%.0f", chunks);
            in.refuse("its data window (" + std::to_string(p.declared.width) + " x " + std::to_string(p.declared.height) +
                      ") needs " + text + " chunks, more than a file of " + std::to_string(file_size) +
                      " bytes has room for");
        }
        // The channels as read, and as many again for the layers made of them.
        pixel_bytes += 2.0 * double(p.declared.width) * double(p.declared.height) * double(std::max(1, p.declared.channels)) *
                       sizeof(float);
        out.push_back(p.declared);
    }
    if (pixel_bytes > double(input_memory_budget())) {
        in.refuse("its parts' pixels need about " + std::to_string(int64_t(pixel_bytes / double(1ull << 20))) +
                  " MiB to read, more than an input may take (half the physical memory)");
    }
    return out;
}

}  // namespace caustica
