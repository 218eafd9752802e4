// The error of a render in rounds, estimated while it runs from the rounds
// themselves (docs/planner.md, "Balanced rounds").
//
// Round i traces N_i fresh photon paths, builds its own caches and renders
// m_i camera samples per pixel with them (passes/render_job.h). Per pixel
// and channel its image splits into the caustic C_i (the caustic class)
// and the remainder P_i (emission, direct and indirect, path traced). The
// rounds are independent.
//
// The caustic's noise has two sources: the photons (the density estimate
// of N_i paths, whose kernel at r_i = s_i r_1 holds about N_i x_i of them,
// x_i = s_i^2) and the camera paths that look the caches up (a caustic
// seen through glass or after a diffuse bounce is sampled by them). So
//
//   Var C_i = s u_i,   u_i = A / (N_i x_i) + B / m_i,
//
// with s per pixel and channel and the shape (A, B) one for the image.
// Successive rounds differ by E (C_{i+1} - C_i)^2 = s (u_i + u_{i+1}) (and a
// drift, below), so the image's sums of those squared differences, one per
// pair of rounds, fit A and B (>= 0, by least squares relative to each
// sum, with a third term G (x_{i+1} - x_i)^2, the drift below, which is
// largest between the first rounds as their camera noise is; the three
// from 4 pairs on, keeping a degree of freedom). Before that B is
// measured within the rounds: a round's caches are fixed, so its samples'
// spread about their mean is camera noise alone (the film keeps the
// caustic's sum of squares), B the mean of sigma^2 / (F^2 + 0.01) over
// pixels, channels and rounds, and A is fitted to what of the sums B
// leaves (the first rounds keep photons and samples nearly in
// proportion, and their differences alone cannot tell the two apart);
// then per pixel and channel
// s = sum (C_{i+1} - C_i)^2 / sum (u_i + u_{i+1}). The film averages the
// rounds by their samples, so the image's caustic sum m_i C_i / sum m_i has
// the variance s (A sum m_i^2 / (N_i x_i) + B sum m_i) / (sum m_i)^2: a
// photons' part and a camera part, which falls with the samples. The
// remainder's is c / sum m_i with c from its successive differences,
// E (P_{i+1} - P_i)^2 = c (1/m_i + 1/m_{i+1}), or, where one sample
// stands out, the square of its share of the pixel's mean if that is more
// (the film keeps each pixel's largest remainder sample). Relative to the
// square of the value mu the image F tends to, plus 0.01 as in
// relative_squared_error, and averaged over pixels and channels they give
// the relative MSE of the image's noise, split into its caustic and
// remainder parts. mu is the pixel without its largest sample or the mean
// of its 8 neighbours, whichever is more, but at most F plus two standard
// deviations. Relative to F itself, a pixel where one rare bright path
// fell (a small light seen through glass: one hit of 700 among 71
// samples over 0.14) counted about 1 where its error against the
// converged image was F^2 / 0.03, and the tumbler's estimate was a fifth
// of its error. One hit among few samples on a highlight looks the same
// as a firefly until its neighbours have theirs: the first rounds'
// estimate is high there.
//
// The density estimate's bias. Round i's radius is r_i = s_i r_1 (s_i from
// the progressive radius reduction), and where the caustic is smooth a
// kernel estimate's bias is about proportional to r^2 (Hachisuka, Jarosz
// and Jensen 2010: the Laplacian of the density times r^2), so that per
// pixel and channel
//
//   E C_i = L + beta x_i,   x_i = s_i^2.
//
// beta is fitted over the (last kStoredRounds) independent rounds by least
// squares weighted by 1 / u_i, of variance Var beta = s Sw / D (Sw = sum
// 1/u_i, D = Sw sum x_i^2 / u_i - (sum x_i / u_i)^2), and the image has
// the bias beta sum(m_i x_i) / sum m_i. beta^2 is estimated by the product
// of the slopes fitted to the two halves of the rounds (alternate ones),
// independent, so unbiased whatever the noise model (beta^2 - Var beta,
// the fallback where a half's x spread too little, takes Var beta from
// the model: with noise the model lacks, a round part that does not fall
// with its photons, it found a bias in every pixel together). With the fit, s comes from the successive
// differences less the fitted drift, sum (d_j - beta dx_j)^2, whose
// expectation is s (sum (u_j + u_{j+1}) - sum dx_j^2 Sw / D). The bias is
// counted only when its mean over the pixels (relative to the caustic
// layer's values) is more than three standard
// errors above 0 (the error over 8 x 8 pixel tiles, wider than a kernel,
// so that neighbouring pixels' correlated fits are not counted as
// independent), and then less those three: per-pixel fits are noisy and
// heavy-tailed, and an insignificant sum is no evidence of a bias. (Two
// were passed by chance in one of the rounds 5 to 9 of ring-caustic's
// target-error render, whose next round, sized by the false bias, ended
// at 0.56 times the target; the test runs every round.) The
// noise is then the drift-free one, the two never below the plain noise.
// It needs the noise's whole shape (5 rounds): fitted with photons alone,
// a bias from 3 rounds came out 5 times the whole error on cornell-glass
// (whose caustic has camera noise), one from 4 rounds 1.2 times it on
// crystal-cabinet; with the shape fitted both were 0. With x
// spread too little (weighted variance below 1e-3 of its mean square)
// there is no fit.
//
// A round that continues the last one with its caches (more samples, no
// new photons) is not independent of it: its samples join the last
// round's (its C and its m), not the rounds the differences are taken of.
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
    // The camera's part of caustic: the noise of the camera paths' lookups,
    // which falls with the samples, not with the photons.
    double caustic_camera = 0.0;
    double remainder = 0.0;  // the path-traced remainder's part of relmse
    // Of the caustic layer alone, relative to its own values (C^2 less its
    // estimated variance, + 0.01).
    double caustic_layer_relmse = 0.0;
    double caustic_layer_bias = 0.0;  // the bias's part of caustic_layer_relmse
    // The caustic noise's shape u_i = A / N_i + B / m_i, as the share of the
    // last round's variance that is camera noise: B / m / (A / N + B / m).
    double camera_share = 0.0;
};

