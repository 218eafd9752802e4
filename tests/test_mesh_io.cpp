// Tests of core/io/mesh_io: OBJ and PLY (ASCII, binary little and big endian),
// degenerate triangles, input errors, and the readers against Assimp 5.2
// (the loader before them) on every shipped mesh.
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Importer.hpp>

#include <array>
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/mesh_io.h"
#include "core/io/mesh_readers.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;

class MeshIoTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("caustica_mesh_io_" + std::to_string(::getpid()) + "_" + info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string write(const std::string& name, const std::string& content) const {
        const std::string path = (dir_ / name).string();
        std::ofstream(path, std::ios::binary) << content;
        return path;
    }

    fs::path dir_;
};

// The message of the InputError that load_mesh(path) throws ("" if none).
std::string load_error(const std::string& path) {
    try {
        load_mesh(path);
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), path);
        return e.what();
    }
    ADD_FAILURE() << "load_mesh(" << path << ") did not throw InputError";
    return "";
}

Vec3 vertex(const TriangleMeshData& mesh, size_t triangle, int corner) {
    return mesh.positions.at(mesh.indices.at(triangle * 3 + size_t(corner)));
}

Vec3 triangle_normal(const TriangleMeshData& mesh, size_t triangle) {
    const Vec3 a = vertex(mesh, triangle, 0), b = vertex(mesh, triangle, 1),
               c = vertex(mesh, triangle, 2);
    return glm::cross(b - a, c - a);
}

const char* kPlyHeader =
    "element vertex 4\n"
    "property float x\nproperty float y\nproperty float z\n"
    "element face 2\n"
    "property list uchar int vertex_indices\n"
    "end_header\n";

