// Chi-square goodness-of-fit test for samplers of directions on the unit
// sphere (BSDFs, luminaires), after Mitsuba 3's chi2.py and pbrt-v4's
// bsdfs_test.cpp: sampled directions are histogrammed on a grid, the pdf is
// integrated numerically over each cell to get the expected counts, cells with
// few expected samples are pooled, and Pearson's statistic is compared with
// the chi-square distribution at a Šidák-corrected significance level.
//
// The grid is uniform in (cos theta, phi), so every cell has the same solid
// angle and the integrand needs no sin(theta) Jacobian (Mitsuba's
// SphericalDomain does the same). Samplers may reject (return nullopt); the
// rejected samples form one more cell whose expected count is
// N (1 - integral of the pdf), so a pdf that integrates to the accepted
// fraction passes and one that does not, fails.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "core/math.h"
#include "core/rng.h"

namespace caustica::stats {

using DirectionSampler = std::function<std::optional<Vec3>(Rng&)>;
using DirectionPdf = std::function<float(const Vec3&)>;  // solid-angle density

struct Chi2Options {
    int cos_theta_bins = 40;       // cells in cos(theta) over [-1, 1]
    int phi_bins = 80;             // cells in phi over [-pi, pi]
    int sample_count = 1'000'000;  // N
    int integration_steps = 16;    // Simpson sub-intervals per cell side (even)
    double min_expected = 5.0;     // cells expecting fewer samples are pooled
    double significance = 0.01;    // family-wise level over num_tests tests
    int num_tests = 1;             // for the Šidák correction
    uint64_t seed = 1;
};

struct Chi2Result {
    bool passed = false;
    double statistic = 0.0;          // Pearson's X^2 over the pooled cells
    int dof = 0;                     // pooled cells - 1
    double p_value = 0.0;            // P(chi2_dof >= statistic)
    double alpha = 0.0;              // Šidák-corrected level; pass iff p_value >= alpha
    double pdf_integral = 0.0;       // integral of the pdf over the sphere
    double accepted_fraction = 0.0;  // samples not rejected / N
    std::string message;             // one-line summary, printable on failure
};

Chi2Result chi2_test(const DirectionSampler& sampler, const DirectionPdf& pdf,
                     const Chi2Options& options);

// Šidák correction: 1 - (1 - significance)^(1 / num_tests).
double sidak_alpha(double significance, int num_tests);
// Regularised upper incomplete gamma function Q(a, x) = Gamma(a, x) / Gamma(a).
double regularized_gamma_q(double a, double x);
// Survival function of the chi-square distribution: Q(dof / 2, x / 2).
double chi2_survival(double x, int dof);

}  // namespace caustica::stats
