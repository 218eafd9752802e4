// Wavefront OBJ, the polygonal subset: "v", "vt", "vn" and "f" lines (face
// corners v, v/vt, v//vn, v/vt/vn; negative indices count back from the
// last vertex so far). "l" and "p" primitives are counted and skipped;
// grouping, smoothing and material statements (o, g, s, usemtl, mtllib, ...)
// are ignored: materials come from the scene file, so no other file is ever
// opened. Anything else is an error naming the line.
//
// Every face corner becomes a vertex of its own (position, and normal and
// texture coordinates when every corner has them), in the order of the
// faces, and each face is triangulated over its own corners.
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/io/mesh_readers.h"
#include "core/log.h"

namespace caustica {

namespace {

constexpr uint32_t kAbsent = std::numeric_limits<uint32_t>::max();

struct Corner {
    uint32_t v = kAbsent, vt = kAbsent, vn = kAbsent;  // counted from 0
};

struct Face {
    size_t first_corner;
    uint32_t corners;
    int line;
};

bool is_space(char c) { return c == ' ' || c == '\t'; }

std::vector<std::string_view> split_words(std::string_view line) {
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && is_space(line[i])) ++i;
        const size_t start = i;
        while (i < line.size() && !is_space(line[i])) ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

// Statements a mesh does not need; they are valid OBJ and are skipped.
bool is_ignored_statement(std::string_view key) {
    static constexpr std::string_view kIgnored[] = {
        "o",     "g",     "s",     "mg",   "usemtl", "mtllib", "usemap",  "maplib",
        "lod",   "bevel", "c_interp", "d_interp", "shadow_obj", "trace_obj", "ctech",
        "stech", "vp",    "cstype", "deg",  "bmat",   "step",   "curv",    "curv2",
        "surf",  "parm",  "trim",  "hole", "scrv",   "sp",     "end",     "con",
        "call",  "csh"};
    for (std::string_view k : kIgnored) {
        if (k == key) return true;
    }
    return false;
}

class ObjReader {
public:
    ObjReader(const std::string& path, std::string_view bytes, MeshBudget& budget)
        : path_(path), bytes_(bytes), budget_(budget) {}

    MeshReadResult read() {
        std::string_view line;
        while (next_statement(line)) parse_statement(line);
        check_forward_references();
        build();
        return std::move(result_);
    }

private:
    [[noreturn]] void fail(int line, const std::string& message) const {
        throw InputError(path_, line, "", message);
    }

    // The next physical line from pos_; "\n", "\r\n" and "\r" end a line.
    bool next_physical_line(std::string_view& line) {
        if (pos_ >= bytes_.size()) return false;
        size_t end = pos_;
        while (end < bytes_.size() && bytes_[end] != '\n' && bytes_[end] != '\r') ++end;
        line = bytes_.substr(pos_, end - pos_);
        if (end < bytes_.size() && bytes_[end] == '\r' && end + 1 < bytes_.size() &&
            bytes_[end + 1] == '\n') {
            ++end;
        }
        pos_ = end < bytes_.size() ? end + 1 : end;
        if (line_ < std::numeric_limits<int>::max()) ++line_;
        return true;
    }

    // The next statement: a line, joined with the following ones while it
    // ends in a backslash. statement_line_ is the line it starts on.
    bool next_statement(std::string_view& statement) {
        if (!next_physical_line(statement)) return false;
        statement_line_ = line_;
        if (statement.empty() || statement.back() != '\\') return true;
        joined_.assign(statement.substr(0, statement.size() - 1));
        std::string_view more;
        while (next_physical_line(more)) {
            joined_ += ' ';
            if (!more.empty() && more.back() == '\\') {
                joined_.append(more.substr(0, more.size() - 1));
                continue;
            }
            joined_.append(more);
            break;
        }
        statement = joined_;
        return true;
    }

    float coordinate(std::string_view token, const char* what) const {
        float value = 0;
        const NumberStatus status = parse_number(token, value);
        if (status == NumberStatus::kInvalid) {
            fail(statement_line_, std::string(what) + ": " + quote_token(token) +
                                      " is not a number");
        }
        if (status == NumberStatus::kOutOfRange) {
            value = std::numeric_limits<float>::infinity();
        }
        return value;
    }

