// Topology checks of a triangle mesh: is it a closed, consistently and
// outward-oriented surface without doubled triangles? A dielectric needs all
// of that, since the smooth dielectric tells inside from outside by the side
// of the surface a ray arrives from (core/bsdf.h): a hole lets rays into the
// glass without refraction, a flipped normal swaps glass and air (and puts
// the Beer-Lambert absorption outside), and a doubled surface makes a ray
// cross the interface twice at one point. Mirrors, metals and diffuse
// surfaces scatter on both sides the same way, so none of this changes how
// they render.
//
// Vertices are welded by exact position first (the OBJ reader gives every
// face corner its own vertex, core/io/obj_reader.cpp), so a mesh is closed
// when its triangles share positions, not necessarily indices.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"

namespace caustica {

struct MeshTopology {
    size_t triangles = 0;            // after dropping duplicates
    size_t duplicate_triangles = 0;  // coincident with an earlier triangle (any winding)
    size_t boundary_edges = 0;       // used by one triangle: the surface has holes
    size_t nonmanifold_edges = 0;    // used by more than two triangles
    size_t misoriented_edges = 0;    // two triangles traverse them the same way
    // Signed volume enclosed, sum over triangles of a . (b x c) / 6: positive
    // for a closed surface whose counter-clockwise side faces outward.
    double signed_volume = 0.0;

    bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
    bool consistently_oriented() const { return misoriented_edges == 0; }
    // Closed and consistent, but the normals point inward.
    bool inward() const { return closed() && consistently_oriented() && signed_volume < 0.0; }
};

MeshTopology analyse_mesh_topology(const std::vector<Vec3>& positions,
                                   const std::vector<uint32_t>& indices);

// One sentence per kind of problem found (empty for a sound mesh), each
// saying what it means for refraction, e.g. "is not closed (4 boundary
// edges): rays enter or leave the glass through the holes without
// refracting". The caller prefixes the mesh's name.
std::vector<std::string> dielectric_mesh_problems(const MeshTopology& t);

}  // namespace caustica
