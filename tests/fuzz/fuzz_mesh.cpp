// libFuzzer target for the mesh readers (core/io/mesh_readers.h): the first
// byte chooses the reader (0 mod 3: PLY, 1: OBJ, 2: a gzipped PLY, inflated
// by core/io/gzip.h as a .ply.gz is), the rest is the file. A
// reader may return a mesh or throw InputError; anything else (another
// exception, a crash, a sanitizer report, a hang, unbounded memory) is a
// finding. Every returned mesh must index only its own vertices.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "core/error.h"
#include "core/io/gzip.h"
#include "core/io/mesh_readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size == 0) return 0;
    const int reader = data[0] % 3;
    const bool obj = reader == 1;
    std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
    const std::string path = obj ? "fuzz.obj" : reader == 2 ? "fuzz.ply.gz" : "fuzz.ply";
    caustica::MeshBudget budget(uint64_t(256) << 20);
    try {
        std::string inflated;
        if (reader == 2) {
            inflated = caustica::gunzip(path, bytes, uint64_t(64) << 20);
            bytes = inflated;
        }
        const caustica::MeshReadResult r = obj ? caustica::read_obj(path, bytes, budget)
                                               : caustica::read_ply(path, bytes, budget);
        const caustica::TriangleMeshData& m = r.mesh;
        if (m.indices.size() % 3 != 0) std::abort();
        if (!m.normals.empty() && m.normals.size() != m.positions.size()) std::abort();
        if (!m.uvs.empty() && m.uvs.size() != m.positions.size()) std::abort();
        for (const uint32_t i : m.indices) {
            if (i >= m.positions.size()) std::abort();
        }
    } catch (const caustica::InputError&) {
    }
    return 0;
}
