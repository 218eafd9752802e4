// Triangle meshes: PLY and OBJ through the checked readers of
// core/io/mesh_readers.h, which see the whole file in memory (read once,
// bounded by its size), so a truncated, inconsistent or hostile file is an
// InputError and never a hang. Positions, winding and vertex order are those
// of the file: no vertices are joined, no normals generated, nothing is
// reordered; an OBJ face corner is a vertex of its own.
#include "core/io/mesh_io.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/gzip.h"
#include "core/io/mesh_readers.h"
#include "core/log.h"

namespace caustica {

namespace {

namespace fs = std::filesystem;

enum class MeshFormat { kPly, kObj };

// The format by the extension; `gzipped` for a .ply.gz (as pbrt-v4 reads).
MeshFormat format_of(const std::string& path, bool& gzipped) {
    std::string ext = lowercase_extension(path);
    gzipped = ext == ".gz";
    if (gzipped) ext = lowercase_extension(path.substr(0, path.size() - 3)) + ext;
    if (ext == ".ply" || ext == ".ply.gz") return MeshFormat::kPly;
    if (ext == ".obj") return MeshFormat::kObj;
    throw InputError(path, 0, "",
                     (ext.empty() ? std::string("a mesh file without an extension")
                                  : "unsupported mesh format '" + ext + "'") +
                         ": meshes are PLY (.ply, ASCII or binary, or gzipped .ply.gz) or Wavefront OBJ (.obj)");
}

// Per-vertex normals and UVs are kept only when all of them are usable.
// Normals are normalised (they may have passed through a scaling transform).
void sanitize_attributes(const std::string& path, TriangleMeshData& data) {
    for (Vec3& n : data.normals) {
        const float length = glm::length(n);
        if (!std::isfinite(length) || length == 0.0f) {
            log_warning(path + ": zero or non-finite vertex normals; ignoring the file's normals");
            data.normals.clear();
            break;
        }
        n /= length;
    }
    for (const Vec2& uv : data.uvs) {
        if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) {
            log_warning(path + ": non-finite texture coordinates; ignoring the file's UVs");
            data.uvs.clear();
            break;
        }
    }
}

void drop_degenerate(TriangleMeshData& data) {
    size_t kept = 0;
    for (size_t t = 0; t < data.indices.size(); t += 3) {
        const uint32_t a = data.indices[t], b = data.indices[t + 1], c = data.indices[t + 2];
        if (is_degenerate(data.positions, a, b, c)) {
            ++data.dropped_degenerate;
            continue;
        }
        data.indices[kept++] = a;
        data.indices[kept++] = b;
        data.indices[kept++] = c;
    }
    data.indices.resize(kept);
}

}  // namespace

bool is_degenerate(const std::vector<Vec3>& positions, uint32_t a, uint32_t b, uint32_t c) {
    if (a == b || b == c || a == c) return true;
    const DVec3 pa(positions[a]), pb(positions[b]), pc(positions[c]);
    const DVec3 e0 = pb - pa, e1 = pc - pa, e2 = pc - pb;
    const double longest_sq =
        std::max(glm::dot(e0, e0), std::max(glm::dot(e1, e1), glm::dot(e2, e2)));
    return glm::length(glm::cross(e0, e1)) <= 1e-12 * longest_sq;
}

TriangleMeshData load_mesh(const std::string& path) {
    return load_mesh(path, input_memory_budget());
}

TriangleMeshData load_mesh(const std::string& path, uint64_t memory_budget) {
    bool gzipped = false;
    const MeshFormat format = format_of(path, gzipped);
    std::string bytes = read_input_file(path, "mesh file", memory_budget);
    // Decompressed in memory, within what the budget leaves beside the file.
    if (gzipped) bytes = gunzip(path, bytes, memory_budget - bytes.size());
    MeshBudget budget(memory_budget - bytes.size());
    MeshReadResult read = format == MeshFormat::kPly ? read_ply(path, bytes, budget)
                                                     : read_obj(path, bytes, budget);
    TriangleMeshData& data = read.mesh;
    if (read.skipped_primitives > 0) {
        log_warning(path + ": ignored " + std::to_string(read.skipped_primitives) +
                    " point and line primitives");
    }
    sanitize_attributes(path, data);
    if (data.indices.empty()) throw InputError(path, 0, "", "mesh has no triangles");
    drop_degenerate(data);
    if (data.indices.empty()) {
        throw InputError(
            path, 0, "",
            "all " + std::to_string(data.dropped_degenerate) + " triangles are degenerate");
    }
    if (data.dropped_degenerate > 0) {
        log_info(path + ": dropped " + std::to_string(data.dropped_degenerate) +
                 " degenerate triangles");
    }
    return std::move(data);
}

}  // namespace caustica