    void parse_statement(std::string_view text) {
        const size_t hash = text.find('#');
        if (hash != std::string_view::npos) text = text.substr(0, hash);
        const std::vector<std::string_view> words = split_words(text);
        if (words.empty()) return;
        const std::string_view key = words[0];
        if (key == "v") {
            const std::string what = "vertex " + std::to_string(positions_.size() + 1) +
                                     " (counted from 1)";
            if (words.size() < 4) fail(statement_line_, what + " needs x, y and z");
            Vec3 p;
            for (int k = 0; k < 3; ++k) p[k] = coordinate(words[size_t(k) + 1], what.c_str());
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
                fail(statement_line_, what + " is not finite");
            }
            budget_.charge(path_, statement_line_, sizeof(Vec3), "the vertices");
            positions_.push_back(p);
        } else if (key == "vt") {
            const std::string what = "texture coordinate " + std::to_string(uvs_.size() + 1);
            if (words.size() < 2) fail(statement_line_, what + " needs u");
            Vec2 uv(coordinate(words[1], what.c_str()),
                    words.size() > 2 ? coordinate(words[2], what.c_str()) : 0.0f);
            budget_.charge(path_, statement_line_, sizeof(Vec2), "the texture coordinates");
            uvs_.push_back(uv);
        } else if (key == "vn") {
            const std::string what = "normal " + std::to_string(normals_.size() + 1);
            if (words.size() < 4) fail(statement_line_, what + " needs x, y and z");
            Vec3 n;
            for (int k = 0; k < 3; ++k) n[k] = coordinate(words[size_t(k) + 1], what.c_str());
            budget_.charge(path_, statement_line_, sizeof(Vec3), "the normals");
            normals_.push_back(n);
        } else if (key == "f") {
            parse_face(words);
        } else if (key == "l" || key == "p") {
            ++result_.skipped_primitives;
        } else if (!is_ignored_statement(key)) {
            fail(statement_line_, "unknown OBJ statement " + quote_token(key) +
                                      " (a mesh takes v, vt, vn and f lines)");
        }
    }

    // One index of a corner: counted from 1, or from the end when negative.
    uint32_t index(std::string_view token, size_t defined, const char* kind) const {
        int64_t value = 0;
        if (parse_number(token, value) != NumberStatus::kOk) {
            fail(statement_line_, std::string("face: the ") + kind + " index " +
                                      quote_token(token) + " is not an integer");
        }
        if (value == 0) {
            fail(statement_line_, std::string("face: ") + kind +
                                      " index 0 (OBJ indices count from 1)");
        }
        if (value < 0) {
            if (uint64_t(-(value + 1)) >= defined) {
                fail(statement_line_, std::string("face: the ") + kind + " index " +
                                          std::string(token) + " is out of range: only " +
                                          std::to_string(defined) + " are defined before it");
            }
            return uint32_t(int64_t(defined) + value);
        }
        if (uint64_t(value) > std::numeric_limits<uint32_t>::max() - 1) {
            fail(statement_line_, std::string("face: the ") + kind + " index " +
                                      std::string(token) + " is out of range");
        }
        return uint32_t(value - 1);  // checked against the totals at the end
    }

    void parse_face(const std::vector<std::string_view>& words) {
        const size_t n = words.size() - 1;
        if (n < 3) {
            fail(statement_line_, "a face needs at least 3 vertices, this one has " +
                                      std::to_string(n));
        }
        budget_.charge(path_, statement_line_, n * sizeof(Corner) + sizeof(Face),
                       "the faces");
        faces_.push_back({corners_.size(), uint32_t(n), statement_line_});
        for (size_t i = 1; i <= n; ++i) {
            const std::string_view word = words[i];
            Corner c;
            const size_t slash1 = word.find('/');
            const std::string_view v = word.substr(0, slash1);
            c.v = index(v, positions_.size(), "vertex");
            if (slash1 != std::string_view::npos) {
                const std::string_view rest = word.substr(slash1 + 1);
                const size_t slash2 = rest.find('/');
                const std::string_view vt = rest.substr(0, slash2);
                if (!vt.empty()) c.vt = index(vt, uvs_.size(), "texture coordinate");
                if (slash2 != std::string_view::npos) {
                    const std::string_view vn = rest.substr(slash2 + 1);
                    if (vn.empty() || vn.find('/') != std::string_view::npos) {
                        fail(statement_line_, "face: the corner " + quote_token(word) +
                                                  " is not v, v/vt, v//vn or v/vt/vn");
                    }
                    c.vn = index(vn, normals_.size(), "normal");
                }
            }
            corners_.push_back(c);
        }
    }

