// Spectra and colour (core/spectrum.h) against the CIE's published values:
// the illuminants' white points, D65 white in linear sRGB, Planck's
// blackbody on the Planckian locus (CIE illuminant A is one at 2856 K),
// the observer's table.
#include <gtest/gtest.h>

#include <cmath>

#include "core/spectrum.h"

namespace caustica {
namespace {

// The Planckian locus's chromaticity at T kelvin: Kim et al.'s cubic
// spline fits (US patent 7,024,034, 2006; 1667-25000 K), an independent
// published approximation of it.
std::array<double, 2> planckian_locus(double T) {
    const double t = 1e3 / T, t2 = t * t, t3 = t2 * t;
    const double x = T <= 4000.0 ? -0.2661239 * t3 - 0.2343589 * t2 + 0.8776956 * t + 0.179910
                                 : -3.0258469 * t3 + 2.1070379 * t2 + 0.2226347 * t + 0.240390;
    const double x2 = x * x, x3 = x2 * x;
    double y;
    if (T <= 2222.0) {
        y = -1.1063814 * x3 - 1.34811020 * x2 + 2.18555832 * x - 0.20219683;
    } else if (T <= 4000.0) {
        y = -0.9549476 * x3 - 1.37418593 * x2 + 2.09137015 * x - 0.16748867;
    } else {
        y = 3.0817580 * x3 - 5.87338670 * x2 + 3.75112997 * x - 0.37001483;
    }
    return {x, y};
}

TEST(Spectrum, TheIlluminantsHaveTheirPublishedWhitePoints) {
    // CIE 15:2004, the 2-degree observer's white points.
    struct White {
        const char* name;
        double x, y;
    };
    for (const White& w : {White{"A", 0.44757, 0.40745}, White{"D65", 0.31271, 0.32902},
                           White{"D50", 0.34567, 0.35850}, White{"C", 0.31006, 0.31616},
                           White{"E", 1.0 / 3.0, 1.0 / 3.0}}) {
        const auto s = cie_illuminant(w.name);
        ASSERT_TRUE(s.has_value()) << w.name;
        const auto xy = chromaticity(spectrum_to_xyz(*s));
        // The tables are 5 nm (A 1 nm) where the published points sum 1 nm
        // or 5 nm tables: a few 1e-5.
        EXPECT_NEAR(xy[0], w.x, 2e-4) << w.name;
        EXPECT_NEAR(xy[1], w.y, 2e-4) << w.name;
    }
    EXPECT_FALSE(cie_illuminant("D66").has_value());
    EXPECT_TRUE(cie_illuminant("f11").has_value());
    EXPECT_EQ(cie_illuminant_names().size(), 20u);
}

TEST(Spectrum, D65WhiteIsSrgbWhite) {
    const auto d65 = *cie_illuminant("D65");
    const auto xyz = spectrum_to_xyz(d65);
    const std::array<double, 3> unit{xyz[0] / xyz[1], 1.0, xyz[2] / xyz[1]};
    const auto rgb = xyz_to_linear_srgb(unit);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(rgb[k], 1.0, 1e-3) << k;
}

TEST(Spectrum, BlackbodiesLieOnThePlanckianLocus) {
    for (double T = 2000.0; T <= 10000.0; T += 500.0) {
        const auto xy = chromaticity(spectrum_to_xyz([T](double l) { return blackbody(T, l); }));
        const auto locus = planckian_locus(T);
        EXPECT_NEAR(xy[0], locus[0], 1e-3) << T;
        EXPECT_NEAR(xy[1], locus[1], 1e-3) << T;
    }
    // Illuminant A is Planck's law as CIE 15:2004 writes it, T = 2848 K
    // with c2 = 1.435e-2 m K (2856 K with today's c2): the table and the
    // formula agree in shape (ratios to 560 nm).
    const auto a = *cie_illuminant("A");
    for (double l = 380.0; l <= 780.0; l += 20.0) {
        const double table = a(l) / a(560.0);
        const double planck = blackbody(2848.0, l, 1.435e-2) / blackbody(2848.0, 560.0, 1.435e-2);
        EXPECT_NEAR(table / planck, 1.0, 1e-4) << l;
    }
}

TEST(Spectrum, TheObserverIsTheCie1931Table) {
    // y-bar peaks at 555 nm at exactly 1; x-bar's and z-bar's published
    // values there and at 600 nm.
    EXPECT_DOUBLE_EQ(cie_xyz_bar(555.0)[1], 1.0);
    EXPECT_NEAR(cie_xyz_bar(600.0)[0], 1.0622, 1e-9);
    EXPECT_NEAR(cie_xyz_bar(450.0)[2], 1.77211, 1e-9);
    EXPECT_EQ(cie_xyz_bar(359.0)[1], 0.0);
    EXPECT_EQ(cie_xyz_bar(831.0)[1], 0.0);
    // Linear between the 5 nm samples.
    EXPECT_NEAR(cie_xyz_bar(552.5)[1], 0.5 * (cie_xyz_bar(550.0)[1] + cie_xyz_bar(555.0)[1]), 1e-12);
}

}  // namespace
}  // namespace caustica

