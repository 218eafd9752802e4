// Where the shooting pass aims its photons: the bounding spheres of the
// specular shapes and, from one emission point, the cones of directions
// toward them (passes/shooting_pass.h, target_specular).
#pragma once

#include <span>
#include <vector>

#include "core/lights.h"
#include "core/scene.h"
#include "core/shapes.h"

namespace caustica {

// Bounding spheres of every shape whose material is specular, in shape order.
std::vector<BoundingSphere> specular_bounding_spheres(const Scene& scene);

// The directions from one emission point toward a set of bounding spheres: a
// mixture of uniform cones, one per sphere (the whole sphere of directions
// when the point is inside it), each replaced by the luminaire's emission cone
// when that is narrower and dropped when the two do not meet. Cone k is chosen
// with probability Omega_k / sum_j Omega_j (Omega: solid angle), so the
// mixture density is
//   pdf(w) = sum_k P(k) [w in cone k] / Omega_k = #{k : w in cone k} / sum_j Omega_j,
// which is also right where cones overlap. Reused across photons: build()
// allocates only when the number of spheres grows.
class TargetCones {
  public:
    void build(std::span<const BoundingSphere> spheres, const Vec3& p,
               const DirectionCone& emission);
    bool empty() const { return cones_.empty(); }
    size_t size() const { return cones_.size(); }
    // A direction from cone `uc` picks, uniform within it (u); *pdf receives
    // the mixture's solid-angle density.
    Vec3 sample(float uc, Vec2 u, float* pdf) const;
    float pdf(const Vec3& w) const;

  private:
    struct Cone {
        Vec3 axis;
        float cos_max;        // -1: the whole sphere
        float one_minus_cos;  // 1 - cos_max, exact for narrow cones
    };
    std::vector<Cone> cones_;
    float total_solid_angle_ = 0.0f;  // sum of 2 pi (1 - cos_max)
};

}  // namespace caustica
