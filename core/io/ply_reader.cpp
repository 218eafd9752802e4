// PLY (Turk 1994; the format of the Stanford repository): a text header of
// elements and their properties, then the element rows in ASCII (one row a
// line) or binary, little or big endian. The header is checked whole before
// any row is read; the declared counts are checked against the bytes after
// it (a binary row of scalars has an exact size, an ASCII value takes at
// least two bytes) and against the memory budget, so nothing is allocated
// for a count the file cannot hold. Rows are then read with every access
// bounded by the buffer.
//
// Read: the "vertex" element's x, y, z (any scalar type), its normals
// nx, ny, nz and texture coordinates (u, v / s, t / texture_u, texture_v /
// texture_s, texture_t) when all components are there, and the "face"
// element's vertex_indices (or vertex_index) list of any count and index
// types. Every other element and property is checked and skipped.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/io/mesh_readers.h"
#include "core/log.h"

namespace caustica {

namespace {

enum class Scalar : uint8_t { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::optional<Scalar> scalar_named(std::string_view name) {
    static constexpr std::pair<std::string_view, Scalar> kNames[] = {
        {"char", Scalar::kInt8},      {"int8", Scalar::kInt8},       {"uchar", Scalar::kUInt8},
        {"uint8", Scalar::kUInt8},    {"short", Scalar::kInt16},     {"int16", Scalar::kInt16},
        {"ushort", Scalar::kUInt16},  {"uint16", Scalar::kUInt16},   {"int", Scalar::kInt32},
        {"int32", Scalar::kInt32},    {"uint", Scalar::kUInt32},     {"uint32", Scalar::kUInt32},
        {"float", Scalar::kFloat32},  {"float32", Scalar::kFloat32}, {"double", Scalar::kFloat64},
        {"float64", Scalar::kFloat64}};
    for (const auto& [n, type] : kNames) {
        if (n == name) return type;
    }
    return std::nullopt;
}

size_t size_of(Scalar type) {
    switch (type) {
        case Scalar::kInt8:
        case Scalar::kUInt8: return 1;
        case Scalar::kInt16:
        case Scalar::kUInt16: return 2;
        case Scalar::kInt32:
        case Scalar::kUInt32:
        case Scalar::kFloat32: return 4;
        case Scalar::kFloat64: return 8;
    }
    return 0;
}

bool is_integer(Scalar type) { return type != Scalar::kFloat32 && type != Scalar::kFloat64; }

const char* type_name(Scalar type) {
    switch (type) {
        case Scalar::kInt8: return "char";
        case Scalar::kUInt8: return "uchar";
        case Scalar::kInt16: return "short";
        case Scalar::kUInt16: return "ushort";
        case Scalar::kInt32: return "int";
        case Scalar::kUInt32: return "uint";
        case Scalar::kFloat32: return "float";
        case Scalar::kFloat64: return "double";
    }
    return "?";
}

// The range of an integer type, as doubles (exact for every type here).
std::pair<double, double> integer_range(Scalar type) {
    switch (type) {
        case Scalar::kInt8: return {-128.0, 127.0};
        case Scalar::kUInt8: return {0.0, 255.0};
        case Scalar::kInt16: return {-32768.0, 32767.0};
        case Scalar::kUInt16: return {0.0, 65535.0};
        case Scalar::kInt32: return {-2147483648.0, 2147483647.0};
        case Scalar::kUInt32: return {0.0, 4294967295.0};
        default: return {0.0, 0.0};
    }
}

// A double as float; beyond float's range it is an infinity (or NaN stays
// NaN), which the conversion itself does not promise.
float to_float(double value) {
    constexpr double kMax = double(std::numeric_limits<float>::max());
    if (value > kMax) return std::numeric_limits<float>::infinity();
    if (value < -kMax) return -std::numeric_limits<float>::infinity();
    return static_cast<float>(value);
}

// What a vertex property is used for.
enum class Role : uint8_t { kNone, kX, kY, kZ, kNx, kNy, kNz, kU, kV, kIndices };

struct Property {
    std::string name;
    bool list = false;
    Scalar count_type = Scalar::kUInt8;  // lists only
    Scalar type = Scalar::kFloat32;
    Role role = Role::kNone;
};

struct Element {
    std::string name;
    uint64_t count = 0;
    int line = 0;  // of its "element" header line
    std::vector<Property> properties;

