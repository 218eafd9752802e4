#include "apps/meshgen/polyhedron.h"

#include <cmath>
#include <stdexcept>

namespace caustica::meshgen {

namespace {

using Polygon = std::vector<DVec3>;

// A square of half-size `extent` in the plane, centred on the plane's point
// nearest the origin, counter-clockwise seen from the normal's side.
Polygon plane_square(const Plane& plane, double extent) {
    const DVec3 helper = std::abs(plane.n.y) < 0.9 ? DVec3(0, 1, 0) : DVec3(1, 0, 0);
    const DVec3 s = glm::normalize(glm::cross(helper, plane.n));
    const DVec3 t = glm::cross(plane.n, s);  // (s, t, n) right-handed
    const DVec3 centre = plane.n * plane.d;
    const double e = 2.0 * extent;
    return {centre + e * (-s - t), centre + e * (s - t), centre + e * (s + t),
            centre + e * (-s + t)};
}

// Sutherland-Hodgman: the part of `polygon` with plane.distance(x) <= eps.
// Corners within eps of the plane count as inside and create no crossing.
Polygon clip(const Polygon& polygon, const Plane& plane, double eps) {
    Polygon out;
    const size_t n = polygon.size();
    for (size_t i = 0; i < n; ++i) {
        const DVec3& p = polygon[i];
        const DVec3& q = polygon[(i + 1) % n];
        const double sp = plane.distance(p), sq = plane.distance(q);
        const bool p_in = sp <= eps, q_in = sq <= eps;
        if (p_in != q_in && std::abs(sp) > eps && std::abs(sq) > eps) {
            out.push_back(p + (q - p) * (sp / (sp - sq)));
        }
        if (q_in) out.push_back(q);
    }
    return out;
}

// Index of a vertex within `weld` of x, added when there is none.
uint32_t welded_index(const DVec3& x, double weld, std::vector<DVec3>& vertices) {
    for (size_t i = 0; i < vertices.size(); ++i) {
        if (glm::length(vertices[i] - x) <= weld) return uint32_t(i);
    }
    vertices.push_back(x);
    return uint32_t(vertices.size() - 1);
}

}  // namespace

Plane plane_through(const DVec3& a, const DVec3& b, const DVec3& c, const DVec3& inside) {
    DVec3 n = glm::normalize(glm::cross(b - a, c - a));
    if (glm::dot(n, a - inside) < 0.0) n = -n;
    return {n, glm::dot(n, a)};
}

ConvexPolyhedron intersect_half_spaces(const std::vector<Plane>& planes, double extent,
                                       double weld) {
    const double eps = 1e-12 * extent;
    ConvexPolyhedron result;
    result.faces.resize(planes.size());
    for (size_t f = 0; f < planes.size(); ++f) {
        Polygon polygon = plane_square(planes[f], extent);
        for (size_t g = 0; g < planes.size() && polygon.size() >= 3; ++g) {
            if (g != f) polygon = clip(polygon, planes[g], eps);
        }
        std::vector<uint32_t>& face = result.faces[f];
        for (const DVec3& x : polygon) {
            const uint32_t v = welded_index(x, weld, result.vertices);
            if (face.empty() || (face.back() != v && face.front() != v)) face.push_back(v);
        }
        if (face.size() < 3) face.clear();
    }
    return result;
}

TriMesh triangulate(const ConvexPolyhedron& polyhedron, std::vector<int>& face_of_triangle) {
    TriMesh mesh;
    for (const DVec3& x : polyhedron.vertices) mesh.positions.push_back(Vec3(x));
    face_of_triangle.clear();
    for (size_t f = 0; f < polyhedron.faces.size(); ++f) {
        const std::vector<uint32_t>& face = polyhedron.faces[f];
        for (size_t k = 1; k + 1 < face.size(); ++k) {
            mesh.triangles.emplace_back(face[0], face[k], face[k + 1]);
            face_of_triangle.push_back(int(f));
        }
    }
    return mesh;
}

}  // namespace caustica::meshgen
