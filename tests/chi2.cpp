#include "tests/chi2.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

namespace caustica::stats {

namespace {

constexpr double kPiD = 3.14159265358979323846;

double sqr_d(double x) { return x * x; }

struct Grid {
    int nz, nphi;
    double dz() const { return 2.0 / nz; }
    double dphi() const { return 2.0 * kPiD / nphi; }
    int cells() const { return nz * nphi; }
    int cell_of(const Vec3& w) const {
        const double z = std::clamp(static_cast<double>(w.z), -1.0, 1.0);
        const double phi = std::atan2(static_cast<double>(w.y), static_cast<double>(w.x));
        const int iz = std::clamp(static_cast<int>((z + 1.0) / dz()), 0, nz - 1);
        const int ip = std::clamp(static_cast<int>((phi + kPiD) / dphi()), 0, nphi - 1);
        return iz * nphi + ip;
    }
};

struct Histogram {
    std::vector<double> counts;
    int accepted = 0;
    int invalid = 0;  // non-finite or non-unit directions
};

Histogram sample_histogram(const DirectionSampler& sampler, const Grid& grid,
                           const Chi2Options& options) {
    Histogram h;
    h.counts.assign(grid.cells(), 0.0);
    Rng rng(options.seed);
    for (int i = 0; i < options.sample_count; ++i) {
        const std::optional<Vec3> w = sampler(rng);
        if (!w) continue;
        if (!is_finite(*w) || std::abs(glm::length(*w) - 1.0f) > 1e-3f) {
            ++h.invalid;
            continue;
        }
        ++h.accepted;
        h.counts[grid.cell_of(*w)] += 1.0;
    }
    return h;
}

// Composite Simpson rule over each cell, in (theta, phi) with
// dw = sin(theta) dtheta dphi: the integrand is then smooth at the poles,
// where it is not as a function of cos(theta) (d sin(theta) / d cos(theta) is
// unbounded there). The nodes are pulled inside the cell by a tiny fraction of
// its width, so a pdf that jumps on a cell boundary (the horizon is one) is
// evaluated on the cell's own side. `bad_pdf` counts negative or non-finite
// values.
std::vector<double> integrate_cells(const DirectionPdf& pdf, const Grid& grid, int steps,
                                    int* bad_pdf) {
    constexpr double kInset = 1e-5;  // fraction of the cell width
    steps = std::max(2, steps + (steps & 1));
    std::vector<double> weight(steps + 1);
    for (int i = 0; i <= steps; ++i) {
        weight[i] = (i == 0 || i == steps) ? 1.0 : (i & 1 ? 4.0 : 2.0);
    }
    const double hphi = grid.dphi() / steps;
    const double node_hphi = hphi * (1.0 - 2.0 * kInset);
    // cos and sin of every phi node, shared by all rows of cells.
    std::vector<double> cos_phi(grid.nphi * (steps + 1)), sin_phi(cos_phi.size());
    for (int ip = 0; ip < grid.nphi; ++ip) {
        for (int b = 0; b <= steps; ++b) {
            const double phi = -kPiD + (ip + kInset) * grid.dphi() + b * node_hphi;
            cos_phi[ip * (steps + 1) + b] = std::cos(phi);
            sin_phi[ip * (steps + 1) + b] = std::sin(phi);
        }
    }
    std::vector<double> integral(grid.cells(), 0.0);
    for (int iz = 0; iz < grid.nz; ++iz) {
        // Cell iz spans z in [z_lo, z_hi], theta in [acos(z_hi), acos(z_lo)].
        const double theta_lo = std::acos(std::min(1.0, -1.0 + (iz + 1) * grid.dz()));
        const double theta_hi = std::acos(std::max(-1.0, -1.0 + iz * grid.dz()));
        const double htheta = (theta_hi - theta_lo) / steps;
        const double node_htheta = htheta * (1.0 - 2.0 * kInset);
        const double theta0 = theta_lo + kInset * (theta_hi - theta_lo);
        const double scale = htheta * hphi / 9.0;
        for (int ip = 0; ip < grid.nphi; ++ip) {
            double sum = 0.0;
            for (int a = 0; a <= steps; ++a) {
                const double theta = theta0 + a * node_htheta;
                const double z = std::cos(theta), sin_theta = std::sin(theta);
                for (int b = 0; b <= steps; ++b) {
                    const int node = ip * (steps + 1) + b;
                    const Vec3 w(static_cast<float>(sin_theta * cos_phi[node]),
                                 static_cast<float>(sin_theta * sin_phi[node]),
                                 static_cast<float>(z));
                    const double p = pdf(w);
                    if (!std::isfinite(p) || p < 0.0) {
                        ++*bad_pdf;
                        continue;
                    }
                    sum += weight[a] * weight[b] * p * sin_theta;
                }
            }
            integral[iz * grid.nphi + ip] = sum * scale;
        }
    }
    return integral;
}

struct Pooled {
    double statistic = 0.0;
    int cells = 0;
};

// Pearson's statistic after pooling: cells are visited by increasing expected
// count and accumulated until the pool expects at least `min_expected`
// samples; then the pool counts as one cell. Sums of multinomial cells are
// multinomial cells, so the statistic stays chi-square distributed.
Pooled pooled_statistic(const std::vector<double>& observed, const std::vector<double>& expected,
                        double min_expected) {
    std::vector<size_t> order(expected.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return expected[a] < expected[b]; });
    Pooled result;
    double pool_obs = 0.0, pool_exp = 0.0;
    auto close_pool = [&] {
        if (pool_exp > 0.0) {
            result.statistic += sqr_d(pool_obs - pool_exp) / pool_exp;
            ++result.cells;
        }
        pool_obs = pool_exp = 0.0;
    };
    for (const size_t i : order) {
        pool_obs += observed[i];
        pool_exp += expected[i];
        if (pool_exp >= min_expected) close_pool();
    }
    close_pool();
    return result;
}

// Series for the lower function P(a, x) = e^-x x^a / Gamma(a) *
// sum_n x^n / (a (a+1) ... (a+n)) (Abramowitz and Stegun 6.5.29); converges
// fast for x < a + 1.
double gamma_p_series(double a, double x) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000; ++n) {
        term *= x / (a + n);
        sum += term;
        if (std::abs(term) < std::abs(sum) * 1e-15) break;
    }
    return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