    bool has_lists() const {
        return std::any_of(properties.begin(), properties.end(),
                           [](const Property& p) { return p.list; });
    }
    // The bytes of one binary row: exact without lists, else the least
    // (every list empty).
    uint64_t min_binary_row() const {
        uint64_t bytes = 0;
        for (const Property& p : properties) bytes += size_of(p.list ? p.count_type : p.type);
        return bytes;
    }
};

enum class Format { kAscii, kBinaryLittle, kBinaryBig };

std::string plural(uint64_t n, const std::string& noun) {
    if (n == 1) return "1 " + noun;
    return std::to_string(n) + " " + (noun == "vertex" ? std::string("vertices") : noun + "s");
}

// The name of one row of an element in messages: "vertex 3", "face 7",
// "edge 2" (counted from 0, as the rows of a PLY file are).
std::string row_name(const Element& e, uint64_t row) {
    return e.name + " " + std::to_string(row) + " (counted from 0)";
}

std::vector<std::string_view> split_words(std::string_view line) {
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        const size_t start = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

class PlyReader {
public:
    PlyReader(const std::string& path, std::string_view bytes, MeshBudget& budget)
        : path_(path), bytes_(bytes), budget_(budget) {}

    MeshReadResult read() {
        parse_header();
        check_layout();
        check_sizes();
        reserve_outputs();
        if (format_ == Format::kAscii) {
            read_ascii_body();
        } else {
            read_binary_body();
        }
        triangulate();
        return std::move(result_);
    }

private:
    [[noreturn]] void fail(int line, const std::string& message) const {
        throw InputError(path_, line, "", message);
    }

    // ---- header ---------------------------------------------------------

    // The next line from pos_ (without its "\n" or "\r\n"); false at the end.
    bool next_line(std::string_view& line) {
        if (pos_ >= bytes_.size()) return false;
        const size_t end = bytes_.find('\n', pos_);
        const size_t stop = end == std::string_view::npos ? bytes_.size() : end;
        line = bytes_.substr(pos_, stop - pos_);
        pos_ = end == std::string_view::npos ? bytes_.size() : end + 1;
        line_unterminated_ = end == std::string_view::npos;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line_ < std::numeric_limits<int>::max()) ++line_;
        return true;
    }

    Scalar scalar_or_fail(std::string_view word) const {
        const std::optional<Scalar> type = scalar_named(word);
        if (!type) {
            fail(line_, "unknown property type " + quote_token(word) +
                            " (char, uchar, short, ushort, int, uint, float, double, or "
                            "int8 ... float64)");
        }
        return *type;
    }

    void parse_header() {
        std::string_view line;
        if (!next_line(line) || line != "ply") {
            fail(line_ == 0 ? 1 : line_, "not a PLY file: the first line is " +
                                             quote_token(line) + ", not 'ply'");
        }
        bool have_format = false;
        while (true) {
            if (!next_line(line)) {
                fail(line_, "the PLY header is incomplete: no end_header line before the end of "
                            "the file (line " + std::to_string(line_) + ")");
            }
            const std::vector<std::string_view> words = split_words(line);
            if (line_unterminated_ && (words.empty() || words[0] != "end_header")) {
                fail(line_, "the PLY header is incomplete: no end_header line before the end of "
                            "the file (line " + std::to_string(line_) + ")");
            }
            if (words.empty()) continue;
            const std::string_view key = words[0];
            if (key == "comment" || key == "obj_info") continue;
            if (key == "end_header") {
                if (words.size() != 1) fail(line_, "unexpected words after end_header");
                break;
            }
            if (key == "format") {
                if (have_format) fail(line_, "a second format line");
                if (words.size() != 3) {
                    fail(line_, "expected 'format ascii|binary_little_endian|binary_big_endian "
                                "1.0'");
                }
                if (words[1] == "ascii") {
                    format_ = Format::kAscii;
                } else if (words[1] == "binary_little_endian") {
                    format_ = Format::kBinaryLittle;
                } else if (words[1] == "binary_big_endian") {
                    format_ = Format::kBinaryBig;
                } else {
                    fail(line_, "unknown PLY format " + quote_token(words[1]) +
                                    " (ascii, binary_little_endian or binary_big_endian)");
                }
                if (words[2] != "1.0") {
                    fail(line_, "unsupported PLY version " + quote_token(words[2]) +
                                    " (only 1.0 exists)");
                }
                have_format = true;
                continue;
            }
            if (!have_format) fail(line_, "the format line must come right after 'ply'");
            if (key == "element") {
                if (words.size() != 3) fail(line_, "expected 'element NAME COUNT'");
                Element e;
                e.name = std::string(words[1]);
                e.line = line_;
                int64_t count = -1;
                if (parse_number(words[2], count) != NumberStatus::kOk || count < 0) {
                    fail(line_, "element " + e.name + ": the count " + quote_token(words[2]) +
                                    " is not a non-negative integer");
                }
                e.count = uint64_t(count);
                for (const Element& other : elements_) {
                    if (other.name == e.name) fail(line_, "a second '" + e.name + "' element");
                }
                elements_.push_back(std::move(e));
                continue;
            }
            if (key == "property") {
                if (elements_.empty()) fail(line_, "a property before the first element");
                Property p;
                if (words.size() >= 2 && words[1] == "list") {
                    if (words.size() != 5) fail(line_, "expected 'property list COUNT_TYPE TYPE NAME'");
                    p.list = true;
                    p.count_type = scalar_or_fail(words[2]);
                    p.type = scalar_or_fail(words[3]);
                    p.name = std::string(words[4]);
                    if (!is_integer(p.count_type)) {
                        fail(line_, "list " + p.name + ": the count type " +
                                        type_name(p.count_type) + " is not an integer type");
                    }
                } else {
                    if (words.size() != 3) fail(line_, "expected 'property TYPE NAME'");
                    p.type = scalar_or_fail(words[1]);
                    p.name = std::string(words[2]);
                }
                Element& e = elements_.back();
                for (const Property& other : e.properties) {
                    if (other.name == p.name) {
                        fail(line_, "element " + e.name + " has a second property '" + p.name + "'");
                    }
                }
                e.properties.push_back(std::move(p));
                continue;
            }
            fail(line_, "unknown PLY header line starting with " + quote_token(key) +
                            (elements_.empty() ? "" : " (is the end_header line missing?)"));
        }
        if (!have_format) fail(line_, "the PLY header has no format line");
        body_ = pos_;
    }

    // Which properties are read, and that the ones needed are there.
    void check_layout() {
        for (size_t i = 0; i < elements_.size(); ++i) {
            Element& e = elements_[i];
            if (e.properties.empty() && e.count > 0) {
                fail(e.line, "element " + e.name + " has no properties");
            }
            if (e.name == "vertex") {
                vertex_ = i;
            } else if (e.name == "face") {
                face_ = i;
            }
        }
        if (!vertex_) fail(line_, "the PLY header has no vertex element");
        Element& v = elements_[*vertex_];
        if (v.count > std::numeric_limits<uint32_t>::max()) {
            fail(v.line, "element vertex: " + std::to_string(v.count) +
                             " vertices are more than 32-bit indices can address");
        }
        const auto find = [&](std::string_view name) -> Property* {
            for (Property& p : v.properties) {
                if (p.name == name && !p.list) return &p;
            }
            return nullptr;
        };
        const std::array<const char*, 3> xyz = {"x", "y", "z"};
        const std::array<Role, 3> position_roles = {Role::kX, Role::kY, Role::kZ};
        for (int k = 0; k < 3; ++k) {
            Property* p = find(xyz[k]);
            if (!p) fail(v.line, std::string("element vertex has no property ") + xyz[k]);
            p->role = position_roles[k];
        }
        Property *nx = find("nx"), *ny = find("ny"), *nz = find("nz");
        if (nx && ny && nz) {
            nx->role = Role::kNx;
            ny->role = Role::kNy;
            nz->role = Role::kNz;
            with_normals_ = true;
        }
        for (const auto& [u_name, v_name] : {std::pair{"u", "v"}, std::pair{"s", "t"},
                                             std::pair{"texture_u", "texture_v"},
                                             std::pair{"texture_s", "texture_t"}}) {
            Property *u = find(u_name), *t = find(v_name);
            if (u && t) {
                u->role = Role::kU;
                t->role = Role::kV;
                with_uvs_ = true;
                break;
            }
        }
        if (face_) {
            Element& f = elements_[*face_];
            Property* indices = nullptr;
            for (Property& p : f.properties) {
                if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
                    indices = &p;
                    break;
                }
            }
            if (!indices) fail(f.line, "element face has no list property vertex_indices");
            if (!is_integer(indices->type)) {
                fail(f.line, std::string("face vertex_indices: the index type ") +
                                 type_name(indices->type) + " is not an integer type");
            }
            indices->role = Role::kIndices;
        }
    }

