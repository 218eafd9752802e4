// The checked mesh readers behind load_mesh (core/io/mesh_io.h): PLY (ASCII,
// binary little and big endian) and Wavefront OBJ, parsed from the file's
// bytes already in memory. Every count a file declares is checked against
// the bytes that follow it and against a memory budget before anything is
// allocated for it, every index against the vertices, every number against
// its type, so a truncated, inconsistent or oversized file is an InputError
// naming the file, the line (text) or byte offset (binary), the element and
// what is wrong, and no input can make a reader loop or grow without bound.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/io/mesh_data.h"
#include "core/math.h"

namespace caustica {

// What a mesh being read may take in memory, in bytes; the readers refuse a
// file whose declared or parsed contents would need more.
class MeshBudget {
public:
    explicit MeshBudget(uint64_t bytes) : limit_(bytes) {}
    // Throws InputError(path, line, ...) when `bytes` more would exceed the
    // budget; `what` says what needs them ("6002 vertices").
    void charge(const std::string& path, int line, uint64_t bytes, const std::string& what);
    uint64_t limit() const { return limit_; }

private:
    uint64_t limit_;
    uint64_t used_ = 0;
};

struct MeshReadResult {
    TriangleMeshData mesh;          // dropped_degenerate still 0
    size_t skipped_primitives = 0;  // point and line primitives, not rendered
};

MeshReadResult read_ply(const std::string& path, std::string_view bytes, MeshBudget& budget);
MeshReadResult read_obj(const std::string& path, std::string_view bytes, MeshBudget& budget);

// Appends the triangles of the polygon with `n` corners (vertex indices) to
// `out`, keeping its winding: a triangle as it is; a quadrilateral as two
// triangles fanned from its concave corner if it has one, else from its
// first; a larger polygon fanned from its first corner (it must be convex).
// Polygons with fewer than three corners add nothing.
void triangulate_polygon(const std::vector<Vec3>& positions, const uint32_t* corners, size_t n,
                         std::vector<uint32_t>& out);

// Numbers in text: the whole token must be the number (a leading '+' is
// allowed; "nan" and "inf" are read as such). kOutOfRange: a float or double
// beyond its type's range (an underflow gives zero or a subnormal), an
// integer beyond int64.
enum class NumberStatus { kOk, kInvalid, kOutOfRange };
NumberStatus parse_number(std::string_view token, float& out);
NumberStatus parse_number(std::string_view token, double& out);
NumberStatus parse_number(std::string_view token, int64_t& out);

// `text` for an error message: at most 40 characters, control and non-ASCII
// bytes escaped, in single quotes.
std::string quote_token(std::string_view text);

}  // namespace caustica
