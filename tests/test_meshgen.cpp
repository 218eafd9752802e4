// Tests of apps/meshgen's solids of revolution: profiles (fillets, offsets,
// Pappus's theorem), the lathe against closed-form volumes, the glassware
// (closed outward 2-manifolds; volumes against Pappus times the N-gon area
// factor; wall and base thickness measured), the PLY writer read back through
// core/io/mesh_io and the scene loader, and `caustica mesh` through the binary.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/meshgen/gem.h"
#include "apps/meshgen/glassware.h"
#include "apps/meshgen/ply_write.h"
#include "core/io/mesh_io.h"
#include "tests/meshgen_checks.h"
#include "tests/test_util.h"

namespace caustica::meshgen {

// For GoogleTest's names of parameterised cases (found by argument-dependent
// lookup, so outside the unnamed namespace).
void PrintTo(const GlasswareKind& kind, std::ostream* os) { *os << kind.name; }

namespace {

using caustica::testing::TempDir;
constexpr double kPi = std::numbers::pi;
constexpr double mm = 1e-3;

Profile polygon(std::vector<DVec2> points) { return Profile{std::move(points)}; }

double surface_area(const TriMesh& mesh) {
    double area = 0.0;
    for (const glm::uvec3& t : mesh.triangles) {
        const DVec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
        area += 0.5 * glm::length(glm::cross(b - a, c - a));
    }
    return area;
}

// How far the mesh's volume can be from the exact polyhedron's because its
// positions are floats: moving each vertex by at most half an ulp of the
// largest coordinate changes the volume by at most that distance times the
// surface area.
double float_volume_tolerance(const TriMesh& mesh) {
    const Bounds box = bounds(mesh);
    const double largest =
        std::max(glm::length(box.lo), glm::length(box.hi));  // bounds every coordinate
    const double half_ulp = 0.5 * largest * std::numeric_limits<float>::epsilon();
    return surface_area(mesh) * half_ulp;
}

void expect_closed_outward_manifold(const TriMesh& mesh) {
    testing::expect_two_opposite_uses_per_edge(mesh);
    const MeshCheck check = check_mesh(mesh);
    EXPECT_TRUE(check.watertight());
    EXPECT_EQ(check.pinched_vertices, 0u);
    EXPECT_EQ(check.unused_vertices, 0u);
    EXPECT_EQ(check.degenerate_triangles, 0u);
    EXPECT_EQ(check.duplicate_triangles, 0u);
    EXPECT_EQ(check.euler_characteristic, 2) << "a closed surface of genus 0";
    EXPECT_GT(signed_volume(mesh), 0.0) << "triangles must face outward";
}

// ---- check_mesh itself ------------------------------------------------------

TriMesh tetrahedron() {
    TriMesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    return m;
}

TEST(MeshgenMeshCheck, TetrahedronIsClosedWithVolumeOneSixth) {
    const TriMesh m = tetrahedron();
    const MeshCheck check = check_mesh(m);
    EXPECT_TRUE(check.closed_manifold());
    EXPECT_EQ(check.euler_characteristic, 2);
    EXPECT_NEAR(signed_volume(m), 1.0 / 6.0, 1e-12);
}

TEST(MeshgenMeshCheck, FindsEachDefect) {
    TriMesh open = tetrahedron();
    open.triangles.pop_back();
    EXPECT_EQ(check_mesh(open).boundary_edges, 3u);

    TriMesh flipped = tetrahedron();
    std::swap(flipped.triangles[3].y, flipped.triangles[3].z);
    const MeshCheck f = check_mesh(flipped);
    EXPECT_EQ(f.overused_edges, 3u);
    EXPECT_FALSE(f.watertight());

    // Two tetrahedra sharing only vertex 0: every edge is fine, vertex 0 is not.
    TriMesh pinched = tetrahedron();
    TriMesh other = tetrahedron();
    for (Vec3& p : other.positions) p = -p;
    for (glm::uvec3& t : other.triangles) std::swap(t.y, t.z);  // keep it outward
    pinched.append(other);
    for (glm::uvec3& t : pinched.triangles) {
        for (int k = 0; k < 3; ++k) {
            if (t[k] == 4) t[k] = 0;
        }
    }
    const MeshCheck p = check_mesh(pinched);
    EXPECT_TRUE(p.watertight());
    EXPECT_EQ(p.pinched_vertices, 1u);
    EXPECT_EQ(p.unused_vertices, 1u);  // the second tetrahedron's own apex

    TriMesh flat = tetrahedron();
    flat.positions[2] = {1.0f, 1.0f, 0.0f};
    flat.positions[3] = {0.5f, 0.5f, 0.0f};  // halfway from 0 to 2: triangle 0 3 2 has no area
    EXPECT_EQ(check_mesh(flat).degenerate_triangles, 1u);

    TriMesh twice = tetrahedron();
    twice.triangles.push_back({2, 1, 0});
    EXPECT_EQ(check_mesh(twice).duplicate_triangles, 1u);
}

// ---- profiles -----------------------------------------------------------------

TEST(MeshgenProfile, PappusVolumeOfASteppedCylinder) {
    // A 2 x 1 disc below a 1 x 2 rod: pi (2^2 1 + 1^2 2) = 6 pi; area 2 + 2.
    const Profile p = polygon({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 3}, {0, 3}});
    EXPECT_EQ(p.problem(), "");
    EXPECT_NEAR(enclosed_area(p), 4.0, 1e-12);
    EXPECT_NEAR(revolved_volume(p), 6.0 * kPi, 1e-12);
    // Scaling by s scales the volume by s^3; lifting does not change it.
    EXPECT_NEAR(revolved_volume(p.transformed(0.5, 7.0)), 6.0 * kPi / 8.0, 1e-12);
}

TEST(MeshgenProfile, RoundedCornersAreTangentArcsOfTheirRadius) {
    constexpr double rho = 0.2;
    constexpr int pieces = 5;  // per quarter circle
    const Profile p = ProfileBuilder(0.5 * kPi / pieces)
                          .corner({0, 0})
                          .corner({1, 0}, rho)
                          .corner({1, 1}, rho)
                          .corner({0, 1})
                          .build();
    ASSERT_EQ(p.points.size(), 2u + 2u * (pieces + 1));
    const DVec2 lower_centre(1 - rho, rho), upper_centre(1 - rho, 1 - rho);
    for (size_t i = 1; i + 1 < p.points.size(); ++i) {
        const DVec2 centre = i <= pieces + 1 ? lower_centre : upper_centre;
        EXPECT_NEAR(glm::length(p.points[i] - centre), rho, 1e-12) << "point " << i;
    }
    // Tangent points: where the straight edges end.
    EXPECT_NEAR(p.points[1].x, 1 - rho, 1e-12);
    EXPECT_NEAR(p.points[1].y, 0, 1e-12);
    EXPECT_NEAR(p.points[pieces + 1].x, 1, 1e-12);
    EXPECT_NEAR(p.points[pieces + 1].y, rho, 1e-12);
    // Each rounded corner keeps, of its rho x rho corner square, the fan of
    // `pieces` triangles from the centre: (pieces / 2) rho^2 sin(pi / (2 pieces)).
    const double kept = 0.5 * pieces * rho * rho * std::sin(0.5 * kPi / pieces);
    EXPECT_NEAR(enclosed_area(p), 1.0 - 2.0 * (rho * rho - kept), 1e-12);
}

// Distance of p from the line through a and b, positive on its left.
double left_distance(DVec2 p, DVec2 a, DVec2 b) {
    const DVec2 d = glm::normalize(b - a);
    return d.x * (p.y - a.y) - d.y * (p.x - a.x);
}

TEST(MeshgenProfile, OffsetChainLiesAtTheDistanceFromEveryEdge) {
    const std::vector<Corner> chain = {
        {{1.0, 0.0}}, {{1.2, 1.0}, 0.5}, {{0.6, 1.6}, 0.2}, {{0.7, 2.2}}};
    constexpr double w = 0.1;
    const std::vector<Corner> offset = offset_chain(chain, w);
    ASSERT_EQ(offset.size(), chain.size());
    for (size_t i = 0; i < chain.size(); ++i) {
        if (i > 0) {
            EXPECT_NEAR(left_distance(offset[i].p, chain[i - 1].p, chain[i].p), w, 1e-12) << i;
        }
        if (i + 1 < chain.size()) {
            EXPECT_NEAR(left_distance(offset[i].p, chain[i].p, chain[i + 1].p), w, 1e-12) << i;
        }
    }
    EXPECT_NEAR(offset[1].fillet, 0.4, 1e-12) << "a left turn: the round's centre side";
    EXPECT_NEAR(offset[2].fillet, 0.3, 1e-12) << "a right turn: the far side";
}

TEST(MeshgenProfile, FilletsThatDoNotFitAndRoundAxisPointsAreRejected) {
    EXPECT_THROW(ProfileBuilder(0.1)
                     .corner({0, 0})
                     .corner({1, 0}, 0.6)
                     .corner({1, 1}, 0.6)
                     .corner({0, 1})
                     .build(),
                 std::invalid_argument);
    EXPECT_THROW(ProfileBuilder(0.1).corner({0, 0}, 0.1).corner({1, 0}).corner({0, 1}).build(),
                 std::invalid_argument);
}

TEST(MeshgenProfile, InvalidProfilesAreNamed) {
    EXPECT_NE(polygon({{0.1, 0}, {1, 0}, {0, 1}}).problem().find("on the axis"), std::string::npos);
    EXPECT_NE(polygon({{0, 0}, {1, 0}, {0, 0.5}, {1, 1}, {0, 2}}).problem().find("off the axis"),
              std::string::npos);
    EXPECT_NE(polygon({{0, 1}, {1, 0.5}, {0, 0}}).problem().find("counter-clockwise"),
              std::string::npos);
    EXPECT_NE(polygon({{0, 0}, {2, 0}, {2, 1}, {0.5, -1}, {0, 2}}).problem().find("not simple"),
              std::string::npos);
    EXPECT_NE(polygon({{0, 0}, {1, 0}, {1, 0}, {0, 1}}).problem().find("repeats"),
              std::string::npos);
    EXPECT_NE(polygon({{0, 0}, {1, 0}}).problem(), "");
}

// ---- the lathe ----------------------------------------------------------------

class MeshgenLathe : public ::testing::TestWithParam<int> {};

TEST_P(MeshgenLathe, CylinderAndConeEncloseTheNgonFactorOfTheirVolume) {
    const int n = GetParam();
    constexpr double r = 0.05, h = 0.1;
    const double factor = n / (2 * kPi) * std::sin(2 * kPi / n);
    EXPECT_NEAR(ngon_area_factor(n), factor, 1e-15);

    const TriMesh cylinder = lathe(polygon({{0, 0}, {r, 0}, {r, h}, {0, h}}), n);
    expect_closed_outward_manifold(cylinder);
    EXPECT_EQ(cylinder.positions.size(), size_t(2 * n + 2));
    EXPECT_EQ(cylinder.triangles.size(), size_t(4 * n));
    EXPECT_NEAR(signed_volume(cylinder), kPi * r * r * h * factor,
                float_volume_tolerance(cylinder));

    const TriMesh cone = lathe(polygon({{0, 0}, {r, 0}, {0, h}}), n);
    expect_closed_outward_manifold(cone);
    EXPECT_EQ(cone.triangles.size(), size_t(2 * n));
    EXPECT_NEAR(signed_volume(cone), kPi * r * r * h / 3 * factor, float_volume_tolerance(cone));
}

// A sphere from a half circle in `pieces` chords: the chord polygon lies
// between the circles of radius R cos(pi / (2 pieces)) and R, so the mesh
// lies between those balls' N-gon-sectioned volumes.
TEST_P(MeshgenLathe, SphereLiesBetweenTheBallsItsChordsTouch) {
    const int n = GetParam();
    constexpr double radius = 0.02;
    constexpr int pieces = 24;
    const Profile half_circle = ProfileBuilder(kPi / pieces)
                                    .corner({0, -radius})
                                    .arc_to({0, radius}, {0, 0}, Turn::CounterClockwise)
                                    .build();
    ASSERT_EQ(half_circle.points.size(), size_t(pieces + 1));
    const TriMesh sphere = lathe(half_circle, n);
    expect_closed_outward_manifold(sphere);
    const double ball = 4.0 / 3.0 * kPi * radius * radius * radius;
    const double inner = std::pow(std::cos(0.5 * kPi / pieces), 3.0);
    const double volume = signed_volume(sphere);
    EXPECT_GE(volume, ngon_area_factor(n) * inner * ball);
    EXPECT_LE(volume, ngon_area_factor(n) * ball);
    EXPECT_NEAR(volume, ngon_area_factor(n) * revolved_volume(half_circle),
                float_volume_tolerance(sphere));
}

INSTANTIATE_TEST_SUITE_P(MeshgenSegments, MeshgenLathe, ::testing::Values(3, 4, 7, 64, 1000));

TEST(MeshgenLatheInput, BadSegmentsAndProfilesAreRejected) {
    const Profile ok = polygon({{0, 0}, {1, 0}, {0, 1}});
    EXPECT_THROW(lathe(ok, 2), std::invalid_argument);
    EXPECT_THROW(lathe(polygon({{0, 1}, {1, 0.5}, {0, 0}}), 8), std::invalid_argument);
    EXPECT_NO_THROW(lathe(ok, 3));
}

// ---- glassware ------------------------------------------------------------------

class MeshgenGlassware : public ::testing::TestWithParam<GlasswareKind> {};

std::string kind_name(const ::testing::TestParamInfo<GlasswareKind>& info) {
    return info.param.name;
}

TEST_P(MeshgenGlassware, IsAClosedOutwardTwoManifold) {
    const TriMesh mesh = glassware_mesh(GetParam().profile, LatheParams{});
    expect_closed_outward_manifold(mesh);
    size_t on_axis = 0;
    for (const Vec3& p : mesh.positions) on_axis += p.x == 0.0f && p.z == 0.0f;
    EXPECT_EQ(on_axis, 2u) << "the axis points are single vertices";
}

TEST_P(MeshgenGlassware, VolumeIsPappusTimesTheNgonFactor) {
    for (const int segments : {12, 64, 301}) {
        for (const double scale : {1.0, 2.0}) {
            LatheParams params;
            params.segments = segments;
            params.scale = scale;
            const Profile profile = placed_profile(GetParam().profile, params);
            const TriMesh mesh = lathe(profile, segments);
            const double pappus = revolved_volume(profile);
            const double volume = signed_volume(mesh);
            EXPECT_NEAR(volume, ngon_area_factor(segments) * pappus, float_volume_tolerance(mesh))
                << segments << " segments, scale " << scale;
            // The N-gon's shortfall: 1 - N / (2 pi) sin(2 pi / N), e.g. 0.16 % for N = 64.
            EXPECT_NEAR(1.0 - volume / pappus, 1.0 - ngon_area_factor(segments), 1e-6);
        }
    }
}

TEST_P(MeshgenGlassware, RestsAtTheLiftAndScales) {
    LatheParams params;
    params.lift = 0.004;
    params.scale = 0.5;
    const Bounds half = bounds(glassware_mesh(GetParam().profile, params));
    const Bounds full = bounds(glassware_mesh(GetParam().profile, LatheParams{}));
    EXPECT_EQ(full.lo.y, double(float(0.001)));
    EXPECT_EQ(half.lo.y, double(float(0.004)));
    EXPECT_NEAR(half.hi.y - half.lo.y, 0.5 * (full.hi.y - full.lo.y), 1e-7);
    EXPECT_NEAR(half.hi.x, 0.5 * full.hi.x, 1e-7);
}

INSTANTIATE_TEST_SUITE_P(MeshgenKinds, MeshgenGlassware, ::testing::ValuesIn(glassware_kinds()),
                         kind_name);

const GlasswareKind& kind(const std::string& name) {
    for (const GlasswareKind& k : glassware_kinds()) {
        if (k.name == name) return k;
    }
    throw std::invalid_argument("no glass " + name);
}

// The wall's thickness at height y (above the table): from the outermost
// point where the profile crosses y to the line of the next edge inward.
double wall_thickness(const Profile& p, double y) {
    struct Crossing {
        double r;
        size_t edge;
    };
    std::vector<Crossing> crossings;
    for (size_t i = 0; i + 1 < p.points.size(); ++i) {
        const DVec2 a = p.points[i], b = p.points[i + 1];
        if ((a.y - y) * (b.y - y) < 0) crossings.push_back({at_height(a, b, y).x, i});
    }
    std::sort(crossings.begin(), crossings.end(),
              [](const Crossing& u, const Crossing& v) { return u.r > v.r; });
    if (crossings.size() < 2) throw std::logic_error("no wall at this height");
    const DVec2 outer(crossings[0].r, y);
    const size_t e = crossings[1].edge;
    return std::abs(left_distance(outer, p.points[e], p.points[e + 1]));
}

TEST(MeshgenGlasswareSize, WallAndBaseThicknessAsDrawn) {
    const LatheParams params;  // lift 1 mm
    struct Wall {
        const char* glass;
        double height;  // above the table
        double thickness;
    };
    for (const Wall& w : {Wall{"tumbler", 40 * mm, 3 * mm}, Wall{"wineglass", 150 * mm, 2.5 * mm},
                          Wall{"decanter", 60 * mm, 4 * mm}, Wall{"decanter", 220 * mm, 4 * mm},
                          Wall{"bowl", 20 * mm, 5 * mm}}) {
        const Profile p = placed_profile(kind(w.glass).profile, params);
        EXPECT_NEAR(wall_thickness(p, params.lift + w.height), w.thickness, 1e-9)
            << w.glass << " at " << w.height;
    }
    // Solid glass on the axis: from the underside up to the inside's floor.
    struct Base {
        const char* glass;
        double thickness;
    };
    for (const Base& b : {Base{"tumbler", 13 * mm}, Base{"decanter", 8 * mm}, Base{"bowl", 9 * mm},
                          Base{"wineglass", 80 * mm}}) {
        const Profile p = placed_profile(kind(b.glass).profile, params);
        EXPECT_NEAR(p.points.back().y - p.points.front().y, b.thickness, 1e-12) << b.glass;
    }
}

TEST(MeshgenGlasswareSize, RealWorldHeightsAndRadii) {
    struct Size {
        const char* glass;
        double height_lo, height_hi, radius_lo, radius_hi;  // mm
    };
    for (const Size& s : {Size{"tumbler", 79, 82, 40, 42}, Size{"wineglass", 185, 205, 38, 45},
                          Size{"decanter", 250, 275, 58, 66}, Size{"bowl", 55, 70, 95, 110}}) {
        const Bounds b = bounds(glassware_mesh(kind(s.glass).profile, LatheParams{}));
        const double height = (b.hi.y - b.lo.y) / mm, radius = b.hi.x / mm;
        EXPECT_GE(height, s.height_lo) << s.glass;
        EXPECT_LE(height, s.height_hi) << s.glass;
        EXPECT_GE(radius, s.radius_lo) << s.glass;
        EXPECT_LE(radius, s.radius_hi) << s.glass;
    }
}

// ---- PLY --------------------------------------------------------------------------

std::vector<std::string> folder_entries(const std::filesystem::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
}

// `loaded` has the mesh's triangles and its vertices to within `tolerance`
// (metres; 0: bit for bit); no triangle dropped, no normals invented.
void expect_loaded_as(const TriangleMeshData& loaded, const TriMesh& mesh, float tolerance) {
    EXPECT_EQ(loaded.dropped_degenerate, 0u);
    EXPECT_TRUE(loaded.normals.empty());
    ASSERT_EQ(loaded.positions.size(), mesh.positions.size());
    ASSERT_EQ(loaded.triangle_count(), mesh.triangles.size());
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        ASSERT_LE(glm::length(loaded.positions[i] - mesh.positions[i]), tolerance)
            << "vertex " << i;
    }
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            ASSERT_EQ(loaded.indices[3 * t + k], mesh.triangles[t][k]) << "triangle " << t;
        }
    }
}

