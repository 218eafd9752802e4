// Triangle mesh files (Wavefront OBJ; PLY ASCII and binary) read through
// Assimp, the only place that talks to it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"

namespace caustica {

struct TriangleMeshData {
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;   // per vertex, empty when the file has none
    std::vector<Vec2> uvs;       // per vertex, empty when the file has none
    std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise seen from outside
    size_t dropped_degenerate = 0;  // zero-area triangles removed at load
    size_t triangle_count() const { return indices.size() / 3; }
};

// Loads every mesh in the file into one triangle list (polygons are
// triangulated, vertices are not welded, no normals are invented). Throws
// InputError naming the path for a missing or unreadable file, an empty mesh,
// or a NaN or infinite vertex (with the vertex index). Degenerate triangles
// (repeated index or zero area) are dropped and counted.
TriangleMeshData load_mesh(const std::string& path);

// Whether load_mesh drops the triangle (a, b, c): a repeated index, or zero
// area, |e0 x e1| <= 1e-12 (longest edge)^2 evaluated in double.
bool is_degenerate(const std::vector<Vec3>& positions, uint32_t a, uint32_t b, uint32_t c);

}  // namespace caustica