// Binary PLY of the unit square (two triangles, counter-clockwise seen from +z).
std::string binary_square_ply(std::endian order) {
    std::string out =
        std::string("ply\nformat ") +
        (order == std::endian::little ? "binary_little_endian" : "binary_big_endian") + " 1.0\n" +
        kPlyHeader;
    const auto put32 = [&](uint32_t bits) {
        for (int k = 0; k < 4; ++k) {
            const int shift = order == std::endian::little ? 8 * k : 8 * (3 - k);
            out.push_back(char((bits >> shift) & 0xffu));
        }
    };
    const float xyz[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    for (float v : xyz) put32(std::bit_cast<uint32_t>(v));
    for (const auto& face : {std::array<uint32_t, 3>{0, 1, 2}, std::array<uint32_t, 3>{0, 2, 3}}) {
        out.push_back(char(3));
        for (uint32_t i : face) put32(i);
    }
    return out;
}

void expect_unit_square(const TriangleMeshData& mesh) {
    ASSERT_EQ(mesh.triangle_count(), 2u);
    EXPECT_EQ(mesh.dropped_degenerate, 0u);
    for (size_t t = 0; t < 2; ++t) {
        const Vec3 n = triangle_normal(mesh, t);
        EXPECT_FLOAT_EQ(n.z, 1.0f) << "triangle " << t << " should face +z";
        EXPECT_EQ(n.x, 0.0f);
        EXPECT_EQ(n.y, 0.0f);
    }
}

TEST_F(MeshIoTest, ObjQuadIsTriangulatedKeepingWinding) {
    const std::string path = write("quad.obj",
                                   "# unit square\n"
                                   "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                   "f 1 2 3 4\n");
    const TriangleMeshData mesh = load_mesh(path);
    expect_unit_square(mesh);
    EXPECT_TRUE(mesh.normals.empty()) << "no normals may be invented";
    EXPECT_TRUE(mesh.uvs.empty());
}

TEST_F(MeshIoTest, ObjNormalsAndUvsAreKept) {
    const std::string path = write("uv.obj",
                                   "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                   "vt 0 0\nvt 1 0\nvt 0 0.5\n"
                                   "vn 0 0 2\n"
                                   "f 1/1/1 2/2/1 3/3/1\n");
    const TriangleMeshData mesh = load_mesh(path);
    ASSERT_EQ(mesh.triangle_count(), 1u);
    ASSERT_EQ(mesh.normals.size(), mesh.positions.size());
    ASSERT_EQ(mesh.uvs.size(), mesh.positions.size());
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        EXPECT_EQ(mesh.normals[i], Vec3(0, 0, 1));  // normalised
    }
    const uint32_t third = mesh.indices[2];
    EXPECT_EQ(mesh.positions[third], Vec3(0, 1, 0));
    EXPECT_EQ(mesh.uvs[third], Vec2(0, 0.5f));
}

TEST_F(MeshIoTest, ObjObjectsAreMerged) {
    const std::string path = write("two.obj",
                                   "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
                                   "o b\nv 0 0 5\nv 1 0 5\nv 0 1 5\nf 4 5 6\n");
    const TriangleMeshData mesh = load_mesh(path);
    ASSERT_EQ(mesh.triangle_count(), 2u);
    EXPECT_EQ(vertex(mesh, 1, 0).z, 5.0f);
}

TEST_F(MeshIoTest, AsciiPly) {
    const std::string path =
        write("square.ply", std::string("ply\nformat ascii 1.0\n") + kPlyHeader +
                                "0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
                                "3 0 1 2\n3 0 2 3\n");
    const TriangleMeshData mesh = load_mesh(path);
    expect_unit_square(mesh);
    EXPECT_EQ(mesh.positions.size(), 4u);
}

TEST_F(MeshIoTest, BinaryLittleEndianPly) {
    expect_unit_square(load_mesh(write("le.ply", binary_square_ply(std::endian::little))));
}

TEST_F(MeshIoTest, BinaryBigEndianPly) {
    expect_unit_square(load_mesh(write("be.ply", binary_square_ply(std::endian::big))));
}

TEST_F(MeshIoTest, DegenerateTrianglesAreDroppedAndCounted) {
    const std::string path = write("degenerate.ply",
                                   "ply\nformat ascii 1.0\n"
                                   "element vertex 5\n"
                                   "property float x\nproperty float y\nproperty float z\n"
                                   "element face 4\n"
                                   "property list uchar int vertex_indices\n"
                                   "end_header\n"
                                   "0 0 0\n1 0 0\n1 1 0\n2 0 0\n1 0 0\n"
                                   "3 0 1 2\n"    // good
                                   "3 0 1 3\n"    // collinear: zero area
                                   "3 0 2 2\n"    // repeated index
                                   "3 0 1 4\n");  // two vertices at the same point
    const TriangleMeshData mesh = load_mesh(path);
    EXPECT_EQ(mesh.triangle_count(), 1u);
    EXPECT_EQ(mesh.dropped_degenerate, 3u);
    EXPECT_EQ(triangle_normal(mesh, 0), Vec3(0, 0, 1));
}

TEST_F(MeshIoTest, ThinButValidTriangleIsKept) {
    // Area / longest edge^2 = 1e-6, far above the 1e-12 threshold.
    const std::string path = write("thin.obj", "v 0 0 0\nv 1000 0 0\nv 500 1 0\nf 1 2 3\n");
    EXPECT_EQ(load_mesh(path).triangle_count(), 1u);
}

TEST_F(MeshIoTest, NanVertexInPlyIsAnInputError) {
    const std::string path = write("nan.ply", std::string("ply\nformat ascii 1.0\n") + kPlyHeader +
                                                  "0 0 0\n1 0 0\n1 nan 0\n0 1 0\n"
                                                  "3 0 1 2\n3 0 2 3\n");
    const std::string message = load_error(path);
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("vertex 2 "), std::string::npos) << message;
    EXPECT_NE(message.find("not finite"), std::string::npos) << message;
}

