#include "core/spectrum.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "core/cie_data.h"

namespace caustica {

namespace {

double sample(const cie_data::SampledData& d, double lambda) {
    const double u = (lambda - d.start) / d.step;
    if (!(u >= 0.0) || u > d.count - 1) return 0.0;
    const int i = std::min(static_cast<int>(u), d.count - 2);
    const double t = u - i;
    return d.values[i] * (1.0 - t) + d.values[i + 1] * t;
}

std::string upper(std::string_view s) {
    std::string out;
    for (char c : s) out += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return out;
}

}  // namespace

double TabulatedSpectrum::operator()(double lambda_nm) const {
    if (values.size() < 2) return values.empty() ? 0.0 : (lambda_nm == start ? values[0] : 0.0);
    const cie_data::SampledData d{start, step, static_cast<int>(values.size()), values.data()};
    return sample(d, lambda_nm);
}

std::array<double, 3> cie_xyz_bar(double lambda_nm) {
    return {sample(cie_data::kCmf[0], lambda_nm), sample(cie_data::kCmf[1], lambda_nm),
            sample(cie_data::kCmf[2], lambda_nm)};
}

std::array<double, 3> spectrum_to_xyz(const std::function<double(double)>& f) {
    std::array<double, 3> xyz{0.0, 0.0, 0.0};
    for (double l = kVisibleMin; l <= kVisibleMax; l += 1.0) {
        const double v = f(l);
        const std::array<double, 3> bar = cie_xyz_bar(l);
        for (int k = 0; k < 3; ++k) xyz[k] += v * bar[k];
    }
    return xyz;
}

std::array<double, 2> chromaticity(const std::array<double, 3>& xyz) {
    const double s = xyz[0] + xyz[1] + xyz[2];
    if (!(s > 0.0)) return {0.0, 0.0};
    return {xyz[0] / s, xyz[1] / s};
}

std::array<double, 3> xyz_to_linear_srgb(const std::array<double, 3>& c) {
    // IEC 61966-2-1:1999, the XYZ to linear sRGB matrix.
    return {3.2406 * c[0] - 1.5372 * c[1] - 0.4986 * c[2],
            -0.9689 * c[0] + 1.8758 * c[1] + 0.0415 * c[2],
            0.0557 * c[0] - 0.2040 * c[1] + 1.0570 * c[2]};
}

std::optional<TabulatedSpectrum> cie_illuminant(std::string_view name) {
    const std::string key = upper(name);
    for (int i = 0; i < cie_data::kIlluminantCount; ++i) {
        const cie_data::NamedData& n = cie_data::kIlluminants[i];
        if (upper(n.name) != key) continue;
        TabulatedSpectrum s;
        s.start = n.data.start;
        s.step = n.data.step;
        s.values.assign(n.data.values, n.data.values + n.data.count);
        return s;
    }
    return std::nullopt;
}

std::vector<std::string> cie_illuminant_names() {
    std::vector<std::string> names;
    for (int i = 0; i < cie_data::kIlluminantCount; ++i) names.emplace_back(cie_data::kIlluminants[i].name);
    return names;
}

double blackbody(double kelvin, double lambda_nm, double c2) {
    constexpr double c = 299792458.0, h = 6.62607015e-34;
    const double l = lambda_nm * 1e-9;
    if (!(kelvin > 0.0) || !(l > 0.0)) return 0.0;
    const double c1 = 2.0 * h * c * c;
    return c1 / (l * l * l * l * l) / std::expm1(c2 / (l * kelvin));
}

}  // namespace caustica