void expect_round_trip(const TriMesh& mesh, const std::string& path) {
    write_ply(path, mesh, "test");
    expect_loaded_as(load_mesh(path), mesh, 0.0f);
}

TEST(MeshgenPly, EveryKindRoundTripsThroughMeshIo) {
    TempDir dir;
    for (const GlasswareKind& k : glassware_kinds()) {
        SCOPED_TRACE(k.name);
        expect_round_trip(glassware_mesh(k.profile, LatheParams{}),
                          dir.file(k.name + std::string(".ply")));
    }
    SCOPED_TRACE("brilliant");
    expect_round_trip(brilliant(BrilliantCut{}).mesh, dir.file("brilliant.ply"));
}

TEST(MeshgenPly, IsBinaryLittleEndianOfTheExpectedSize) {
    const TriMesh mesh = tetrahedron();
    const std::string bytes = ply_bytes(mesh, "four faces");
    const std::string header_end = "end_header\n";
    const size_t header = bytes.find(header_end) + header_end.size();
    EXPECT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\ncomment four faces\n", 0), 0u);
    EXPECT_EQ(bytes.size(), header + 4 * 12 + 4 * 13) << "3 floats a vertex, 1 + 3 ints a face";
    float x = 0.0f;
    std::memcpy(&x, bytes.data() + header + 12, 4);  // vertex 1's x, on a little-endian host
    EXPECT_EQ(x, 1.0f);
}