    // Positive indices may name a vertex defined further down.
    void check_forward_references() const {
        for (const Face& f : faces_) {
            for (uint32_t k = 0; k < f.corners; ++k) {
                const Corner& c = corners_[f.first_corner + k];
                const auto check = [&](uint32_t i, size_t defined, const char* kind) {
                    if (i != kAbsent && i >= defined) {
                        fail(f.line, std::string("face: the ") + kind + " index " +
                                         std::to_string(uint64_t(i) + 1) +
                                         " is out of range: the file has " +
                                         std::to_string(defined));
                    }
                };
                check(c.v, positions_.size(), "vertex");
                check(c.vt, uvs_.size(), "texture coordinate");
                check(c.vn, normals_.size(), "normal");
            }
        }
    }

    void build() {
        size_t with_vt = 0, with_vn = 0;
        for (const Corner& c : corners_) {
            with_vt += c.vt != kAbsent;
            with_vn += c.vn != kAbsent;
        }
        const bool uvs = with_vt > 0 && with_vt == corners_.size();
        const bool normals = with_vn > 0 && with_vn == corners_.size();
        if (with_vn > 0 && !normals) {
            log_warning(path_ + ": " + std::to_string(corners_.size() - with_vn) + " of " +
                        std::to_string(corners_.size()) +
                        " face corners have no normal; ignoring the file's normals");
        }
        if (with_vt > 0 && !uvs) {
            log_warning(path_ + ": " + std::to_string(corners_.size() - with_vt) + " of " +
                        std::to_string(corners_.size()) +
                        " face corners have no texture coordinates; ignoring the file's UVs");
        }
        if (corners_.size() > std::numeric_limits<uint32_t>::max()) {
            fail(0, std::to_string(corners_.size()) +
                        " face corners are more than 32-bit indices can address");
        }
        TriangleMeshData& mesh = result_.mesh;
        budget_.charge(path_, 0,
                       corners_.size() * (sizeof(Vec3) + (normals ? sizeof(Vec3) : 0) +
                                          (uvs ? sizeof(Vec2) : 0) + 3 * sizeof(uint32_t)),
                       std::to_string(corners_.size()) + " face corners");
        mesh.positions.reserve(corners_.size());
        if (normals) mesh.normals.reserve(corners_.size());
        if (uvs) mesh.uvs.reserve(corners_.size());
        mesh.indices.reserve(3 * corners_.size());
        std::vector<uint32_t> local;
        for (const Face& f : faces_) {
            local.clear();
            for (uint32_t k = 0; k < f.corners; ++k) {
                const Corner& c = corners_[f.first_corner + k];
                local.push_back(uint32_t(mesh.positions.size()));
                mesh.positions.push_back(positions_[c.v]);
                if (normals) mesh.normals.push_back(normals_[c.vn]);
                if (uvs) mesh.uvs.push_back(uvs_[c.vt]);
            }
            triangulate_polygon(mesh.positions, local.data(), local.size(), mesh.indices);
        }
    }

    const std::string& path_;
    std::string_view bytes_;
    MeshBudget& budget_;

    size_t pos_ = 0;
    int line_ = 0;
    int statement_line_ = 0;
    std::string joined_;

    std::vector<Vec3> positions_, normals_;
    std::vector<Vec2> uvs_;
    std::vector<Corner> corners_;
    std::vector<Face> faces_;
    MeshReadResult result_;
};

}  // namespace

MeshReadResult read_obj(const std::string& path, std::string_view bytes, MeshBudget& budget) {
    return ObjReader(path, bytes, budget).read();
}

}  // namespace caustica