namespace caustica {

namespace {

double sigmoid(double x) { return 0.5 + x / (2.0 * std::sqrt(1.0 + x * x)); }

// D65 times the observer, per 1 nm from 360 nm, normalised so that a
// reflectance of 1 gives Y = 1.
struct D65Observer {
    std::vector<std::array<double, 3>> w;
    D65Observer() {
        const TabulatedSpectrum d65 = *cie_illuminant("D65");
        double y = 0.0;
        for (double l = kVisibleMin; l <= kVisibleMax; l += 1.0) {
            const std::array<double, 3> bar = cie_xyz_bar(l);
            const double e = d65(l);
            w.push_back({e * bar[0], e * bar[1], e * bar[2]});
            y += e * bar[1];
        }
        for (auto& v : w)
            for (double& x : v) x /= y;
    }
};

const D65Observer& d65_observer() {
    static const D65Observer o;
    return o;
}

// The linear sRGB of reflectance s(lambda) under D65, summed per 1 nm.
template <class Reflectance>
std::array<double, 3> rgb_under_d65(const Reflectance& s) {
    const D65Observer& o = d65_observer();
    std::array<double, 3> xyz{0.0, 0.0, 0.0};
    for (size_t i = 0; i < o.w.size(); ++i) {
        const double v = s(kVisibleMin + static_cast<double>(i));
        for (int k = 0; k < 3; ++k) xyz[k] += v * o.w[i][k];
    }
    return xyz_to_linear_srgb(xyz);
}

// Solves the 3 x 3 system a x = b (Gaussian elimination with pivoting);
// false when singular.
bool solve3(std::array<std::array<double, 3>, 3> a, std::array<double, 3> b, std::array<double, 3>& x) {
    for (int col = 0; col < 3; ++col) {
        int pivot = col;
        for (int r = col + 1; r < 3; ++r)
            if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
        if (!(std::abs(a[pivot][col]) > 1e-300)) return false;
        std::swap(a[col], a[pivot]);
        std::swap(b[col], b[pivot]);
        for (int r = col + 1; r < 3; ++r) {
            const double f = a[r][col] / a[col][col];
            for (int k = col; k < 3; ++k) a[r][k] -= f * a[col][k];
            b[r] -= f * b[col];
        }
    }
    for (int r = 2; r >= 0; --r) {
        double v = b[r];
        for (int k = r + 1; k < 3; ++k) v -= a[r][k] * x[k];
        x[r] = v / a[r][r];
    }
    return true;
}

}  // namespace

double SigmoidSpectrum::operator()(double lambda_nm) const {
    const double t = (lambda_nm - kVisibleMin) / (kVisibleMax - kVisibleMin);
    return sigmoid((c[0] * t + c[1]) * t + c[2]);
}

std::array<double, 3> reflectance_to_linear_srgb(const std::function<double(double)>& s) {
    return rgb_under_d65(s);
}

SigmoidSpectrum rgb_to_spectrum(const std::array<double, 3>& rgb_in) {
    std::array<double, 3> target;
    for (int k = 0; k < 3; ++k) target[k] = std::clamp(std::isfinite(rgb_in[k]) ? rgb_in[k] : 0.0, 1e-6, 1.0 - 1e-6);
    SigmoidSpectrum s;  // grey: 1/2 everywhere, D65's (1/2, 1/2, 1/2)
    const std::array<double, 3> grey = rgb_under_d65(s);
    constexpr int kSteps = 24;
    for (int step = 1; step <= kSteps; ++step) {
        // Along the line from grey, denser towards the target's edge.
        const double f = 1.0 - std::pow(1.0 - static_cast<double>(step) / kSteps, 3.0);
        std::array<double, 3> goal;
        for (int k = 0; k < 3; ++k) goal[k] = grey[k] + f * (target[k] - grey[k]);
        for (int iter = 0; iter < 30; ++iter) {
            const std::array<double, 3> r0 = rgb_under_d65(s);
            std::array<double, 3> res;
            double err = 0.0;
            for (int k = 0; k < 3; ++k) {
                res[k] = goal[k] - r0[k];
                err = std::max(err, std::abs(res[k]));
            }
            if (err < (step == kSteps ? 1e-9 : 1e-5)) break;
            std::array<std::array<double, 3>, 3> J;
            for (int j = 0; j < 3; ++j) {
                std::array<double, 3> c = s.c;
                const double h = 1e-6 * std::max(1.0, std::abs(c[j]));
                c[j] += h;
                const std::array<double, 3> r1 = rgb_under_d65(SigmoidSpectrum{c});
                for (int k = 0; k < 3; ++k) J[k][j] = (r1[k] - r0[k]) / h;
            }
            std::array<double, 3> dc{};
            if (!solve3(J, res, dc)) break;
            // Damped: halve the step until the residual falls.
            double lambda = 1.0;
            for (int tries = 0; tries < 20; ++tries, lambda *= 0.5) {
                std::array<double, 3> c = s.c;
                for (int j = 0; j < 3; ++j) c[j] += lambda * dc[j];
                const std::array<double, 3> r1 = rgb_under_d65(SigmoidSpectrum{c});
                double e1 = 0.0;
                for (int k = 0; k < 3; ++k) e1 = std::max(e1, std::abs(goal[k] - r1[k]));
                if (e1 < err) {
                    s.c = c;
                    break;
                }
            }
        }
    }
    return s;
}

}  // namespace caustica