    // The declared rows must fit in the bytes after the header: a binary row
    // of scalars has an exact size (a row with lists at least its counts), an
    // ASCII value takes at least two bytes (a digit and a separator; only
    // the file's last value may lack its newline).
    void check_sizes() const {
        const bool ascii = format_ == Format::kAscii;
        const uint64_t available = bytes_.size() - body_;
        uint64_t needed = 0;
        bool exact = true;  // no list before: rows have known offsets
        for (const Element& e : elements_) {
            const uint64_t row = ascii ? 2 * e.properties.size() : e.min_binary_row();
            if (row == 0) continue;
            const uint64_t left = needed >= available ? 0 : available - needed;
            const uint64_t fit = ascii ? (left + 1) / row : left / row;
            if (e.count > fit) {
                std::string message = "the file is truncated or its header is wrong: the " +
                                      plural(e.count, e.name) + " declared here take ";
                if (ascii) {
                    message += "at least " + std::to_string(row) + " bytes each (" +
                               plural(e.properties.size(), "value") + ")";
                } else {
                    message += std::string(e.has_lists() ? "at least " : "") +
                               std::to_string(row) + " bytes each";
                }
                message += ", but only " + std::to_string(left) + " bytes are left";
                if (ascii) {
                    message += " (the file ends at line " +
                               std::to_string(line_ + std::count(bytes_.begin() + long(body_),
                                                                 bytes_.end(), '\n')) +
                               ")";
                }
                if (!ascii && exact && !e.has_lists()) {
                    message += "; the file ends inside " + row_name(e, fit) +
                               " at byte offset " + std::to_string(body_ + needed + fit * row);
                }
                fail(e.line, message);
            }
            needed += e.count * row;
            if (e.has_lists()) exact = false;
        }
    }