TEST(MeshgenPly, LoadsAsASceneMesh) {
    TempDir dir;
    LatheParams params;
    params.segments = 24;
    const TriMesh mesh = glassware_mesh(tumbler_profile, params);
    write_ply(dir.file("tumbler.ply"), mesh, "");
    const Scene scene = testing::scene_from_string(R"([camera]
position = [0, 0.1, 0.4]
look_at = [0, 0.04, 0]
fov_y = 40
resolution = [16, 12]
[materials.glass]
type = "dielectric"
ior = 1.5
[[shapes]]
type = "mesh"
material = "glass"
file = "tumbler.ply"
[[lights]]
type = "point"
position = [0, 0.3, 0]
intensity = 1
)",
                                                   dir.path().string());
    ASSERT_EQ(scene.shapes.size(), 1u);
    const auto& geometry = std::get<MeshGeometry>(scene.shapes[0].geometry);
    EXPECT_EQ(geometry.triangle_count(), mesh.triangles.size());
    EXPECT_NEAR(geometry.total_area, surface_area(mesh), 1e-6 * surface_area(mesh));
}

TEST(MeshgenPly, WritesAtomically) {
    TempDir dir;
    const std::string path = dir.file("mesh.ply");
    std::ofstream(path) << "old";
    write_ply(path, tetrahedron(), "");
    EXPECT_EQ(folder_entries(dir.path()), std::vector<std::string>{"mesh.ply"})
        << "the temporary file is renamed over the target";
    EXPECT_EQ(load_mesh(path).triangle_count(), 4u);

    const std::string missing = dir.file("absent/mesh.ply");
    try {
        write_ply(missing, tetrahedron(), "");
        ADD_FAILURE() << "writing into a missing folder must throw";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    }

    // A folder in the way: the rename fails and the temporary is removed.
    std::filesystem::create_directories(dir.file("busy.ply/inside"));
    EXPECT_THROW(write_ply(dir.file("busy.ply"), tetrahedron(), ""), std::runtime_error);
    EXPECT_EQ(folder_entries(dir.path()), (std::vector<std::string>{"busy.ply", "mesh.ply"}));
}

