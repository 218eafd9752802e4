// Vector math on GLM, shared constants and small numeric helpers.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <glm/glm.hpp>

namespace caustica {

using Vec2 = glm::vec2;
using Vec3 = glm::vec3;
using Vec4 = glm::vec4;
using DVec3 = glm::dvec3;
using Mat4 = glm::mat4;

inline constexpr float kPi = 3.14159265358979323846f;
inline constexpr float kInvPi = 0.31830988618379067154f;
inline constexpr float kInv2Pi = 0.15915494309189533577f;
inline constexpr float kInv4Pi = 0.07957747154594766788f;
inline constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;

inline float sqr(float x) { return x * x; }
inline float safe_sqrt(float x) { return std::sqrt(std::max(0.0f, x)); }
inline float clamp01(float x) { return std::clamp(x, 0.0f, 1.0f); }
inline bool is_finite(const Vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
inline float max_component(const Vec3& v) { return std::max(v.x, std::max(v.y, v.z)); }
inline float radians(float deg) { return deg * (kPi / 180.0f); }

// smoothstep(a, b, x): 0 below a, 1 above b, 3t^2 - 2t^3 in between.
inline float smoothstep(float a, float b, float x) {
    if (a == b) return x < a ? 0.0f : 1.0f;
    const float t = clamp01((x - a) / (b - a));
    return t * t * (3.0f - 2.0f * t);
}

// Orthonormal frame around a unit normal (Duff et al. 2017, "Building an
// Orthonormal Basis, Revisited"). Local coordinates have the normal as +z.
struct Frame {
    Vec3 s, t, n;

    Frame() : s(1, 0, 0), t(0, 1, 0), n(0, 0, 1) {}
    explicit Frame(const Vec3& normal) : n(normal) {
        const float sign = std::copysign(1.0f, n.z);
        const float a = -1.0f / (sign + n.z);
        const float b = n.x * n.y * a;
        s = Vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
        t = Vec3(b, sign + n.y * n.y * a, -n.y);
    }
    Vec3 to_local(const Vec3& v) const { return {glm::dot(v, s), glm::dot(v, t), glm::dot(v, n)}; }
    Vec3 to_world(const Vec3& v) const { return s * v.x + t * v.y + n * v.z; }
};

// Local shading-frame trigonometry (normal = +z), pbrt conventions.
inline float cos_theta(const Vec3& w) { return w.z; }
inline float abs_cos_theta(const Vec3& w) { return std::abs(w.z); }
inline bool same_hemisphere(const Vec3& a, const Vec3& b) { return a.z * b.z > 0.0f; }

// Spherical direction from polar angle theta (to +z) and azimuth phi.
inline Vec3 spherical_direction(float sin_theta, float cos_theta, float phi) {
    return {std::clamp(sin_theta, -1.0f, 1.0f) * std::cos(phi),
            std::clamp(sin_theta, -1.0f, 1.0f) * std::sin(phi),
            std::clamp(cos_theta, -1.0f, 1.0f)};
}

// The geometric normal on the side of direction w.
inline Vec3 facing(const Vec3& ng, const Vec3& w) { return glm::dot(ng, w) >= 0.0f ? ng : -ng; }

// The uniform scale factor of a linear map that is a similarity (a
// rotation, perhaps mirrored, times one scale: columns of equal length,
// orthogonal to 1e-5 of it), or nullopt.
inline std::optional<double> similarity_scale(const glm::dmat3& a) {
    const double s0 = glm::length(a[0]), s1 = glm::length(a[1]), s2 = glm::length(a[2]);
    const double tol = 1e-5 * std::max({s0, s1, s2});
    if (std::abs(s0 - s1) > tol || std::abs(s0 - s2) > tol) return std::nullopt;
    if (std::abs(glm::dot(a[0], a[1])) > tol * s0 || std::abs(glm::dot(a[0], a[2])) > tol * s0 ||
        std::abs(glm::dot(a[1], a[2])) > tol * s0) {
        return std::nullopt;
    }
    return s0;
}

// The squared difference d of a value from its reference r, relative to
// r^2 + 0.01: one term of the relative MSE that image comparisons
// (apps/image_metrics.h) and a render's noise estimate report.
inline double relative_squared_error(double d, double r) { return d * d / (r * r + 0.01); }

// Offsets a ray origin along the geometric normal by a few ulps so that the
// new ray cannot re-hit the surface it leaves (Wächter and Binder, "A Fast and
// Robust Method for Avoiding Self-Intersection", Ray Tracing Gems, ch. 6).
// `n` points to the side the ray leaves on.
Vec3 offset_ray_origin(const Vec3& p, const Vec3& n);

}  // namespace caustica
