// The triangle list a mesh file is read into (core/io/mesh_io.h), apart from
// the loader so that the format readers (core/io/mesh_readers.h) can fill it
// without depending on the loader that calls them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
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

// Every triangle of a list of three indices each wound the other way, so
// that its other side faces out.
template <typename Index>
void reverse_winding(std::vector<Index>& indices) {
    for (size_t i = 0; i + 2 < indices.size(); i += 3) std::swap(indices[i + 1], indices[i + 2]);
}

}  // namespace caustica
