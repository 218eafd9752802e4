#include "passes/round_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace caustica {

namespace {

// Per pixel and channel, the film's remainder sum (emission, direct,
// indirect).
double rest_sum(const Film& film, size_t k) {
    return film.sums(PathClass::Emission)[k] + film.sums(PathClass::Direct)[k] +
           film.sums(PathClass::Indirect)[k];
}

// The coefficients >= 0 of D_j ~ sum_t coef_t X_t[j], least squares
// relative to D_j: every subset of the terms with fewer coefficients than
// sums (one of each term at least), solved, and the best fit whose
// coefficients are all >= 0 kept (the terms are few: 3).
std::vector<double> fit_nonnegative(const std::vector<double>& d, const std::vector<std::vector<double>>& X) {
    const size_t T = X.size();
    size_t counted = 0;  // the sums that count (> 0), for the degrees of freedom
    for (const double dj : d) counted += dj > 0.0 ? 1 : 0;
    std::vector<double> best(T, 0.0);
    double best_residual = std::numeric_limits<double>::infinity();
    // Subsets by size, fewer terms first: a tie goes to the fewer.
    std::vector<unsigned> masks;
    for (unsigned mask = 1; mask < (1u << T); ++mask) masks.push_back(mask);
    std::stable_sort(masks.begin(), masks.end(),
                     [](unsigned a, unsigned b) { return __builtin_popcount(a) < __builtin_popcount(b); });
    for (const unsigned mask : masks) {
        std::vector<size_t> terms;
        for (size_t t = 0; t < T; ++t) {
            if (mask & (1u << t)) terms.push_back(t);
        }
        const size_t k = terms.size();
        if (k > 1 && k >= counted) continue;  // keep a degree of freedom
        // Normal equations, weights 1 / D_j^2, by Gaussian elimination.
        std::vector<double> M(k * (k + 1), 0.0);
        for (size_t j = 0; j < d.size(); ++j) {
            if (!(d[j] > 0.0)) continue;
            const double w = 1.0 / (d[j] * d[j]);
            for (size_t a = 0; a < k; ++a) {
                for (size_t b = 0; b < k; ++b) M[a * (k + 1) + b] += w * X[terms[a]][j] * X[terms[b]][j];
                M[a * (k + 1) + k] += w * X[terms[a]][j] * d[j];
            }
        }
        bool ok = true;
        double scale = 0.0;
        for (size_t a = 0; a < k; ++a) scale = std::max(scale, std::abs(M[a * (k + 1) + a]));
        for (size_t a = 0; a < k && ok; ++a) {
            size_t pivot = a;
            for (size_t r = a + 1; r < k; ++r) {
                if (std::abs(M[r * (k + 1) + a]) > std::abs(M[pivot * (k + 1) + a])) pivot = r;
            }
            // Relative to the matrix: collinear terms (photons and samples
            // in proportion, as balanced rounds keep them) are one term.
            if (!(std::abs(M[pivot * (k + 1) + a]) > 1e-10 * scale)) {
                ok = false;
                break;
            }
            for (size_t c = 0; c <= k; ++c) std::swap(M[a * (k + 1) + c], M[pivot * (k + 1) + c]);
            for (size_t r = 0; r < k; ++r) {
                if (r == a) continue;
                const double f = M[r * (k + 1) + a] / M[a * (k + 1) + a];
                for (size_t c = a; c <= k; ++c) M[r * (k + 1) + c] -= f * M[a * (k + 1) + c];
            }
        }
        if (!ok) continue;
        std::vector<double> coef(T, 0.0);
        for (size_t a = 0; a < k; ++a) {
            coef[terms[a]] = M[a * (k + 1) + k] / M[a * (k + 1) + a];
            if (!(coef[terms[a]] >= 0.0) || !std::isfinite(coef[terms[a]])) ok = false;
        }
        if (!ok) continue;
        double residual = 0.0;
        for (size_t j = 0; j < d.size(); ++j) {
            if (!(d[j] > 0.0)) continue;
            double f = 0.0;
            for (size_t t = 0; t < T; ++t) f += coef[t] * X[t][j];
            residual += (d[j] - f) * (d[j] - f) / (d[j] * d[j]);
        }
        if (residual < best_residual) {
            best_residual = residual;
            best = coef;
        }
    }
    return best;
}

}  // namespace

