#include "core/lights.h"

#include <limits>
#include <sstream>

#include "core/sampling.h"

namespace caustica {

namespace {

const ShapeGeometry& geometry_of(const AreaLight& l, std::span<const Shape> shapes) {
    return shapes[l.shape].geometry;
}

float spot_falloff(const SpotLight& l, float cos_theta) {
    return smoothstep(l.cos_outer, l.cos_inner, cos_theta);
}

// Whether the cone a sphere of squared radius r2 subtends from a point at
// squared distance d2 from its centre can be sampled: the point is outside,
// and the cone's squared sine is a normal float (a far and tiny sphere's
// flushes to zero, and the sampling would divide by it). Otherwise the
// sphere is sampled by area; sample_li and pdf_li agree on which.
bool sphere_cone_samplable(float d2, float r2) {
    return d2 > r2 * 1.0001f && r2 / d2 >= std::numeric_limits<float>::min();
}

// Uniform sampling of the cone a sphere subtends from an outside point
// (pbrt-v4, "Sampling Spheres"); nullopt when ref is inside.
std::optional<LightLiSample> sample_sphere_cone(const AreaLight& l, const SphereGeometry& s,
                                                const Vec3& ref, Vec2 u) {
    const Vec3 to_center = s.center - ref;
    const float d2 = glm::dot(to_center, to_center);
    const float r2 = s.radius * s.radius;
    if (!sphere_cone_samplable(d2, r2)) return std::nullopt;
    const float sin2_max = r2 / d2;
    const float sin_max = std::sqrt(sin2_max);
    const float one_minus_cos_max = subtended_cone_one_minus_cos(sin2_max);
    const auto [cos_theta, sin2_theta] = sample_cone_angle(u.x, one_minus_cos_max);
    // The point on the sphere seen along the sampled direction, from the
    // angle alpha at the centre between the normal there and the direction
    // to ref (pbrt-v4, "Sampling Spheres"): no ray-sphere intersection.
    const float cos_alpha =
        sin2_theta / sin_max + cos_theta * safe_sqrt(1.0f - sin2_theta / sin2_max);
    const float sin_alpha = safe_sqrt(1.0f - cos_alpha * cos_alpha);
    const Frame frame(to_center / std::sqrt(d2));
    const Vec3 n = frame.to_world(-spherical_direction(sin_alpha, cos_alpha, 2.0f * kPi * u.y));
    LightLiSample ls;
    ls.p_light = s.center + s.radius * n;
    ls.n_light = n;
    const Vec3 to_light = ls.p_light - ref;
    ls.distance = glm::length(to_light);
    ls.wi = to_light / ls.distance;
    const Vec3 wi = ls.wi;
    ls.pdf = cone_pdf(one_minus_cos_max);
    ls.Li = area_light_L(l, n, -wi);
    return ls;
}

std::optional<LightLiSample> sample_area_light(const AreaLight& l, std::span<const Shape> shapes,
                                               const Vec3& ref, float uc, Vec2 u) {
    const ShapeGeometry& g = geometry_of(l, shapes);
    if (const auto* s = std::get_if<SphereGeometry>(&g)) {
        if (auto ls = sample_sphere_cone(l, *s, ref, u)) return ls;
    }
    const AreaSample as = sample_area(g, uc, u);
    const Vec3 to_light = as.p - ref;
    const float dist2 = glm::dot(to_light, to_light);
    if (dist2 == 0.0f) return std::nullopt;
    LightLiSample ls;
    ls.distance = std::sqrt(dist2);
    ls.wi = to_light / ls.distance;
    const float cos_light = std::abs(glm::dot(as.n, ls.wi));
    if (cos_light == 0.0f) return std::nullopt;
    ls.pdf = as.pdf_area * dist2 / cos_light;
    ls.p_light = as.p;
    ls.n_light = as.n;
    ls.Li = area_light_L(l, as.n, -ls.wi);
    return ls;
}

LightLiSample delta_sample(const Vec3& position, const Vec3& ref, const Color& I) {
    LightLiSample ls;
    const Vec3 to_light = position - ref;
    const float dist2 = glm::dot(to_light, to_light);
    ls.distance = std::sqrt(dist2);
    ls.wi = to_light / ls.distance;
    ls.pdf = 1.0f;
    ls.delta = true;
    ls.p_light = position;
    ls.Li = I / dist2;
    return ls;
}

}  // namespace

bool is_delta(const Light& light) { return !std::holds_alternative<AreaLight>(light); }

Color area_light_L(const AreaLight& light, const Vec3& n, const Vec3& w) {
    return light.two_sided || glm::dot(n, w) > 0.0f ? light.L : Color(0.0f);
}

Color delta_intensity(const Light& light, const Vec3& w) {
    return std::visit(
        [&](const auto& l) -> Color {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, PointLight>) {
                return l.I;
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                return l.I * spot_falloff(l, glm::dot(w, l.frame.n));
            } else if constexpr (std::is_same_v<T, GoniometricLight>) {
                return l.I_per_unit * l.distribution->intensity(l.frame.to_local(w));
            } else {
                return Color(0.0f);
            }
        },
        light);
}

