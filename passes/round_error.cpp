#include "passes/round_error.h"

#include <algorithm>
#include <cmath>

namespace caustica {

namespace {

// Per pixel and channel, the film's remainder sum (emission, direct,
// indirect) and its caustic sum.
double rest_sum(const Film& film, size_t k) {
    return film.sums(PathClass::Emission)[k] + film.sums(PathClass::Direct)[k] +
           film.sums(PathClass::Indirect)[k];
}

}  // namespace

RoundErrorTracker::RoundErrorTracker(int width, int height) {
    const size_t n = static_cast<size_t>(std::max(width, 0)) * static_cast<size_t>(std::max(height, 0));
    for (std::vector<double>* v : {&prev_caustic_, &prev_rest_, &last_c_, &last_p_, &c_dd_, &p_dd_, &fit_wc_, &fit_wxc_, &c_dx_}) {
        v->assign(3 * n, 0.0);
    }
    for (std::vector<double>* v :
         {&c_pairs_, &p_pairs_, &last_inv_n_, &last_inv_m_, &weight_m2_over_n_, &fit_w_, &fit_wx_, &fit_wxx_, &film_mx_, &dx2_, &last_x_pix_}) {
        v->assign(n, 0.0);
    }
    prev_samples_.assign(n, 0);
    rounds_seen_.assign(n, 0);
    last_m_.assign(n, 0);
}

void RoundErrorTracker::add_round(const Film& film, double photon_paths, bool continues_last,
                                  double radius_scale) {
    const double N = continues_last ? last_photons_ : std::max(photon_paths, 1.0);
    if (!(N > 0.0)) return;  // nothing to continue
    const double x = continues_last ? last_x_ : (std::isfinite(radius_scale) && radius_scale > 0.0
                                                     ? radius_scale * radius_scale
                                                     : 1.0);
    // The fit's weights N_i relative to the first round's, for range.
    if (rounds_ == 0 && !continues_last) weight_unit_ = N;
    const double w = N / weight_unit_;
    const std::vector<uint32_t>& samples = film.sample_counts();
    const std::vector<double>& caustic = film.sums(PathClass::Caustic);
    for (size_t i = 0; i < prev_samples_.size(); ++i) {
        const uint32_t m = samples[i] - prev_samples_[i];
        prev_samples_[i] = samples[i];
        if (m == 0) continue;
        const bool paired = !continues_last && rounds_seen_[i] > 0;
        for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
            const double c = caustic[k], r = rest_sum(film, k);
            if (!continues_last) {
                const double dc = (c - prev_caustic_[k]) / m, dr = (r - prev_rest_[k]) / m;
                if (paired) {
                    c_dd_[k] += (dc - last_c_[k]) * (dc - last_c_[k]);
                    c_dx_[k] += (dc - last_c_[k]) * (x - last_x_pix_[i]);
                    p_dd_[k] += (dr - last_p_[k]) * (dr - last_p_[k]);
                }
                last_c_[k] = dc;
                last_p_[k] = dr;
                fit_wc_[k] += w * dc;
                fit_wxc_[k] += w * x * dc;
            }
            prev_caustic_[k] = c;
            prev_rest_[k] = r;
        }
        film_mx_[i] += m * x;
        if (continues_last) {
            const double before = last_m_[i];
            last_m_[i] += m;
            weight_m2_over_n_[i] += (double(last_m_[i]) * last_m_[i] - before * before) / N;
            continue;
        }
        if (paired) {
            dx2_[i] += (x - last_x_pix_[i]) * (x - last_x_pix_[i]);
            c_pairs_[i] += last_inv_n_[i] + 1.0 / N;
            p_pairs_[i] += last_inv_m_[i] + 1.0 / m;
        }
        last_x_pix_[i] = x;
        last_inv_n_[i] = 1.0 / N;
        last_inv_m_[i] = 1.0 / m;
        ++rounds_seen_[i];
        fit_w_[i] += w;
        fit_wx_[i] += w * x;
        fit_wxx_[i] += w * x * x;
        weight_m2_over_n_[i] += double(m) * m / N;
        last_m_[i] = m;
    }
    if (!continues_last) {
        ++rounds_;
        last_photons_ = N;
        last_x_ = x;
    }
}

