#include "core/io/gzip.h"

#include <zlib.h>

#include <algorithm>

#include "core/error.h"

namespace caustica {

namespace {

// A size for messages: exact below 1 MiB, else in MiB.
std::string size_text(uint64_t bytes) {
    if (bytes < (uint64_t(1) << 20)) return std::to_string(bytes) + " bytes";
    return std::to_string(bytes >> 20) + " MiB";
}

}  // namespace

bool is_gzip(std::string_view bytes) {
    return bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
           static_cast<unsigned char>(bytes[1]) == 0x8b;
}

std::string gunzip(const std::string& path, std::string_view bytes, uint64_t max_bytes) {
    if (!is_gzip(bytes)) throw InputError(path, 0, "", "not a gzip file (its first two bytes are not 1f 8b)");
    z_stream z{};
    // 16 + MAX_WBITS: a gzip header and trailer (CRC-32 and length checked).
    if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) throw InputError(path, 0, "", "cannot start decompressing the gzip file");
    struct End {
        z_stream& z;
        ~End() { inflateEnd(&z); }
    } end{z};
    std::string out;
    size_t in_pos = 0;
    constexpr size_t kChunk = size_t(1) << 20;
    int status = Z_OK;
    for (;;) {
        // zlib counts in uInt: feed at most 1 GiB at a time.
        if (z.avail_in == 0 && in_pos < bytes.size()) {
            const size_t n = std::min(bytes.size() - in_pos, size_t(1) << 30);
            z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data() + in_pos));
            z.avail_in = static_cast<uInt>(n);
            in_pos += n;
        }
        const size_t had = out.size();
        const size_t room = static_cast<size_t>(std::min<uint64_t>(kChunk, max_bytes - std::min<uint64_t>(max_bytes, had) + 1));
        out.resize(had + room);
        z.next_out = reinterpret_cast<Bytef*>(out.data() + had);
        z.avail_out = static_cast<uInt>(room);
        status = inflate(&z, Z_NO_FLUSH);
        out.resize(had + (room - z.avail_out));
        if (out.size() > max_bytes) {
            throw InputError(path, 0, "", "the gzip file decompresses to more than the " + size_text(max_bytes) +
                                              " allowed for it (what an input may take in memory)");
        }
        if (status == Z_STREAM_END) {
            // Another member may follow (concatenated gzip files are one file).
            const size_t at = in_pos - z.avail_in;
            if (at == bytes.size()) break;
            if (!is_gzip(bytes.substr(at))) {
                throw InputError(path, 0, "", "not a readable gzip file: " + std::to_string(bytes.size() - at) +
                                                  " bytes after its end that are not gzip");
            }
            inflateReset(&z);
            z.avail_in = 0;
            in_pos = at;
            continue;
        }
        if (status != Z_OK && status != Z_BUF_ERROR) {
            throw InputError(path, 0, "", std::string("not a readable gzip file: ") + (z.msg ? z.msg : "corrupt data"));
        }
        if (status == Z_BUF_ERROR && z.avail_in == 0 && in_pos >= bytes.size()) {
            throw InputError(path, 0, "", "not a readable gzip file: it ends inside its compressed data");
        }
    }
    return out;
}

}  // namespace caustica
