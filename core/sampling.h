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
// Uniform over the cone of directions within acos(cos_theta_max) of +z;
// pdf = 1 / (2 pi (1 - cos_theta_max)).
Vec3 sample_uniform_cone(Vec2 u, float cos_theta_max);
inline float uniform_cone_pdf(float cos_theta_max) {
    return 1.0f / (2.0f * kPi * (1.0f - cos_theta_max));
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