RoundErrorTracker::RoundErrorTracker(int width, int height) {
    pixels_ = static_cast<size_t>(std::max(width, 0)) * static_cast<size_t>(std::max(height, 0));
    const size_t n = pixels_;
    // resize on empty buffers: zero pages, no writes (PixelBuffer).
    for (PixelBuffer<double>* v : {&prev_caustic_, &prev_rest_, &last_p_, &p_dd_}) v->resize(3 * n);
    // The caustic's squares: filled when the film tracks them.
    prev_caustic_sq_.resize(3 * n);
    round_sq_.resize(3 * n);
    for (PixelBuffer<double>* v : {&p_pairs_, &last_inv_m_, &m2_over_nx_, &film_mx_}) v->resize(n);
    prev_samples_.resize(n);
    rounds_seen_.resize(n);
}

void RoundErrorTracker::add_round(const Film& film, double photon_paths, bool continues_last,
                                  double radius_scale) {
    if (continues_last && stored_.empty()) return;  // nothing to continue
    const double N = continues_last ? last_photons_ : std::max(photon_paths, 1.0);
    const double x = continues_last ? last_x_
                     : std::isfinite(radius_scale) && radius_scale > 0.0 ? radius_scale * radius_scale
                                                                         : 1.0;
    if (!continues_last) {
        if (stored_.size() == static_cast<size_t>(kStoredRounds)) stored_.erase(stored_.begin());
        Stored s;
        s.photons = N;
        s.x = x;
        s.c.resize(3 * pixels_);
        s.m.resize(pixels_);
        stored_.push_back(std::move(s));
    }
    Stored& round = stored_.back();
    const PixelBuffer<uint32_t>& samples = film.sample_counts();
    const PixelBuffer<double>& caustic = film.sums(PathClass::Caustic);
    const PixelBuffer<double>& squares = film.caustic_squares();
    const bool squared = squares.size() == 3 * pixels_;
    double camera = 0.0, camera_count = 0.0, camera_samples = 0.0;
    for (size_t i = 0; i < pixels_; ++i) {
        const uint32_t m = samples[i] - prev_samples_[i];
        prev_samples_[i] = samples[i];
        if (m == 0) continue;
        const bool paired = !continues_last && rounds_seen_[i] > 0;
        const uint32_t before = round.m[i];
        round.m[i] += m;
        for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
            const double c = caustic[k], r = rest_sum(film, k);
            const double dc = (c - prev_caustic_[k]) / m;
            // A continued round's samples join the last round's mean.
            round.c[k] = static_cast<float>((round.c[k] * double(before) + dc * m) / round.m[i]);
            if (!continues_last) {
                const double dr = (r - prev_rest_[k]) / m;
                if (paired) p_dd_[k] += (dr - last_p_[k]) * (dr - last_p_[k]);
                last_p_[k] = dr;
            }
            prev_caustic_[k] = c;
            prev_rest_[k] = r;
            if (squared) {
                const double q = squares[k] - prev_caustic_sq_[k];
                prev_caustic_sq_[k] = squares[k];
                round_sq_[k] = continues_last ? round_sq_[k] + q : q;
                const uint32_t M = round.m[i];
                if (M >= 2) {
                    // The samples' variance within the round, relative to
                    // the image as the differences the shape is fitted to.
                    const double mean = round.c[k];
                    const double var = std::max(round_sq_[k] - M * mean * mean, 0.0) / (M - 1.0);
                    const double F = (c + r) / samples[i];
                    camera += var / (F * F + 0.01);
                    camera_count += 1.0;
                    camera_samples += M;
                }
            }
        }
        film_mx_[i] += m * x;
        // sum m_i^2 / (N_i x_i), the last round's m grown by a continued one.
        m2_over_nx_[i] += (double(round.m[i]) * round.m[i] - double(before) * before) / (N * x);
        if (continues_last) continue;
        if (paired) p_pairs_[i] += last_inv_m_[i] + 1.0 / m;
        last_inv_m_[i] = 1.0 / m;
        ++rounds_seen_[i];
    }
    // A continued round's measure replaces its round's: the same caches,
    // more samples.
    round.camera = camera_count > 0.0 ? camera / camera_count : 0.0;
    round.camera_samples = camera_count > 0.0 ? camera_samples / 3.0 : 0.0;
    if (!continues_last) {
        ++rounds_;
        last_photons_ = N;
        last_x_ = x;
    }
}