TEST_F(MeshIoTest, InfVertexInBinaryPlyIsAnInputError) {
    std::string data = binary_square_ply(std::endian::little);
    const float inf = std::numeric_limits<float>::infinity();
    const size_t header = data.find("end_header\n") + std::strlen("end_header\n");
    std::memcpy(&data[header + 3 * 4 * 3], &inf, 4);  // x of vertex 3
    const std::string message = load_error(write("inf.ply", data));
    EXPECT_NE(message.find("vertex 3 "), std::string::npos) << message;
}

TEST_F(MeshIoTest, NanVertexInObjNamesFileVertexAndLine) {
    const std::string path =
        write("nan.obj", "# comment\nv 0 0 0\nv 1 0 0\nvn 0 0 1\nv 1 1 -nan\nf 3 2 1\n");
    const std::string message = load_error(path);
    EXPECT_NE(message.find(path + ":5:"), std::string::npos) << message;
    EXPECT_NE(message.find("vertex 3 "), std::string::npos) << message;
}

TEST_F(MeshIoTest, MissingFileIsAnInputError) {
    const std::string path = (dir_ / "absent.obj").string();
    const std::string message = load_error(path);
    EXPECT_NE(message.find("cannot open"), std::string::npos) << message;
}

TEST_F(MeshIoTest, UnparsableAndEmptyFilesAreInputErrors) {
    load_error(write("garbage.ply", "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n?\n"));
    load_error(write("empty.obj", ""));
    load_error(write("points.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\n"));
    load_error(write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"));
    load_error(write("badindex.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n"));
}

fs::path shared_dir() {
    if (const char* env = std::getenv("CAUSTICA_SHARED_DIR")) return env;
#ifdef CAUSTICA_SOURCE_DIR
    return fs::path(CAUSTICA_SOURCE_DIR) / ".." / "shared";
#else
    return {};
#endif
}

TEST(MeshIoSharedTest, WineglassLoadsCompletely) {
    const fs::path path = shared_dir() / "scenes" / "meshes" / "wineglass.ply";
    if (shared_dir().empty() || !fs::exists(path)) {
        GTEST_SKIP() << "shared scenes not found (" << path << ")";
    }
    const TriangleMeshData mesh = load_mesh(path.string());
    EXPECT_EQ(mesh.positions.size(), 6002u);
    EXPECT_EQ(mesh.triangle_count(), 12000u);
    EXPECT_EQ(mesh.dropped_degenerate, 0u);
    for (const Vec3& p : mesh.positions) ASSERT_TRUE(is_finite(p));
}

// ---- the readers against Assimp --------------------------------------------

void collect_assimp(const aiScene& scene, const aiNode& node, TriangleMeshData& out) {
    for (unsigned i = 0; i < node.mNumMeshes; ++i) {
        const aiMesh& mesh = *scene.mMeshes[node.mMeshes[i]];
        const uint32_t base = uint32_t(out.positions.size());
        for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
            const aiVector3D& p = mesh.mVertices[v];
            out.positions.emplace_back(p.x, p.y, p.z);
            if (mesh.HasNormals()) {
                const aiVector3D& n = mesh.mNormals[v];
                out.normals.emplace_back(n.x, n.y, n.z);
            }
            if (mesh.HasTextureCoords(0)) {
                const aiVector3D& uv = mesh.mTextureCoords[0][v];
                out.uvs.emplace_back(uv.x, uv.y);
            }
        }
        for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
            const aiFace& face = mesh.mFaces[f];
            if (face.mNumIndices != 3) continue;
            for (int k = 0; k < 3; ++k) out.indices.push_back(base + face.mIndices[k]);
        }
    }
    for (unsigned c = 0; c < node.mNumChildren; ++c) collect_assimp(scene, *node.mChildren[c], out);
}

