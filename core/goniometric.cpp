// The goniometric intensity of a luminaire: the bilinear interpolant of its
// candela table, its exact flux, and the sampling table over the sphere.
#include "core/goniometric.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace caustica {

namespace {

constexpr double kPiD = 3.14159265358979323846;
constexpr double kDegToRad = kPiD / 180.0;
constexpr float kRadToDeg = 180.0f / kPi;
constexpr float kAngleEps = kIesAngleToleranceDeg;

// Angle in degrees wrapped into [0, 360).
float wrap360(float a) {
    float r = std::fmod(a, 360.0f);
    if (r < 0.0f) r += 360.0f;
    return r >= 360.0f ? 0.0f : r;
}

// Interpolation between two columns of the table for a horizontal angle.
struct ColumnLerp {
    size_t j0 = 0, j1 = 0;
    float t = 0.0f;  // weight of j1
};

// Folds C (degrees, any value) into the table's horizontal range by its
// symmetry and finds the bracketing columns. A Full table shorter than 360
// degrees interpolates between its last and first columns across the gap.
ColumnLerp horizontal_lerp(const IesProfile& p, float c) {
    const std::vector<float>& h = p.horizontal_deg;
    if (h.size() < 2 || p.symmetry == IesSymmetry::Axial) return {};
    float x = wrap360(c);
    switch (p.symmetry) {
        case IesSymmetry::Quadrilateral:
            if (x > 180.0f) x = 360.0f - x;
            if (x > 90.0f) x = 180.0f - x;
            break;
        case IesSymmetry::Bilateral:
            if (x > 180.0f) x = 360.0f - x;
            break;
        default:
            x = h.front() + wrap360(c - h.front());
            break;
    }
    const size_t n = h.size();
    if (x >= h.back()) {
        const float end = h.front() + 360.0f;
        if (p.symmetry == IesSymmetry::Full && end > h.back()) {
            return {n - 1, 0, std::clamp((x - h.back()) / (end - h.back()), 0.0f, 1.0f)};
        }
        return {n - 1, n - 1, 0.0f};
    }
    const size_t j =
        std::clamp<size_t>(std::upper_bound(h.begin(), h.end(), x) - h.begin(), 1, n - 1);
    const float t = (x - h[j - 1]) / (h[j] - h[j - 1]);
    return {j - 1, j, std::clamp(t, 0.0f, 1.0f)};
}

// Integral of a column's piecewise-linear I(gamma) times sin(gamma) over the
// vertical range, exactly: on [a, b] (h = b - a, radians) the hat functions
// give int (b - g)/h sin g dg = cos a - (sin b - sin a)/h and
// int (g - a)/h sin g dg = (sin b - sin a)/h - cos b.
std::vector<double> vertical_weights(const std::vector<float>& v) {
    std::vector<double> w(v.size(), 0.0);
    for (size_t i = 0; i + 1 < v.size(); ++i) {
        const double a = v[i] * kDegToRad, b = v[i + 1] * kDegToRad, h = b - a;
        const double slope = (std::sin(b) - std::sin(a)) / h;
        w[i] += std::cos(a) - slope;
        w[i + 1] += slope - std::cos(b);
    }
    return w;
}

// Horizontal knots of the unfolded interpolant in [-360, 720]: where
// intensity() may have a kink in C.
std::vector<float> horizontal_knots(const IesProfile& p) {
    std::vector<float> knots;
    if (p.symmetry == IesSymmetry::Axial) return knots;
    for (float c : p.horizontal_deg) {
        std::vector<float> images{c};
        if (p.symmetry == IesSymmetry::Quadrilateral) images = {c, 180 - c, 180 + c, 360 - c};
        if (p.symmetry == IesSymmetry::Bilateral) images = {c, 360 - c};
        for (float x : images) {
            const float w = wrap360(x);
            knots.insert(knots.end(), {w - 360.0f, w, w + 360.0f});
        }
    }
    std::sort(knots.begin(), knots.end());
    return knots;
}

// Angles to evaluate for a cell [lo, hi]: its ends and the knots within it.
std::vector<float> cell_candidates(double lo, double hi, const std::vector<float>& knots) {
    std::vector<float> out{static_cast<float>(lo), static_cast<float>(hi)};
    const auto first = std::lower_bound(knots.begin(), knots.end(), lo - kAngleEps);
    for (auto it = first; it != knots.end() && *it <= hi + kAngleEps; ++it) out.push_back(*it);
    return out;
}

}  // namespace

float IesProfile::intensity(float gamma_deg, float c_deg) const {
    const size_t nv = vertical_deg.size();
    if (nv < 2 || candela.size() != nv * horizontal_deg.size()) return 0.0f;
    if (!(gamma_deg >= vertical_deg.front() && gamma_deg <= vertical_deg.back())) return 0.0f;
    const size_t i =
        std::clamp<size_t>(std::upper_bound(vertical_deg.begin(), vertical_deg.end(), gamma_deg) -
                               vertical_deg.begin(),
                           1, nv - 1);
    const float s = std::clamp(
        (gamma_deg - vertical_deg[i - 1]) / (vertical_deg[i] - vertical_deg[i - 1]), 0.0f, 1.0f);
    const ColumnLerp h = horizontal_lerp(*this, c_deg);
    auto column = [&](size_t j) {
        const float* cd = candela.data() + j * nv;
        return (1.0f - s) * cd[i - 1] + s * cd[i];
    };
    return (1.0f - h.t) * column(h.j0) + h.t * column(h.j1);
}

