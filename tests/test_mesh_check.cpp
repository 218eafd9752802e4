// core/mesh_check: boundary, non-manifold and misoriented edges, duplicated
// triangles and the signed volume, on a cube and its broken variants; and
// the scene loader's one warning line per problem for glass meshes only.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "core/io/mesh_io.h"
#include "core/mesh_check.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

// The cube [0, s]^3 as 12 triangles, counter-clockwise seen from outside.
// `split` gives every triangle its own three vertices, as the OBJ reader
// does.
struct Mesh {
    std::vector<Vec3> positions;
    std::vector<uint32_t> indices;
};

Mesh cube(float s = 1.0f, bool split = false) {
    Mesh m;
    for (int i = 0; i < 8; ++i) m.positions.emplace_back(i & 1 ? s : 0, i & 2 ? s : 0, i & 4 ? s : 0);
    // Quads (corner index = x + 2 y + 4 z), counter-clockwise from outside.
    const uint32_t quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
    for (const auto& q : quads) m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
    if (split) {
        Mesh out;
        for (uint32_t i : m.indices) {
            out.indices.push_back(static_cast<uint32_t>(out.positions.size()));
            out.positions.push_back(m.positions[i]);
        }
        return out;
    }
    return m;
}

MeshTopology analyse(const Mesh& m) { return analyse_mesh_topology(m.positions, m.indices); }

TEST(MeshCheck, ClosedCubeIsSound) {
    for (const bool split : {false, true}) {
        const MeshTopology t = analyse(cube(2.0f, split));
        EXPECT_EQ(t.triangles, 12u);
        EXPECT_EQ(t.boundary_edges, 0u) << "split " << split;
        EXPECT_EQ(t.nonmanifold_edges, 0u);
        EXPECT_EQ(t.misoriented_edges, 0u);
        EXPECT_EQ(t.duplicate_triangles, 0u);
        EXPECT_NEAR(t.signed_volume, 8.0, 1e-9);
        EXPECT_TRUE(t.closed());
        EXPECT_FALSE(t.inward());
        EXPECT_TRUE(dielectric_mesh_problems(t).empty());
    }
}

TEST(MeshCheck, MissingFaceLeavesFourBoundaryEdges) {
    Mesh m = cube(1.0f, true);
    m.indices.resize(m.indices.size() - 6);  // drop the last quad
    const MeshTopology t = analyse(m);
    EXPECT_EQ(t.boundary_edges, 4u);
    EXPECT_EQ(t.misoriented_edges, 0u);
    EXPECT_FALSE(t.closed());
    EXPECT_FALSE(t.inward()) << "an open mesh has no inside to be out of";
    const auto problems = dielectric_mesh_problems(t);
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("not closed (4 boundary edges)"), std::string::npos) << problems[0];
}

TEST(MeshCheck, FlippedCubeIsInsideOut) {
    Mesh m = cube(1.0f);
    for (size_t i = 0; i < m.indices.size(); i += 3) std::swap(m.indices[i + 1], m.indices[i + 2]);
    const MeshTopology t = analyse(m);
    EXPECT_TRUE(t.closed());
    EXPECT_TRUE(t.consistently_oriented());
    EXPECT_NEAR(t.signed_volume, -1.0, 1e-9);
    EXPECT_TRUE(t.inward());
    const auto problems = dielectric_mesh_problems(t);
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("inside out"), std::string::npos) << problems[0];
}

TEST(MeshCheck, OneFlippedTriangleIsInconsistent) {
    Mesh m = cube(1.0f);
    std::swap(m.indices[1], m.indices[2]);
    const MeshTopology t = analyse(m);
    EXPECT_TRUE(t.closed());
    EXPECT_EQ(t.misoriented_edges, 3u) << "each of its edges meets a neighbour wound the same way";
    EXPECT_FALSE(t.inward());
    const auto problems = dielectric_mesh_problems(t);
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("inconsistent orientation (3 edges"), std::string::npos)
        << problems[0];
}

