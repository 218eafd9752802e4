// Spectra over the visible and their colour: the CIE 1931 2-degree
// observer (5 nm tables, linearly interpolated), CIE XYZ, linear sRGB
// (Rec. 709 primaries, D65 white), the CIE illuminants and Planck's
// blackbody, and RGB reflectances upsampled to smooth spectra.
// Wavelengths in nanometres. The first part of spectral transport (issue
// 14); nothing renders with it yet.
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace caustica {

inline constexpr double kVisibleMin = 360.0, kVisibleMax = 830.0;

// A tabulated spectrum: linear between samples, 0 outside them.
struct TabulatedSpectrum {
    double start = 0.0, step = 1.0;
    std::vector<double> values;
    double operator()(double lambda_nm) const;
};

// The colour-matching functions at `lambda_nm` (0 outside 360-830 nm).
std::array<double, 3> cie_xyz_bar(double lambda_nm);

// XYZ of spectrum f (relative: integral of f x-bar, y-bar, z-bar over
// 360-830 nm in 1 nm steps, the CIE's summation).
std::array<double, 3> spectrum_to_xyz(const std::function<double(double)>& f);
// The chromaticity (x, y) of XYZ.
std::array<double, 2> chromaticity(const std::array<double, 3>& xyz);
// Linear sRGB (IEC 61966-2-1's matrix, D65 white) of XYZ.
std::array<double, 3> xyz_to_linear_srgb(const std::array<double, 3>& xyz);

// A CIE illuminant by name ("A", "D65", "F11", ...; case-insensitive), as
// colord-data ships it; nullopt for another name.
std::optional<TabulatedSpectrum> cie_illuminant(std::string_view name);
std::vector<std::string> cie_illuminant_names();

// Planck's law: spectral radiance of a blackbody at `kelvin`, W / (m^2 sr m)
// at `lambda_nm`, with the radiation constant c2 given (the 2019 SI value
// by default; CIE 15:2004 writes illuminant A as 2848 K with c2 = 1.435e-2
// m K, 2856 K with today's c2).
double blackbody(double kelvin, double lambda_nm, double c2 = 1.438776877e-2);

}  // namespace caustica

namespace caustica {

// A smooth reflectance spectrum, Jakob and Hanika's sigmoid of a quadratic
// (2019): s(lambda) = S(c0 t^2 + c1 t + c2), S(x) = 1/2 + x / (2 sqrt(1 +
// x^2)), t = (lambda - 360) / 470 over 360-830 nm. In (0, 1) at every
// wavelength: an albedo that never exceeds 1.
struct SigmoidSpectrum {
    std::array<double, 3> c{0.0, 0.0, 0.0};
    double operator()(double lambda_nm) const;
};

// The linear sRGB of reflectance `s` lit by D65 (D65's white is (1, 1, 1)).
std::array<double, 3> reflectance_to_linear_srgb(const std::function<double(double)>& s);

// The sigmoid spectrum whose reflectance under D65 is `rgb` (linear sRGB,
// each channel clamped to [0, 1]): Gauss-Newton steps from grey, followed
// along the line from grey to `rgb` so that each step starts near its
// solution. Exactly 0 or 1 are limits the sigmoid only approaches; the
// fit stops within 1e-6 of them.
SigmoidSpectrum rgb_to_spectrum(const std::array<double, 3>& rgb);

}  // namespace caustica

namespace caustica {

// The wavelengths of one path, hero-wavelength style (Wilkie et al. 2014):
// the hero's primary sample u and its rotations u + i/3 (mod 1), each
// mapped through the inverse CDF of p(lambda), proportional to |r-bar| +
// |g-bar| + |b-bar| (the linear sRGB colour-matching functions, the least
// colour noise in the film's primaries of the pdfs tried; spectrum.cpp)
// over 360-830 nm, so that each lambda_i is distributed by p
// and the three are stratified. Three, not Wilkie's four: a path's
// spectral values travel in the three channels of Color (core/spectral.h),
// so the per-ray code is the same in RGB and spectral rendering; the
// estimator is unbiased for any count.
struct WavelengthSample {
    static constexpr int kCount = 3;
    std::array<double, kCount> lambda{}, pdf{};  // nm, 1/nm
};
WavelengthSample sample_wavelengths(double u);
// p(lambda) of sample_wavelengths, in 1/nm (0 outside 360-830 nm).
double wavelength_pdf(double lambda_nm);
// The XYZ estimate of spectral values f(lambda_i) at `w`'s wavelengths:
// (1/3) sum f(lambda_i) xyz-bar(lambda_i) / p(lambda_i), unbiased for the
// integral of f xyz-bar over 360-830 nm (the continuous integral of the
// interpolated tables, which spectrum_to_xyz's 1 nm sum equals to about
// 1e-5).
std::array<double, 3> xyz_estimate(const WavelengthSample& w, const std::array<double, WavelengthSample::kCount>& f);

}  // namespace caustica

namespace caustica {

// Photometry of a spectrum f (radiometric, per nm): 683 lm/W times the
// integral of f y-bar (the CIE luminous efficiency function V = y-bar), as
// core/photometry.h's RGB conversion applies 683 lm/W to the luminance Y.
double photometric_of_spectrum(const std::function<double(double)>& f);
// The factor that makes f's photometric value `photometric` (lumens,
// candela, nits): a source of any spectrum then gives exactly that. 0 for a
// spectrum with no visible power.
double photometric_scale(const std::function<double(double)>& f, double photometric);

}  // namespace caustica
