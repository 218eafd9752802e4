// Solids of revolution: a closed (r, y) profile revolved about the y axis
// with N flat segments.
#pragma once

#include "apps/meshgen/profile.h"
#include "apps/meshgen/tri_mesh.h"

namespace caustica::meshgen {

// Revolves `profile` (see Profile: closed, counter-clockwise, first and last
// point on the axis) about +y with `segments` >= 3 flat segments: profile
// point i becomes a ring of vertices (r cos theta_k, y, -r sin theta_k) at
// theta_k = 2 pi k / segments, the two axis points single vertices. Each
// profile edge sweeps a band of quads split into two triangles each (a fan
// of triangles where the edge starts or ends on the axis). The result is
// closed, 2-manifold, of genus 0, with outward counter-clockwise triangles:
// segments * (n - 2) + 2 vertices and 2 segments * (n - 2) triangles for n
// profile points. Throws std::invalid_argument for an invalid profile or
// segment count.
TriMesh lathe(const Profile& profile, int segments);

// The ratio of a regular N-gon's area to that of its circumscribed circle,
// N / (2 pi) sin(2 pi / N). Every horizontal section of the lathe is a
// regular N-gon inscribed in the smooth solid's circular section, so the
// mesh encloses exactly this fraction of revolved_volume(profile).
double ngon_area_factor(int segments);

}  // namespace caustica::meshgen
