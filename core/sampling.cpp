#include "core/sampling.h"

#include <algorithm>
#include <numeric>

namespace caustica {

Vec2 sample_uniform_disk_concentric(Vec2 u) {
    const Vec2 o = 2.0f * u - Vec2(1.0f);
    if (o.x == 0.0f && o.y == 0.0f) return {0.0f, 0.0f};
    float r, theta;
    if (std::abs(o.x) > std::abs(o.y)) {
        r = o.x;
        theta = (kPi / 4.0f) * (o.y / o.x);
    } else {
        r = o.y;
        theta = kPi / 2.0f - (kPi / 4.0f) * (o.x / o.y);
    }
    return r * Vec2(std::cos(theta), std::sin(theta));
}

Vec3 sample_cosine_hemisphere(Vec2 u) {
    const Vec2 d = sample_uniform_disk_concentric(u);
    const float z = safe_sqrt(1.0f - d.x * d.x - d.y * d.y);
    return {d.x, d.y, z};
}

Vec3 sample_uniform_sphere(Vec2 u) {
    const float z = 1.0f - 2.0f * u.x;
    const float r = safe_sqrt(1.0f - z * z);
    const float phi = 2.0f * kPi * u.y;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

Vec3 sample_cone(Vec2 u, float one_minus_cos_max) {
    const ConeAngle a = sample_cone_angle(u.x, one_minus_cos_max);
    return spherical_direction(safe_sqrt(a.sin2_theta), a.cos_theta, 2.0f * kPi * u.y);
}

Vec2 sample_uniform_triangle(Vec2 u) {
    // Heitz 2019, "A Low-Distortion Map Between Triangle and Square".
    float b0, b1;
    if (u.x < u.y) {
        b0 = u.x / 2.0f;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0f;
        b0 = u.x - b1;
    }
    return {b0, b1};
}

Distribution1D::Distribution1D(std::span<const float> weights)
    : func_(weights.begin(), weights.end()), cdf_(weights.size() + 1) {
    const size_t n = func_.size();
    cdf_[0] = 0.0;
    for (size_t i = 0; i < n; ++i) {
        func_[i] = std::max(0.0f, std::isfinite(func_[i]) ? func_[i] : 0.0f);
        cdf_[i + 1] = cdf_[i] + func_[i];
    }
    integral_ = n > 0 ? cdf_[n] / static_cast<double>(n) : 0.0;
    if (cdf_[n] == 0.0) {
        for (size_t i = 1; i <= n; ++i) cdf_[i] = static_cast<double>(i) / n;
    } else {
        const double total = cdf_[n];
        for (size_t i = 1; i <= n; ++i) cdf_[i] /= total;
    }
}

float Distribution1D::sample_continuous(float u, float* pdf, size_t* offset) const {
    const size_t n = func_.size();
    const auto it = std::upper_bound(cdf_.begin(), cdf_.end(), static_cast<double>(u));
    const size_t i = std::min<size_t>(std::max<ptrdiff_t>(it - cdf_.begin() - 1, 0), n - 1);
    if (offset) *offset = i;
    const double width = cdf_[i + 1] - cdf_[i];
    double du = u - cdf_[i];
    if (width > 0.0) du /= width;
    if (pdf) {
        *pdf = integral_ > 0.0 ? static_cast<float>(func_[i] / integral_)
                               : 1.0f;
    }
    return std::min(static_cast<float>((i + du) / n), kOneMinusEpsilon);
}

size_t Distribution1D::sample_discrete(float u, float* pmf, float* u_remapped) const {
    const size_t n = func_.size();
    const auto it = std::upper_bound(cdf_.begin(), cdf_.end(), static_cast<double>(u));
    size_t i = std::min<size_t>(std::max<ptrdiff_t>(it - cdf_.begin() - 1, 0), n - 1);
    // Skip zero-probability cells that a u on a cdf plateau might land in.
    while (i + 1 < n && cdf_[i + 1] == cdf_[i]) ++i;
    if (pmf) *pmf = discrete_pmf(i);
    if (u_remapped) {
        const double width = cdf_[i + 1] - cdf_[i];
        *u_remapped = width > 0.0
                          ? std::min(static_cast<float>((u - cdf_[i]) / width), kOneMinusEpsilon)
                          : 0.0f;
    }
    return i;
}

float Distribution1D::discrete_pmf(size_t i) const {
    return static_cast<float>(cdf_[i + 1] - cdf_[i]);
}

Distribution2D::Distribution2D(std::span<const float> weights, size_t nu, size_t nv) {
    conditional_.reserve(nv);
    std::vector<float> marginal(nv);
    for (size_t v = 0; v < nv; ++v) {
        conditional_.emplace_back(weights.subspan(v * nu, nu));
        marginal[v] = static_cast<float>(conditional_.back().integral());
    }
    marginal_ = Distribution1D(marginal);
}

Vec2 Distribution2D::sample_continuous(Vec2 u, float* pdf) const {
    float pdf_v = 0.0f, pdf_u = 0.0f;
    size_t v = 0;
    const float d1 = marginal_.sample_continuous(u.y, &pdf_v, &v);
    const float d0 = conditional_[v].sample_continuous(u.x, &pdf_u, nullptr);
    if (pdf) *pdf = pdf_u * pdf_v;
    return {d0, d1};
}

float Distribution2D::pdf(Vec2 p) const {
    const size_t nv = conditional_.size();
    const size_t nu = conditional_[0].size();
    const size_t iu = std::min<size_t>(static_cast<size_t>(std::max(0.0f, p.x) * nu), nu - 1);
    const size_t iv = std::min<size_t>(static_cast<size_t>(std::max(0.0f, p.y) * nv), nv - 1);
    const double integral = marginal_.integral();
    if (integral == 0.0) return 0.0f;
    return static_cast<float>(conditional_[iv].func(iu) / integral);
}

}  // namespace caustica