namespace caustica {
namespace {

// Jakob and Hanika's upsampling: over the sRGB cube (a grid of 9 steps per
// channel, its faces included), the reflectance found gives back its RGB
// under D65 within 1e-3, and stays in [0, 1] at every wavelength.
TEST(Spectrum, AnRgbAlbedoRoundTripsThroughItsSpectrum) {
    double worst = 0.0;
    for (int r = 0; r <= 8; ++r) {
        for (int g = 0; g <= 8; ++g) {
            for (int b = 0; b <= 8; ++b) {
                const std::array<double, 3> rgb{r / 8.0, g / 8.0, b / 8.0};
                const SigmoidSpectrum s = rgb_to_spectrum(rgb);
                const auto back = reflectance_to_linear_srgb(s);
                for (int k = 0; k < 3; ++k) {
                    worst = std::max(worst, std::abs(back[k] - rgb[k]));
                    EXPECT_NEAR(back[k], rgb[k], 1e-3) << r << " " << g << " " << b << " channel " << k;
                }
                for (double l = kVisibleMin; l <= kVisibleMax; l += 10.0) {
                    ASSERT_GE(s(l), 0.0);
                    ASSERT_LE(s(l), 1.0);
                }
            }
        }
    }
    RecordProperty("worst_channel_error", std::to_string(worst));
    // Grey is flat; white is (nearly) 1 everywhere.
    const SigmoidSpectrum grey = rgb_to_spectrum({0.5, 0.5, 0.5});
    EXPECT_NEAR(grey(400.0), grey(700.0), 1e-3);
    EXPECT_GT(rgb_to_spectrum({1.0, 1.0, 1.0})(550.0), 0.999);
}

}  // namespace
}  // namespace caustica

