// Triangle meshes through Assimp (the only file that includes it).
//
// Only aiProcess_Triangulate and aiProcess_ValidateDataStructure are asked
// for: no vertex joining, no generated normals, no reordering, so winding and
// positions are those of the file. Node transforms are applied here (OBJ and
// PLY give an identity hierarchy; other formats Assimp reads may not), and a
// mirroring transform flips the winding back so that counter-clockwise stays
// outward.
//
// NaN and infinity: Assimp 5.2's parser (fast_atoreal_move) reads "nan",
// "inf" and "-inf" tokens in ASCII PLY and OBJ as the IEEE values, and binary
// PLY copies the bits, so a non-finite vertex reaches us intact and is found
// by checking the loaded positions; no pre-scan of the text is needed.
// Assimp's PLY vertices keep the file's order (the reported index is the
// file's), but its OBJ reader copies one vertex per face corner, so for OBJ
// the offending "v" line is looked up in the text, on the error path only.
#include "core/mesh_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/log.h"

namespace caustica {

namespace {

namespace fs = std::filesystem;

struct MeshInstance {
    const aiMesh* mesh;
    unsigned mesh_index;
    aiMatrix4x4 worldFromObject;
};

void collect_instances(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                       std::vector<MeshInstance>& out) {
    const aiMatrix4x4 worldFromNode = parent * node.mTransformation;
    for (unsigned i = 0; i < node.mNumMeshes; ++i) {
        const unsigned m = node.mMeshes[i];
        if (m < scene.mNumMeshes) out.push_back({scene.mMeshes[m], m, worldFromNode});
    }
    for (unsigned i = 0; i < node.mNumChildren; ++i) {
        collect_instances(scene, *node.mChildren[i], worldFromNode, out);
    }
}

std::string format_vec(const aiVector3D& v) {
    std::ostringstream out;
    out << "(" << v.x << ", " << v.y << ", " << v.z << ")";
    return out.str();
}

bool is_finite(const aiVector3D& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

bool has_obj_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".obj";
}

// The first "v x y z" line of an OBJ file with a non-finite coordinate, as
// (line number, vertex number counted from 1 as in "f" lines).
std::optional<std::pair<int, size_t>> find_nonfinite_obj_vertex(const std::string& path) {
    std::ifstream in(path);
    std::string line;
    size_t vertex = 0;
    for (int line_number = 1; std::getline(in, line); ++line_number) {
        const size_t start = line.find_first_not_of(" \t");
        if (start == std::string::npos || line.compare(start, 1, "v") != 0) continue;
        if (start + 1 >= line.size() || (line[start + 1] != ' ' && line[start + 1] != '\t')) {
            continue;  // vt, vn, vp
        }
        ++vertex;
        const char* p = line.c_str() + start + 1;
        for (int k = 0; k < 3; ++k) {
            char* end = nullptr;
            const float value = std::strtof(p, &end);
            if (end == p) break;
            if (!std::isfinite(value)) return std::pair{line_number, vertex};
            p = end;
        }
    }
    return std::nullopt;
}

[[noreturn]] void throw_nonfinite_vertex(const std::string& path, const aiScene& scene,
                                         const MeshInstance& instance, unsigned v,
                                         const aiVector3D& position) {
    if (has_obj_extension(path)) {
        if (const auto found = find_nonfinite_obj_vertex(path)) {
            throw InputError(
                path, found->first, "",
                "vertex " + std::to_string(found->second) + " (counted from 1) is not finite");
        }
    }
    std::string where = "vertex " + std::to_string(v) + " (counted from 0)";
    if (scene.mNumMeshes > 1) {
        where += " of mesh " + std::to_string(instance.mesh_index);
        if (instance.mesh->mName.length > 0)
            where += " '" + std::string(instance.mesh->mName.C_Str()) + "'";
    }
    throw InputError(path, 0, "", where + " is not finite: " + format_vec(position));
}

// Appends one mesh instance: positions (and normals/UVs when wanted) in world
// space, and its triangles. Point and line primitives are counted in
// `skipped_primitives`.
void append_instance(const std::string& path, const aiScene& scene, const MeshInstance& inst,
                     bool with_normals, bool with_uvs, TriangleMeshData& data,
                     size_t& skipped_primitives) {
    const aiMesh& mesh = *inst.mesh;
    const bool identity = inst.worldFromObject == aiMatrix4x4();
    const aiMatrix3x3 normalFromObject = aiMatrix3x3(inst.worldFromObject).Inverse().Transpose();
    const bool mirrored = inst.worldFromObject.Determinant() < 0;

    const size_t base = data.positions.size();
    if (base + mesh.mNumVertices > std::numeric_limits<uint32_t>::max()) {
        throw InputError(path, 0, "", "too many vertices for 32-bit indices");
    }
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D p =
            identity ? mesh.mVertices[v] : inst.worldFromObject * mesh.mVertices[v];
        if (!is_finite(mesh.mVertices[v]) || !is_finite(p)) {
            throw_nonfinite_vertex(path, scene, inst, v, mesh.mVertices[v]);
        }
        data.positions.emplace_back(p.x, p.y, p.z);
        if (with_normals) {
            aiVector3D n = identity ? mesh.mNormals[v] : normalFromObject * mesh.mNormals[v];
            data.normals.emplace_back(n.x, n.y, n.z);
        }
        if (with_uvs) {
            const aiVector3D& uv = mesh.mTextureCoords[0][v];
            data.uvs.emplace_back(uv.x, uv.y);
        }
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices != 3) {
            ++skipped_primitives;
            continue;
        }
        for (int k = 0; k < 3; ++k) {
            if (face.mIndices[k] >= mesh.mNumVertices) {
                throw InputError(path, 0, "",
                                 "face " + std::to_string(f) + " has vertex index " +
                                     std::to_string(face.mIndices[k]) + " out of range");
            }
        }
        const uint32_t a = uint32_t(base + face.mIndices[0]);
        const uint32_t b = uint32_t(base + face.mIndices[mirrored ? 2 : 1]);
        const uint32_t c = uint32_t(base + face.mIndices[mirrored ? 1 : 2]);
        data.indices.insert(data.indices.end(), {a, b, c});
    }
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
    std::error_code ec;
    if (!fs::is_regular_file(path, ec) || !std::ifstream(path)) {
        throw InputError(path, 0, "", "cannot open mesh file");
    }
    Assimp::Importer importer;
    const aiScene* scene =
        importer.ReadFile(path, aiProcess_Triangulate | aiProcess_ValidateDataStructure);
    if (!scene)
        throw InputError(path, 0, "",
                         std::string("cannot read mesh: ") + importer.GetErrorString());
    if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) {
        throw InputError(path, 0, "", "cannot read mesh: incomplete scene");
    }

    std::vector<MeshInstance> instances;
    if (scene->mRootNode) {
        collect_instances(*scene, *scene->mRootNode, aiMatrix4x4(), instances);
    } else {
        for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
            instances.push_back({scene->mMeshes[m], m, aiMatrix4x4()});
        }
    }
    bool with_normals = !instances.empty(), with_uvs = !instances.empty();
    for (const MeshInstance& inst : instances) {
        with_normals = with_normals && inst.mesh->HasNormals();
        with_uvs = with_uvs && inst.mesh->HasTextureCoords(0);
    }

    TriangleMeshData data;
    size_t skipped_primitives = 0;
    for (const MeshInstance& inst : instances) {
        append_instance(path, *scene, inst, with_normals, with_uvs, data, skipped_primitives);
    }
    if (skipped_primitives > 0) {
        log_warning(path + ": ignored " + std::to_string(skipped_primitives) +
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
    return data;
}

}  // namespace caustica
