#include "apps/meshgen/ply_write.h"

#include <bit>
#include <cstdint>
#include <stdexcept>

#include "core/io/image_io.h"

namespace caustica::meshgen {

namespace {

void put_u32_le(uint32_t bits, std::string& out) {
    for (int k = 0; k < 4; ++k) out.push_back(char((bits >> (8 * k)) & 0xffu));
}

}  // namespace

std::string ply_bytes(const TriMesh& mesh, const std::string& comment) {
    std::string out = "ply\nformat binary_little_endian 1.0\n";
    if (!comment.empty()) out += "comment " + comment + "\n";
    out += "element vertex " + std::to_string(mesh.positions.size()) +
           "\nproperty float x\nproperty float y\nproperty float z\n"
           "element face " +
           std::to_string(mesh.triangles.size()) +
           "\nproperty list uchar int vertex_indices\nend_header\n";
    out.reserve(out.size() + mesh.positions.size() * 12 + mesh.triangles.size() * 13);
    for (const Vec3& p : mesh.positions) {
        for (int k = 0; k < 3; ++k) put_u32_le(std::bit_cast<uint32_t>(p[k]), out);
    }
    for (const glm::uvec3& t : mesh.triangles) {
        out.push_back(char(3));
        for (int k = 0; k < 3; ++k) put_u32_le(t[k], out);
    }
    return out;
}

void write_ply(const std::string& path, const TriMesh& mesh, const std::string& comment) {
    if (comment.find('\n') != std::string::npos) {
        throw std::invalid_argument("write_ply: the comment has a line break");
    }
    write_text_file_atomic(path, ply_bytes(mesh, comment));
}

}  // namespace caustica::meshgen
