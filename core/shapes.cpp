#include "core/shapes.h"

#include "core/error.h"

namespace caustica {

namespace {

Vec3 triangle_point(const Vec3& a, const Vec3& b, const Vec3& c, Vec2 bary) {
    return a + bary.x * (b - a) + bary.y * (c - a);
}

float triangle_area(const Vec3& a, const Vec3& b, const Vec3& c) {
    return 0.5f * glm::length(glm::cross(b - a, c - a));
}

// Picks one of two roots of a t^2 + b t + c = 0 in (tmin, tmax), nearest
// first, with the cancellation-free form of the quadratic formula.
std::optional<double> nearest_root(double a, double b, double c, double tmin, double tmax,
                                   double* t_far = nullptr) {
    const double disc = b * b - 4.0 * a * c;
    if (disc < 0.0 || a == 0.0) return std::nullopt;
    const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    double t0 = q / a, t1 = q != 0.0 ? c / q : t0;
    if (t0 > t1) std::swap(t0, t1);
    if (t_far) *t_far = t1;
    if (t0 > tmin && t0 < tmax) return t0;
    if (t1 > tmin && t1 < tmax) return t1;
    return std::nullopt;
}

// Face prim's shading normal at barycentrics b (its vertex normals, each
// through `place`, interpolated and turned to sp.ng's side; sp.ng without
// vertex normals) and its uv (the vertices' uvs interpolated, else b).
template <typename Place>
void shade_face(const MeshGeometry& m, uint32_t prim, Vec2 b, Place place, SurfacePoint& sp) {
    const uint32_t* i = &m.indices[3 * size_t(prim)];
    sp.ns = sp.ng;
    if (!m.normals.empty()) {
        const Vec3 ns = (1.0f - b.x - b.y) * place(m.normals[i[0]]) + b.x * place(m.normals[i[1]]) +
                        b.y * place(m.normals[i[2]]);
        const float len = glm::length(ns);
        if (len > 0.0f) sp.ns = glm::dot(ns, sp.ng) < 0 ? -ns / len : ns / len;
    }
    sp.uv = m.uvs.empty() ? b : (1.0f - b.x - b.y) * m.uvs[i[0]] + b.x * m.uvs[i[1]] + b.y * m.uvs[i[2]];
}

// A sphere around the centre c that holds every point in `points`.
template <typename Points>
BoundingSphere sphere_around(const Vec3& c, const Points& points) {
    float r2 = 0.0f;
    for (const Vec3& p : points) r2 = std::max(r2, glm::dot(p - c, p - c));
    return {c, std::sqrt(r2)};
}

}  // namespace

QuadGeometry QuadGeometry::make(const Vec3& v0, const Vec3& v1, const Vec3& v2, const Vec3& v3) {
    QuadGeometry q{{v0, v1, v2, v3}, glm::normalize(glm::cross(v1 - v0, v3 - v0))};
    return q;
}

float QuadGeometry::area() const {
    return triangle_area(v[0], v[1], v[3]) + triangle_area(v[2], v[3], v[1]);
}

void MeshGeometry::finalize() {
    const size_t n = triangle_count();
    triangle_areas.resize(n);
    total_area = 0.0;
    for (size_t i = 0; i < n; ++i) {
        triangle_areas[i] = triangle_area(positions[indices[3 * i]], positions[indices[3 * i + 1]],
                                          positions[indices[3 * i + 2]]);
        total_area += triangle_areas[i];
    }
    area_distribution = Distribution1D(triangle_areas);
}

InstanceGeometry::Extent InstanceGeometry::mesh_extent(const MeshGeometry& mesh) {
    Extent e;
    for (const Vec3& p : mesh.positions) e.box.extend(p);
    e.sphere = sphere_around(e.box.center(), mesh.positions);
    return e;
}

InstanceGeometry InstanceGeometry::make(std::shared_ptr<const MeshGeometry> mesh,
                                       const glm::dmat4& to_world, const Extent& extent) {
    InstanceGeometry g;
    const glm::dmat3 a(to_world);
    g.linear = glm::mat3(a);
    g.translation = Vec3(to_world[3]);
    g.normal_matrix = glm::mat3(glm::transpose(glm::inverse(a)));
    g.mirrored = glm::determinant(a) < 0.0;
    // The mesh's box, its 8 corners where the transform puts them.
    for (int k = 0; k < 8; ++k) g.bounds.extend(g.point(extent.box.corner(k)));
    // The mesh's bounding sphere, its radius scaled by a bound on the linear
    // part's largest singular value: a similarity's scale, else the least
    // of two upper bounds on the largest eigenvalue of a^T a, its Frobenius
    // norm and its largest Gershgorin row sum (the float radius rounded up).
    const BoundingSphere& local = extent.sphere;
    double sigma = 0.0;
    if (const auto scale = similarity_scale(a)) {
        g.scale = *scale;
        sigma = *scale;
    } else {
        const glm::dmat3 ata = glm::transpose(a) * a;
        double frobenius2 = 0.0, gershgorin = 0.0;
        for (int r = 0; r < 3; ++r) {
            double row = 0.0;
            for (int c = 0; c < 3; ++c) {
                row += std::abs(ata[c][r]);
                frobenius2 += ata[c][r] * ata[c][r];
            }
            gershgorin = std::max(gershgorin, row);
        }
        sigma = std::sqrt(std::min(std::sqrt(frobenius2), gershgorin));
    }
    g.sphere = {g.point(local.center), static_cast<float>(local.radius * sigma * (1.0 + 1e-6))};
    g.mesh = std::move(mesh);
    return g;
}

void InstanceGeometry::triangle(uint32_t f, Vec3 out[3]) const {
    for (int k = 0; k < 3; ++k) out[k] = point(mesh->positions[mesh->indices[3 * size_t(f) + k]]);
}

float InstanceGeometry::triangle_area(uint32_t f) const {
    Vec3 v[3];
    triangle(f, v);
    return caustica::triangle_area(v[0], v[1], v[2]);
}

Vec3 InstanceGeometry::face_normal(uint32_t f) const {
    const Vec3 n = caustica::face_normal(*mesh, f);
    const Vec3 w = normal_matrix * n;
    const float l = glm::length(w);
    return l > 0.0f ? w / l : Vec3(0.0f);
}

double InstanceGeometry::area() const {
    if (scale > 0.0) return scale * scale * mesh->total_area;
    double sum = 0.0;
    for (uint32_t f = 0; f < mesh->triangle_count(); ++f) sum += triangle_area(f);
    return sum;
}

float triangle_area_of(const ShapeGeometry& g, uint32_t prim) {
    if (const auto* m = std::get_if<MeshGeometry>(&g)) return m->triangle_areas[prim];
    return std::get<InstanceGeometry>(g).triangle_area(prim);
}

Vec3 face_normal_of(const ShapeGeometry& g, uint32_t f) {
    if (const auto* m = std::get_if<MeshGeometry>(&g)) return face_normal(*m, f);
    return std::get<InstanceGeometry>(g).face_normal(f);
}

MeshGeometry world_mesh(const InstanceGeometry& g) {
    MeshGeometry m;
    const MeshGeometry& o = *g.mesh;
    m.positions.reserve(o.positions.size());
    for (const Vec3& p : o.positions) m.positions.push_back(g.point(p));
    m.normals.reserve(o.normals.size());
    for (const Vec3& n : o.normals) m.normals.push_back(g.shading_normal(n));
    m.uvs = o.uvs;
    m.indices = o.indices;
    m.finalize();
    return m;
}

float shape_area(const ShapeGeometry& g) {
    return std::visit(
        [](const auto& s) -> float {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                return 4.0f * kPi * s.radius * s.radius;
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                return s.area();
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                return kPi * s.radius * s.radius;
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                return 2.0f * kPi * s.radius * s.height;
            } else if constexpr (std::is_same_v<T, InstanceGeometry>) {
                return static_cast<float>(s.area());
            } else {
                return static_cast<float>(s.total_area);
            }
        },
        g);
}

