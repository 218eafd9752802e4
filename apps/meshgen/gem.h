// The standard round brilliant: 57 facets (1 table, 8 stars, 8 bezels, 16
// upper girdle, 16 lower girdle and 8 pavilion mains; no culet) above and
// below a polygonal girdle band, built as the convex polyhedron bounded by
// the facet planes, so every facet is exactly planar.
//
// Construction (R = diameter / 2, h = girdle / 2, azimuths phi_k = k 45 deg,
// the girdle polygon's corners on the circle of radius R at multiples of
// 360 deg / girdle_sides):
//
// * bezel k: tilted by crown_angle towards phi_k, touching the girdle top at
//   G_k = (R at phi_k, +h); pavilion main k likewise by pavilion_angle at
//   (R at phi_k, -h); their apexes meet at the point where the culet would be;
// * table: the height where the bezels reach radius r_t = table R, so the
//   table is the octagon C_k = (r_t at phi_k);
// * star point S_k at phi_k + 22.5 deg on the ridge of bezels k and k+1, at
//   the radius a fraction `star` of the way from the table's edge to the
//   girdle; star k is the plane through C_k, C_k+1, S_k;
// * upper girdle facets: the planes through S_k, G_k, H_k and S_k, H_k, G_k+1
//   with H_k = (R at phi_k + 22.5 deg, +h);
// * lower girdle point P_k on the ridge of pavilion mains k and k+1 at the
//   radius (1 - lower_girdle) R; lower girdle facets through P_k, G_k, H_k and
//   P_k, H_k, G_k+1 at height -h.
//
// The girdle is `girdle` thick at the 16 points G_k, H_k where the facets
// touch it; between them the planar facets scallop the round girdle, as on a
// cut stone, thinning it (to 0.3 % of the diameter midway with the defaults).
// Defaults: Tolkowsky's crown and pavilion angles with a modern 56 % table
// (its corner-to-corner width over the girdle diameter), which give a crown
// height of 15.1 %, a pavilion depth of 43.1 % and a total depth of 60.2 %.
//
// | parameter        | default   | meaning                                              |
// |------------------|-----------|------------------------------------------------------|
// | diameter         | 0.01 m    | girdle diameter (corners of the girdle polygon)      |
// | table            | 0.56      | table octagon, corner to corner, / diameter          |
// | crown_angle      | 34.5 deg  | bezels to the girdle plane                           |
// | pavilion_angle   | 40.75 deg | pavilion mains to the girdle plane                   |
// | girdle           | 0.02      | girdle thickness at G_k, H_k / diameter              |
// | star             | 0.5       | star length: table edge to S_k / table edge to girdle|
// | lower_girdle     | 0.775     | girdle to P_k / girdle to the axis, radially         |
// | girdle_sides     | 64        | girdle polygon sides, a multiple of 16               |
// | lift             | 0.001 m   | table up, the pavilion's point at y = lift           |
#pragma once

#include <string>
#include <vector>

#include "apps/meshgen/polyhedron.h"

namespace caustica::meshgen {

struct BrilliantCut {
    double diameter = 0.01;
    double table = 0.56;
    double crown_angle = 34.5;      // degrees
    double pavilion_angle = 40.75;  // degrees
    double girdle = 0.02;
    double star = 0.5;
    double lower_girdle = 0.775;
    int girdle_sides = 64;
    double lift = 0.001;

    // "" when usable, else what is wrong.
    std::string problem() const;
};

enum class FacetKind { Table, Star, Bezel, UpperGirdle, LowerGirdle, PavilionMain, Girdle };
inline constexpr int kFacetKindCount = 7;
const char* facet_kind_name(FacetKind kind);
// How many facets of a kind a standard round brilliant has (the girdle:
// girdle_sides).
int standard_facet_count(FacetKind kind, int girdle_sides);

struct Facet {
    FacetKind kind;
    Plane plane;  // in the mesh's coordinates (lifted)
};

struct Gem {
    TriMesh mesh;
    std::vector<int> facet_of_triangle;  // index into facets
    std::vector<Facet> facets;           // every plane of the construction, in order
};

// Throws std::invalid_argument when cut.problem() is not empty or the
// proportions do not give every facet of the standard cut.
Gem brilliant(const BrilliantCut& cut);

}  // namespace caustica::meshgen