    void reserve_outputs() {
        const Element& v = elements_[*vertex_];
        const uint64_t per_vertex = sizeof(Vec3) + (with_normals_ ? sizeof(Vec3) : 0) +
                                    (with_uvs_ ? sizeof(Vec2) : 0);
        budget_.charge(path_, v.line, v.count * per_vertex, plural(v.count, "vertex") + " of " +
                                                                std::to_string(per_vertex) +
                                                                " bytes");
        result_.mesh.positions.reserve(v.count);
        if (with_normals_) result_.mesh.normals.reserve(v.count);
        if (with_uvs_) result_.mesh.uvs.reserve(v.count);
        if (face_) {
            // A face is at least one triangle and its size.
            const Element& f = elements_[*face_];
            budget_.charge(path_, f.line, f.count * 16, plural(f.count, "face"));
            face_sizes_.reserve(f.count);
            corners_.reserve(f.count * 3);
        }
    }

    // ---- rows -------------------------------------------------------------

    // Takes one row's values: called per property with its value (for a
    // list, per item after on_list_count).
    void begin_row(const Element& e, uint64_t row) {
        row_element_ = &e;
        row_ = row;
        row_values_.fill(0.0);
        face_corners_.clear();
    }

    void on_value(const Property& p, double value) {
        if (p.role == Role::kIndices) {
            if (!(value >= 0.0) || value >= double(elements_[*vertex_].count)) {
                std::ostringstream v;
                v << value;
                fail(where_line(), where_offset() + row_name(*row_element_, row_) +
                                       " has vertex index " + v.str() +
                                       ", out of range for the " +
                                       plural(elements_[*vertex_].count, "vertex") +
                                       " of the file");
            }
            face_corners_.push_back(uint32_t(value));
        } else if (p.role != Role::kNone) {
            row_values_[size_t(p.role)] = value;
        }
    }

