#include "apps/meshgen/ply_write.h"

#include <unistd.h>

#include <atomic>
#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace caustica::meshgen {

namespace {

namespace fs = std::filesystem;

void put_u32_le(uint32_t bits, std::string& out) {
    for (int k = 0; k < 4; ++k) out.push_back(char((bits >> (8 * k)) & 0xffu));
}

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
    throw std::runtime_error("cannot write PLY '" + path + "': " + reason);
}

std::string temporary_sibling(const std::string& path) {
    static std::atomic<uint64_t> counter{0};
    const fs::path target(path);
    std::string name(".");
    name.append(target.filename().string())
        .append(".tmp-")
        .append(std::to_string(::getpid()))
        .append("-")
        .append(std::to_string(counter.fetch_add(1)));
    return (target.parent_path() / name).string();
}

void write_file(const std::string& path, const std::string& temp, const std::string& bytes) {
    std::FILE* file = std::fopen(temp.c_str(), "wb");
    if (!file) fail(path, std::strerror(errno));
    const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
    const int write_errno = errno;
    const bool closed = std::fclose(file) == 0;
    if (!written || !closed) {
        const int reason = written ? errno : write_errno;
        std::remove(temp.c_str());
        fail(path, std::strerror(reason));
    }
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
    if (comment.find('\n') != std::string::npos) fail(path, "the comment has a line break");
    const std::string bytes = ply_bytes(mesh, comment);
    const std::string temp = temporary_sibling(path);
    write_file(path, temp, bytes);
    std::error_code ec;
    fs::rename(temp, path, ec);
    if (ec) {
        const std::string reason = ec.message();
        fs::remove(temp, ec);
        fail(path, "cannot rename the temporary file: " + reason);
    }
}

}  // namespace caustica::meshgen