ErrorEstimate RoundErrorTracker::estimate(const Film& film) const {
    ErrorEstimate e;
    e.rounds = rounds_;
    if (rounds_ < 2) return e;
    const std::vector<uint32_t>& samples = film.sample_counts();
    const std::vector<double>& caustic = film.sums(PathClass::Caustic);
    // Two sets of sums: with a from the plain successive differences, and
    // with the fitted drift taken out of them (and the bias then counted).
    // The second is used only when the bias is significant over the image.
    double count = 0.0, pixels = 0.0;
    double noise[2] = {0.0, 0.0}, layer_noise[2] = {0.0, 0.0}, remainder = 0.0;
    double bias = 0.0, bias_sq = 0.0, layer_bias = 0.0;
    for (size_t i = 0; i < samples.size(); ++i) {
        const double S = samples[i];
        if (rounds_seen_[i] < 2 || !(S > 0.0)) continue;
        // The fit's determinant; none when the radius stayed (nearly) the same.
        const double sw = fit_w_[i], swx = fit_wx_[i];
        const double D = sw * fit_wxx_[i] - swx * swx;
        const bool fit = rounds_seen_[i] >= 3 && D > 1e-9 * sw * fit_wxx_[i];
        const double x_image = film_mx_[i] / S;  // sum m_i x_i / sum m_i
        // E sum (d_j - beta dx_j)^2 = a (sum (1/N_j + 1/N_{j+1}) - sum dx_j^2 Sw / D):
        // the fitted beta takes up the part of the noise along x.
        double pairs = c_pairs_[i];
        if (fit) {
            const double along = dx2_[i] * sw / (weight_unit_ * D);
            if (pairs - along > 0.1 * pairs) pairs -= along;
        }
        double pixel_bias = 0.0;
        for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
            const double beta = fit ? (sw * fit_wxc_[k] - swx * fit_wc_[k]) / D : 0.0;
            const double dd = c_dd_[k] - 2.0 * beta * c_dx_[k] + beta * beta * dx2_[i];
            const double a[2] = {c_dd_[k] / c_pairs_[i], std::max(dd, 0.0) / pairs};
            const double c = p_dd_[k] / p_pairs_[i];
            const double C = caustic[k] / S;
            const double F = C + rest_sum(film, k) / S;
            const double rel = 1.0 / (F * F + 0.01), layer_rel = 1.0 / (C * C + 0.01);
            for (int j = 0; j < 2; ++j) {
                const double var_caustic = a[j] * weight_m2_over_n_[i] / (S * S);
                noise[j] += var_caustic * rel;
                layer_noise[j] += var_caustic * layer_rel;
            }
            remainder += c / S * rel;
            if (fit) {
                // a in the fit's weight unit: Var C_i = a / N_i = (a / unit) / w_i.
                const double var_beta = a[1] / weight_unit_ * sw / D;
                const double b2 = (beta * beta - var_beta) * x_image * x_image;
                pixel_bias += b2 * rel;
                layer_bias += b2 * layer_rel;
            }
            count += 1.0;
        }
        // A pixel's three channels are one value for the spread (they
        // share the photons and the camera paths).
        bias += pixel_bias;
        bias_sq += pixel_bias * pixel_bias;
        pixels += 1.0;
    }
    if (count > 0.0) {
        e.valid = true;
        // The bias's mean over pixels and its standard error; counted when
        // it is at least two standard errors above 0, less those two (the
        // per-pixel fits are noisy and heavy-tailed where the noise model
        // fits less well, and an insignificant sum is no evidence of bias).
        const double mean = bias / pixels;
        const double se = std::sqrt(std::max(bias_sq / pixels - mean * mean, 0.0) / pixels);
        const bool biased = mean - 2.0 * se > 0.0;
        const int j = biased ? 1 : 0;
        const double kept = biased ? (mean - 2.0 * se) / mean : 0.0;  // the share of the sums kept
        e.caustic_bias = kept * bias / count;
        e.caustic_layer_bias = kept * std::max(layer_bias, 0.0) / count;
        e.caustic = noise[j] / count + e.caustic_bias;
        e.remainder = remainder / count;
        e.caustic_layer_relmse = layer_noise[j] / count + e.caustic_layer_bias;
        e.relmse = e.caustic + e.remainder;
    }
    return e;
}

}  // namespace caustica