    // For positions and normals of float type the value is the float read,
    // exactly; for other types it is rounded to float here.
    void end_row() {
        if (row_element_ == &elements_[*vertex_]) {
            const auto& r = row_values_;
            const Vec3 p{to_float(r[size_t(Role::kX)]), to_float(r[size_t(Role::kY)]),
                         to_float(r[size_t(Role::kZ)])};
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
                std::ostringstream text;
                text << "(" << p.x << ", " << p.y << ", " << p.z << ")";
                fail(where_line(), where_offset() + row_name(*row_element_, row_) +
                                       " is not finite: " + text.str());
            }
            result_.mesh.positions.push_back(p);
            if (with_normals_) {
                result_.mesh.normals.emplace_back(to_float(r[size_t(Role::kNx)]),
                                                  to_float(r[size_t(Role::kNy)]),
                                                  to_float(r[size_t(Role::kNz)]));
            }
            if (with_uvs_) {
                result_.mesh.uvs.emplace_back(to_float(r[size_t(Role::kU)]),
                                              to_float(r[size_t(Role::kV)]));
            }
        } else if (face_ && row_element_ == &elements_[*face_]) {
            const size_t n = face_corners_.size();
            if (n < 3) {
                ++result_.skipped_primitives;
                return;
            }
            face_sizes_.push_back(uint32_t(n));
            corners_.insert(corners_.end(), face_corners_.begin(), face_corners_.end());
        }
    }

    // A polygon beyond a triangle: its corners and triangles beyond the one
    // charged per face.
    void charge_corners(const Property& p, uint64_t corners) {
        if (p.role != Role::kIndices || corners <= 3) return;
        budget_.charge(path_, where_line(), (corners - 3) * 16,
                       where_offset() + row_name(*row_element_, row_) + " with " +
                           plural(corners, "corner"));
    }

    // Where the current row is, for messages: the line (ASCII) or a byte
    // offset prefix (binary).
    int where_line() const { return format_ == Format::kAscii ? row_line_ : 0; }
    std::string where_offset() const {
        if (format_ == Format::kAscii) return "";
        return "at byte offset " + std::to_string(row_offset_) + ": ";
    }

    // A value that does not fit its declared type.
    [[noreturn]] void fail_value(const Property& p, std::string_view token,
                                 const std::string& why) const {
        fail(where_line(), where_offset() + row_name(*row_element_, row_) + ": " + p.name +
                               " = " + quote_token(token) + " " + why);
    }

    // ---- ASCII ------------------------------------------------------------

