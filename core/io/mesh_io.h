// Triangle mesh files: PLY (ASCII, binary little and big endian, or either
// gzipped) and Wavefront OBJ, read by the checked readers of
// core/io/mesh_readers.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/io/mesh_data.h"
#include "core/math.h"

namespace caustica {

// Loads the mesh of a .ply, .ply.gz or .obj file (by its extension, in any
// case; a .ply.gz decompressed in memory within the budget) into
// one triangle list (polygons are triangulated, vertices are not welded, no
// normals are invented). Throws InputError naming the path for another
// extension, a missing file or one that is not a regular file, a truncated
// or inconsistent file (with the line or byte offset and what is wrong), an
// index out of range, a file whose contents would need more than half the
// physical memory, an empty mesh, or a NaN or infinite vertex (with the
// vertex index). Degenerate triangles (repeated index or zero area) are
// dropped and counted.
TriangleMeshData load_mesh(const std::string& path);
// The same within `memory_budget` bytes (file and mesh) instead.
TriangleMeshData load_mesh(const std::string& path, uint64_t memory_budget);

// Whether load_mesh drops the triangle (a, b, c): a repeated index, or zero
// area, |e0 x e1| <= 1e-12 (longest edge)^2 evaluated in double.
bool is_degenerate(const std::vector<Vec3>& positions, uint32_t a, uint32_t b, uint32_t c);

}  // namespace caustica