TEST(MeshCheck, DoubledSurfaceIsFoundOnceWhateverItsWinding) {
    for (const bool reversed : {false, true}) {
        Mesh m = cube(1.0f, true);
        Mesh copy = cube(1.0f, true);
        if (reversed) {
            for (size_t i = 0; i < copy.indices.size(); i += 3) {
                std::swap(copy.indices[i + 1], copy.indices[i + 2]);
            }
        }
        const uint32_t base = static_cast<uint32_t>(m.positions.size());
        m.positions.insert(m.positions.end(), copy.positions.begin(), copy.positions.end());
        for (uint32_t i : copy.indices) m.indices.push_back(base + i);
        const MeshTopology t = analyse(m);
        EXPECT_EQ(t.duplicate_triangles, 12u);
        EXPECT_EQ(t.triangles, 12u);
        EXPECT_TRUE(t.closed()) << "the duplicates are set aside before the edges are counted";
        EXPECT_NEAR(t.signed_volume, 1.0, 1e-9);
        const auto problems = dielectric_mesh_problems(t);
        ASSERT_EQ(problems.size(), 1u) << "reversed " << reversed;
        EXPECT_NE(problems[0].find("12 duplicated triangles"), std::string::npos) << problems[0];
    }
}

TEST(MeshCheck, FinSharesAnEdgeWithThreeTriangles) {
    Mesh m = cube(1.0f);
    // A fin on the edge from corner 0 to corner 4 (along z).
    m.positions.emplace_back(-1.0f, -1.0f, 0.5f);
    m.indices.insert(m.indices.end(), {0, 4, 8});
    const MeshTopology t = analyse(m);
    EXPECT_EQ(t.nonmanifold_edges, 1u);
    EXPECT_EQ(t.boundary_edges, 2u) << "the fin's two free edges";
    EXPECT_EQ(dielectric_mesh_problems(t).size(), 2u);
}

TEST(MeshCheck, FarFromTheOriginTheVolumeStaysExact) {
    Mesh m = cube(0.5f);
    for (Vec3& p : m.positions) p += Vec3(1000.0f, -2000.0f, 500.0f);
    EXPECT_NEAR(analyse(m).signed_volume, 0.125, 1e-9);
}

// The loader warns once per problem, naming the file, for glass meshes; a
// mirror mesh with the same hole is not a problem and gets no warning.
std::string open_cube_obj() {
    return "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
           "f 1 5 7 3\nf 2 4 8 6\nf 1 2 6 5\nf 3 7 8 4\nf 1 3 4 2\n";  // no +z face
}

std::string scene_with(const std::string& material) {
    return R"(
        [camera]
        position = [0, 0, 5]
        look_at = [0, 0, 0]
        fov_y = 30
        resolution = [4, 4]
        [materials.m]
        )" + material + R"(
        [[shapes]]
        type = "mesh"
        material = "m"
        file = "open.obj"
        [[lights]]
        type = "point"
        position = [0, 3, 0]
        intensity = 1
    )";
}

TEST(MeshCheck, LoaderWarnsOncePerProblemForGlassOnly) {
    testing::TempDir dir;
    dir.write("open.obj", open_cube_obj());
    for (const std::string material :
         {"type = \"dielectric\"", "type = \"mirror\"", "type = \"diffuse\""}) {
        ::testing::internal::CaptureStderr();
        const Scene scene = testing::scene_from_string(scene_with(material), dir.path().string());
        const std::string log = ::testing::internal::GetCapturedStderr();
        const auto warnings = std::count(log.begin(), log.end(), '\n');
        if (material == "type = \"dielectric\"") {
            EXPECT_EQ(warnings, 1) << log;
            EXPECT_NE(log.find("warning: " + dir.file("open.obj") + ": glass mesh"),
                      std::string::npos)
                << log;
            EXPECT_NE(log.find("is not closed (4 boundary edges)"), std::string::npos) << log;
        } else {
            EXPECT_EQ(log, "") << material;
        }
    }
}

// The shared wine glass, whose generator states that it is watertight with
// outward normals and a signed volume of 2.22894549e-4 m^3.
TEST(MeshCheck, SharedWineglassIsSound) {
    const std::string shared = testing::shared_dir();
    if (shared.empty()) GTEST_SKIP() << "shared validation data not found";
    const TriangleMeshData mesh = load_mesh(shared + "/scenes/meshes/wineglass.ply");
    const MeshTopology t = analyse_mesh_topology(mesh.positions, mesh.indices);
    EXPECT_EQ(t.triangles, 12000u);
    EXPECT_TRUE(dielectric_mesh_problems(t).empty());
    EXPECT_NEAR(t.signed_volume, 2.22894549042655e-4, 1e-9);
}

}  // namespace
}  // namespace caustica
