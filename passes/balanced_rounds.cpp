#include "passes/balanced_rounds.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace caustica {

namespace {

constexpr double kMinRoundPhotons = 16384.0;
// A target error stops a render from this many independent rounds on
// (continued ones not counted): before, the estimate has neither the
// caustic noise's full shape, its drift term included, nor its bias
// (passes/round_error.h). An estimate below the target earlier asks for
// a small round: kSmallRound of the time so far (at least one pass and
// kMinRoundPhotons photons, at most the last round's photons and a pass),
// so that the rounds still needed move the error little.
constexpr int kMinRoundsToStop = RoundErrorTracker::kShapeRounds;
constexpr double kSmallRound = 0.05;
// A round towards a target error aims at kTargetAim times the target, not
// at the target: the small rounds after it end the render just below it,
// where a round aimed at the target itself ended it well below whenever
// the error fell faster than 1 / time (a share moved, an estimate high in
// the first rounds): cornell-glass, crystal-spot and the tumbler at 0.52
// to 0.67 of their targets.
constexpr double kTargetAim = 1.25;
// And before the estimate may stop the render (kMinRoundsToStop rounds), at
// most kEarlyTargetRound of the time so far: the first rounds' estimate is
// high where a highlight's hits are still lone (passes/round_error.h); on
// the tumbler, 2.1 times the error at round 3 (107 spp), and the doubling
// round it asked for ended at 0.59 times the target.
constexpr double kEarlyTargetRound = 0.5;

std::string percent(double f) { return std::to_string(static_cast<int>(std::lround(100.0 * f))) + " %"; }

// A round of the last round's photons and the passes that keep the share f,
// but no longer than `most` seconds (a round towards a target error).
RoundChoice fixed_photon_round(const BalanceInputs& in, double f, double left, double most,
                               RoundChoice c) {
    const double tp = std::max(in.last_pass_seconds, 1e-6);
    const double ts = std::max(in.last_photon_seconds, 1e-6);
    const double m = std::max(1.0, std::min(std::round((1.0 - f) / f * ts / tp), std::floor((most - ts) / tp)));
    const bool timed = in.time_limit > 0.0;
    c.photons = static_cast<uint64_t>(std::max(in.last_photons, 1.0));
    c.passes = static_cast<int>(m);
    c.kind = RoundChoice::NewRound;
    c.why = in.estimate.valid ? "photons' share " + percent(f) + " by the measured error"
                              : std::string("equal time until the error is measured");
    if (timed && left < 2.0 * (ts + m * tp)) {
        // The last round: its photons if they fit, then passes to the limit.
        c.passes = -1;
        if (ts + tp > left) {
            c.kind = RoundChoice::Continue;
            c.photons = 0;
            c.why = "the last round: no time for more photons, the last caches until the time limit";
        } else {
            c.why += ", the last round";
        }
    }
    return c;
}

}  // namespace

double balanced_photon_share(const ErrorEstimate& e, double photon_seconds, double gather_seconds,
                             double render_seconds, double alpha) {
    constexpr double kMin = 0.02, kMax = 0.95;
    if (!e.valid || !(photon_seconds > 0.0) || !(gather_seconds > 0.0)) return 0.5;
    // The caustic's camera noise falls with the samples, as the remainder does.
    const double bias = std::max(e.caustic_bias, 0.0), camera = std::max(e.caustic_camera, 0.0);
    const double noise = std::max(e.caustic - bias - camera, 0.0);
    const double samples_part = std::max(e.remainder, 0.0) + camera;
    const double a = std::sqrt(noise * photon_seconds);
    const double b = std::sqrt(samples_part * gather_seconds);
    if (!(bias > 0.0)) {
        if (!(a + b > 0.0)) return 0.5;
        return std::clamp(a / (a + b), kMin, kMax);
    }
    // E(f) is convex on (0, 1) (each term is): its minimum by golden-section
    // search over [kMin, kMax].
    const double T = std::max(render_seconds, photon_seconds + gather_seconds);
    const double q = 2.0 * (1.0 - std::clamp(alpha, 0.0, 1.0));
    const auto error = [&](double f) {
        const double tc = photon_seconds / (f * T);
        return noise * tc + bias * std::pow(tc, q) + samples_part * gather_seconds / ((1.0 - f) * T);
    };
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double lo = kMin, hi = kMax;
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    double e1 = error(x1), e2 = error(x2);
    for (int it = 0; it < 60; ++it) {
        if (e1 <= e2) {
            hi = x2;
            x2 = x1;
            e2 = e1;
            x1 = hi - g * (hi - lo);
            e1 = error(x1);
        } else {
            lo = x1;
            x1 = x2;
            e1 = e2;
            x2 = lo + g * (hi - lo);
            e2 = error(x2);
        }
    }
    return std::clamp(0.5 * (lo + hi), kMin, kMax);
}