// The committed files in scenes/meshes are what the generator makes with the
// defaults, the drop with 128 segments on y = 0 (the commands in
// scenes/meshes/README.md), to 0.1 um, a few float
// ulps (another libm may round a sine differently), and stay under 1 MB.
TEST(MeshgenShipped, FilesInScenesMeshesMatchTheGenerator) {
    const std::filesystem::path dir =
        std::filesystem::path(CAUSTICA_SOURCE_DIR) / "scenes" / "meshes";
    const LatheParams defaults;
    LatheParams drop_params;  // the chandelier's: finer, its belly on y = 0
    drop_params.segments = 128;
    drop_params.lift = 0.0;
    const std::vector<std::pair<std::string, TriMesh>> shipped = {
        {"tumbler.ply", glassware_mesh(tumbler_profile, defaults)},
        {"wineglass-lathe.ply", glassware_mesh(wineglass_profile, defaults)},
        {"decanter.ply", glassware_mesh(decanter_profile, defaults)},
        {"bowl.ply", glassware_mesh(bowl_profile, defaults)},
        {"brilliant.ply", brilliant(BrilliantCut{}).mesh},
        {"drop.ply", glassware_mesh(drop_profile, drop_params)}};
    for (const auto& [file, mesh] : shipped) {
        SCOPED_TRACE(file);
        const std::filesystem::path path = dir / file;
        EXPECT_LT(std::filesystem::file_size(path), 1u << 20);
        expect_loaded_as(load_mesh(path.string()), mesh, 1e-7f);
    }
}

