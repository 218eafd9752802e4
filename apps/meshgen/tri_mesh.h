// The triangle mesh the generators build, and the measurements that tell
// whether it is a closed solid: watertightness (every edge shared by exactly
// two triangles that traverse it in opposite directions), pinched vertices,
// degenerate and duplicate triangles, enclosed volume and bounding box.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/math.h"

namespace caustica::meshgen {

// Triangles are counter-clockwise seen from outside, so (b - a) x (c - a)
// points out of the solid.
struct TriMesh {
    std::vector<Vec3> positions;
    std::vector<glm::uvec3> triangles;

    // Appends `other` (its indices shifted past this mesh's vertices).
    void append(const TriMesh& other);
};

struct Bounds {
    DVec3 lo, hi;
};

// What check_mesh found; a closed, orientable, 2-manifold surface has every
// count at zero.
struct MeshCheck {
    size_t boundary_edges = 0;    // directed edges whose reverse no triangle has
    size_t overused_edges = 0;    // directed edges that two or more triangles share
    size_t pinched_vertices = 0;  // vertices whose triangles do not form one closed fan
    size_t unused_vertices = 0;   // vertices no triangle uses
    size_t degenerate_triangles = 0;
    size_t duplicate_triangles = 0;  // the same three vertices as an earlier triangle
    long euler_characteristic = 0;   // V - E + F; 2 for a closed surface of genus 0

    bool watertight() const { return boundary_edges == 0 && overused_edges == 0; }
    bool closed_manifold() const {
        return watertight() && pinched_vertices == 0 && unused_vertices == 0 &&
               degenerate_triangles == 0 && duplicate_triangles == 0;
    }
};

MeshCheck check_mesh(const TriMesh& mesh);

// Whether core/io/mesh_io would drop the triangle at load (a repeated index or
// zero area; see caustica::is_degenerate).
bool is_degenerate(const TriMesh& mesh, const glm::uvec3& triangle);

// Enclosed volume by the divergence theorem, V = 1/6 sum a . (b x c) over the
// triangles (about the bounding-box centre, to keep the products small);
// positive when the triangles face outward.
double signed_volume(const TriMesh& mesh);

Bounds bounds(const TriMesh& mesh);

// One line: triangle and vertex counts, bounding box, volume, watertightness.
std::string summary(const TriMesh& mesh);

}  // namespace caustica::meshgen