    // One value token of `type` from the current line, as a double.
    double ascii_value(const Property& p, Scalar type, std::string_view token) const {
        if (is_integer(type)) {
            int64_t value = 0;
            const NumberStatus status = parse_number(token, value);
            if (status != NumberStatus::kOk) {
                fail_value(p, token, std::string("is not an integer (the type is ") +
                                         type_name(type) + ")");
            }
            const auto [low, high] = integer_range(type);
            if (double(value) < low || double(value) > high) {
                fail_value(p, token, std::string("is out of range for ") + type_name(type));
            }
            return double(value);
        }
        if (type == Scalar::kFloat32) {
            float value = 0;
            const NumberStatus status = parse_number(token, value);
            if (status == NumberStatus::kInvalid) fail_value(p, token, "is not a number");
            if (status == NumberStatus::kOutOfRange) fail_value(p, token, "is out of range for float");
            return double(value);
        }
        double value = 0;
        const NumberStatus status = parse_number(token, value);
        if (status == NumberStatus::kInvalid) fail_value(p, token, "is not a number");
        if (status == NumberStatus::kOutOfRange) fail_value(p, token, "is out of range for double");
        return value;
    }

    void read_ascii_body() {
        bool warned_extra = false;
        for (const Element& e : elements_) {
            for (uint64_t row = 0; row < e.count; ++row) {
                std::string_view line;
                std::vector<std::string_view> words;
                while (words.empty()) {
                    if (!next_line(line)) {
                        fail(line_ + 1, "the file ends after " + std::to_string(row) + " of the " +
                                            std::to_string(e.count) + " " + e.name +
                                            " rows the header declares (it is truncated in " +
                                            row_name(e, row) + ")");
                    }
                    words = split_words(line);
                }
                row_line_ = line_;
                begin_row(e, row);
                size_t next = 0;
                const auto take = [&](const Property& p) -> std::string_view {
                    if (next >= words.size()) {
                        fail(row_line_, row_name(e, row) + " has too few values: " + p.name +
                                            " is missing (" + plural(words.size(), "value") +
                                            " on the line)");
                    }
                    return words[next++];
                };
                for (const Property& p : e.properties) {
                    if (!p.list) {
                        on_value(p, ascii_value(p, p.type, take(p)));
                        continue;
                    }
                    const double count = ascii_value(p, p.count_type, take(p));
                    if (count < 0) fail_value(p, words[next - 1], "is a negative list length");
                    if (count > double(words.size() - next)) {
                        fail(row_line_, row_name(e, row) + ": the list " + p.name +
                                            " declares " + std::string(words[next - 1]) + " items, but only " +
                                            std::to_string(words.size() - next) +
                                            " values follow on the line");
                    }
                    charge_corners(p, uint64_t(count));
                    for (uint64_t k = 0; k < uint64_t(count); ++k) {
                        on_value(p, ascii_value(p, p.type, take(p)));
                    }
                }
                if (next < words.size() && !warned_extra) {
                    log_warning(path_ + ":" + std::to_string(row_line_) + ": " +
                                row_name(e, row) + " has " +
                                plural(words.size() - next, "value") +
                                " more than its properties; ignored (and on later lines)");
                    warned_extra = true;
                }
                end_row();
            }
        }
        std::string_view line;
        while (next_line(line)) {
            if (!split_words(line).empty()) {
                log_warning(path_ + ":" + std::to_string(line_) +
                            ": text after the last element of the PLY file is ignored");
                break;
            }
        }
    }

    // ---- binary -----------------------------------------------------------