namespace caustica {
namespace {

TEST(Spectrum, WavelengthSamplesFollowTheirPdf) {
    // The pdf integrates to 1, and the inverse CDF puts u's quantiles where
    // the pdf's integral reaches them.
    double total = 0.0;
    for (double l = kVisibleMin; l < kVisibleMax; l += 0.05) total += 0.05 * wavelength_pdf(l + 0.025);
    EXPECT_NEAR(total, 1.0, 1e-6);
    for (const double u : {0.1, 0.25, 0.5, 0.75, 0.9}) {
        const double lambda = sample_wavelengths(u).lambda[0];
        double below = 0.0;
        for (double l = kVisibleMin; l < lambda; l += 0.01) below += 0.01 * wavelength_pdf(std::min(l + 0.005, lambda));
        EXPECT_NEAR(below, u, 1e-4) << u;
    }
    // The hero's rotations: three wavelengths, each with its pdf.
    const WavelengthSample w = sample_wavelengths(0.3);
    for (int i = 0; i < WavelengthSample::kCount; ++i) {
        EXPECT_EQ(w.pdf[i], wavelength_pdf(w.lambda[i]));
        EXPECT_GT(w.pdf[i], 0.0);
        EXPECT_GE(w.lambda[i], kVisibleMin);
        EXPECT_LE(w.lambda[i], kVisibleMax);
    }
}

// The three-wavelength estimate of XYZ is unbiased: its mean over N
// independent paths is the exact XYZ within its own standard error (4
// sigma), for D65 and for a 2700 K blackbody.
TEST(Spectrum, HeroWavelengthXyzEstimatesAreUnbiased) {
    const TabulatedSpectrum d65 = *cie_illuminant("D65");
    const auto warm = [](double l) { return blackbody(2700.0, l) * 1e-13; };
    for (int which = 0; which < 2; ++which) {
        const auto f = [&](double l) { return which == 0 ? d65(l) : warm(l); };
        const std::array<double, 3> exact = spectrum_to_xyz(f);
        constexpr int kPaths = 40000;
        std::array<double, 3> sum{}, sq{};
        uint64_t state = 0x9E3779B97F4A7C15ull;
        for (int n = 0; n < kPaths; ++n) {
            state = state * 6364136223846793005ull + 1442695040888963407ull;
            const double u = static_cast<double>(state >> 11) * 0x1.0p-53;
            const WavelengthSample w = sample_wavelengths(u);
            std::array<double, WavelengthSample::kCount> v;
            for (int i = 0; i < WavelengthSample::kCount; ++i) v[i] = f(w.lambda[i]);
            const std::array<double, 3> e = xyz_estimate(w, v);
            for (int k = 0; k < 3; ++k) {
                sum[k] += e[k];
                sq[k] += e[k] * e[k];
            }
        }
        for (int k = 0; k < 3; ++k) {
            const double mean = sum[k] / kPaths;
            const double se = std::sqrt(std::max(sq[k] / kPaths - mean * mean, 0.0) / kPaths);
            // The 1 nm sum against the continuous integral: 1e-5 of it.
            EXPECT_NEAR(mean, exact[k], 4.0 * se + 1e-5 * exact[k]) << which << " " << k << " se " << se;
            EXPECT_LT(se, 0.01 * exact[k]) << "the pdf follows the observer: a low variance";
        }
    }
}

}  // namespace
}  // namespace caustica

namespace caustica {
namespace {

// A 1000 lm source of any spectrum gives 1000 lm, and a white (D65) one of
// 683 lm is linear sRGB (1, 1, 1) W, as core/photometry.h's RGB
// convention has it: the two modes agree on a white light's power.
TEST(Spectrum, PhotometricUnitsHoldForAnySpectrum) {
    const TabulatedSpectrum d65 = *cie_illuminant("D65"), a = *cie_illuminant("A"), f11 = *cie_illuminant("F11");
    const std::function<double(double)> spectra[] = {
        [&](double l) { return d65(l); }, [&](double l) { return a(l); }, [&](double l) { return f11(l); },
        [](double l) { return blackbody(2000.0, l); }, [](double l) { return blackbody(10000.0, l); },
        [](double l) { return l > 600.0 && l < 610.0 ? 1.0 : 0.0; }};
    for (const auto& f : spectra) {
        const double s = photometric_scale(f, 1000.0);
        ASSERT_GT(s, 0.0);
        EXPECT_NEAR(photometric_of_spectrum([&](double l) { return s * f(l); }), 1000.0, 1e-9);
    }
    const double s = photometric_scale([&](double l) { return d65(l); }, 683.0);
    const auto rgb = xyz_to_linear_srgb(spectrum_to_xyz([&](double l) { return s * d65(l); }));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(rgb[k], 1.0, 1e-3) << k;
    EXPECT_EQ(photometric_scale([](double) { return 0.0; }, 1000.0), 0.0);
    EXPECT_EQ(photometric_scale([](double l) { return l > 900.0 ? 1.0 : 0.0; }, 1000.0), 0.0);
}

}  // namespace
}  // namespace caustica
