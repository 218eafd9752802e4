// The glassware profiles. Each is drawn counter-clockwise in the (r, y)
// plane: out along the underside from the axis, up the outside, over the
// rim, down the inside (for open vessels) and back to the axis. Inner walls
// are the outer wall's chain offset by the wall thickness (offset_chain), so
// that walls have exactly their thickness and their rounds stay concentric.
#include "apps/meshgen/glassware.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

namespace caustica::meshgen {

namespace {

constexpr double mm = 1e-3;

std::vector<Corner> reversed(std::vector<Corner> chain) {
    std::reverse(chain.begin(), chain.end());
    return chain;
}

// The wall of an open vessel, walked as the profile goes: up the outside,
// over the rim, down the inside.
struct VesselWall {
    std::vector<Corner> outside, inside;
};

// `outside` (the outer wall from where the cavity begins up to the rim's
// outer corner) with the inside offset from it by `wall`; the inside's lowest
// corner slides along its wall down to the cavity's floor at height `floor`
// and is rounded with `floor_fillet`; the rim's two corners are rounded with
// wall / 2, which makes the rim a half circle.
VesselWall vessel_wall(std::vector<Corner> outside, double wall, double floor,
                       double floor_fillet) {
    std::vector<Corner> inside = offset_chain(outside, wall);
    inside.front() = {at_height(inside[0].p, inside[1].p, floor), floor_fillet};
    inside.back().fillet = 0.5 * wall;
    outside.back().fillet = 0.5 * wall;
    return {std::move(outside), reversed(std::move(inside))};
}

// An open vessel's profile: `base` (from the axis on the underside out to
// where the wall begins), the wall, and the cavity's floor back to the axis.
Profile open_vessel(ProfileBuilder& base, const VesselWall& wall) {
    const double floor = wall.inside.back().p.y;
    return base.corners(wall.outside).corners(wall.inside).corner({0, floor}).build();
}

}  // namespace

std::string LatheParams::problem() const {
    if (segments < 3) return "segments must be at least 3, got " + std::to_string(segments);
    if (segments > 100000) {
        return "segments must be at most 100000, got " + std::to_string(segments);
    }
    if (!(scale > 0.0) || !std::isfinite(scale)) {
        return "scale must be a finite number > 0, got " + std::to_string(scale);
    }
    if (!std::isfinite(lift)) return "lift must be finite, got " + std::to_string(lift);
    return "";
}

double LatheParams::max_arc_step() const { return 2.0 * std::numbers::pi / segments; }

Profile tumbler_profile(double max_arc_step) {
    constexpr double height = 80 * mm, wall = 3 * mm, base = 13 * mm;
    const VesselWall side =
        vessel_wall({{{38 * mm, 0}, 3 * mm}, {{41 * mm, height}}}, wall, base, 5 * mm);
    return open_vessel(ProfileBuilder(max_arc_step).corner({0, 0}), side);
}

Profile wineglass_profile(double max_arc_step) {
    constexpr double stem = 4 * mm, wall = 2.5 * mm, cavity_floor = 80 * mm;
    // The knop: a circle of radius 5.5 mm about (2 mm, 50 mm) cut by the stem.
    const DVec2 knop_centre(2 * mm, 50 * mm);
    constexpr double knop_radius = 5.5 * mm;
    const double knop_half_height =
        std::sqrt(knop_radius * knop_radius - (stem - knop_centre.x) * (stem - knop_centre.x));
    // The bowl's outside: from the top of the stem out to its widest round and
    // in again to the rim (a tulip).
    const VesselWall bowl = vessel_wall(
        {{{stem, 74 * mm}, 6 * mm}, {{44 * mm, 92 * mm}, 38 * mm}, {{34 * mm, 195 * mm}}}, wall,
        cavity_floor, 8 * mm);
    return open_vessel(
        ProfileBuilder(max_arc_step)
            .corner({0, 0})
            .corner({37 * mm, 0}, 1.5 * mm)  // the foot's edge, rounded above and below
            .corner({37 * mm, 3 * mm}, 1.5 * mm)
            .corner({stem, 9 * mm}, 5 * mm)  // the foot's top rises into the stem
            .corner({stem, knop_centre.y - knop_half_height})
            .arc_to({stem, knop_centre.y + knop_half_height}, knop_centre, Turn::CounterClockwise),
        bowl);
}

Profile decanter_profile(double max_arc_step) {
    constexpr double wall = 4 * mm, base = 8 * mm;
    const VesselWall side = vessel_wall({{{58 * mm, 0}, 6 * mm},          // base edge
                                         {{64 * mm, 110 * mm}, 70 * mm},  // shoulder
                                         {{19 * mm, 185 * mm}, 40 * mm},  // into the neck
                                         {{17 * mm, 250 * mm}, 4 * mm},   // lip flares out
                                         {{22 * mm, 262 * mm}}},
                                        wall, base, 10 * mm);
    return open_vessel(ProfileBuilder(max_arc_step).corner({0, 0}), side);
}

Profile bowl_profile(double max_arc_step) {
    constexpr double wall = 5 * mm, cavity_floor = 12 * mm;
    const VesselWall side = vessel_wall({{{52 * mm, 10 * mm}, 4 * mm},  // foot ring into the bowl
                                         {{96 * mm, 40 * mm}, 45 * mm},
                                         {{103 * mm, 62 * mm}}},
                                        wall, cavity_floor, 20 * mm);
    return open_vessel(ProfileBuilder(max_arc_step)
                           .corner({0, 3 * mm})  // the underside is recessed 3 mm in the foot ring
                           .corner({38 * mm, 3 * mm}, 2 * mm)
                           .corner({41 * mm, 0}, 1 * mm)
                           .corner({48 * mm, 0}, 1.5 * mm),
                       side);
}

// A chandelier's crystal drop (a pendeloque), hanging from its tip: a round
// belly 15 mm across tapering to the tip 48 mm above its bottom.
Profile drop_profile(double max_arc_step) {
    return ProfileBuilder(max_arc_step)
        .corner({0, 0})
        .corner({9 * mm, 0}, 7.5 * mm)
        .corner({1.5 * mm, 46 * mm}, 1.5 * mm)
        .corner({0, 48 * mm})
        .build();
}

std::span<const GlasswareKind> glassware_kinds() {
    static constexpr std::array<GlasswareKind, 5> kinds = {{
        {"tumbler", "old-fashioned tumbler, 80 mm tall, 3 mm wall, 13 mm solid base",
         tumbler_profile},
        {"wineglass", "stemmed wine glass, 195 mm tall: foot, knopped stem, 2.5 mm tulip bowl",
         wineglass_profile},
        {"decanter", "decanter, 263 mm tall, 4 mm wall, neck and flared lip, open top",
         decanter_profile},
        {"bowl", "shallow bowl, 205 mm across, 5 mm wall, on a low foot ring", bowl_profile},
        {"drop", "chandelier crystal drop, 48 mm long, 15 mm across, solid, its tip up", drop_profile},
    }};
    return kinds;
}

Profile placed_profile(ProfileFunction profile, const LatheParams& params) {
    return profile(params.max_arc_step()).transformed(params.scale, params.lift);
}

TriMesh glassware_mesh(ProfileFunction profile, const LatheParams& params) {
    return lathe(placed_profile(profile, params), params.segments);
}

}  // namespace caustica::meshgen