double IesProfile::total_lumens() const {
    const size_t nv = vertical_deg.size(), nh = horizontal_deg.size();
    if (nv < 2 || nh == 0 || candela.size() != nv * nh) return 0.0;
    // Bilinear cells integrate separably: the C hat functions each give
    // half the interval, so Phi = sum over C intervals of dC/2 (G_j + G_j+1)
    // with G_j = int I_j(gamma) sin(gamma) dgamma.
    const std::vector<double> wv = vertical_weights(vertical_deg);
    std::vector<double> g(nh, 0.0);
    for (size_t j = 0; j < nh; ++j) {
        for (size_t i = 0; i < nv; ++i) g[j] += wv[i] * candela[j * nv + i];
    }
    if (symmetry == IesSymmetry::Axial || nh == 1) return 2.0 * kPiD * g[0];
    double sum = 0.0;
    for (size_t j = 0; j + 1 < nh; ++j) {
        sum += 0.5 * (horizontal_deg[j + 1] - horizontal_deg[j]) * kDegToRad * (g[j] + g[j + 1]);
    }
    switch (symmetry) {
        case IesSymmetry::Quadrilateral:
            return 4.0 * sum;
        case IesSymmetry::Bilateral:
            return 2.0 * sum;
        default: {
            const double gap = horizontal_deg.front() + 360.0 - horizontal_deg.back();
            return sum + 0.5 * std::max(0.0, gap) * kDegToRad * (g[nh - 1] + g[0]);
        }
    }
}

GoniometricDistribution::GoniometricDistribution(const IesProfile& profile, int n_gamma, int n_c)
    : profile_(profile), n_gamma_(n_gamma), n_c_(n_c) {
    CHECK(n_gamma > 0 && n_c > 0);
    // Row k spans cos(gamma) in [1 - 2 (k+1)/n, 1 - 2 k/n]; column l spans
    // C in [360 l/n, 360 (l+1)/n]. Both map to rectangles in (gamma, C), where
    // the interpolant is bilinear between knots, so its maximum over a cell
    // is attained at the cell's corners, at knots on its edges or inside it:
    // evaluating there gives each cell the exact supremum of intensity().
    std::vector<std::vector<float>> gammas(n_gamma), cs(n_c);
    for (int k = 0; k < n_gamma; ++k) {
        auto angle = [&](int row) {
            return std::acos(std::clamp(1.0 - 2.0 * row / n_gamma, -1.0, 1.0)) / kDegToRad;
        };
        gammas[k] = cell_candidates(angle(k), angle(k + 1), profile.vertical_deg);
    }
    const std::vector<float> c_knots = horizontal_knots(profile);
    for (int l = 0; l < n_c; ++l) {
        cs[l] = cell_candidates(360.0 * l / n_c, 360.0 * (l + 1) / n_c, c_knots);
    }
    std::vector<float> weights(static_cast<size_t>(n_gamma) * n_c, 0.0f);
    for (int k = 0; k < n_gamma; ++k) {
        for (int l = 0; l < n_c; ++l) {
            float w = 0.0f;
            for (float g : gammas[k]) {
                for (float c : cs[l]) w = std::max(w, profile.intensity(g, c));
            }
            weights[static_cast<size_t>(k) * n_c + l] = w;
        }
    }
    distribution_ = Distribution2D(weights, n_c, n_gamma);
    integral_ = profile.total_lumens();
    for (float cd : profile.candela) max_intensity_ = std::max(max_intensity_, cd);
}

float GoniometricDistribution::intensity(const Vec3& w) const {
    const float gamma = std::atan2(std::sqrt(w.x * w.x + w.y * w.y), w.z) * kRadToDeg;
    const float c = std::atan2(w.y, w.x) * kRadToDeg;
    return profile_.intensity(gamma, c);
}

// (u, v) in [0,1)^2 maps to C = 2 pi u, cos(gamma) = 1 - 2 v, so
// d(omega) = d(cos gamma) dC = 4 pi du dv and pdf_omega = pdf_uv / (4 pi).
Vec3 GoniometricDistribution::sample(Vec2 u, float* pdf) const {
    if (n_gamma_ == 0 || distribution_.integral() == 0.0) {
        if (pdf) *pdf = 0.0f;
        return {0.0f, 0.0f, 1.0f};
    }
    float pdf_uv = 0.0f;
    const Vec2 p = distribution_.sample_continuous(u, &pdf_uv);
    const float cos_gamma = 1.0f - 2.0f * p.y;
    const float sin_gamma = safe_sqrt(1.0f - cos_gamma * cos_gamma);
    if (pdf) *pdf = pdf_uv * kInv4Pi;
    return spherical_direction(sin_gamma, cos_gamma, 2.0f * kPi * p.x);
}

float GoniometricDistribution::pdf(const Vec3& w) const {
    if (n_gamma_ == 0) return 0.0f;
    float phi = std::atan2(w.y, w.x);
    if (phi < 0.0f) phi += 2.0f * kPi;
    const Vec2 p(std::min(phi * kInv2Pi, kOneMinusEpsilon),
                 clamp01(0.5f * (1.0f - std::clamp(w.z, -1.0f, 1.0f))));
    return distribution_.pdf(p) * kInv4Pi;
}

}  // namespace caustica