    double binary_value(const Property& p, Scalar type) {
        const size_t n = size_of(type);
        if (bytes_.size() - pos_ < n) {
            fail(0, "at byte offset " + std::to_string(pos_) + ": the file ends inside " +
                        row_name(*row_element_, row_) + " (property " + p.name + ")");
        }
        std::array<unsigned char, 8> raw{};
        std::memcpy(raw.data(), bytes_.data() + pos_, n);
        pos_ += n;
        const bool swap = (format_ == Format::kBinaryBig) != (std::endian::native == std::endian::big);
        if (swap) std::reverse(raw.begin(), raw.begin() + long(n));
        switch (type) {
            case Scalar::kInt8: return double(std::bit_cast<int8_t>(raw[0]));
            case Scalar::kUInt8: return double(raw[0]);
            case Scalar::kInt16: {
                int16_t v;
                std::memcpy(&v, raw.data(), 2);
                return double(v);
            }
            case Scalar::kUInt16: {
                uint16_t v;
                std::memcpy(&v, raw.data(), 2);
                return double(v);
            }
            case Scalar::kInt32: {
                int32_t v;
                std::memcpy(&v, raw.data(), 4);
                return double(v);
            }
            case Scalar::kUInt32: {
                uint32_t v;
                std::memcpy(&v, raw.data(), 4);
                return double(v);
            }
            case Scalar::kFloat32: {
                float v;
                std::memcpy(&v, raw.data(), 4);
                return double(v);
            }
            case Scalar::kFloat64: {
                double v;
                std::memcpy(&v, raw.data(), 8);
                return v;
            }
        }
        return 0.0;
    }

    void read_binary_body() {
        pos_ = body_;
        for (const Element& e : elements_) {
            for (uint64_t row = 0; row < e.count; ++row) {
                row_offset_ = pos_;
                begin_row(e, row);
                for (const Property& p : e.properties) {
                    if (!p.list) {
                        on_value(p, binary_value(p, p.type));
                        continue;
                    }
                    const size_t count_at = pos_;
                    const double count = binary_value(p, p.count_type);
                    if (count < 0) {
                        fail(0, "at byte offset " + std::to_string(count_at) + ": " +
                                    row_name(e, row) + ": the list " + p.name +
                                    " has a negative length");
                    }
                    const uint64_t items = uint64_t(count);
                    if (items > (bytes_.size() - pos_) / size_of(p.type)) {
                        fail(0, "at byte offset " + std::to_string(count_at) + ": " +
                                    row_name(e, row) + ": the list " + p.name + " of " +
                                    std::to_string(items) +
                                    " items runs past the end of the file (it is truncated, "
                                    "or the header is wrong)");
                    }
                    charge_corners(p, items);
                    for (uint64_t k = 0; k < items; ++k) on_value(p, binary_value(p, p.type));
                }
                end_row();
            }
        }
        if (pos_ < bytes_.size()) {
            log_warning(path_ + ": " + std::to_string(bytes_.size() - pos_) +
                        " bytes after the last element of the PLY file (from byte offset " +
                        std::to_string(pos_) + ") are ignored");
        }
    }

    // Faces to triangles, in the file's order.
    void triangulate() {
        std::vector<uint32_t>& out = result_.mesh.indices;
        out.reserve(corners_.size());
        size_t at = 0;
        for (const uint32_t n : face_sizes_) {
            triangulate_polygon(result_.mesh.positions, corners_.data() + at, n, out);
            at += n;
        }
    }

    const std::string& path_;
    std::string_view bytes_;
    MeshBudget& budget_;

    size_t pos_ = 0;  // next byte to read
    int line_ = 0;    // lines read so far
    bool line_unterminated_ = false;  // the last line read ends the file without a newline
    size_t body_ = 0;  // the first byte after the header
    Format format_ = Format::kAscii;
    std::vector<Element> elements_;
    std::optional<size_t> vertex_, face_;
    bool with_normals_ = false, with_uvs_ = false;

    const Element* row_element_ = nullptr;
    uint64_t row_ = 0;
    int row_line_ = 0;
    size_t row_offset_ = 0;
    std::array<double, 10> row_values_{};
    std::vector<uint32_t> face_corners_;

    std::vector<uint32_t> face_sizes_, corners_;
    MeshReadResult result_;
};

}  // namespace

MeshReadResult read_ply(const std::string& path, std::string_view bytes, MeshBudget& budget) {
    return PlyReader(path, bytes, budget).read();
}

}  // namespace caustica
