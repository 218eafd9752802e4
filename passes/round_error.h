// The error of a render in rounds, estimated while it runs from the rounds
// themselves (docs/planner.md, "Balanced rounds").
//
// Round i traces N_i fresh photon paths, builds its own caches and renders
// m_i camera samples per pixel with them (passes/render_job.h). Per pixel
// and channel its image splits into the caustic C_i (the caustic class)
// and the remainder P_i (emission, direct and indirect, path traced). The
// rounds are independent, and their variances are modelled as
//
//   Var C_i = a / N_i   (photon noise; the camera noise of the caustic's
//                        lookups is counted in it)
//   Var P_i = c / m_i   (camera noise)
//
// with a and c per pixel and channel. Successive rounds differ by
//
//   E (C_{i+1} - C_i)^2 = a (1/N_i + 1/N_{i+1}) + (drift)^2,
//   E (P_{i+1} - P_i)^2 = c (1/m_i + 1/m_{i+1}),
//
// so sum (C_{i+1} - C_i)^2 / sum (1/N_i + 1/N_{i+1}) estimates a from
// n >= 2 rounds (and likewise c). Successive differences rather than the
// spread about the mean: the rounds' radii shrink (progressive), so their
// caustics' means drift slowly, and the drift between neighbours is a small
// part of their difference where the drift over all rounds is not. The
// film averages the rounds by their samples, so the image's caustic is
// sum m_i C_i / sum m_i and the remainder sum m_i P_i / sum m_i, of
// variances
//
//   Var C = a sum(m_i^2 / N_i) / (sum m_i)^2,   Var P = c / sum m_i.
//
// Relative to the image F (F^2 + 0.01, as relative_squared_error) and
// averaged over pixels and channels they give the relative MSE of the
// image's noise, split into its caustic and remainder parts.
//
// The density estimate's bias. Round i's radius is r_i = s_i r_1 (s_i from
// the progressive radius reduction), and where the caustic is smooth a
// kernel estimate's bias is about proportional to r^2 (Hachisuka, Jarosz
// and Jensen 2010: the Laplacian of the density times r^2), so that per
// pixel and channel
//
//   E C_i = L + beta x_i,   x_i = s_i^2.
//
// beta is fitted over the independent rounds by least squares weighted by
// their 1 / Var C_i = N_i / a, of variance Var beta = a Sw / D (Sw = sum
// N_i, D = Sw sum N_i x_i^2 - (sum N_i x_i)^2); beta^2 - Var beta is an
// unbiased estimate of beta^2, and the image, which averages the rounds by
// their samples, has the bias beta sum(m_i x_i) / sum m_i. Summed over the
// pixels like the noise (and never below 0 in all), it is the caustic's
// bias part. With two rounds it is 0 (the fit has no degree of freedom
// left to tell a drift from noise), and so it is when the radius does not
// change between rounds. With the fit, the photon noise a is estimated
// from the successive differences less the fitted drift,
// sum (C_{i+1} - C_i - beta (x_{i+1} - x_i))^2, whose expectation is
// a (sum (1/N_i + 1/N_{i+1}) - sum (x_{i+1} - x_i)^2 Sw / D) (the fitted
// beta takes up the noise along x), so that a strong bias does not pass
// for noise.
//
// A round that continues the last one with its caches (more samples, no
// new photons) is not independent of it: it adds to the last round's m,
// not to the rounds the variances are estimated from.
#pragma once

#include <cstdint>
#include <vector>

#include "passes/film.h"

namespace caustica {

struct ErrorEstimate {
    bool valid = false;      // at least two independent rounds
    int rounds = 0;          // independent rounds counted
    double relmse = 0.0;     // of the combined image: caustic + remainder
    double caustic = 0.0;    // the caustic's part of relmse: its noise and its bias
    double caustic_bias = 0.0;  // the bias's part of caustic
    double remainder = 0.0;  // the path-traced remainder's part of relmse
    // Of the caustic layer alone, relative to its own values (C^2 + 0.01).
    double caustic_layer_relmse = 0.0;
    double caustic_layer_bias = 0.0;  // the bias's part of caustic_layer_relmse
};

class RoundErrorTracker {
public:
    RoundErrorTracker(int width, int height);

    // After a round's sample passes: `film` holds every round so far; the
    // round traced `photon_paths` (> 0) and estimated the caustic at
    // `radius_scale` times the first round's radius. `continues_last`: the
    // round used the last round's caches.
    void add_round(const Film& film, double photon_paths, bool continues_last, double radius_scale = 1.0);

    int rounds() const { return rounds_; }
    ErrorEstimate estimate(const Film& film) const;

private:
    int rounds_ = 0;
    double last_photons_ = 0.0;
    // Per pixel: the film's sums when the last round ended (caustic,
    // remainder; RGB) and its samples.
    std::vector<double> prev_caustic_, prev_rest_;
    std::vector<uint32_t> prev_samples_;
    // Per pixel and channel: the last independent round's C and P, and
    // the sums of squared differences of successive rounds.
    std::vector<double> last_c_, last_p_, c_dd_, p_dd_;
    // Per pixel: sum (1/N_i + 1/N_{i+1}) and sum (1/m_i + 1/m_{i+1}) over
    // the successive pairs, 1/N and 1/m of the last independent round with
    // samples there, the rounds with samples there; sum m_i^2 / N_i over
    // every round (a continuing one added to the last) and m of the last.
    std::vector<double> c_pairs_, p_pairs_, last_inv_n_, last_inv_m_, weight_m2_over_n_;
    std::vector<uint32_t> rounds_seen_, last_m_;
    // The bias's fit. Per pixel: sum N_i, sum N_i x_i, sum N_i x_i^2 over
    // the independent rounds with samples there, and sum m_i x_i over every
    // round; per pixel and channel: sum N_i C_i and sum N_i x_i C_i.
    // And for the photon noise a without the drift beta (x_{i+1} - x_i)
    // that successive differences hold: per pixel sum (x_{i+1} - x_i)^2
    // and the last independent round's x there, per pixel and channel
    // sum (C_{i+1} - C_i)(x_{i+1} - x_i).
    double last_x_ = 1.0, weight_unit_ = 1.0;
    std::vector<double> fit_w_, fit_wx_, fit_wxx_, film_mx_, fit_wc_, fit_wxc_, dx2_, last_x_pix_, c_dx_;
};

}  // namespace caustica