class RoundErrorTracker {
public:
    // The independent rounds whose caustic images are kept for the fits.
    static constexpr int kStoredRounds = 8;
    // The rounds from which the noise's whole shape (camera and drift
    // terms) and the bias are fitted; before, the camera term is measured
    // within the rounds and the photons' fitted to the rest.
    static constexpr int kShapeRounds = 5;
    static_assert(kShapeRounds <= kStoredRounds);
    // The standard errors above 0 a bias must be to count (less those).
    static constexpr double kBiasSignificance = 3.0;

    RoundErrorTracker(int width, int height);

    // After a round's sample passes: `film` holds every round so far; the
    // round traced `photon_paths` (> 0) and estimated the caustic at
    // `radius_scale` times the first round's radius. `continues_last`: the
    // round used the last round's caches.
    void add_round(const Film& film, double photon_paths, bool continues_last, double radius_scale = 1.0);

    int rounds() const { return rounds_; }
    ErrorEstimate estimate(const Film& film) const;

private:
    struct Stored {
        double photons = 0.0, x = 1.0;
        // The caustic's camera noise measured within the round (its caches
        // fixed): the mean over pixels and channels of the samples'
        // variance relative to the image, sigma^2 / (F^2 + 0.01), and the
        // samples it is from (0: none, no pixel had two).
        double camera = 0.0, camera_samples = 0.0;
        PixelBuffer<float> c;       // per pixel and channel: the round's caustic
        PixelBuffer<uint32_t> m;    // per pixel: its samples
    };
    size_t pixels_ = 0;
    int rounds_ = 0;
    double last_photons_ = 0.0, last_x_ = 1.0;
    std::vector<Stored> stored_;  // the last kStoredRounds independent rounds, oldest first
    // Per pixel: the film's sums when the last round ended (caustic,
    // remainder; RGB) and its samples.
    PixelBuffer<double> prev_caustic_, prev_rest_, prev_caustic_sq_;
    // Per pixel and channel, the last independent round's caustic sum of
    // squares (a continued round's joined), for its camera noise.
    PixelBuffer<double> round_sq_;
    PixelBuffer<uint32_t> prev_samples_;
    // Per pixel, over every round: sum m_i^2 / (N_i x_i), sum m_i x_i.
    PixelBuffer<double> m2_over_nx_, film_mx_;
    // The remainder: per pixel and channel the last independent round's P
    // and sum (P_{i+1} - P_i)^2; per pixel sum (1/m_i + 1/m_{i+1}), 1/m of
    // the last round with samples there, the rounds with samples there.
    PixelBuffer<double> last_p_, p_dd_, p_pairs_, last_inv_m_;
    PixelBuffer<uint32_t> rounds_seen_;
};

}  // namespace caustica
