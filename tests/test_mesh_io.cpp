// Tests of core/mesh_io: OBJ and PLY (ASCII, binary little and big endian)
// through Assimp, degenerate triangles, and input errors.
#include <gtest/gtest.h>
#include <unistd.h>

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
#include "core/mesh_io.h"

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

}  // namespace
}  // namespace caustica
