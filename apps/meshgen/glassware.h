// Crystal glassware as solids of revolution, at real size in metres, +y up,
// standing on y = 0 before LatheParams places them. Every profile is one
// closed polygon (the glass in cross-section) drawn with rounded corners:
//
// | glass       | size (height x radius)  | glass                                          |
// |-------------|-------------------------|------------------------------------------------|
// | tumbler     | 80 x 41 mm              | 3 mm wall tapering 38 -> 41 mm, 13 mm solid    |
// |             |                         | base, 1.5 mm round rim, 3 mm round base edge   |
// | wineglass   | 195 x 42 mm             | 37 mm foot with a round edge, 4 mm stem with a |
// |             |                         | 7.5 mm knop, tulip bowl with a 2.5 mm wall     |
// | decanter    | 263 x 63 mm             | 4 mm wall, 8 mm base, shoulder, 13 mm neck     |
// |             |                         | bore, flared lip; open at the top              |
// | bowl        | 63 x 102 mm             | shallow bowl, 5 mm wall, on a 48 mm foot ring  |
// |             |                         | with a recessed underside                      |
// | drop        | 48 x 7.7 mm             | a chandelier's solid crystal drop: round belly |
// |             |                         | tapering to the tip it hangs from              |
//
// Open vessels are still closed solids of glass: outer wall up, round rim,
// inner wall down to the inside bottom on the axis.
#pragma once

#include <span>
#include <string>

#include "apps/meshgen/lathe.h"

namespace caustica::meshgen {

// How a profile becomes a mesh.
struct LatheParams {
    int segments = 64;    // flat segments around the axis; fillets and arcs use steps of
                          // at most 2 pi / segments too
    double scale = 1.0;   // uniform, about the origin on the table
    double lift = 0.001;  // m; the glass rests at y = lift (a gap above a table at y = 0
                          // avoids coplanar surfaces)

    // "" when usable, else what is wrong (segments < 3, scale <= 0, not finite...).
    std::string problem() const;
    double max_arc_step() const;  // 2 pi / segments
};

// A profile at real size standing on y = 0, its arcs in steps of at most
// `max_arc_step` radians.
using ProfileFunction = Profile (*)(double max_arc_step);

Profile tumbler_profile(double max_arc_step);
Profile wineglass_profile(double max_arc_step);
Profile decanter_profile(double max_arc_step);
Profile bowl_profile(double max_arc_step);
Profile drop_profile(double max_arc_step);

struct GlasswareKind {
    const char* name;
    const char* description;
    ProfileFunction profile;
};

// Every glass above, in the order of the table.
std::span<const GlasswareKind> glassware_kinds();

// The profile as params place it: arc step from the segments, scaled, lifted.
Profile placed_profile(ProfileFunction profile, const LatheParams& params);

// lathe(placed_profile(profile, params), params.segments).
TriMesh glassware_mesh(ProfileFunction profile, const LatheParams& params);

}  // namespace caustica::meshgen
