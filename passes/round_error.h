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
// image's noise, split into its caustic and remainder parts. The bias of
// the density estimate (the radius, which shrinks from round to round) is
// not in it: it is small next to the noise at the radii the planner picks
// (docs/planner.md says how that was checked).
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
    double caustic = 0.0;    // the caustic's part of relmse
    double remainder = 0.0;  // the path-traced remainder's part of relmse
    // Of the caustic layer alone, relative to its own values (C^2 + 0.01).
    double caustic_layer_relmse = 0.0;
};

class RoundErrorTracker {
public:
    RoundErrorTracker(int width, int height);

    // After a round's sample passes: `film` holds every round so far; the
    // round traced `photon_paths` (> 0). `continues_last`: the round used
    // the last round's caches.
    void add_round(const Film& film, double photon_paths, bool continues_last);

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
};

}  // namespace caustica
