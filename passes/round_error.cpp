#include "passes/round_error.h"

#include <algorithm>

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
    for (std::vector<double>* v : {&prev_caustic_, &prev_rest_, &last_c_, &last_p_, &c_dd_, &p_dd_}) {
        v->assign(3 * n, 0.0);
    }
    for (std::vector<double>* v : {&c_pairs_, &p_pairs_, &last_inv_n_, &last_inv_m_, &weight_m2_over_n_}) {
        v->assign(n, 0.0);
    }
    prev_samples_.assign(n, 0);
    rounds_seen_.assign(n, 0);
    last_m_.assign(n, 0);
}

void RoundErrorTracker::add_round(const Film& film, double photon_paths, bool continues_last) {
    const double N = continues_last ? last_photons_ : std::max(photon_paths, 1.0);
    if (!(N > 0.0)) return;  // nothing to continue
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
                    p_dd_[k] += (dr - last_p_[k]) * (dr - last_p_[k]);
                }
                last_c_[k] = dc;
                last_p_[k] = dr;
            }
            prev_caustic_[k] = c;
            prev_rest_[k] = r;
        }
        if (continues_last) {
            const double before = last_m_[i];
            last_m_[i] += m;
            weight_m2_over_n_[i] += (double(last_m_[i]) * last_m_[i] - before * before) / N;
            continue;
        }
        if (paired) {
            c_pairs_[i] += last_inv_n_[i] + 1.0 / N;
            p_pairs_[i] += last_inv_m_[i] + 1.0 / m;
        }
        last_inv_n_[i] = 1.0 / N;
        last_inv_m_[i] = 1.0 / m;
        ++rounds_seen_[i];
        weight_m2_over_n_[i] += double(m) * m / N;
        last_m_[i] = m;
    }
    if (!continues_last) {
        ++rounds_;
        last_photons_ = N;
    }
}

ErrorEstimate RoundErrorTracker::estimate(const Film& film) const {
    ErrorEstimate e;
    e.rounds = rounds_;
    if (rounds_ < 2) return e;
    const std::vector<uint32_t>& samples = film.sample_counts();
    const std::vector<double>& caustic = film.sums(PathClass::Caustic);
    double count = 0.0;
    for (size_t i = 0; i < samples.size(); ++i) {
        const double S = samples[i];
        if (rounds_seen_[i] < 2 || !(S > 0.0)) continue;
        for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
            const double a = c_dd_[k] / c_pairs_[i];
            const double c = p_dd_[k] / p_pairs_[i];
            const double var_caustic = a * weight_m2_over_n_[i] / (S * S);
            const double var_rest = c / S;
            const double C = caustic[k] / S;
            const double F = C + rest_sum(film, k) / S;
            const double rel = 1.0 / (F * F + 0.01);
            e.caustic += var_caustic * rel;
            e.remainder += var_rest * rel;
            e.caustic_layer_relmse += var_caustic / (C * C + 0.01);
            count += 1.0;
        }
    }
    if (count > 0.0) {
        e.valid = true;
        e.caustic /= count;
        e.remainder /= count;
        e.caustic_layer_relmse /= count;
        e.relmse = e.caustic + e.remainder;
    }
    return e;
}

}  // namespace caustica
