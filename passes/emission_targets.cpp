#include "passes/emission_targets.h"

#include "core/error.h"

namespace caustica {

namespace {

// sin of the cone angle from its cosine.
float sin_from_cos(float c) { return safe_sqrt(1.0f - c * c); }

}  // namespace

std::vector<BoundingSphere> specular_bounding_spheres(const Scene& scene) {
    std::vector<BoundingSphere> spheres;
    for (const Shape& shape : scene.shapes) {
        if (!is_specular(scene.materials[shape.material])) continue;
        BoundingSphere b = bounding_sphere(shape.geometry);
        // A little slack, so that float round-off in the cone test never
        // excludes a ray that grazes the shape.
        b.radius = b.radius * 1.0001f + 1e-6f * max_component(glm::abs(b.center));
        spheres.push_back(b);
    }
    return spheres;
}

void TargetCones::build(std::span<const BoundingSphere> spheres, const Vec3& p,
                        const DirectionCone& emission) {
    cones_.clear();
    total_solid_angle_ = 0.0f;
    const bool emission_bounded = emission.cos_max > -1.0f;
    const float emission_sin = sin_from_cos(emission.cos_max);
    const float emission_omc = 1.0f - emission.cos_max;
    for (const BoundingSphere& s : spheres) {
        const Vec3 to_center = s.center - p;
        const float d2 = glm::dot(to_center, to_center);
        const float r2 = s.radius * s.radius;
        Cone cone{Vec3(0.0f, 0.0f, 1.0f), -1.0f, 2.0f};  // p inside: every direction
        if (d2 > r2) {
            const float sin2_max = r2 / d2;
            const float cos_max = safe_sqrt(1.0f - sin2_max);
            cone = Cone{to_center / std::sqrt(d2), cos_max, subtended_cone_one_minus_cos(sin2_max)};
        }
        if (emission_bounded) {
            if (cone.cos_max > -1.0f) {
                // The cones are disjoint when the angle between their axes
                // exceeds the sum a + b of their half-angles, which needs
                // a + b < pi, i.e. cos a + cos b > 0:
                //   cos(axes) < cos(a + b) = cos a cos b - sin a sin b.
                const float cos_sum =
                    cone.cos_max * emission.cos_max - sin_from_cos(cone.cos_max) * emission_sin;
                if (cone.cos_max + emission.cos_max > 0.0f &&
                    glm::dot(cone.axis, emission.axis) < cos_sum - 1e-6f) {
                    continue;
                }
            }
            if (emission_omc < cone.one_minus_cos) {
                cone = Cone{emission.axis, emission.cos_max, emission_omc};
            }
        }
        cones_.push_back(cone);
        total_solid_angle_ += cone_solid_angle(cone.one_minus_cos);
    }
    if (!(total_solid_angle_ > 0.0f)) cones_.clear();
}

Vec3 TargetCones::sample(float uc, Vec2 u, float* pdf) const {
    DCHECK(!cones_.empty());
    // Cone k with probability Omega_k / sum Omega.
    float target = uc * total_solid_angle_;
    size_t k = 0;
    for (; k + 1 < cones_.size(); ++k) {
        const float omega = cone_solid_angle(cones_[k].one_minus_cos);
        if (target < omega) break;
        target -= omega;
    }
    const Cone& chosen = cones_[k];
    const Vec3 w = Frame(chosen.axis).to_world(sample_cone(u, chosen.one_minus_cos));
    // The chosen cone always counts, whatever round-off says about w.
    int inside = 1;
    for (size_t j = 0; j < cones_.size(); ++j) {
        if (j != k && glm::dot(w, cones_[j].axis) >= cones_[j].cos_max) ++inside;
    }
    *pdf = static_cast<float>(inside) / total_solid_angle_;
    return w;
}

float TargetCones::pdf(const Vec3& w) const {
    if (cones_.empty()) return 0.0f;
    int inside = 0;
    for (const Cone& c : cones_) inside += glm::dot(w, c.axis) >= c.cos_max;
    return static_cast<float>(inside) / total_solid_angle_;
}

TargetDisks::TargetDisks(std::vector<BoundingSphere> spheres) : spheres_(std::move(spheres)) {
    std::vector<float> r2(spheres_.size());
    for (size_t k = 0; k < spheres_.size(); ++k) {
        r2[k] = spheres_[k].radius * spheres_[k].radius;
        total_area_ += double(kPi) * r2[k];
    }
    choice_ = Distribution1D(r2);
}

Vec3 behind_world(const BoundingSphere& world, const Vec3& x, const Vec3& d) {
    return x - d * (glm::dot(x - world.center, d) + world.radius * 1.001f);
}

TargetDisks::Origin TargetDisks::sample(const BoundingSphere& world, const Vec3& d, float uc, Vec2 u) const {
    Origin o;
    if (spheres_.empty() || !(total_area_ > 0.0)) return o;
    float pmf = 0.0f;
    const size_t k = choice_.sample_discrete(uc, &pmf);
    const BoundingSphere& s = spheres_[k];
    const Frame f(d);
    const Vec2 q = sample_uniform_disk_concentric(u) * s.radius;
    const Vec3 x = s.center + f.s * q.x + f.t * q.y;
    o.p = behind_world(world, x, d);
    o.pdf_area = pdf(x, d);
    return o;
}

float TargetDisks::pdf(const Vec3& x, const Vec3& d) const {
    if (!(total_area_ > 0.0)) return 0.0f;
    int covering = 0;
    for (const BoundingSphere& s : spheres_) {
        const Vec3 q = x - s.center;
        const Vec3 perpendicular = q - d * glm::dot(q, d);
        // The sampled point's own disk holds it up to round-off: the slack
        // of specular_bounding_spheres keeps it inside.
        if (glm::dot(perpendicular, perpendicular) <= s.radius * s.radius * 1.0001f) ++covering;
    }
    return static_cast<float>(covering / total_area_);
}

}  // namespace caustica
