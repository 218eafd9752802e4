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