// The mesh as the loader before the checked readers read it: Assimp 5.2 with
// aiProcess_Triangulate | aiProcess_ValidateDataStructure, meshes merged in
// node order (every file here has identity transforms).
TriangleMeshData assimp_mesh(const std::string& path) {
    Assimp::Importer importer;
    const aiScene* scene =
        importer.ReadFile(path, aiProcess_Triangulate | aiProcess_ValidateDataStructure);
    EXPECT_NE(scene, nullptr) << path << ": " << importer.GetErrorString();
    TriangleMeshData out;
    if (scene && scene->mRootNode) collect_assimp(*scene, *scene->mRootNode, out);
    return out;
}

MeshReadResult read_mesh_bytes(const std::string& path) {
    const std::string bytes = read_input_file(path, "mesh file", uint64_t(1) << 32);
    MeshBudget budget(uint64_t(1) << 34);
    const bool obj = fs::path(path).extension() == ".obj";
    return obj ? read_obj(path, bytes, budget) : read_ply(path, bytes, budget);
}

bool same_bits(const void* a, const void* b, size_t bytes) { return std::memcmp(a, b, bytes) == 0; }

// The triangle with its smallest index first (same winding).
std::array<uint32_t, 3> rotated_to_smallest(const uint32_t* t) {
    const int m = t[0] <= t[1] && t[0] <= t[2] ? 0 : (t[1] <= t[2] ? 1 : 2);
    return {t[m], t[(m + 1) % 3], t[(m + 2) % 3]};
}

// Positions, normals and UVs bit for bit; triangles in the same order with
// the same winding, and with the same first corner when `exact_corners`
// (Assimp rotates a triangle after a polygon when it would start at the
// polygon's first corner; geometry and winding are the same).
void expect_same_mesh(const TriangleMeshData& ours, const TriangleMeshData& ref,
                      bool exact_corners, const std::string& what) {
    ASSERT_EQ(ours.positions.size(), ref.positions.size()) << what;
    EXPECT_TRUE(same_bits(ours.positions.data(), ref.positions.data(),
                          ours.positions.size() * sizeof(Vec3)))
        << what;
    ASSERT_EQ(ours.normals.size(), ref.normals.size()) << what;
    EXPECT_TRUE(same_bits(ours.normals.data(), ref.normals.data(),
                          ours.normals.size() * sizeof(Vec3)))
        << what;
    ASSERT_EQ(ours.uvs.size(), ref.uvs.size()) << what;
    EXPECT_TRUE(same_bits(ours.uvs.data(), ref.uvs.data(), ours.uvs.size() * sizeof(Vec2)))
        << what;
    ASSERT_EQ(ours.indices.size(), ref.indices.size()) << what;
    if (exact_corners) {
        EXPECT_EQ(ours.indices, ref.indices) << what;
        return;
    }
    for (size_t t = 0; t < ours.indices.size(); t += 3) {
        EXPECT_EQ(rotated_to_smallest(&ours.indices[t]), rotated_to_smallest(&ref.indices[t]))
            << what << ", triangle " << t / 3;
    }
}

TEST(MeshIoAssimpTest, EveryShippedMeshReadsAsAssimpReadIt) {
    std::vector<fs::path> dirs = {fs::path(CAUSTICA_SOURCE_DIR) / "scenes"};
    if (!shared_dir().empty() && fs::exists(shared_dir() / "scenes")) {
        dirs.push_back(shared_dir() / "scenes");
    }
    std::vector<std::string> meshes;
    for (const fs::path& dir : dirs) {
        for (const auto& entry : fs::recursive_directory_iterator(dir)) {
            const std::string ext = entry.path().extension().string();
            if (entry.is_regular_file() && (ext == ".ply" || ext == ".obj")) {
                meshes.push_back(entry.path().string());
            }
        }
    }
    std::sort(meshes.begin(), meshes.end());
    ASSERT_GE(meshes.size(), 10u) << "the shipped meshes were not found";
    for (const std::string& path : meshes) {
        const MeshReadResult ours = read_mesh_bytes(path);
        expect_same_mesh(ours.mesh, assimp_mesh(path), true, path);
        EXPECT_EQ(ours.skipped_primitives, 0u) << path;
    }
}