ErrorEstimate RoundErrorTracker::estimate(const Film& film) const {
    ErrorEstimate e;
    e.rounds = rounds_;
    if (rounds_ < 2 || stored_.size() < 2) return e;
    const PixelBuffer<uint32_t>& samples = film.sample_counts();
    const PixelBuffer<double>& caustic = film.sums(PathClass::Caustic);
    const size_t R = stored_.size();
    // Per pixel and channel, the image F and 1 / (F^2 + 0.01) (0 where no
    // sample fell), which the noise shape's sums weigh by (the per-pixel
    // sums further down weigh by the value the pixel tends to instead).
    std::vector<double> rel(3 * pixels_, 0.0), image(3 * pixels_, 0.0);
    for (size_t i = 0; i < pixels_; ++i) {
        const double S = samples[i];
        if (!(S > 0.0)) continue;
        for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
            const double F = (caustic[k] + rest_sum(film, k)) / S;
            image[k] = F;
            rel[k] = 1.0 / (F * F + 0.01);
        }
    }

    // The noise's shape: per pair of stored rounds the image's sum of
    // squared differences (relative, as the error), against 1 / (N x), the
    // mean 1/m of the pair's rounds and the drift's (x_{j+1} - x_j)^2.
    std::vector<double> d(R - 1, 0.0), u(R - 1, 0.0), v(R - 1, 0.0), g(R - 1, 0.0), inv_m(R, 0.0);
    for (size_t r = 0; r < R; ++r) {
        double sum = 0.0, count = 0.0;
        for (size_t i = 0; i < pixels_; ++i) {
            if (stored_[r].m[i] > 0) {
                sum += 1.0 / stored_[r].m[i];
                count += 1.0;
            }
        }
        inv_m[r] = count > 0.0 ? sum / count : 0.0;
    }
    for (size_t j = 0; j + 1 < R; ++j) {
        const Stored &p = stored_[j], &q = stored_[j + 1];
        double sum = 0.0, count = 0.0;
        for (size_t i = 0; i < pixels_; ++i) {
            const double S = samples[i];
            if (p.m[i] == 0 || q.m[i] == 0 || !(S > 0.0)) continue;
            for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
                const double dc = double(q.c[k]) - double(p.c[k]);
                sum += dc * dc * rel[k];
                count += 1.0;
            }
        }
        d[j] = count > 0.0 ? sum / count : 0.0;
        u[j] = 1.0 / (p.photons * p.x) + 1.0 / (q.photons * q.x);
        v[j] = inv_m[j] + inv_m[j + 1];
        g[j] = (q.x - p.x) * (q.x - p.x);
    }
    // The drift is largest between the first rounds, as their camera noise
    // is: without its term the drift passes for camera noise.
    // The three terms from 5 rounds (4 sums) on, with a degree of freedom
    // left; from fewer, A alone, with B measured (below). (From 4 rounds, two of the three
    // fitted to 3 sums took crystal-cabinet's photon noise for camera
    // noise, and the next round's photon share fell to its floor.)
    std::vector<std::vector<double>> terms = {u};
    const bool shape = R >= static_cast<size_t>(kShapeRounds);
    if (shape) {
        terms.push_back(v);
        terms.push_back(g);
    }
    // Before the shape can be fitted, B is the camera noise the rounds
    // measured within themselves (their caches fixed), and A is fitted to
    // what of the differences it leaves. (With photons alone, a caustic
    // seen through glass took its camera noise for photon noise: on
    // cornell-glass round 4 put 0.0026 on the photons where the fit at
    // round 5 found none, and the render shot 5.3 M photon paths where a
    // hand-set 1 M did better.) Rounds balanced by the
    // differences alone keep photons and samples nearly in proportion, so
    // the differences cannot tell the two apart this early; the
    // within-round measure can, though it ignores the gain of stratified
    // samples (an upper bound on the camera part).
    double measured_B = 0.0, measured_samples = 0.0;
    for (const Stored& st : stored_) {
        measured_B += st.camera * st.camera_samples;
        measured_samples += st.camera_samples;
    }
    measured_B = measured_samples > 0.0 ? measured_B / measured_samples : 0.0;
    std::vector<double> fitted_d = d;
    if (!shape && measured_B > 0.0) {
        for (size_t j = 0; j < fitted_d.size(); ++j) fitted_d[j] = std::max(d[j] - measured_B * v[j], 0.0);
    }
    const std::vector<double> coef = fit_nonnegative(fitted_d, terms);
    double A = coef[0], B = shape ? coef[1] : measured_B;
    if (!(A > 0.0) && !(B > 0.0)) A = 1.0;  // no differences at all: any shape
    {
        const Stored& last = stored_.back();
        const double un = A / (last.photons * last.x), um = B * inv_m[R - 1];
        e.camera_share = un + um > 0.0 ? um / (un + um) : 0.0;
    }

    // Per pixel and channel: the noise scale s (plain, and without the
    // fitted drift), split into the photons' part and the camera's, and
    // the bias; two sets of sums, the second used only when the bias is
    // significant over the image.
    struct Sums {
        double photon = 0.0, camera = 0.0, layer = 0.0;
    } noise[2];
    double count = 0.0, remainder = 0.0, bias = 0.0, layer_bias = 0.0;
    // The bias per tile of kTile x kTile pixels, for its standard error:
    // a density estimate's kernel spans a few pixels, so neighbouring
    // pixels' fits are not independent; tiles wider than the kernel are.
    constexpr int kTile = 8;
    const int width = film.width(), height = film.height();
    const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
    std::vector<double> tile_bias(static_cast<size_t>(tiles_x) * tiles_y, 0.0);
    std::vector<double> tile_pixels(tile_bias.size(), 0.0);
    // The variance of the image's remainder at k: from the rounds'
    // differences, or, where one sample stands out, its share of the mean
    // squared, (x_max - t) / S with t the mean of the others, if that is
    // more, and that share alone where it is more than half the pixel.
    // The differences are unbiased, but a lone bright sample (a small
    // light seen through glass) moves them by the size of the round it
    // fell in: on the tumbler, one hit among 71 samples in a round of 35
    // gave a ninth of its squared error, one among 282 in a round of 10
    // 23 times it. Where no sample stands out the share is a few standard
    // deviations over S, below the noise.
    const PixelBuffer<float>& rest_max = film.remainder_max();
    auto remainder_variance = [&](size_t k) {
        const size_t i = k / 3;
        const double S = samples[i];
        const double rounds = p_pairs_[i] > 0.0 ? p_dd_[k] / p_pairs_[i] / S : 0.0;
        if (rest_max.empty() || !(S >= 2.0)) return rounds;
        const double others = (rest_sum(film, k) - rest_max[k]) / (S - 1.0);
        const double share = (rest_max[k] - others) / S;
        // One sample more than half the pixel: its share is the error.
        if (share > 0.5 * image[k]) return share * share;
        return std::max(rounds, share * share);
    };
    // The square of the image at k without the remainder's largest sample
    // there ((sum - max) / (S - 1)): a lone rare bright path's pixel as it
    // would be without it (F^2 less F's variance is no better: one hit of
    // L among S samples over b keeps 2 L b / S of it, 100 times b^2 on the
    // tumbler's firefly).
    auto trimmed2 = [&](size_t k) {
        const size_t i = k / 3;
        const double S = samples[i];
        if (rest_max.empty() || !(S >= 2.0)) return image[k] * image[k];
        const double t = (caustic[k] + rest_sum(film, k) - rest_max[k]) / (S - 1.0);
        return t * t;
    };
    // The square of the mean of the image's 8 neighbours of k (those with
    // samples): where a pixel's own samples cannot tell the value it tends
    // to (one hit looks the same on a highlight many pixels wide as on a
    // lone firefly's dark background), its neighbours can.
    auto neighbours2 = [&](size_t k) {
        const size_t i = k / 3, ch = k % 3;
        const int x = static_cast<int>(i % static_cast<size_t>(width)), y = static_cast<int>(i / static_cast<size_t>(width));
        double sum = 0.0, n = 0.0;
        for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
                const int nx = x + dx, ny = y + dy;
                if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= width || ny >= height) continue;
                const size_t j = static_cast<size_t>(ny) * width + nx;
                if (samples[j] == 0) continue;
                sum += image[3 * j + ch];
                n += 1.0;
            }
        }
        const double mean = n > 0.0 ? sum / n : 0.0;
        return mean * mean;
    };
    std::vector<double> ur(R), xr(R);
    for (size_t i = 0; i < pixels_; ++i) {
        const double S = samples[i];
        if (rounds_seen_[i] < 2 || !(S > 0.0)) continue;
        // The stored rounds with samples here, their u and x, and the fit's sums.
        size_t n = 0;
        double pairs = 0.0, sw = 0.0, swx = 0.0, swxx = 0.0, dx2 = 0.0;
        size_t idx[kStoredRounds];
        for (size_t r = 0; r < R; ++r) {
            const Stored& st = stored_[r];
            if (st.m[i] == 0) continue;
            const double ui = A / (st.photons * st.x) + B / st.m[i];
            if (!(ui > 0.0)) continue;
            ur[n] = ui;
            xr[n] = st.x;
            idx[n] = r;
            sw += 1.0 / ui;
            swx += st.x / ui;
            swxx += st.x * st.x / ui;
            if (n > 0) {
                pairs += ur[n - 1] + ui;
                dx2 += (st.x - xr[n - 1]) * (st.x - xr[n - 1]);
            }
            ++n;
        }
        if (n < 2) continue;
        // The fit needs the noise's whole shape (5 stored rounds), 4 rounds
        // with samples here and x spread enough: D / (Sw Swxx) is
        // x's weighted variance over its mean square.
        const double D = sw * swxx - swx * swx;
        bool fit = R >= static_cast<size_t>(kShapeRounds) && n >= 4 && D > 1e-3 * sw * swxx;
        double pairs_fit = pairs;
        if (fit) {
            pairs_fit = pairs - dx2 * sw / D;
            if (!(pairs_fit > 0.1 * pairs)) fit = false;
        }
        const double x_image = film_mx_[i] / S;  // sum m_i x_i / sum m_i
        // The image's caustic variance per unit s: its photons' and its camera's.
        const double var_photon = A * m2_over_nx_[i] / (S * S), var_camera = B / S;
        double pixel_bias = 0.0, pixel_layer_bias = 0.0;
        for (size_t k = 3 * i; k < 3 * i + 3; ++k) {
            double dd = 0.0, ddx = 0.0, wc = 0.0, wxc = 0.0;
            // The same sums over the rounds of each half (alternate ones).
            double h_sw[2] = {0.0, 0.0}, h_swx[2] = {0.0, 0.0}, h_swxx[2] = {0.0, 0.0};
            double h_wc[2] = {0.0, 0.0}, h_wxc[2] = {0.0, 0.0};
            for (size_t t = 0; t < n; ++t) {
                const double c = stored_[idx[t]].c[k];
                wc += c / ur[t];
                wxc += xr[t] * c / ur[t];
                const size_t h = t % 2;
                h_sw[h] += 1.0 / ur[t];
                h_swx[h] += xr[t] / ur[t];
                h_swxx[h] += xr[t] * xr[t] / ur[t];
                h_wc[h] += c / ur[t];
                h_wxc[h] += xr[t] * c / ur[t];
                if (t > 0) {
                    const double dc = c - double(stored_[idx[t - 1]].c[k]);
                    dd += dc * dc;
                    ddx += dc * (xr[t] - xr[t - 1]);
                }
            }
            const double beta = fit ? (sw * wxc - swx * wc) / D : 0.0;
            const double s[2] = {dd / pairs,
                                 fit ? std::max(dd - 2.0 * beta * ddx + beta * beta * dx2, 0.0) / pairs_fit
                                     : dd / pairs};
            // Relative to the square of the value the image tends to, not
            // of its own: F^2 over-counts it by the variance (E F^2 = mu^2
            // + Var F), and a pixel a rare bright path fell in (a small
            // light seen through glass, one hit in its samples) has Var F
            // about F^2: weighed by 1 / (F^2 + 0.01) its error vanished
            // from the estimate while it dominated the image's.
            const double var_caustic = s[0] * (var_photon + var_camera);
            const double var_rest = remainder_variance(k);
            const double C = caustic[k] / S;
            // The value the pixel tends to: itself without its largest
            // sample, or its neighbours, whichever is more, but never more
            // than two standard deviations above its own value (a dark
            // pixel beside a bright one is not as bright as its
            // neighbours; a noisy one may be). (The smaller of F and the
            // neighbours, the plain cap, was below the mean where the
            // image is noisy: 1.6 times the error on cornell-glass.)
            const double F = image[k];
            const double cap = F + 2.0 * std::sqrt(var_caustic + var_rest);
            const double value2 = std::min(cap * cap, std::max(trimmed2(k), neighbours2(k)));
            const double pixel_rel = 1.0 / (value2 + 0.01);
            const double layer_rel = 1.0 / (std::max(C * C - var_caustic, 0.0) + 0.01);
            for (int j = 0; j < 2; ++j) {
                noise[j].photon += s[j] * var_photon * pixel_rel;
                noise[j].camera += s[j] * var_camera * pixel_rel;
                noise[j].layer += s[j] * (var_photon + var_camera) * layer_rel;
            }
            remainder += var_rest * pixel_rel;
            if (fit) {
                // beta^2 from the product of two independent halves' slopes
                // (alternate rounds), unbiased whatever the noise model:
                // beta^2 - Var beta relied on the model's variance, and
                // where that was low every tile's sum was high together
                // (ring-caustic's target rounds 5 to 7 counted a bias of
                // 1.5 times their measured error).
                double half_beta[2] = {0.0, 0.0};
                bool halves = true;
                for (int h = 0; h < 2; ++h) {
                    const double Dh = h_sw[h] * h_swxx[h] - h_swx[h] * h_swx[h];
                    if (!(Dh > 1e-3 * h_sw[h] * h_swxx[h])) {
                        halves = false;
                        break;
                    }
                    half_beta[h] = (h_sw[h] * h_wxc[h] - h_swx[h] * h_wc[h]) / Dh;
                }
                const double b2 = (halves ? half_beta[0] * half_beta[1] : beta * beta - s[1] * sw / D) *
                                  x_image * x_image;
                pixel_bias += b2 * pixel_rel;
                pixel_layer_bias += b2 * layer_rel;
            }
            count += 1.0;
        }
        const size_t tx = (i % static_cast<size_t>(width)) / kTile, ty = (i / static_cast<size_t>(width)) / kTile;
        tile_bias[ty * tiles_x + tx] += pixel_layer_bias;
        tile_pixels[ty * tiles_x + tx] += 1.0;
        bias += pixel_bias;
        layer_bias += pixel_layer_bias;
    }
    if (count > 0.0) {
        e.valid = true;
        // The bias's mean per pixel and its standard error over the tiles,
        // relative to the caustic layer's values (a bias is the caustic's:
        // weighed as the image's error is, a pixel where the remainder has
        // a lone hit would weigh its caustic's noisy fit by the dark value
        // under the hit); counted when it is at least kBiasSignificance
        // standard errors above 0, less those (per-pixel fits are noisy
        // and heavy-tailed, and an insignificant sum is no evidence of a
        // bias).
        double pixels = 0.0;
        for (const double p : tile_pixels) pixels += p;
        const double mean = layer_bias / pixels;
        double var = 0.0;
        for (size_t t = 0; t < tile_bias.size(); ++t) {
            const double dev = tile_bias[t] - tile_pixels[t] * mean;
            var += dev * dev;
        }
        const double se = std::sqrt(var) / pixels;
        const bool biased = mean - kBiasSignificance * se > 0.0;
        const double kept = biased ? (mean - kBiasSignificance * se) / mean : 0.0;  // the share of the sums kept
        // The image's sum weighs the pixels' fits otherwise than the test's
        // and may be below 0 where the layer's is above: no bias then.
        e.caustic_bias = biased ? kept * std::max(bias, 0.0) / count : 0.0;
        e.caustic_layer_bias = biased ? kept * std::max(layer_bias, 0.0) / count : 0.0;
        // With a bias the noise is the drift-free one, but never the two
        // together below the plain noise: just past the threshold little of
        // the bias is kept, and the estimate must not drop there.
        const Sums& plain = noise[0];
        const Sums& drift_free = noise[biased ? 1 : 0];
        const double plain_caustic = (plain.photon + plain.camera) / count;
        const double fitted = (drift_free.photon + drift_free.camera) / count + e.caustic_bias;
        const double scale = fitted < plain_caustic && fitted > 0.0 ? plain_caustic / fitted : 1.0;
        e.caustic_bias *= scale;
        e.caustic_camera = scale * drift_free.camera / count;
        e.caustic = scale * fitted;
        e.remainder = remainder / count;
        const double plain_layer = plain.layer / count;
        e.caustic_layer_relmse = std::max(plain_layer, drift_free.layer / count + e.caustic_layer_bias);
        e.relmse = e.caustic + e.remainder;
    }
    return e;
}

}  // namespace caustica