Color light_power(const Light& light, std::span<const Shape> shapes) {
    return std::visit(
        [&](const auto& l) -> Color {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                // Phi = L pi A per emitting side (Lambertian).
                return l.L * (kPi * shape_area(geometry_of(l, shapes)) * (l.two_sided ? 2.f : 1.f));
            } else if constexpr (std::is_same_v<T, PointLight>) {
                return l.I * (4.0f * kPi);
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                // 2 pi I [ (1 - cos_inner) + (cos_inner - cos_outer) / 2 ]: the
                // smoothstep averages 1/2 over its interval in cos theta.
                return l.I * (2.0f * kPi * ((1.0f - l.cos_inner) +
                                            0.5f * (l.cos_inner - l.cos_outer)));
            } else {
                return l.I_per_unit * static_cast<float>(l.distribution->integral());
            }
        },
        light);
}

std::optional<LightLiSample> sample_li(const Light& light, std::span<const Shape> shapes,
                                       const Vec3& ref, float uc, Vec2 u) {
    return std::visit(
        [&](const auto& l) -> std::optional<LightLiSample> {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                return sample_area_light(l, shapes, ref, uc, u);
            } else {
                LightLiSample ls = delta_sample(l.position, ref, Color(1.0f));
                ls.Li *= delta_intensity(light, -ls.wi);
                return ls;
            }
        },
        light);
}

float pdf_li(const Light& light, std::span<const Shape> shapes, const Vec3& ref,
             const Vec3& p_light, const Vec3& n_light) {
    const auto* l = std::get_if<AreaLight>(&light);
    if (!l) return 0.0f;
    const ShapeGeometry& g = geometry_of(*l, shapes);
    if (const auto* s = std::get_if<SphereGeometry>(&g)) {
        const float d2 = glm::dot(s->center - ref, s->center - ref);
        const float r2 = s->radius * s->radius;
        if (sphere_cone_samplable(d2, r2)) {
            // cone_pdf(subtended_cone_one_minus_cos(sin2_max)), as sample_li
            // gives it, up to the rounding of this order of operations, which
            // the renders keep.
            const float sin2_max = r2 / d2;
            return 1.0f / (2.0f * kPi * sin2_max / (1.0f + safe_sqrt(1.0f - sin2_max)));
        }
    }
    const Vec3 to_light = p_light - ref;
    const float dist2 = glm::dot(to_light, to_light);
    const float cos_light = std::abs(glm::dot(n_light, to_light)) / std::sqrt(dist2);
    if (cos_light == 0.0f) return 0.0f;
    return dist2 / (cos_light * shape_area(g));
}