uint32_t primitive_count(const ShapeGeometry& g) {
    if (const auto* m = std::get_if<MeshGeometry>(&g)) {
        return static_cast<uint32_t>(m->triangle_count());
    }
    if (const auto* i = std::get_if<InstanceGeometry>(&g)) {
        return static_cast<uint32_t>(i->mesh->triangle_count());
    }
    return 1;
}

Bounds3 primitive_bounds(const ShapeGeometry& g, uint32_t prim) {
    Bounds3 b;
    std::visit(
        [&](const auto& s) {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                b.extend(s.center - Vec3(s.radius));
                b.extend(s.center + Vec3(s.radius));
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                for (const Vec3& v : s.v) b.extend(v);
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                // Extent of a disk along each axis: r sqrt(1 - n_i^2).
                const Vec3 e = s.radius * glm::sqrt(glm::max(Vec3(0.0f), 1.0f - s.normal * s.normal));
                b.extend(s.center - e);
                b.extend(s.center + e);
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                const Vec3 e =
                    s.radius * glm::sqrt(glm::max(Vec3(0.0f), 1.0f - s.axis * s.axis));
                const Vec3 top = s.base + s.height * s.axis;
                b.extend(s.base - e);
                b.extend(s.base + e);
                b.extend(top - e);
                b.extend(top + e);
            } else if constexpr (std::is_same_v<T, MeshGeometry>) {
                for (int k = 0; k < 3; ++k) b.extend(s.positions[s.indices[3 * prim + k]]);
            } else {
                Vec3 v[3];
                s.triangle(prim, v);
                for (const Vec3& p : v) b.extend(p);
            }
        },
        g);
    return b;
}

