#include "core/spectral.h"

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace caustica {

namespace {

constexpr int kTableSize = static_cast<int>(kVisibleMax - kVisibleMin) + 1;  // 1 nm

float table_at(const std::vector<float>& t, float lambda) {
    const float u = lambda - static_cast<float>(kVisibleMin);
    if (!(u >= 0.0f) || u > static_cast<float>(kTableSize - 1)) return 0.0f;
    const int i = std::min(static_cast<int>(u), kTableSize - 2);
    const float f = u - static_cast<float>(i);
    return t[i] * (1.0f - f) + t[i + 1] * f;
}

// D65 scaled to luminance 1 (integral of D65 y-bar over 1 nm steps = 1).
const std::vector<double>& d65_unit() {
    static const std::vector<double> t = [] {
        const TabulatedSpectrum d65 = *cie_illuminant("D65");
        std::vector<double> v(kTableSize);
        double y = 0.0;
        for (int i = 0; i < kTableSize; ++i) {
            v[i] = d65(kVisibleMin + i);
            y += v[i] * cie_xyz_bar(kVisibleMin + i)[1];
        }
        for (double& x : v) x /= y;
        return v;
    }();
    return t;
}

// The metamer basis: D65 times a partition of unity of three smooth steps
// (blue below 490 nm, red above 600 nm, green between), mixed so that basis
// c has XYZ e_c. The steps sum to 1, so the three bases sum to D65.
struct MetamerBasis {
    std::array<std::vector<float>, 3> b;
    MetamerBasis() {
        const auto logistic = [](double x) { return 1.0 / (1.0 + std::exp(-x)); };
        std::array<std::vector<double>, 3> h;
        for (auto& v : h) v.resize(kTableSize);
        for (int i = 0; i < kTableSize; ++i) {
            const double l = kVisibleMin + i;
            const double blue = 1.0 - logistic((l - 490.0) / 15.0);
            const double red = logistic((l - 600.0) / 15.0);
            h[0][i] = blue;
            h[1][i] = 1.0 - blue - red;
            h[2][i] = red;
        }
        // Column j of M: the XYZ of D65 h_j. Basis c = sum_j K[c][j] D65 h_j
        // with K = M^-1 (GLM's [column][row]) has XYZ e_c.
        glm::dmat3 M(0.0);
        for (int i = 0; i < kTableSize; ++i) {
            const auto bar = cie_xyz_bar(kVisibleMin + i);
            for (int j = 0; j < 3; ++j) {
                for (int k = 0; k < 3; ++k) M[j][k] += d65_unit()[i] * h[j][i] * bar[k];
            }
        }
        const glm::dmat3 K = glm::inverse(M);
        for (int c = 0; c < 3; ++c) {
            b[c].resize(kTableSize);
            for (int i = 0; i < kTableSize; ++i) {
                double v = 0.0;
                for (int j = 0; j < 3; ++j) v += K[c][j] * d65_unit()[i] * h[j][i];
                b[c][i] = static_cast<float>(v);
            }
        }
    }
};

const MetamerBasis& metamer_basis() {
    static const MetamerBasis m;
    return m;
}

// A reflectance's spectrum; a grey one exactly constant, so that a path
// over grey surfaces keeps equal values at its three wavelengths.
SigmoidSpectrum reflectance_spectrum(const Color& c) {
    if (c.r == c.g && c.g == c.b) {
        SigmoidSpectrum s;
        if (!(c.r > 0.0f)) {
            s.c = {0.0, 0.0, -1e6};  // black: at3 gives exactly 0
            return s;
        }
        const double v = std::clamp(static_cast<double>(c.r), 1e-6, 1.0 - 1e-6);
        const double y = 2.0 * v - 1.0;  // S(x) = 1/2 + x / (2 sqrt(1 + x^2)) = v
        s.c = {0.0, 0.0, y / std::sqrt(1.0 - y * y)};
        return s;
    }
    return rgb_to_spectrum({c.r, c.g, c.b});
}

float sigmoid_at(const SigmoidSpectrum& s, float lambda) {
    const float t = (lambda - static_cast<float>(kVisibleMin)) * (1.0f / static_cast<float>(kVisibleMax - kVisibleMin));
    const float x = (static_cast<float>(s.c[0]) * t + static_cast<float>(s.c[1])) * t + static_cast<float>(s.c[2]);
    if (!(std::abs(x) < 1e6f)) return x > 0.0f ? 1.0f : 0.0f;  // x * x stays finite
    return 0.5f + 0.5f * x / std::sqrt(1.0f + x * x);
}

Color at3(const SigmoidSpectrum& s, const PathWavelengths& w) {
    if (s.c[0] == 0.0 && s.c[1] == 0.0) {  // constant; black exactly 0 (the sigmoid only nears it)
        return s.c[2] <= -1e5 ? Color(0.0f) : Color(sigmoid_at(s, w.lambda[0]));
    }
    return {sigmoid_at(s, w.lambda[0]), sigmoid_at(s, w.lambda[1]), sigmoid_at(s, w.lambda[2])};
}

// Per-channel parameters (R, G, B) as a function of wavelength.
float channel_interpolate(const Color& c, float lambda) {
    constexpr float kB = 465.0f, kG = 550.0f, kR = 610.0f;
    if (lambda <= kB) return c.b;
    if (lambda >= kR) return c.r;
    if (lambda <= kG) return c.b + (c.g - c.b) * (lambda - kB) / (kG - kB);
    return c.g + (c.r - c.g) * (lambda - kG) / (kR - kG);
}

Color channels_at(const Color& c, const PathWavelengths& w) {
    if (c.r == c.g && c.g == c.b) return c;
    return {channel_interpolate(c, w.lambda[0]), channel_interpolate(c, w.lambda[1]),
            channel_interpolate(c, w.lambda[2])};
}

}  // namespace

namespace {

// The observer at 1 nm (linear between the 5 nm samples, as cie_xyz_bar),
// and sample_wavelengths' inverse CDF as a WavelengthSampler: per sample a
// table lookup instead of a search (with 2048 segments it follows
// sample_wavelengths' density to a fraction of a per cent).
struct FastWavelengths {
    WavelengthSampler standard;
    std::vector<std::array<float, 3>> bar;  // 1 nm
    std::vector<double> rgb_weight;         // |r-bar| + |g-bar| + |b-bar| at 1 nm
    FastWavelengths() {
        standard.lambda.resize(WavelengthSampler::kSegments + 1);
        for (int k = 0; k <= WavelengthSampler::kSegments; ++k) {
            standard.lambda[k] = static_cast<float>(
                sample_wavelengths(static_cast<double>(k) / WavelengthSampler::kSegments).lambda[0]);
        }
        standard.lambda[0] = static_cast<float>(kVisibleMin);
        standard.lambda.back() = static_cast<float>(kVisibleMax);
        bar.resize(kTableSize);
        rgb_weight.resize(kTableSize);
        for (int i = 0; i < kTableSize; ++i) {
            const auto b = cie_xyz_bar(kVisibleMin + i);
            bar[i] = {static_cast<float>(b[0]), static_cast<float>(b[1]), static_cast<float>(b[2])};
            const auto rgb = xyz_to_linear_srgb(b);
            rgb_weight[i] = std::abs(rgb[0]) + std::abs(rgb[1]) + std::abs(rgb[2]);
        }
    }
    std::array<float, 3> bar_at(float l) const {
        const float u = std::clamp(l - static_cast<float>(kVisibleMin), 0.0f, static_cast<float>(kTableSize - 1));
        const int i = std::min(static_cast<int>(u), kTableSize - 2);
        const float f = u - static_cast<float>(i);
        return {bar[i][0] + f * (bar[i + 1][0] - bar[i][0]), bar[i][1] + f * (bar[i + 1][1] - bar[i][1]),
                bar[i][2] + f * (bar[i + 1][2] - bar[i][2])};
    }
};

const FastWavelengths& fast_wavelengths() {
    static const FastWavelengths t;
    return t;
}

}  // namespace

WavelengthSampler WavelengthSampler::of_density(const std::vector<double>& p) {
    WavelengthSampler s;
    if (p.size() != static_cast<size_t>(kTableSize)) return s;
    // The CDF of the piecewise-linear density at the 1 nm points.
    std::vector<double> cdf(kTableSize, 0.0);
    for (int i = 1; i < kTableSize; ++i) cdf[i] = cdf[i - 1] + 0.5 * (std::max(0.0, p[i - 1]) + std::max(0.0, p[i]));
    const double total = cdf.back();
    if (!(total > 0.0) || !std::isfinite(total)) return s;
    s.lambda.resize(kSegments + 1);
    int i = 0;
    while (i < kTableSize - 2 && !(cdf[i + 1] > 0.0)) ++i;  // the table starts where the density does
    for (int k = 0; k <= kSegments; ++k) {
        const double target = total * static_cast<double>(k) / kSegments;
        while (i < kTableSize - 2 && cdf[i + 1] < target) ++i;
        // Within [i, i + 1] the CDF is quadratic; its linear interpolation
        // is enough: the table defines the density it draws from (and the
        // estimate stays unbiased wherever that density is not 0, a
        // segment across a gap of the spectrum included).
        const double span = cdf[i + 1] - cdf[i];
        const double t = span > 0.0 ? std::clamp((target - cdf[i]) / span, 0.0, 1.0) : 0.0;
        s.lambda[k] = static_cast<float>(kVisibleMin + i + t);
    }
    for (int k = 1; k <= kSegments; ++k) s.lambda[k] = std::max(s.lambda[k], s.lambda[k - 1]);
    return s;
}

PathWavelengths PathWavelengths::sample(float u) { return sample(u, fast_wavelengths().standard); }

PathWavelengths PathWavelengths::sample(float u, const WavelengthSampler& from) {
    const FastWavelengths& t = fast_wavelengths();
    const std::vector<float>& table = from.empty() ? t.standard.lambda : from.lambda;
    constexpr int kSegments = WavelengthSampler::kSegments;
    PathWavelengths w;
    for (int i = 0; i < 3; ++i) {
        float ui = u + static_cast<float>(i) * (1.0f / 3.0f);
        ui -= std::floor(ui);
        const float x = ui * kSegments;
        const int k = std::clamp(static_cast<int>(x), 0, kSegments - 1);
        const float f = std::clamp(x - static_cast<float>(k), 0.0f, 1.0f);
        const float width = table[k + 1] - table[k];
        w.lambda[i] = table[k] + f * width;
        w.pdf[i] = width > 0.0f ? 1.0f / (kSegments * width) : 0.0f;
        const auto bar = t.bar_at(w.lambda[i]);
        const float inv_3pdf = width * (static_cast<float>(kSegments) / 3.0f);  // 1 / (3 pdf), 0 with it
        for (int c = 0; c < 3; ++c) w.xyz_weight[i][c] = bar[c] * inv_3pdf;
    }
    return w;
}

Color PathWavelengths::to_xyz(const Color& s) const {
    Color xyz(0.0f);
    for (int i = 0; i < 3; ++i) {
        xyz.r += s[i] * xyz_weight[i][0];
        xyz.g += s[i] * xyz_weight[i][1];
        xyz.b += s[i] * xyz_weight[i][2];
    }
    return xyz;
}

void PathWavelengths::drop_secondary(Color& beta) {
    if (secondary_dropped) return;
    secondary_dropped = true;
    beta = Color(3.0f * beta.r, 0.0f, 0.0f);
}

MaterialSpectrum make_material_spectrum(const Material& m, const std::optional<Dispersion>& dispersion) {
    MaterialSpectrum s;
    s.lookup_material = m;
    if (const auto* d = std::get_if<DiffuseBsdf>(&m)) {
        s.a = reflectance_spectrum(d->albedo);
        s.lookup_material = DiffuseBsdf{Color(1.0f)};
    } else if (const auto* p = std::get_if<PhongBsdf>(&m)) {
        s.a = reflectance_spectrum(p->kd);
        s.b = reflectance_spectrum(p->ks);
        PhongBsdf l = *p;
        const float yd = p->kd.luminance(), ys = p->ks.luminance();
        l.kd = Color(yd > 0.0f ? 1.0f : 0.0f);
        l.ks = Color(yd > 0.0f ? ys / yd : (ys > 0.0f ? 1.0f : 0.0f));
        s.lookup_material = l;
    } else if (const auto* r = std::get_if<MirrorBsdf>(&m)) {
        s.a = reflectance_spectrum(r->reflectance);
    } else if (std::holds_alternative<DielectricBsdf>(m)) {
        if (dispersion && dispersion->dispersive()) s.dispersion = dispersion;
    }
    return s;
}

Material at_wavelengths(const Material& m, const MaterialSpectrum& s, const PathWavelengths& w,
                        bool* dispersive) {
    *dispersive = false;
    return std::visit(
        [&](const auto& b) -> Material {
            using T = std::decay_t<decltype(b)>;
            if constexpr (std::is_same_v<T, DiffuseBsdf>) {
                return DiffuseBsdf{at3(s.a, w)};
            } else if constexpr (std::is_same_v<T, PhongBsdf>) {
                PhongBsdf p = b;
                p.kd = at3(s.a, w);
                p.ks = at3(s.b, w);
                // The fits of kd and ks, each in [0, 1], may sum to more
                // than 1 where the RGB sum is at 1: scaled back.
                for (int i = 0; i < 3; ++i) {
                    const float sum = p.kd[i] + p.ks[i];
                    if (sum > 1.0f) {
                        p.kd[i] /= sum;
                        p.ks[i] /= sum;
                    }
                }
                return p;
            } else if constexpr (std::is_same_v<T, MirrorBsdf>) {
                return MirrorBsdf{at3(s.a, w)};
            } else if constexpr (std::is_same_v<T, ConductorBsdf>) {
                return ConductorBsdf{channels_at(b.eta, w), channels_at(b.k, w)};
            } else {
                DielectricBsdf d = b;
                d.absorption = channels_at(b.absorption, w);
                if (s.dispersion) {
                    d.eta = static_cast<float>(s.dispersion->ior(w.lambda[0]));
                    *dispersive = true;
                }
                return d;
            }
        },
        m);
}

Color store_reflectance(const Material& m, const MaterialSpectrum& s, const PathWavelengths& w) {
    if (std::holds_alternative<DiffuseBsdf>(m)) return at3(s.a, w);
    if (const auto* p = std::get_if<PhongBsdf>(&m)) {
        return p->kd.luminance() > 0.0f ? at3(s.a, w) : at3(s.b, w);
    }
    return Color(1.0f);
}

namespace {

struct SmitsBasis {
    SigmoidSpectrum cyan, magenta, yellow, red, green, blue;
};

const SmitsBasis& smits_basis() {
    static const SmitsBasis basis = [] {
        SmitsBasis b;
        b.cyan = rgb_to_spectrum({0.0, 1.0, 1.0});
        b.magenta = rgb_to_spectrum({1.0, 0.0, 1.0});
        b.yellow = rgb_to_spectrum({1.0, 1.0, 0.0});
        b.red = rgb_to_spectrum({1.0, 0.0, 0.0});
        b.green = rgb_to_spectrum({0.0, 1.0, 0.0});
        b.blue = rgb_to_spectrum({0.0, 0.0, 1.0});
        return b;
    }();
    return basis;
}

float smits_at(const Color& c, double l) {
    const SmitsBasis& b = smits_basis();
    const double r = c.r, g = c.g, bl = c.b;
    double v;
    if (r <= g && r <= bl) {
        v = r + (g <= bl ? (g - r) * b.cyan(l) + (bl - g) * b.blue(l) : (bl - r) * b.cyan(l) + (g - bl) * b.green(l));
    } else if (g <= r && g <= bl) {
        v = g + (r <= bl ? (r - g) * b.magenta(l) + (bl - r) * b.blue(l) : (bl - g) * b.magenta(l) + (r - bl) * b.red(l));
    } else {
        v = bl + (r <= g ? (r - bl) * b.yellow(l) + (g - r) * b.green(l) : (g - bl) * b.yellow(l) + (r - g) * b.red(l));
    }
    return static_cast<float>(std::clamp(v, 0.0, 1.0));
}

}  // namespace

Color rgb_reflectance_at(const Color& rgb, const PathWavelengths& w) {
    return {smits_at(rgb, w.lambda[0]), smits_at(rgb, w.lambda[1]), smits_at(rgb, w.lambda[2])};
}

Material textured_at_wavelengths(const Material& textured, Material resolved, const PathWavelengths& w) {
    if (const auto* d = std::get_if<DiffuseBsdf>(&textured)) {
        std::get<DiffuseBsdf>(resolved).albedo = rgb_reflectance_at(d->albedo, w);
    } else if (const auto* p = std::get_if<PhongBsdf>(&textured)) {
        PhongBsdf& q = std::get<PhongBsdf>(resolved);
        q.kd = rgb_reflectance_at(p->kd, w);
        q.ks = rgb_reflectance_at(p->ks, w);
        q.exponent = p->exponent;
        for (int i = 0; i < 3; ++i) {
            const float sum = q.kd[i] + q.ks[i];
            if (sum > 1.0f) {
                q.kd[i] /= sum;
                q.ks[i] /= sum;
            }
        }
    }
    return resolved;
}

Color textured_store_reflectance(const Material& textured, const PathWavelengths& w) {
    if (const auto* d = std::get_if<DiffuseBsdf>(&textured)) return rgb_reflectance_at(d->albedo, w);
    if (const auto* p = std::get_if<PhongBsdf>(&textured)) {
        return rgb_reflectance_at(p->kd.luminance() > 0.0f ? p->kd : p->ks, w);
    }
    return Color(1.0f);
}

float EmitterSpectrum::operator()(float lambda_nm) const { return table_at(per_nm, lambda_nm); }

Color EmitterSpectrum::at(const PathWavelengths& w) const {
    return {(*this)(w.lambda[0]), (*this)(w.lambda[1]), (*this)(w.lambda[2])};
}

EmitterSpectrum emitter_spectrum(const std::function<double(double)>& s) {
    std::vector<double> v(kTableSize);
    double y = 0.0;
    for (int i = 0; i < kTableSize; ++i) {
        v[i] = std::max(0.0, s(kVisibleMin + i));
        y += v[i] * cie_xyz_bar(kVisibleMin + i)[1];
    }
    EmitterSpectrum e;
    if (!(y > 0.0) || !std::isfinite(y)) return e;
    e.per_nm.resize(kTableSize);
    std::array<double, 3> xyz{0.0, 0.0, 0.0};
    for (int i = 0; i < kTableSize; ++i) {
        e.per_nm[i] = static_cast<float>(v[i] / y);
        const auto bar = cie_xyz_bar(kVisibleMin + i);
        for (int k = 0; k < 3; ++k) xyz[k] += static_cast<double>(e.per_nm[i]) * bar[k];
    }
    e.xyz = Color(static_cast<float>(xyz[0]), static_cast<float>(xyz[1]), static_cast<float>(xyz[2]));
    std::vector<double> density(kTableSize);
    for (int i = 0; i < kTableSize; ++i) density[i] = v[i] * fast_wavelengths().rgb_weight[i];
    e.sampler = WavelengthSampler::of_density(density);
    const auto rgb = xyz_to_linear_srgb(xyz);
    e.rgb = Color(static_cast<float>(rgb[0]), static_cast<float>(rgb[1]), static_cast<float>(rgb[2]));
    return e;
}

EmitterSpectrum rgb_emitter_spectrum(const Color& rgb) {
    const float m = rgb.max_component();
    if (!(m > 0.0f)) return {};
    const SigmoidSpectrum r = reflectance_spectrum(rgb / m);
    return emitter_spectrum([&](double l) {
        const int i = std::clamp(static_cast<int>(std::lround(l - kVisibleMin)), 0, kTableSize - 1);
        return d65_unit()[i] * r(l);
    });
}

Color rgb_of_spectrum(const std::function<double(double)>& s, double integral) {
    double total = 0.0;
    for (int i = 0; i < kTableSize; ++i) total += std::max(0.0, s(kVisibleMin + i));
    if (!(total > 0.0)) return Color(0.0f);
    const auto xyz = spectrum_to_xyz([&](double l) { return std::max(0.0, s(l)) * integral / total; });
    const auto rgb = xyz_to_linear_srgb(xyz);
    return {static_cast<float>(rgb[0]), static_cast<float>(rgb[1]), static_cast<float>(rgb[2])};
}

Color xyz_metamer(const Color& xyz, const PathWavelengths& w) {
    const MetamerBasis& b = metamer_basis();
    Color out;
    for (int i = 0; i < 3; ++i) {
        out[i] = xyz.r * table_at(b.b[0], w.lambda[i]) + xyz.g * table_at(b.b[1], w.lambda[i]) +
                 xyz.b * table_at(b.b[2], w.lambda[i]);
    }
    return out;
}

}  // namespace caustica