std::optional<LightLeSample> sample_le(const Light& light, std::span<const Shape> shapes, float uc,
                                       Vec2 u_pos, Vec2 u_dir) {
    return std::visit(
        [&](const auto& l) -> std::optional<LightLeSample> {
            using T = std::decay_t<decltype(l)>;
            LightLeSample s;
            if constexpr (std::is_same_v<T, AreaLight>) {
                const AreaSample as = sample_area(geometry_of(l, shapes), uc, u_pos);
                Vec3 n = as.n;
                float sides = 1.0f;
                if (l.two_sided) {
                    // Reuse the direction sample's first dimension to pick a side.
                    sides = 2.0f;
                    if (u_dir.x < 0.5f) {
                        n = -n;
                        u_dir.x = u_dir.x * 2.0f;
                    } else {
                        u_dir.x = (u_dir.x - 0.5f) * 2.0f;
                    }
                }
                const Frame frame(n);
                s.origin = as.p;
                s.normal = n;
                s.direction = frame.to_world(sample_cosine_hemisphere(u_dir));
                // L cos / (pdf_A * cos / (sides * pi)) = sides * pi * L / pdf_A.
                s.weight = l.L * (sides * kPi / as.pdf_area);
            } else if constexpr (std::is_same_v<T, PointLight>) {
                s.origin = l.position;
                s.direction = sample_uniform_sphere(u_dir);
                s.normal = s.direction;
                s.weight = l.I * (4.0f * kPi);
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                s.origin = l.position;
                const Vec3 local = sample_cone(u_dir, 1.0f - l.cos_outer);
                s.direction = l.frame.to_world(local);
                s.normal = s.direction;
                s.weight = l.I * (spot_falloff(l, local.z) / cone_pdf(1.0f - l.cos_outer));
            } else {
                float pdf = 0.0f;
                const Vec3 local = l.distribution->sample(u_dir, &pdf);
                if (pdf <= 0.0f) return std::nullopt;
                s.origin = l.position;
                s.direction = l.frame.to_world(local);
                s.normal = s.direction;
                s.weight = l.I_per_unit * (l.distribution->intensity(local) / pdf);
            }
            return s;
        },
        light);
}

LightPositionSample sample_le_position(const Light& light, std::span<const Shape> shapes, float uc,
                                       Vec2 u_pos) {
    return std::visit(
        [&](const auto& l) -> LightPositionSample {
            using T = std::decay_t<decltype(l)>;
            LightPositionSample ps;
            if constexpr (std::is_same_v<T, AreaLight>) {
                const AreaSample as = sample_area(geometry_of(l, shapes), uc, u_pos);
                ps.p = as.p;
                ps.n = as.n;
                ps.pdf_area = as.pdf_area;
            } else {
                ps.p = l.position;
                ps.delta = true;
            }
            return ps;
        },
        light);
}

Color emitted_radiance_or_intensity(const Light& light, const LightPositionSample& ps,
                                    const Vec3& w) {
    if (const auto* l = std::get_if<AreaLight>(&light)) return area_light_L(*l, ps.n, w);
    return delta_intensity(light, w);
}

DirectionCone emission_cone(const Light& light, const LightPositionSample& ps) {
    return std::visit(
        [&](const auto& l) -> DirectionCone {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                if (l.two_sided) return DirectionCone{};
                return DirectionCone{ps.n, 0.0f};
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                return DirectionCone{l.frame.n, l.cos_outer};
            } else {
                return DirectionCone{};
            }
        },
        light);
}

std::string to_string(const Light& light) {
    std::ostringstream out;
    std::visit(
        [&](const auto& l) {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                out << "area_light(shape=" << l.shape << ", radiance=" << l.L.to_string()
                    << (l.two_sided ? ", two_sided" : "") << ")";
            } else if constexpr (std::is_same_v<T, PointLight>) {
                out << "point_light(intensity=" << l.I.to_string() << ")";
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                out << "spot_light(intensity=" << l.I.to_string() << ", cos_inner=" << l.cos_inner
                    << ", cos_outer=" << l.cos_outer << ")";
            } else {
                out << "ies_light(file=" << l.file << ", scale=" << l.I_per_unit.to_string() << ")";
            }
        },
        light);
    return out.str();
}

}  // namespace caustica
