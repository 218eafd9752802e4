// Profiles for solids of revolution: closed polygons in the (r, y) half-plane
// (r = distance from the axis, y = height), built from corners that may be
// rounded by tangent circular arcs ("fillets") and from circular arcs, so
// that a glass reads as its drawing: "the foot's edge is a 1.5 mm round, the
// wall is 3 mm thick". Lengths are in metres, angles in radians.
//
//   ProfileBuilder b(kArcStep);
//   b.corner({0, 0})                          // on the axis
//       .corner({0.038, 0}, 0.003)            // base edge, rounded with r = 3 mm
//       .corner({0.041, 0.080}, 0.0015)       // ...
//       .corner({0, 0.013});                  // back on the axis
//   const Profile p = b.build();
#pragma once

#include <string>
#include <vector>

#include "core/math.h"

namespace caustica::meshgen {

using DVec2 = glm::dvec2;  // x = r (distance from the axis), y = height

// A closed profile: the polygon points[0], points[1], ..., points[n-1], closed
// by the edge along the axis from the last point back to the first. The
// first and last points lie on the axis (r = 0), all others off it (r > 0);
// the polygon is simple and counter-clockwise in the (r, y) plane (the glass
// lies to the left when walking along it).
struct Profile {
    std::vector<DVec2> points;

    // What is wrong with the profile, or "" when it is valid.
    std::string problem() const;
    // Every point scaled by `scale` about the origin, then raised by `lift`.
    Profile transformed(double scale, double lift) const;
};

// Area of the profile polygon (shoelace formula).
double enclosed_area(const Profile& profile);

// Volume of the smooth solid swept by revolving the profile polygon about the
// axis: Pappus's second theorem, V = 2 pi A r_centroid = 2 pi int int r dA,
// with int int r dA = 1/6 sum (r_i + r_i+1)(r_i y_i+1 - r_i+1 y_i) over the
// polygon's edges.
double revolved_volume(const Profile& profile);

// A polygon corner, rounded with a circular arc of radius `fillet` tangent to
// both of its edges (0: left sharp).
struct Corner {
    DVec2 p;
    double fillet = 0.0;
};

// The chain `chain` moved `distance` to the left of its walking direction:
// each edge shifted along its left normal, inner corners where consecutive
// shifted edges meet, end corners shifted along their edge's normal. Fillet
// radii shrink by `distance` on left turns and grow by it on right turns, so
// that the rounds stay concentric (a round smaller than the offset becomes a
// sharp corner, the exact offset there). The ends keep no fillet.
std::vector<Corner> offset_chain(const std::vector<Corner>& chain, double distance);

// The point of the line through a and b at height y (r at radius r).
DVec2 at_height(DVec2 a, DVec2 b, double y);
DVec2 at_radius(DVec2 a, DVec2 b, double r);

enum class Turn { CounterClockwise, Clockwise };

// Collects corners and arcs; build() rounds the corners and checks the result.
class ProfileBuilder {
  public:
    // Arcs and fillets are split into pieces of at most `max_arc_step` radians.
    explicit ProfileBuilder(double max_arc_step);

    ProfileBuilder& corner(DVec2 p, double fillet = 0.0);
    ProfileBuilder& corners(const std::vector<Corner>& chain);
    // A circular arc from the last corner to `end` around `centre`, turning
    // `turn` in the (r, y) plane; its points become sharp corners, `end`
    // exactly. Throws std::invalid_argument when `end` is not as far from the
    // centre as the last corner (to 1e-9 relative).
    ProfileBuilder& arc_to(DVec2 end, DVec2 centre, Turn turn);

    // The rounded polygon. Throws std::invalid_argument when a fillet does not
    // fit on its edges (the tangent lengths of an edge's two ends exceed it),
    // a fillet sits on an axis point, or the profile is invalid (see
    // Profile::problem).
    Profile build() const;

  private:
    double max_arc_step_;
    std::vector<Corner> corners_;
};

}  // namespace caustica::meshgen
