#include "core/io/mesh_readers.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/error.h"

namespace caustica {

namespace {

std::string size_text(uint64_t bytes) {
    if (bytes >= (uint64_t(10) << 20)) return std::to_string(bytes >> 20) + " MiB";
    if (bytes >= (uint64_t(10) << 10)) return std::to_string(bytes >> 10) + " KiB";
    return std::to_string(bytes) + " bytes";
}

// A unit vector the way the quad rule below has always computed it (the
// reciprocal of the float length, applied per component; zero stays zero),
// so that concave quads keep the triangulation they had.
Vec3 normalized_for_quad(Vec3 v) {
    const float length = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    if (length == 0.0f) return v;
    const float inverse = 1.0f / length;
    return Vec3(v.x * inverse, v.y * inverse, v.z * inverse);
}

float dot_for_quad(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

}  // namespace

void MeshBudget::charge(const std::string& path, int line, uint64_t bytes,
                        const std::string& what) {
    if (bytes > limit_ - used_) {
        throw InputError(path, line, "",
                         what + " would need about " + size_text(used_ + bytes) +
                             " of memory, more than the " + size_text(limit_) +
                             " a mesh may take on this machine (half its physical memory)");
    }
    used_ += bytes;
}

void triangulate_polygon(const std::vector<Vec3>& positions, const uint32_t* corners, size_t n,
                         std::vector<uint32_t>& out) {
    if (n < 3) return;
    if (n == 3) {
        out.insert(out.end(), {corners[0], corners[1], corners[2]});
        return;
    }
    if (n == 4) {
        // A simple quad has at most one concave corner: the one whose two
        // angles to the diagonal add up to more than pi. Fanning from it
        // keeps both triangles inside the quad.
        size_t start = 0;
        for (size_t i = 0; i < 4; ++i) {
            const Vec3 v = positions[corners[i]];
            const Vec3 left = normalized_for_quad(positions[corners[(i + 3) % 4]] - v);
            const Vec3 diag = normalized_for_quad(positions[corners[(i + 2) % 4]] - v);
            const Vec3 right = normalized_for_quad(positions[corners[(i + 1) % 4]] - v);
            const float angle =
                std::acos(dot_for_quad(left, diag)) + std::acos(dot_for_quad(right, diag));
            if (angle > 3.1415926538f) {
                start = i;
                break;
            }
        }
        const uint32_t a = corners[start], b = corners[(start + 1) % 4],
                       c = corners[(start + 2) % 4], d = corners[(start + 3) % 4];
        out.insert(out.end(), {a, b, c, a, c, d});
        return;
    }
    for (size_t k = 1; k + 1 < n; ++k) {
        out.insert(out.end(), {corners[0], corners[k], corners[k + 1]});
    }
}

namespace {

std::string_view without_plus(std::string_view token) {
    if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
        token.remove_prefix(1);
    }
    return token;
}

template <typename T>
NumberStatus from_chars_whole(std::string_view token, T& out) {
    token = without_plus(token);
    if (token.empty()) return NumberStatus::kInvalid;
    const char* end = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), end, out);
    if (ptr != end) return NumberStatus::kInvalid;
    if (ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
    return ec == std::errc() ? NumberStatus::kOk : NumberStatus::kInvalid;
}

}  // namespace

NumberStatus parse_number(std::string_view token, double& out) {
    const NumberStatus status = from_chars_whole(token, out);
    if (status != NumberStatus::kOutOfRange) return status;
    // from_chars reports an underflow as out of range too; it is zero.
    long double wide = 0;
    if (from_chars_whole(token, wide) == NumberStatus::kOk &&
        std::fabs(wide) <= static_cast<long double>(std::numeric_limits<double>::max())) {
        out = static_cast<double>(wide);
        return NumberStatus::kOk;
    }
    return NumberStatus::kOutOfRange;
}

NumberStatus parse_number(std::string_view token, float& out) {
    const NumberStatus status = from_chars_whole(token, out);
    if (status != NumberStatus::kOutOfRange) return status;
    double wide = 0;
    if (parse_number(token, wide) == NumberStatus::kOk &&
        std::fabs(wide) <= double(std::numeric_limits<float>::max())) {
        out = static_cast<float>(wide);  // an underflow: zero or a subnormal
        return NumberStatus::kOk;
    }
    return NumberStatus::kOutOfRange;
}

NumberStatus parse_number(std::string_view token, int64_t& out) {
    return from_chars_whole(token, out);
}

std::string quote_token(std::string_view text) {
    std::string out = "'";
    const size_t shown = text.size() > 40 ? 40 : text.size();
    for (size_t i = 0; i < shown; ++i) {
        const unsigned char c = static_cast<unsigned char>(text[i]);
        if (c >= 0x20 && c < 0x7f) {
            out.push_back(char(c));
        } else {
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02x", unsigned(c));
            out += hex;
        }
    }
    out += "'";
    if (shown < text.size()) out += " (" + std::to_string(text.size()) + " characters)";
    return out;
}

}  // namespace caustica
