// Convex polyhedra as intersections of half-spaces: every face is computed
// in its own plane (a large square clipped by every other half-space), so
// faces are exactly planar by construction, and the corners that several
// faces share are welded into single vertices.
#pragma once

#include <cstdint>
#include <vector>

#include "apps/meshgen/tri_mesh.h"

namespace caustica::meshgen {

// The plane n . x = d with unit outward normal n; the solid is n . x <= d.
struct Plane {
    DVec3 n;
    double d;

    double distance(const DVec3& x) const { return glm::dot(n, x) - d; }
};

// The plane through three points, its normal pointing away from `inside`.
Plane plane_through(const DVec3& a, const DVec3& b, const DVec3& c, const DVec3& inside);

struct ConvexPolyhedron {
    std::vector<DVec3> vertices;
    // One polygon per input plane (vertex indices, counter-clockwise seen from
    // outside); empty for a plane that does not bound the solid in a face.
    std::vector<std::vector<uint32_t>> faces;
};

// The intersection of the half-spaces n . x <= d. `extent` bounds the solid
// (|x|, |y|, |z| < extent); corners closer than `weld` are one vertex.
ConvexPolyhedron intersect_half_spaces(const std::vector<Plane>& planes, double extent,
                                       double weld);

// Each face as a fan of triangles from its first corner; `face_of_triangle`
// receives the index of the plane each triangle lies in.
TriMesh triangulate(const ConvexPolyhedron& polyhedron, std::vector<int>& face_of_triangle);

}  // namespace caustica::meshgen
