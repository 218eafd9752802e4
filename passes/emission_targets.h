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

// Where the parallel rays of one direction d from an infinite light
// (environment, sun) start so that they reach the spheres: a mixture of
// disks, sphere k's projection along d, chosen with probability
// r_k^2 / sum_j r_j^2 and uniform on it, so that the density per unit area
// (of the plane facing d) is
//   pdf(x) = sum_k P(k) [x in disk k] / (pi r_k^2) = #{k : x in disk k} / (pi sum_j r_j^2),
// right where disks overlap, as TargetCones' mixture is. A ray that misses
// every disk misses every sphere. The ray starts on the plane facing d
// behind the sphere `world` (which holds the scene), outside it.
class TargetDisks {
  public:
    explicit TargetDisks(std::vector<BoundingSphere> spheres);
    bool empty() const { return spheres_.empty(); }
    struct Origin {
        Vec3 p;
        float pdf_area = 0.0f;
    };
    Origin sample(const BoundingSphere& world, const Vec3& d, float uc, Vec2 u) const;
    // The density per unit area of sample() at the ray through x along d.
    float pdf(const Vec3& x, const Vec3& d) const;

  private:
    std::vector<BoundingSphere> spheres_;
    Distribution1D choice_;     // by r^2
    double total_area_ = 0.0;   // pi sum r^2
};

// The start, on the plane facing d behind `world`, of the ray along d
// through x.
Vec3 behind_world(const BoundingSphere& world, const Vec3& x, const Vec3& d);

}  // namespace caustica