RoundChoice next_balanced_round(const BalanceInputs& in) {
    RoundChoice c;
    if (in.target_error > 0.0 && in.estimate.valid && in.estimate.rounds >= kMinRoundsToStop) {
        const double e = in.target_caustic_layer ? in.estimate.caustic_layer_relmse : in.estimate.relmse;
        if (e <= in.target_error) {
            c.why = "the error estimate reached the target";
            return c;
        }
    }
    const bool timed = in.time_limit > 0.0;
    const double tp = std::max(in.last_pass_seconds, 1e-6);
    const double ts = std::max(in.last_photon_seconds, 1e-6);
    const double left = timed ? in.time_limit - in.elapsed : std::numeric_limits<double>::infinity();
    const double fewest = std::max(kMinRoundPhotons, in.min_photons);
    if (timed && left < 0.5 * tp) {
        c.why = "the time limit";
        return c;
    }
    // The round's time: as long as the render so far (the estimate is
    // renewed as often as the time doubles), or, when the one after it
    // would not fit, all the time left.
    double round_seconds = std::max(in.elapsed, ts + tp);
    if (in.target_error > 0.0 && in.estimate.valid) {
        // The error falls about as 1 / time: no longer than kTargetAim
        // times the target needs.
        const double e = in.target_caustic_layer ? in.estimate.caustic_layer_relmse : in.estimate.relmse;
        const double needed = in.elapsed * (e / (kTargetAim * in.target_error) - 1.0);
        const double smallest = std::min(
            ts + tp, std::max(kSmallRound * in.elapsed,
                              tp + fewest * ts / std::max(in.last_photons, 1.0)));
        round_seconds = std::min(round_seconds, std::max(needed, smallest));
        if (in.estimate.rounds < kMinRoundsToStop) {
            round_seconds = std::min(round_seconds, std::max(kEarlyTargetRound * in.elapsed, smallest));
        }
    }
    const bool last = timed && left < 2.0 * round_seconds;
    if (last) round_seconds = left;
    if (!(in.last_photons > 0.0)) {
        // Nothing shot (the path tracer finds every caustic): sample passes only.
        c.kind = RoundChoice::NewRound;
        c.passes = last ? -1 : static_cast<int>(std::max(1.0, std::floor(round_seconds / tp)));
        c.why = "no photons: sample passes only";
        return c;
    }
    double f = balanced_photon_share(in.estimate, in.photon_seconds, in.gather_seconds,
                                     timed ? in.time_limit : in.elapsed + round_seconds, in.alpha);
    if (in.last_share > 0.0) {
        // One round's estimate moves the share at most halfway to either
        // end: a noisy estimate (a few sums fit its shape) must not starve
        // a part for a whole round, which is as long as the render so far.
        f = std::clamp(f, 0.5 * in.last_share, 1.0 - 0.5 * (1.0 - in.last_share));
    }
    c.photon_share = in.estimate.valid ? f : 0.0;
    if (in.fixed_photons) {
        // Towards a target the round's time is kept, the share bent (the
        // photons are fixed): a share's passes alone ran the gem's round 4,
        // due to be 5 % of the render, to 44 s and 0.55 times the target.
        const double most = in.target_error > 0.0 && in.estimate.valid ? round_seconds
                                                                     : std::numeric_limits<double>::infinity();
        return fixed_photon_round(in, f, left, most, c);
    }
    const double seconds_per_photon = ts / std::max(in.last_photons, 1.0);
    double photons = std::max(fewest, f * round_seconds / seconds_per_photon);
    if (in.max_photons > 0.0) photons = std::min(photons, in.max_photons);
    const double photon_seconds = photons * seconds_per_photon;
    if (last && photon_seconds + tp > left) {
        c.kind = RoundChoice::Continue;
        c.passes = -1;
        c.why = "the last round: no time for more photons, the last caches until the time limit";
        return c;
    }
    c.kind = RoundChoice::NewRound;
    c.photons = static_cast<uint64_t>(photons);
    c.passes = last ? -1 : static_cast<int>(std::max(1.0, std::round((1.0 - f) * round_seconds / tp)));
    c.why = (in.estimate.valid ? "photons' share " + percent(f) + " by the measured error"
                               : std::string("equal time until the error is measured")) +
            (last ? ", the last round" : "");
    return c;
}

}  // namespace caustica