TEST_F(MeshIoTest, ReadersMatchAssimpOnPolygonsTypesAndAttributes) {
    // Convex and concave quads (the dart's reflex corner is its second),
    // triangles, normals and UVs, double and short coordinates, ushort and
    // uint indices, both byte orders, OBJ corners with vt and vn, negative
    // indices and two objects.
    const std::string ascii = write(
        "poly.ply",
        "ply\nformat ascii 1.0\ncomment polygons\n"
        "element vertex 8\nproperty double x\nproperty double y\nproperty double z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property float u\nproperty float v\n"
        "element face 4\nproperty list uchar ushort vertex_indices\nend_header\n"
        "0 0 0 0 0 1 0 0\n1 0.5 0 0 0 1 0.1 0.2\n2 0 0 0 0 1 0.3 0.4\n1 2 0 0 0 1 1 1\n"
        "0 0 1 0 1 0 0.5 0.5\n1 0 1 0 1 0 0.25 0.75\n1 1 1.3 0 1 0 1e-3 7\n0 1 1.1 0 1 0 3 3\n"
        "4 0 1 2 3\n3 4 5 6\n4 4 5 6 7\n3 7 4 6\n");
    std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 5\n"
                     "property short x\nproperty short y\nproperty short z\n"
                     "element face 2\nproperty list int uint vertex_indices\nend_header\n";
    const auto put = [&](uint64_t bits, int bytes) {
        for (int k = bytes - 1; k >= 0; --k) be.push_back(char((bits >> (8 * k)) & 0xffu));
    };
    for (int v : {0, 0, 0, 3, 0, 0, 3, 3, 0, 0, 3, 0, 9, 9, -9}) put(uint16_t(int16_t(v)), 2);
    put(4, 4);
    for (uint32_t i : {0u, 1u, 2u, 3u}) put(i, 4);
    put(3, 4);
    for (uint32_t i : {4u, 0u, 2u}) put(i, 4);
    const std::string binary = write("be.ply", be);
    const std::string obj = write("poly.obj",
                                  "o first\nv 0 0 0\nv 1 0.5 0\nv 2 0 0\nv 1 2 0\n"
                                  "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
                                  "f 1/1/1 2/2/1 3/3/1 4/1/1\n"
                                  "o second\nv 0 0 1\nv 1 0 1\nv 1 1 1\n"
                                  "f -3/-3/-1 -2/-2/-1 -1/-1/-1\nf 5/1/1 7/3/1 6/2/1 2/1/1\n");
    for (const std::string& path : {ascii, binary, obj}) {
        expect_same_mesh(read_mesh_bytes(path).mesh, assimp_mesh(path), false, path);
    }
}

TEST_F(MeshIoTest, LargerPolygonsAreFannedFromTheirFirstCorner) {
    const std::string path = write("hexagon.obj",
                                   "v 2 0 0\nv 1 1.7 0\nv -1 1.7 0\nv -2 0 0\nv -1 -1.7 0\n"
                                   "v 1 -1.7 0\nf 1 2 3 4 5 6\n");
    const TriangleMeshData mesh = load_mesh(path);
    ASSERT_EQ(mesh.triangle_count(), 4u);
    EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5}));
}

TEST_F(MeshIoTest, PointsAndLinesAreSkipped) {
    const std::string ply = write("points.ply",
                                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                  "property float y\nproperty float z\nelement face 3\n"
                                  "property list uchar int vertex_index\nend_header\n"
                                  "0 0 0\n1 0 0\n0 1 0\n1 0\n2 0 1\n3 0 1 2\n");
    EXPECT_EQ(load_mesh(ply).triangle_count(), 1u);
    const std::string obj =
        write("lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\np 3\nf 1 2 3\n");
    EXPECT_EQ(load_mesh(obj).triangle_count(), 1u);
}

}  // namespace
}  // namespace caustica
