// Balanced rounds: photons against camera samples, by the measured error
// (docs/planner.md, "Balanced rounds", derives the rule).
//
// A render the planner gives rounds (shoot.photons = "auto" under a time
// limit or a target error) runs as progressive rounds: each round a fresh
// shooting pass and caches, then sample passes (passes/render_job.h). After
// every round the error of the image is estimated from the rounds
// (passes/round_error.h), split into the caustic's part E_c, which falls
// with the time T_c spent on photons (shooting and cache builds), and the
// remainder's E_p, which falls with the time T_p spent on camera samples.
// With E_c T_c and E_p T_p constant, the whole error E_c + E_p of a render
// of T = T_c + T_p seconds is least at the photons' share
//
//   f = sqrt(E_c T_c) / (sqrt(E_c T_c) + sqrt(E_p T_p)),
//
// and each next round spends that share of its time on photons and the
// rest on sample passes (with fixed_photons, the photon map's: the same
// photons every round, and m = (1 - f) / f x their seconds / a pass's). A round lasts as long as the render so far (so
// the rounds double and the estimate is renewed as the time doubles), the
// last one all the time left. The photons and the passes of a round keep
// the ratio f sets, so that the film, which averages the rounds' caustics
// by their samples, weighs them about as their photons would.
#pragma once

#include <cstdint>
#include <string>

#include "passes/round_error.h"

namespace caustica {

// What the render has measured when it asks for the next round.
struct BalanceInputs {
    double time_limit = 0.0;          // seconds from the render's start; 0: none
    double elapsed = 0.0;             // seconds since the render's start
    double target_error = 0.0;        // > 0: stop when the estimate reaches it
    bool target_caustic_layer = false;  // the target is the caustic layer's relMSE
    ErrorEstimate estimate;
    int rounds = 0;                   // rounds done
    double photon_seconds = 0.0;      // T_c: shooting passes and cache builds, summed
    double gather_seconds = 0.0;      // T_p: sample passes, summed
    double last_photon_seconds = 0.0; // the last round's shooting and caches
    double last_photons = 0.0;        // the last round's photon paths (traced); 0: none shot
    double last_pass_seconds = 0.0;   // the last sample pass
    double max_photons = 0.0;         // a round's photon paths at most (memory)
    double min_photons = 0.0;         // a round's photon paths at least (0: kMinRoundPhotons)
    // Every round the last one's photon paths (the photon map: its lookups
    // at the progressive radius gather more photons as a round holds more,
    // so that a pass's time would grow with them): only the passes follow f.
    bool fixed_photons = false;
    double alpha = 2.0 / 3.0;         // caustic.alpha: how fast the bias falls
    double last_share = 0.0;          // the share the last round aimed at (0: none)
};

struct RoundChoice {
    enum Kind { Stop, NewRound, Continue } kind = Stop;
    uint64_t photons = 0;  // NewRound: the round's photon paths
    int passes = 0;        // sample passes, or -1: until the deadline
    double photon_share = 0.0;  // f, the share the choice aims at (0: no estimate yet)
    std::string why;
};

// The round after the first (which the plan sizes).
RoundChoice next_balanced_round(const BalanceInputs& in);

// f from the estimate's parts and the times spent (0.5 when either part
// has no measurement); clamped to [0.02, 0.95], so that neither part is
// starved on a noisy estimate. The caustic's camera noise
// (e.caustic_camera) falls with the samples and counts with the remainder.
// The caustic's bias (e.caustic_bias) falls
// slower than its noise, as T_c^-q with q = 2 (1 - alpha) (the radius's
// r^2 ~ (photons traced)^(alpha - 1)): with a bias, f minimises
//
//   E(f) = E_n T_c / (f T) + E_b (T_c / (f T))^q + E_p T_p / ((1 - f) T)
//
// for a render of `render_seconds` T (the closed form above when E_b = 0).
double balanced_photon_share(const ErrorEstimate& e, double photon_seconds, double gather_seconds,
                             double render_seconds = 0.0, double alpha = 2.0 / 3.0);

}  // namespace caustica