Bounds3 shape_bounds(const ShapeGeometry& g) {
    if (const auto* m = std::get_if<MeshGeometry>(&g)) {
        Bounds3 b;
        for (const Vec3& p : m->positions) b.extend(p);
        return b;
    }
    if (const auto* i = std::get_if<InstanceGeometry>(&g)) return i->bounds;
    return primitive_bounds(g, 0);
}

AreaSample sample_area(const ShapeGeometry& g, float uc, Vec2 u) {
    return std::visit(
        [&](const auto& s) -> AreaSample {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                const Vec3 n = sample_uniform_sphere(u);
                return {s.center + s.radius * n, n, 1.0f / shape_area(g)};
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                const float a0 = triangle_area(s.v[0], s.v[1], s.v[3]);
                const float total = s.area();
                const Vec2 b = sample_uniform_triangle(u);
                const bool first = uc * total < a0;
                const Vec3 p = first ? triangle_point(s.v[0], s.v[1], s.v[3], b)
                                     : triangle_point(s.v[2], s.v[3], s.v[1], b);
                // surface_point's coordinates: the second triangle's are 1 - b.
                return {p, s.normal(), 1.0f / total, 0u, first ? b : Vec2(1.0f) - b};
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                const Vec2 d = s.radius * sample_uniform_disk_concentric(u);
                const Frame f = s.frame();
                return {s.center + f.s * d.x + f.t * d.y, s.normal, 1.0f / shape_area(g)};
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                const Frame f = s.frame();
                const float phi = 2.0f * kPi * u.y;
                const Vec3 radial = f.s * std::cos(phi) + f.t * std::sin(phi);
                return {s.base + s.axis * (u.x * s.height) + s.radius * radial, radial,
                        1.0f / shape_area(g)};
            } else if constexpr (std::is_same_v<T, InstanceGeometry>) {
                // By the mesh's own areas; the density is per world area.
                float pmf = 0.0f;
                const auto tri = static_cast<uint32_t>(s.mesh->area_distribution.sample_discrete(uc, &pmf));
                Vec3 v[3];
                s.triangle(tri, v);
                const Vec2 bary = sample_uniform_triangle(u);
                return {triangle_point(v[0], v[1], v[2], bary), s.face_normal(tri), pmf / s.triangle_area(tri), tri,
                        bary};
            } else {
                float pmf = 0.0f;
                const size_t tri = s.area_distribution.sample_discrete(uc, &pmf);
                const Vec3& a = s.positions[s.indices[3 * tri]];
                const Vec3& b = s.positions[s.indices[3 * tri + 1]];
                const Vec3& c = s.positions[s.indices[3 * tri + 2]];
                const Vec2 bary = sample_uniform_triangle(u);
                const Vec3 p = triangle_point(a, b, c, bary);
                return {p, glm::normalize(glm::cross(b - a, c - a)), static_cast<float>(1.0 / s.total_area),
                        static_cast<uint32_t>(tri), bary};
            }
        },
        g);
}