namespace caustica {

namespace {

// p(lambda) proportional to |r-bar| + |g-bar| + |b-bar|, the magnitudes of
// the linear sRGB colour-matching functions (the sRGB matrix times x-bar,
// y-bar, z-bar), piecewise linear between the tables' 5 nm samples: its
// values there and its CDF at them. Against x-bar + y-bar + z-bar it
// lowers a path's colour noise: for D65 white, three stratified hero
// wavelengths' relative standard deviation per sample goes from 0.74,
// 0.41, 0.27 (R, G, B) to 0.29, 0.08, 0.43, and for illuminant A from
// 0.59, 0.36, 0.52 to 0.36, 0.12, 0.48 (mean squares 0.26 to 0.09 and
// 0.24 to 0.12).
struct WavelengthTable {
    std::vector<double> lambda, p, cdf;
    WavelengthTable() {
        const cie_data::SampledData& x = cie_data::kCmf[0];
        for (int i = 0; i < x.count; ++i) {
            const double l = x.start + i * x.step;
            const std::array<double, 3> rgb = xyz_to_linear_srgb(cie_xyz_bar(l));
            lambda.push_back(l);
            p.push_back(std::abs(rgb[0]) + std::abs(rgb[1]) + std::abs(rgb[2]));
        }
        cdf.assign(lambda.size(), 0.0);
        for (size_t i = 1; i < lambda.size(); ++i) {
            cdf[i] = cdf[i - 1] + 0.5 * (p[i - 1] + p[i]) * (lambda[i] - lambda[i - 1]);
        }
        const double total = cdf.back();
        for (size_t i = 0; i < lambda.size(); ++i) {
            p[i] /= total;
            cdf[i] /= total;
        }
    }
    double pdf(double l) const {
        if (!(l >= lambda.front()) || l > lambda.back()) return 0.0;
        const size_t i = std::min(static_cast<size_t>((l - lambda.front()) / (lambda[1] - lambda[0])), lambda.size() - 2);
        const double t = (l - lambda[i]) / (lambda[i + 1] - lambda[i]);
        return p[i] * (1.0 - t) + p[i + 1] * t;
    }
    // The inverse of the CDF: within a segment the pdf is linear, so the
    // CDF is quadratic in t.
    double invert(double u) const {
        u = std::clamp(u, 0.0, 1.0);
        const size_t i = std::min(static_cast<size_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()),
                                  cdf.size() - 1);
        const size_t k = i == 0 ? 0 : i - 1;
        const double h = lambda[k + 1] - lambda[k];
        const double a = p[k], b = p[k + 1];
        const double target = (u - cdf[k]) / h;  // integral of the pdf over [0, t] / h
        // a t + (b - a) t^2 / 2 = target
        double t;
        const double d = b - a;
        if (std::abs(d) < 1e-12 * std::max(a, b)) {
            t = a > 0.0 ? target / a : 0.0;
        } else {
            t = (-a + std::sqrt(std::max(a * a + 2.0 * d * target, 0.0))) / d;
        }
        return lambda[k] + std::clamp(t, 0.0, 1.0) * h;
    }
};

const WavelengthTable& wavelength_table() {
    static const WavelengthTable t;
    return t;
}

}  // namespace

WavelengthSample sample_wavelengths(double u) {
    const WavelengthTable& t = wavelength_table();
    WavelengthSample w;
    for (int i = 0; i < WavelengthSample::kCount; ++i) {
        double ui = u + static_cast<double>(i) / WavelengthSample::kCount;
        ui -= std::floor(ui);
        w.lambda[i] = t.invert(ui);
        w.pdf[i] = t.pdf(w.lambda[i]);
    }
    return w;
}

double wavelength_pdf(double lambda_nm) { return wavelength_table().pdf(lambda_nm); }

std::array<double, 3> xyz_estimate(const WavelengthSample& w, const std::array<double, WavelengthSample::kCount>& f) {
    std::array<double, 3> xyz{0.0, 0.0, 0.0};
    for (int i = 0; i < WavelengthSample::kCount; ++i) {
        if (!(w.pdf[i] > 0.0)) continue;
        const std::array<double, 3> bar = cie_xyz_bar(w.lambda[i]);
        for (int k = 0; k < 3; ++k) xyz[k] += f[i] * bar[k] / w.pdf[i];
    }
    for (double& v : xyz) v /= WavelengthSample::kCount;
    return xyz;
}

}  // namespace caustica

namespace caustica {

double photometric_of_spectrum(const std::function<double(double)>& f) {
    return 683.0 * spectrum_to_xyz(f)[1];
}

double photometric_scale(const std::function<double(double)>& f, double photometric) {
    const double v = photometric_of_spectrum(f);
    return v > 0.0 && std::isfinite(v) ? photometric / v : 0.0;
}

}  // namespace caustica
