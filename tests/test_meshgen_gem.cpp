// Tests of apps/meshgen's round brilliant, measured on the mesh: a closed
// convex solid; exactly the 57 facets of the standard cut plus the girdle,
// each one plane; the crown and pavilion angles, table, star and lower
// girdle proportions read back from the vertices; 8-fold mirror symmetry.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <ostream>
#include <set>
#include <stdexcept>

#include "apps/meshgen/gem.h"
#include "tests/meshgen_checks.h"

namespace caustica::meshgen {

// For GoogleTest's names of parameterised cases (found by argument-dependent
// lookup, so outside the unnamed namespace).
void PrintTo(const BrilliantCut& cut, std::ostream* os) {
    *os << cut.diameter * 1e3 << " mm, table " << cut.table << ", crown " << cut.crown_angle
        << " deg, pavilion " << cut.pavilion_angle << " deg";
}

namespace {

constexpr double kPi = std::numbers::pi;

double degrees(double radians) { return radians * 180.0 / kPi; }

DVec3 vertex(const Gem& gem, uint32_t i) { return DVec3(gem.mesh.positions[i]); }

DVec3 unit_normal(const Gem& gem, const glm::uvec3& t) {
    const DVec3 a = vertex(gem, t.x), b = vertex(gem, t.y), c = vertex(gem, t.z);
    return glm::normalize(glm::cross(b - a, c - a));
}

double area(const Gem& gem, const glm::uvec3& t) {
    const DVec3 a = vertex(gem, t.x), b = vertex(gem, t.y), c = vertex(gem, t.z);
    return 0.5 * glm::length(glm::cross(b - a, c - a));
}

// What the mesh says about one facet: its triangles, its corners, and the
// plane of its largest triangle.
struct MeasuredFacet {
    std::vector<size_t> triangles;
    std::set<uint32_t> corners;
    DVec3 normal;
    double offset = 0.0;  // normal . x on the plane
};

std::map<int, MeasuredFacet> measure_facets(const Gem& gem) {
    std::map<int, MeasuredFacet> facets;
    std::map<int, double> largest;
    for (size_t t = 0; t < gem.mesh.triangles.size(); ++t) {
        const glm::uvec3& tri = gem.mesh.triangles[t];
        MeasuredFacet& f = facets[gem.facet_of_triangle[t]];
        f.triangles.push_back(t);
        f.corners.insert({tri.x, tri.y, tri.z});
        const double a = area(gem, tri);
        if (a > largest[gem.facet_of_triangle[t]]) {
            largest[gem.facet_of_triangle[t]] = a;
            f.normal = unit_normal(gem, tri);
            f.offset = glm::dot(f.normal, vertex(gem, tri.x));
        }
    }
    return facets;
}

// The facets of one kind, from the mesh.
std::vector<const MeasuredFacet*> of_kind(const Gem& gem, const std::map<int, MeasuredFacet>& m,
                                          FacetKind kind) {
    std::vector<const MeasuredFacet*> out;
    for (const auto& [id, facet] : m) {
        if (gem.facets[id].kind == kind) out.push_back(&facet);
    }
    return out;
}

double radius(const DVec3& p) { return std::hypot(p.x, p.z); }

TEST(MeshgenBrilliant, IsAClosedConvexSolid) {
    const Gem gem = brilliant(BrilliantCut{});
    testing::expect_two_opposite_uses_per_edge(gem.mesh);
    const MeshCheck check = check_mesh(gem.mesh);
    EXPECT_TRUE(check.closed_manifold());
    EXPECT_EQ(check.euler_characteristic, 2);
    EXPECT_GT(signed_volume(gem.mesh), 0.0);
    // Convex: every vertex on the inner side of every facet's plane.
    const std::map<int, MeasuredFacet> facets = measure_facets(gem);
    for (const auto& [id, f] : facets) {
        for (const Vec3& p : gem.mesh.positions) {
            ASSERT_LE(glm::dot(f.normal, DVec3(p)) - f.offset, 1e-6 * BrilliantCut{}.diameter)
                << facet_kind_name(gem.facets[id].kind) << " facet " << id;
        }
    }
}

TEST(MeshgenBrilliant, HasTheFiftySevenFacetsOfTheStandardCut) {
    for (const int sides : {16, 32, 64, 128}) {
        BrilliantCut cut;
        cut.girdle_sides = sides;
        const Gem gem = brilliant(cut);
        const std::map<int, MeasuredFacet> facets = measure_facets(gem);
        // Corners each facet has: the girdle's corners between G_k and H_k add
        // sides / 16 - 1 corners to every upper and lower girdle facet.
        const std::map<FacetKind, size_t> corners = {
            {FacetKind::Table, 8},
            {FacetKind::Star, 3},
            {FacetKind::Bezel, 4},
            {FacetKind::UpperGirdle, 3 + size_t(sides / 16 - 1)},
            {FacetKind::LowerGirdle, 3 + size_t(sides / 16 - 1)},
            {FacetKind::PavilionMain, 4},
            {FacetKind::Girdle, 4}};
        int crown_and_pavilion = 0;
        for (int k = 0; k < kFacetKindCount; ++k) {
            const FacetKind kind = FacetKind(k);
            const auto found = of_kind(gem, facets, kind);
            EXPECT_EQ(int(found.size()), standard_facet_count(kind, sides))
                << facet_kind_name(kind) << ", " << sides << " girdle sides";
            if (kind != FacetKind::Girdle) crown_and_pavilion += int(found.size());
            for (const MeasuredFacet* f : found) {
                EXPECT_EQ(f->corners.size(), corners.at(kind)) << facet_kind_name(kind);
            }
        }
        EXPECT_EQ(crown_and_pavilion, 57) << sides << " girdle sides";
        testing::expect_two_opposite_uses_per_edge(gem.mesh);
    }
}

TEST(MeshgenBrilliant, EveryTriangleLiesInItsFacetsOnePlane) {
    const BrilliantCut cut;
    const Gem gem = brilliant(cut);
    const double tolerance = 1e-6 * cut.diameter;
    const std::map<int, MeasuredFacet> facets = measure_facets(gem);
    ASSERT_EQ(facets.size(), gem.facets.size());
    for (const auto& [id, f] : facets) {
        for (const size_t t : f.triangles) {
            const glm::uvec3& tri = gem.mesh.triangles[t];
            for (const uint32_t v : {tri.x, tri.y, tri.z}) {
                EXPECT_NEAR(glm::dot(f.normal, vertex(gem, v)), f.offset, tolerance)
                    << facet_kind_name(gem.facets[id].kind) << " facet " << id;
                EXPECT_NEAR(gem.facets[id].plane.distance(vertex(gem, v)), 0.0, tolerance)
                    << "off the construction's plane";
            }
        }
    }
    // No two facets share a plane (coplanar neighbours would be one facet).
    for (const auto& [a, fa] : facets) {
        for (const auto& [b, fb] : facets) {
            if (a < b) {
                EXPECT_LT(glm::dot(fa.normal, fb.normal), 1.0 - 1e-6) << a << " and " << b;
            }
        }
    }
}

// The default (Tolkowsky) cut and one with other proportions, size and lift,
// so that every parameter is seen to act.
BrilliantCut other_cut() {
    BrilliantCut cut;
    cut.diameter = 0.0065;
    cut.table = 0.54;
    cut.crown_angle = 33.0;
    cut.pavilion_angle = 41.5;
    cut.girdle = 0.03;
    cut.star = 0.45;
    cut.lower_girdle = 0.8;
    cut.girdle_sides = 32;
    cut.lift = 0.0;
    return cut;
}

class MeshgenBrilliantCut : public ::testing::TestWithParam<BrilliantCut> {};

TEST_P(MeshgenBrilliantCut, AnglesAndProportionsMeasuredOnTheMesh) {
    const BrilliantCut cut = GetParam();
    const Gem gem = brilliant(cut);
    const std::map<int, MeasuredFacet> facets = measure_facets(gem);
    const double d = cut.diameter, r = 0.5 * d;
    for (const MeasuredFacet* f : of_kind(gem, facets, FacetKind::Bezel)) {
        EXPECT_NEAR(degrees(std::acos(f->normal.y)), cut.crown_angle, 1e-4);
    }
    for (const MeasuredFacet* f : of_kind(gem, facets, FacetKind::PavilionMain)) {
        EXPECT_NEAR(degrees(std::acos(-f->normal.y)), cut.pavilion_angle, 1e-4);
    }
    const MeasuredFacet& table = *of_kind(gem, facets, FacetKind::Table).front();
    EXPECT_NEAR(table.normal.y, 1.0, 1e-9);
    double table_width = 0.0;  // corner to corner
    for (const uint32_t a : table.corners) {
        for (const uint32_t b : table.corners) {
            table_width = std::max(table_width, glm::length(vertex(gem, a) - vertex(gem, b)));
        }
    }
    EXPECT_NEAR(table_width / d, cut.table, 1e-6);

    // Star points: the star facets' corners farthest from the axis; the star
    // length runs from the table's edge (r_t cos 22.5 deg) towards the girdle.
    const double table_edge = 0.5 * table_width * std::cos(kPi / 8);
    for (const MeasuredFacet* f : of_kind(gem, facets, FacetKind::Star)) {
        double star_point = 0.0;
        for (const uint32_t v : f->corners)
            star_point = std::max(star_point, radius(vertex(gem, v)));
        EXPECT_NEAR((star_point - table_edge) / (r - table_edge), cut.star, 1e-5);
    }
    // Lower girdle points: the lower girdle facets' corners nearest the axis.
    for (const MeasuredFacet* f : of_kind(gem, facets, FacetKind::LowerGirdle)) {
        double inner = r;
        for (const uint32_t v : f->corners) inner = std::min(inner, radius(vertex(gem, v)));
        EXPECT_NEAR((r - inner) / r, cut.lower_girdle, 1e-5);
    }

    // Heights: total depth, and the girdle's thickness at the bezel points
    // (the tallest girdle faces).
    const Bounds box = bounds(gem.mesh);
    EXPECT_NEAR(box.lo.y, cut.lift, 1e-9) << "the pavilion's point rests at the lift";
    const double crown = (r - 0.5 * table_width) * std::tan(cut.crown_angle * kPi / 180);
    const double pavilion = r * std::tan(cut.pavilion_angle * kPi / 180);
    EXPECT_NEAR((box.hi.y - box.lo.y) / d, (crown + pavilion) / d + cut.girdle, 1e-6);
    double girdle = 0.0;
    for (const MeasuredFacet* f : of_kind(gem, facets, FacetKind::Girdle)) {
        double lo = 1.0, hi = -1.0;
        for (const uint32_t v : f->corners) {
            lo = std::min(lo, vertex(gem, v).y);
            hi = std::max(hi, vertex(gem, v).y);
        }
        girdle = std::max(girdle, hi - lo);
    }
    EXPECT_NEAR(girdle / d, cut.girdle, 1e-6);
    EXPECT_NEAR(box.hi.x / r, 1.0, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(MeshgenCuts, MeshgenBrilliantCut,
                         ::testing::Values(BrilliantCut{}, other_cut()),
                         [](const ::testing::TestParamInfo<BrilliantCut>& cut) {
                             return cut.index == 0 ? std::string("Tolkowsky")
                                                   : std::string("Other");
                         });

// The mirror image of p in the vertical plane at azimuth phi.
DVec3 mirrored(const DVec3& p, double phi) {
    const DVec3 n(-std::sin(phi), 0, std::cos(phi));  // normal of the mirror plane
    return p - 2.0 * glm::dot(p, n) * n;
}

TEST(MeshgenBrilliant, HasEightMirrorPlanesThroughItsAxis) {
    const BrilliantCut cut;
    const Gem gem = brilliant(cut);
    const double tolerance = 1e-6 * cut.diameter;
    for (int m = 0; m < 8; ++m) {  // the mirrors of the 8-fold cut lie every 22.5 degrees
        const double phi = m * kPi / 8;
        size_t unmatched = 0;
        for (const Vec3& p : gem.mesh.positions) {
            const DVec3 image = mirrored(DVec3(p), phi);
            double nearest = 1.0;
            for (const Vec3& q : gem.mesh.positions) {
                nearest = std::min(nearest, glm::length(DVec3(q) - image));
            }
            unmatched += nearest > tolerance;
        }
        EXPECT_EQ(unmatched, 0u) << "mirror at " << degrees(phi) << " deg";
    }
}

TEST(MeshgenBrilliant, BadCutsAreRejected) {
    const auto with = [](auto change) {
        BrilliantCut cut;
        change(cut);
        return cut;
    };
    EXPECT_NE(with([](BrilliantCut& c) { c.girdle_sides = 40; }).problem(), "");
    EXPECT_NE(with([](BrilliantCut& c) { c.table = 0; }).problem(), "");
    EXPECT_NE(with([](BrilliantCut& c) { c.crown_angle = 90; }).problem(), "");
    EXPECT_NE(with([](BrilliantCut& c) { c.diameter = std::nan(""); }).problem(), "");
    EXPECT_EQ(BrilliantCut{}.problem(), "");
    // Too thin a girdle: the facets' scallops cut through it and girdle faces vanish.
    EXPECT_THROW(brilliant(with([](BrilliantCut& c) { c.girdle = 0.001; })), std::invalid_argument);
}

}  // namespace
}  // namespace caustica::meshgen
