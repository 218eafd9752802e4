// Writes a TriMesh as binary little-endian PLY (vertex x, y, z as float;
// faces as "list uchar int vertex_indices"), a layout core/io/mesh_io reads
// back exactly.
#pragma once

#include <string>

#include "apps/meshgen/tri_mesh.h"

namespace caustica::meshgen {

// The PLY file's bytes; `comment` (one line) goes into the header.
std::string ply_bytes(const TriMesh& mesh, const std::string& comment);

// Writes ply_bytes atomically with core's write_text_file_atomic: into a
// temporary file beside `path`, then renamed over it, so that a reader never
// sees a partial file and a failed write leaves neither the target changed
// nor a temporary behind. Throws std::runtime_error naming the path.
void write_ply(const std::string& path, const TriMesh& mesh, const std::string& comment);

}  // namespace caustica::meshgen