// Legendre's continued fraction for Q(a, x) (Abramowitz and Stegun 6.5.31),
//   Q = e^-x x^a / Gamma(a) * 1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / ...)),
// evaluated with the modified Lentz method; converges fast for x >= a + 1.
double gamma_q_continued_fraction(double a, double x) {
    constexpr double kTiny = 1e-300;
    double b = x + 1.0 - a;
    double c = 1.0 / kTiny;
    double d = 1.0 / b;
    double h = d;
    for (int i = 1; i < 10000; ++i) {
        const double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (std::abs(d) < kTiny) d = kTiny;
        c = b + an / c;
        if (std::abs(c) < kTiny) c = kTiny;
        d = 1.0 / d;
        const double delta = d * c;
        h *= delta;
        if (std::abs(delta - 1.0) < 1e-15) break;
    }
    return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

std::string format_summary(const Chi2Result& r, int invalid, int bad_pdf, double zero_cell_samples,
                           const std::string& worst) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "chi2 = %.2f, dof = %d, p = %.4g (alpha = %.3g), pdf integral = %.6f, "
                  "accepted fraction = %.6f, invalid samples = %d, bad pdf values = %d, "
                  "samples in zero-pdf cells = %.0f; ",
                  r.statistic, r.dof, r.p_value, r.alpha, r.pdf_integral, r.accepted_fraction,
                  invalid, bad_pdf, zero_cell_samples);
    return buf + worst;
}

std::string worst_cell(const std::vector<double>& observed, const std::vector<double>& expected,
                       const Grid& grid) {
    size_t worst = 0;
    double worst_term = -1.0;
    for (size_t i = 0; i < expected.size(); ++i) {
        if (expected[i] <= 0.0) continue;
        const double term = sqr_d(observed[i] - expected[i]) / expected[i];
        if (term > worst_term) {
            worst_term = term;
            worst = i;
        }
    }
    const int iz = static_cast<int>(worst) / grid.nphi, ip = static_cast<int>(worst) % grid.nphi;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "worst cell: cos theta in [%.3f, %.3f], phi in [%.3f, %.3f], observed %.0f, "
                  "expected %.1f",
                  -1.0 + iz * grid.dz(), -1.0 + (iz + 1) * grid.dz(), -kPiD + ip * grid.dphi(),
                  -kPiD + (ip + 1) * grid.dphi(), observed[worst], expected[worst]);
    return buf;
}

}  // namespace

double sidak_alpha(double significance, int num_tests) {
    return 1.0 - std::pow(1.0 - significance, 1.0 / std::max(1, num_tests));
}

double regularized_gamma_q(double a, double x) {
    if (!(a > 0.0) || std::isnan(x)) return std::nan("");
    if (x <= 0.0) return 1.0;
    if (std::isinf(x)) return 0.0;
    return x < a + 1.0 ? 1.0 - gamma_p_series(a, x) : gamma_q_continued_fraction(a, x);
}

double chi2_survival(double x, int dof) { return regularized_gamma_q(0.5 * dof, 0.5 * x); }

Chi2Result chi2_test(const DirectionSampler& sampler, const DirectionPdf& pdf,
                     const Chi2Options& options) {
    const Grid grid{options.cos_theta_bins, options.phi_bins};
    const double n = options.sample_count;

    const Histogram hist = sample_histogram(sampler, grid, options);
    int bad_pdf = 0;
    const std::vector<double> integral =
        integrate_cells(pdf, grid, options.integration_steps, &bad_pdf);

    Chi2Result r;
    r.pdf_integral = std::accumulate(integral.begin(), integral.end(), 0.0);
    r.accepted_fraction = n > 0.0 ? hist.accepted / n : 0.0;
    r.alpha = sidak_alpha(options.significance, options.num_tests);

    // Direction cells, then one cell for the rejected samples.
    std::vector<double> observed = hist.counts, expected(integral.size());
    double zero_cell_samples = 0.0;
    for (size_t i = 0; i < integral.size(); ++i) {
        expected[i] = n * integral[i];
        if (expected[i] == 0.0) zero_cell_samples += observed[i];
    }
    const std::string worst = worst_cell(observed, expected, grid);
    observed.push_back(n - hist.accepted - hist.invalid);
    expected.push_back(std::max(0.0, n * (1.0 - r.pdf_integral)));

    const Pooled pooled = pooled_statistic(observed, expected, options.min_expected);
    r.statistic = pooled.statistic;
    r.dof = pooled.cells - 1;
    r.p_value = r.dof > 0 ? chi2_survival(r.statistic, r.dof) : 0.0;
    // Samples in cells whose quadrature found no density are reported but not
    // failed outright: a sliver of a cell can hold a little density between
    // the nodes. The pooling charges them to the statistic, so a sampler that
    // really puts mass where the pdf is zero still fails.
    r.passed = r.dof > 0 && std::isfinite(r.statistic) && r.p_value >= r.alpha &&
               hist.invalid == 0 && bad_pdf == 0;
    r.message = format_summary(r, hist.invalid, bad_pdf, zero_cell_samples, worst);
    return r;
}

}  // namespace caustica::stats
