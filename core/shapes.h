// Shape geometry: analytic spheres, quads, disks and cylinders, and triangle
// meshes, all in world space (transforms are applied at load time). This file
// holds the math — intersection, surface points, area sampling — and no ray
// engine: core/embree_scene.cpp calls into it.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/math.h"
#include "core/sampling.h"

namespace caustica {

// Sphere; outward normal; uv = (phi / 2pi, theta / pi) with theta from +y.
struct SphereGeometry {
    Vec3 center{0.0f};
    float radius = 1.0f;
};

// Planar quad v0 v1 v2 v3 (a parallelogram or any planar convex quad).
// Normal n = normalize((v1 - v0) x (v3 - v0)): counter-clockwise seen from
// the side it points to. uv: bilinear coordinates with v0 at (0,0), v1 at
// (1,0), v3 at (0,1).
struct QuadGeometry {
    Vec3 v[4];
    Vec3 n;  // unit normal, set by make()
    static QuadGeometry make(const Vec3& v0, const Vec3& v1, const Vec3& v2, const Vec3& v3);
    const Vec3& normal() const { return n; }
    float area() const;
};

// Disk of `radius` around `center`, facing `normal`; uv = (r / radius, phi / 2pi).
struct DiskGeometry {
    Vec3 center{0.0f};
    Vec3 normal{0.0f, 1.0f, 0.0f};
    float radius = 1.0f;
    Frame frame() const { return Frame(normal); }
};

// Open cylinder side around `axis` from `base` to base + height * axis; the
// normal points away from the axis. uv = (phi / 2pi, height fraction).
struct CylinderGeometry {
    Vec3 base{0.0f};
    Vec3 axis{0.0f, 1.0f, 0.0f};
    float radius = 1.0f;
    float height = 1.0f;
    Frame frame() const { return Frame(axis); }
};

// Indexed triangle mesh; flat shaded unless per-vertex normals are given.
struct MeshGeometry {
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;  // empty: flat
    std::vector<Vec2> uvs;      // empty: per-triangle barycentric uv
    std::vector<uint32_t> indices;
    std::vector<float> triangle_areas;
    Distribution1D area_distribution;  // triangles by area, for sampling
    double total_area = 0.0;
    size_t triangle_count() const { return indices.size() / 3; }
    void finalize();  // fills triangle_areas, area_distribution, total_area
};

struct Bounds3 {
    Vec3 lo{std::numeric_limits<float>::max()};
    Vec3 hi{-std::numeric_limits<float>::max()};
    void extend(const Vec3& p) { lo = glm::min(lo, p); hi = glm::max(hi, p); }
    void extend(const Bounds3& b) { lo = glm::min(lo, b.lo); hi = glm::max(hi, b.hi); }
    bool empty() const { return lo.x > hi.x; }
    Vec3 center() const { return 0.5f * (lo + hi); }
    // Corner k of 8: bit 0 picks x's end, bit 1 y's, bit 2 z's.
    Vec3 corner(int k) const {
        return {(k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z};
    }
};

// A sphere that holds the whole shape.
struct BoundingSphere {
    Vec3 center{0.0f};
    float radius = 0.0f;
};

// A mesh placed by an affine transform: an instance. The mesh, in its own
// (object) space, is shared by every instance of it, and the ray engine
// builds its hierarchy once (an Embree instance per shape); an instance
// holds its transform alone. Primitives and barycentrics are the mesh's.
// A mirroring transform keeps the mesh's vertex order (so barycentrics stay
// the mesh's, and its world triangles wind clockwise); normals go through
// the inverse transpose, which keeps them outward either way.
struct InstanceGeometry {
    std::shared_ptr<const MeshGeometry> mesh;
    glm::mat3 linear{1.0f};         // object to world, linear part
    Vec3 translation{0.0f};
    glm::mat3 normal_matrix{1.0f};  // inverse transpose of `linear`
    bool mirrored = false;          // det(linear) < 0 (for messages and tests)
    Bounds3 bounds;                 // world space
    BoundingSphere sphere;          // world space
    double scale = 0.0;             // a similarity's uniform scale; 0: another transform
    // The mesh's own box and bounding sphere (mesh_extent), computed once
    // for all its instances.
    struct Extent {
        Bounds3 box;
        BoundingSphere sphere;
    };
    static Extent mesh_extent(const MeshGeometry& mesh);
    // `to_world` must be affine and invertible (the loader checks it).
    static InstanceGeometry make(std::shared_ptr<const MeshGeometry> mesh, const glm::dmat4& to_world,
                                 const Extent& extent);
    Vec3 point(const Vec3& p) const { return linear * p + translation; }
    // Face f's vertices in world space, in the mesh's order.
    void triangle(uint32_t f, Vec3 out[3]) const;
    float triangle_area(uint32_t f) const;
    // Unit outward normal of face f: the mesh's face normal through the
    // inverse transpose (outward under a mirror too, and never NaN where the
    // world triangle's float vertices collapse).
    Vec3 face_normal(uint32_t f) const;
    // A vertex normal of the mesh placed: through the inverse transpose, unit.
    Vec3 shading_normal(const Vec3& n) const { return glm::normalize(normal_matrix * n); }
    // The world-space area: a similarity's scale^2 times the mesh's, else
    // summed face by face (O(triangles): asked for once per use, not kept).
    double area() const;
};

using ShapeGeometry = std::variant<SphereGeometry, QuadGeometry, DiskGeometry, CylinderGeometry,
                                   MeshGeometry, InstanceGeometry>;

struct ShapeMotion;  // core/motion.h

// A shape of the scene: its geometry and what it is made of.
struct Shape {
    std::string name;
    ShapeGeometry geometry;
    uint32_t material = 0;  // index into Scene::materials
    int32_t light = -1;     // index into Scene::lights when the shape emits
    // Its motion over the shutter (core/motion.h), or null: it holds still.
    // `geometry` is then the shape as placed, before the motion moves it.
    std::shared_ptr<const ShapeMotion> motion = nullptr;
};

// A point on a surface with what shading needs.
struct SurfacePoint {
    Vec3 p;
    Vec3 ng;  // geometric normal, the shape's outward side
    Vec3 ns;  // shading normal, same side as ng
    Vec2 uv;
};

// Area sample of a shape: point, normal and density per unit area.
struct AreaSample {
    Vec3 p;
    Vec3 n;
    float pdf_area = 0.0f;
    // The point as surface_point takes it (primitive, barycentrics), for
    // its surface coordinates (a textured emitter's uv).
    uint32_t primitive = 0;
    Vec2 b{0.0f};
};

float shape_area(const ShapeGeometry& g);
Bounds3 shape_bounds(const ShapeGeometry& g);
// Bounds of one primitive (triangle index for meshes; 0 otherwise).
Bounds3 primitive_bounds(const ShapeGeometry& g, uint32_t prim);
uint32_t primitive_count(const ShapeGeometry& g);
AreaSample sample_area(const ShapeGeometry& g, float uc, Vec2 u);

// Analytic ray intersection for spheres, disks and cylinders in double
// precision: nearest t in (tmin, tmax), or nullopt. Used by the ray engine's
// user-geometry callbacks.
//
// `from_surface`: the origin lies on this sphere's (cylinder side's)
// surface, not offset from it (its re-projected hit point, within float
// rounding). The root at the origin itself is then skipped by the
// direction instead of by an offset: a ray heading inside meets the far
// root only, one heading outside nothing. An offset along the normal would
// move every internally reflected ray inward, shrinking its angle of
// incidence at each bounce (by offset / radius: 3e-3 per bounce for a 2 mm
// ball with the 256-ulp offset), so that light trapped by total internal
// reflection leaked out.
std::optional<double> intersect_sphere(const SphereGeometry& s, const DVec3& o, const DVec3& d,
                                       double tmin, double tmax, bool from_surface = false);
std::optional<double> intersect_disk(const DiskGeometry& s, const DVec3& o, const DVec3& d,
                                     double tmin, double tmax);
std::optional<double> intersect_cylinder(const CylinderGeometry& s, const DVec3& o,
                                         const DVec3& d, double tmin, double tmax,
                                         bool from_surface = false);
// Spheres and cylinder sides: rays leave their surface without an offset
// (see intersect_sphere).
bool spawns_from_surface(const ShapeGeometry& g);

// Surface point from a hit. `b` is the ray engine's barycentric (u, v) for
// triangles and quads; analytic shapes recompute from `p_hit`. Without
// `with_uv`, a sphere's, a disk's and a cylinder's uv (an atan2, and an
// acos for the sphere) are left at 0: what a hit on a specular, untextured,
// non-emitting shape needs (Scene::intersect); every other field is the same.
SurfacePoint surface_point(const ShapeGeometry& g, uint32_t prim, Vec2 b, const Vec3& p_hit, bool with_uv = true);

// Unit normal of face f (zero for a degenerate face).
inline Vec3 face_normal(const MeshGeometry& m, uint32_t f) {
    const Vec3& a = m.positions[m.indices[3 * size_t(f)]];
    const Vec3& b = m.positions[m.indices[3 * size_t(f) + 1]];
    const Vec3& c = m.positions[m.indices[3 * size_t(f) + 2]];
    const Vec3 n = glm::cross(b - a, c - a);
    const float l = glm::length(n);
    return l > 0.0f ? n / l : Vec3(0.0f);
}

// The outward geometric normal (not normalised) of a shape at a point p on
// it: from the centre on spheres, from the axis on cylinders, the face's on
// meshes; false for a primitive the shape does not have.
bool outward_normal(const ShapeGeometry& g, uint32_t prim, const Vec3& p, Vec3* n);

BoundingSphere bounding_sphere(const ShapeGeometry& g);

std::string shape_type_name(const ShapeGeometry& g);

// Meshes and instances: shapes whose primitives are triangles.
inline bool is_triangle_shape(const ShapeGeometry& g) {
    return std::holds_alternative<MeshGeometry>(g) || std::holds_alternative<InstanceGeometry>(g);
}
// The world-space area of primitive `prim` of a mesh or an instance.
float triangle_area_of(const ShapeGeometry& g, uint32_t prim);
// Unit geometric normal of face f of a mesh or an instance, outward.
Vec3 face_normal_of(const ShapeGeometry& g, uint32_t f);
// An instance's triangles in world space, in the mesh's vertex order (a
// mirrored instance's then wind clockwise): for builds that walk world
// geometry (the illumination maps), kept only while they run.
MeshGeometry world_mesh(const InstanceGeometry& g);

}  // namespace caustica