std::optional<double> intersect_sphere(const SphereGeometry& s, const DVec3& o, const DVec3& d,
                                       double tmin, double tmax, bool from_surface) {
    // Hearn-Baker form for the discriminant (Haines et al., "Precision
    // Improvements for Ray/Sphere Intersection", Ray Tracing Gems, ch. 7).
    const DVec3 f = o - DVec3(s.center);
    const double a = glm::dot(d, d);
    const double b = 2.0 * glm::dot(f, d);
    // From the surface the roots are 0 (the origin) and -b / a: heading
    // outside (b >= 0) nothing is hit, found before any division.
    if (from_surface && !(b < 0.0)) return std::nullopt;
    const double r = s.radius;
    const DVec3 l = f - (glm::dot(f, d) / a) * d;
    const double disc = 4.0 * a * (r * r - glm::dot(l, l));
    if (disc < 0.0) return std::nullopt;
    const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    if (from_surface) {
        // Heading inside, the far root is q / a, q = (|b| + sqrt(disc)) / 2
        // without cancellation.
        const double t = q / a;
        return t > tmin && t < tmax ? std::optional(t) : std::nullopt;
    }
    const double c = glm::dot(f, f) - r * r;
    double t0 = q / a, t1 = q != 0.0 ? c / q : t0;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > tmin && t0 < tmax) return t0;
    if (t1 > tmin && t1 < tmax) return t1;
    return std::nullopt;
}

std::optional<double> intersect_disk(const DiskGeometry& s, const DVec3& o, const DVec3& d,
                                     double tmin, double tmax) {
    const DVec3 n(s.normal);
    const double denom = glm::dot(n, d);
    if (denom == 0.0) return std::nullopt;
    const double t = glm::dot(DVec3(s.center) - o, n) / denom;
    if (!(t > tmin && t < tmax)) return std::nullopt;
    const DVec3 p = o + t * d - DVec3(s.center);
    if (glm::dot(p, p) > static_cast<double>(s.radius) * s.radius) return std::nullopt;
    return t;
}

std::optional<double> intersect_cylinder(const CylinderGeometry& s, const DVec3& o,
                                         const DVec3& d, double tmin, double tmax,
                                         bool from_surface) {
    const DVec3 axis(s.axis);
    const DVec3 f = o - DVec3(s.base);
    // Components perpendicular to the axis.
    const DVec3 dp = d - glm::dot(d, axis) * axis;
    const DVec3 fp = f - glm::dot(f, axis) * axis;
    const double a = glm::dot(dp, dp);
    const double b = 2.0 * glm::dot(fp, dp);
    const double c = glm::dot(fp, fp) - static_cast<double>(s.radius) * s.radius;
    const auto within_height = [&](double tt) {
        const double h = glm::dot(f + tt * d, axis);
        return h >= 0.0 && h <= s.height;
    };
    if (from_surface) {
        // As for the sphere: the far root (-b + sqrt(disc)) / (2 a) when
        // heading inside (b < 0), nothing when heading outside.
        if (!(b < 0.0) || a == 0.0) return std::nullopt;
        const double t = (-b + std::sqrt(std::max(0.0, b * b - 4.0 * a * c))) / (2.0 * a);
        if (t > tmin && t < tmax && within_height(t)) return t;
        return std::nullopt;
    }
    double t_far = 0.0;
    auto t = nearest_root(a, b, c, tmin, tmax, &t_far);
    if (t && within_height(*t)) return t;
    // The near root lies outside the height range: the far root may still hit.
    if (t && *t < t_far && t_far < tmax && within_height(t_far)) return t_far;
    return std::nullopt;
}