// ---- caustica mesh ------------------------------------------------------------------

TEST(MeshgenCli, WritesAMeshAndPrintsItsSummary) {
    TempDir dir;
    const std::string out = dir.file("glass.ply");
    const testing::RunResult r =
        testing::run_caustica("mesh tumbler --out " + out + " --segments 16 --lift 0.002");
    ASSERT_EQ(r.status, 0) << r.output;
    LatheParams params;
    params.segments = 16;
    params.lift = 0.002;
    const TriMesh expected = glassware_mesh(tumbler_profile, params);
    EXPECT_NE(r.output.find(std::to_string(expected.triangles.size()) + " triangles"),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("watertight yes"), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_EQ(load_mesh(out).triangle_count(), expected.triangles.size());

    const testing::RunResult gem =
        testing::run_caustica("mesh brilliant --out " + dir.file("gem.ply") + " --scale 0.5");
    ASSERT_EQ(gem.status, 0) << gem.output;
    EXPECT_NE(gem.output.find("57 facets + 64 girdle faces"), std::string::npos) << gem.output;
    const TriangleMeshData loaded = load_mesh(dir.file("gem.ply"));
    float width = 0.0f;
    for (const Vec3& p : loaded.positions) width = std::max(width, 2.0f * p.x);
    EXPECT_NEAR(width, 0.005f, 1e-6f) << "half the 1 cm default";
}

TEST(MeshgenCli, BadParametersExitWithStatusTwo) {
    TempDir dir;
    const std::string out = dir.file("x.ply");
    struct Bad {
        std::string args, message;
    };
    for (const Bad& bad : {
             Bad{"tumbler --out " + out + " --segments 2",
                 "--segments: expected an integer in [3, 4096], got \"2\""},
             Bad{"tumbler --out " + out + " --scale 0",
                 "--scale: expected a finite number in [0.001, 1000], got \"0\""},
             Bad{"bowl --out " + out + " --scale -1", "--scale"},
             Bad{"bowl --out " + out + " --scale nan", "--scale"},
             Bad{"bowl --out " + out + " --lift inf", "--lift"},
             Bad{"vase --out " + out, "unknown mesh \"vase\""},
             Bad{"brilliant --out " + out + " --segments 40", "multiple of 16"},
             Bad{"decanter --out " + dir.file("no/such/x.ply"), "does not exist"},
             Bad{"decanter --out " + dir.file("x.obj"), "expected a .ply file name"},
             Bad{"decanter", "--out"},
         }) {
        const testing::RunResult r = testing::run_caustica("mesh " + bad.args);
        EXPECT_EQ(r.status, 2) << bad.args << "\n" << r.output;
        EXPECT_NE(r.output.find(bad.message), std::string::npos) << bad.args << "\n" << r.output;
    }
    EXPECT_TRUE(folder_entries(dir.path()).empty()) << "nothing is written";
    // A folder that cannot be written is an I/O error, not a bad argument.
    const testing::RunResult r =
        testing::run_caustica("mesh decanter --out /proc/caustica-meshgen-test.ply");
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_NE(r.output.find("cannot write '/proc/caustica-meshgen-test.ply'"), std::string::npos)
        << r.output;
}

TEST(MeshgenCli, HelpNamesEveryKind) {
    const testing::RunResult r = testing::run_caustica("mesh --help");
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* name : {"tumbler", "wineglass", "decanter", "bowl", "brilliant", "--segments",
                             "--scale", "--lift", "--out"}) {
        EXPECT_NE(r.output.find(name), std::string::npos) << name;
    }
}

}  // namespace
}  // namespace caustica::meshgen
