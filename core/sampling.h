// Sample warps (unit square -> domain, with their densities) and piecewise-
// constant 1D/2D distributions for importance sampling tables.
#pragma once

#include <span>
#include <vector>

#include "core/math.h"

namespace caustica {

// Concentric map of the unit square to the unit disk (Shirley and Chiu 1997).
Vec2 sample_uniform_disk_concentric(Vec2 u);
// Cosine-weighted hemisphere around +z; pdf = cos(theta) / pi.
Vec3 sample_cosine_hemisphere(Vec2 u);
inline float cosine_hemisphere_pdf(float cos_theta) { return cos_theta * kInvPi; }
// Uniform on the unit sphere; pdf = 1 / (4 pi).
Vec3 sample_uniform_sphere(Vec2 u);
// Uniform over the cone of directions within theta_max of +z. The cone is
// given by one_minus_cos_max = 1 - cos(theta_max), the form that keeps narrow
// cones exact where cos(theta_max) rounds to 1 (pbrt-v4, "Sampling Spheres"):
// solid angle 2 pi one_minus_cos_max, pdf = 1 / solid angle.
struct ConeAngle {
    float cos_theta;
    float sin2_theta;
};
// The polar angle of the cone sample for u in [0, 1).
inline ConeAngle sample_cone_angle(float u, float one_minus_cos_max) {
    const float one_minus_cos = u * one_minus_cos_max;
    return {1.0f - one_minus_cos, one_minus_cos * (2.0f - one_minus_cos)};
}
Vec3 sample_cone(Vec2 u, float one_minus_cos_max);
inline float cone_solid_angle(float one_minus_cos_max) { return 2.0f * kPi * one_minus_cos_max; }
inline float cone_pdf(float one_minus_cos_max) {
    return 1.0f / cone_solid_angle(one_minus_cos_max);
}
// 1 - cos(theta_max) of the cone that a sphere subtends from an outside
// point, from sin^2(theta_max) = r^2 / d^2 without the cancellation in 1 - cos.
inline float subtended_cone_one_minus_cos(float sin2_max) {
    return sin2_max / (1.0f + safe_sqrt(1.0f - sin2_max));
}
// Uniform barycentrics (b0, b1) on a triangle; b2 = 1 - b0 - b1.
Vec2 sample_uniform_triangle(Vec2 u);

// Power heuristic with beta = 2 (Veach 1997, eq. 9.13), for one sample of
// each strategy.
inline float power_heuristic(float pdf_a, float pdf_b) {
    const float a = pdf_a * pdf_a, b = pdf_b * pdf_b;
    if (std::isinf(a)) return 1.0f;
    return a + b > 0.0f ? a / (a + b) : 0.0f;
}

// Piecewise-constant density on [0, 1) from non-negative weights.
class Distribution1D {
public:
    Distribution1D() = default;
    explicit Distribution1D(std::span<const float> weights);

    size_t size() const { return func_.size(); }
    double integral() const { return integral_; }  // mean of the weights
    // Continuous sample in [0, 1); `pdf` is the density on [0, 1), `offset`
    // the cell index.
    float sample_continuous(float u, float* pdf, size_t* offset) const;
    // Discrete sample of a cell with probability weight / sum.
    size_t sample_discrete(float u, float* pmf, float* u_remapped = nullptr) const;
    float discrete_pmf(size_t i) const;
    float func(size_t i) const { return func_[i]; }
    size_t memory_bytes() const { return func_.capacity() * sizeof(float) + cdf_.capacity() * sizeof(double); }

private:
    std::vector<float> func_;
    std::vector<double> cdf_;
    double integral_ = 0.0;
};

// Piecewise-constant density on [0,1)^2 from an nu x nv grid of weights
// (row-major, v outer), sampled as a marginal in v and a conditional in u.
class Distribution2D {
public:
    Distribution2D() = default;
    Distribution2D(std::span<const float> weights, size_t nu, size_t nv);

    Vec2 sample_continuous(Vec2 u, float* pdf) const;
    float pdf(Vec2 p) const;
    double integral() const { return marginal_.integral(); }

private:
    std::vector<Distribution1D> conditional_;
    Distribution1D marginal_;
};

}  // namespace caustica