SurfacePoint surface_point(const ShapeGeometry& g, uint32_t prim, Vec2 b, const Vec3& p_hit, bool with_uv) {
    return std::visit(
        [&](const auto& s) -> SurfacePoint {
            using T = std::decay_t<decltype(s)>;
            SurfacePoint sp;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                const Vec3 n = glm::normalize(p_hit - s.center);
                // Re-project onto the surface to remove the error of o + t d.
                sp.p = s.center + s.radius * n;
                sp.ng = sp.ns = n;
                if (!with_uv) return sp;
                const float phi = std::atan2(n.z, n.x);
                sp.uv = {(phi < 0 ? phi + 2 * kPi : phi) * kInv2Pi,
                         std::acos(std::clamp(n.y, -1.0f, 1.0f)) * kInvPi};
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                sp.p = b.x + b.y <= 1.0f
                           ? triangle_point(s.v[0], s.v[1], s.v[3], b)
                           : triangle_point(s.v[2], s.v[3], s.v[1], Vec2(1.0f) - b);
                sp.ng = sp.ns = s.normal();
                sp.uv = b;
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                const Frame f = s.frame();
                Vec3 local = f.to_local(p_hit - s.center);
                local.z = 0.0f;
                sp.p = s.center + f.to_world(local);
                sp.ng = sp.ns = s.normal;
                if (!with_uv) return sp;
                const float phi = std::atan2(local.y, local.x);
                sp.uv = {std::sqrt(local.x * local.x + local.y * local.y) / s.radius,
                         (phi < 0 ? phi + 2 * kPi : phi) * kInv2Pi};
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                const Frame f = s.frame();
                const Vec3 local = f.to_local(p_hit - s.base);
                const Vec3 radial = glm::normalize(Vec3(local.x, local.y, 0.0f));
                sp.p = s.base + f.to_world(Vec3(s.radius * radial.x, s.radius * radial.y, local.z));
                sp.ng = sp.ns = f.to_world(radial);
                if (!with_uv) return sp;
                const float phi = std::atan2(radial.y, radial.x);
                sp.uv = {(phi < 0 ? phi + 2 * kPi : phi) * kInv2Pi, local.z / s.height};
            } else if constexpr (std::is_same_v<T, InstanceGeometry>) {
                Vec3 v[3];
                s.triangle(prim, v);
                sp.p = triangle_point(v[0], v[1], v[2], b);
                sp.ng = s.face_normal(prim);
                // Each vertex normal placed, then interpolated: the
                // flattened mesh's (world_mesh).
                shade_face(*s.mesh, prim, b, [&](const Vec3& n) { return s.shading_normal(n); }, sp);
            } else {
                const uint32_t* i = &s.indices[3 * size_t(prim)];
                const Vec3 &a = s.positions[i[0]], &bb = s.positions[i[1]], &c = s.positions[i[2]];
                sp.p = triangle_point(a, bb, c, b);
                sp.ng = glm::normalize(glm::cross(bb - a, c - a));
                shade_face(s, prim, b, [](const Vec3& n) { return n; }, sp);
            }
            return sp;
        },
        g);
}

bool spawns_from_surface(const ShapeGeometry& g) {
    return std::holds_alternative<SphereGeometry>(g) || std::holds_alternative<CylinderGeometry>(g);
}

bool outward_normal(const ShapeGeometry& g, uint32_t prim, const Vec3& p, Vec3* n) {
    return std::visit(
        [&](const auto& s) -> bool {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                *n = p - s.center;
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                *n = s.normal();
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                *n = s.normal;
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                const Vec3 d = p - s.base;
                *n = d - s.axis * glm::dot(d, s.axis);
            } else if constexpr (std::is_same_v<T, InstanceGeometry>) {
                if (prim >= s.mesh->triangle_count()) return false;
                *n = face_normal_of(g, prim);
            } else {
                if (prim >= s.triangle_count()) return false;
                *n = face_normal(s, prim);
            }
            return true;
        },
        g);
}

BoundingSphere bounding_sphere(const ShapeGeometry& g) {
    return std::visit(
        [&](const auto& s) -> BoundingSphere {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                return {s.center, s.radius};
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                return sphere_around(0.25f * (s.v[0] + s.v[1] + s.v[2] + s.v[3]), s.v);
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                return {s.center, s.radius};
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                return {s.base + (0.5f * s.height) * s.axis,
                        std::sqrt(s.radius * s.radius + 0.25f * s.height * s.height)};
            } else if constexpr (std::is_same_v<T, InstanceGeometry>) {
                return s.sphere;
            } else {
                return InstanceGeometry::mesh_extent(s).sphere;
            }
        },
        g);
}

std::string shape_type_name(const ShapeGeometry& g) {
    static const char* names[] = {"sphere", "quad", "disk", "cylinder", "mesh", "instance"};
    return names[g.index()];
}

}  // namespace caustica
