// Balanced rounds (passes/balanced_rounds.h) and the error estimate they
// steer by (passes/round_error.h): the estimate against the squared error
// of synthetic rounds of known variance, the share rule against the optimum
// it is derived from, the next round's size, and whole renders that stop at
// a target error and give a dominant caustic more photon time than a faint
// one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "passes/balanced_rounds.h"
#include "passes/render_job.h"
#include "passes/round_error.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

// Synthetic rounds into a film: per pixel and channel a caustic mu_c plus
// one N(0, a / N_i) offset per round (photon noise, shared by the round's
// samples) and a remainder mu_p plus N(0, c) per sample (camera noise).
struct SyntheticRounds {
    static constexpr int kSize = 64;
    static constexpr double kMuCaustic = 0.6, kMuRest = 0.4;
    double a = 0.4e-3 * 1e5, c = 0.02;  // photon and camera variances' scales
    Film film{kSize, kSize};
    RoundErrorTracker tracker{kSize, kSize};
    std::mt19937_64 rng{7};
    double sum_m2_over_n = 0.0, sum_m = 0.0;  // for the analytic variance
    double last_n = 0.0, last_m = 0.0;

    // A lone bright sample of value `firefly` (every channel, in the
    // remainder) in the first pass of round `firefly_round` (0 first) at
    // each of these pixels: a rare path, a small light seen through glass,
    // whose mean is negligible.
    double firefly = 0.0;
    int firefly_round = -1;
    std::vector<size_t> firefly_pixels;
    int rounds_done = 0;

    SyntheticRounds() {
        film.track_remainder_max();
        film.track_caustic_squares();
    }

    double camera = 0.0;  // the caustic's camera noise: variance per sample
    // A photon noise of the round that does not fall with its photons (a
    // kernel of k nearest photons holds k whatever the round's count):
    // variance per round, outside the estimate's model.
    double round_variance = 0.0;
    double beta = 0.0;  // the caustic's bias per unit of x = (r_i / r_1)^2
    double sum_mx = 0.0;

    // xr: the round's (r_i / r_1)^2; its caustic's mean is mu_c + beta xr.
    void round(double photons, int passes, bool continues = false, double xr = 1.0) {
        std::normal_distribution<double> g(0.0, 1.0);
        const double n = continues ? last_n : photons;
        std::vector<double> offset(3 * kSize * kSize);
        // A kernel at r_i = sqrt(x) r_1 holds about n x photons.
        for (double& o : offset) o = std::sqrt(a / (n * xr) + round_variance) * g(rng);
        if (continues) {
            // The same photons: the last round's offsets. Keep them.
            offset = last_offset;
        }
        for (int s = 0; s < passes; ++s) {
            for (int y = 0; y < kSize; ++y) {
                for (int x = 0; x < kSize; ++x) {
                    PathContributions pc;
                    const size_t k = 3 * (static_cast<size_t>(y) * kSize + x);
                    Color caustic, rest;
                    for (int ch = 0; ch < 3; ++ch) {
                        caustic[ch] = static_cast<float>(kMuCaustic + beta * xr + offset[k + ch] +
                                                         std::sqrt(camera) * g(rng));
                        rest[ch] = static_cast<float>(kMuRest + std::sqrt(c) * g(rng));
                    }
                    if (rounds_done == firefly_round && s == 0 &&
                        std::find(firefly_pixels.begin(), firefly_pixels.end(), k / 3) != firefly_pixels.end()) {
                        rest += Color(static_cast<float>(firefly));
                    }
                    pc.add(PathClass::Caustic, caustic);
                    pc.add(PathClass::Direct, rest);
                    film.add_sample(x, y, pc);
                }
            }
        }
        tracker.add_round(film, photons, continues, std::sqrt(xr));
        sum_mx += passes * xr;
        if (continues) {
            sum_m2_over_n += ((last_m + passes) * (last_m + passes) - last_m * last_m) / (n * xr);
            last_m += passes;
        } else {
            sum_m2_over_n += double(passes) * passes / (n * xr);
            last_m = passes;
            last_n = n;
        }
        sum_m += passes;
        last_offset = offset;
        ++rounds_done;
    }

    // The analytic parts of the relative MSE, and the squared error the
    // film's combined image actually has against mu.
    double caustic_part() const {
        return (a * sum_m2_over_n + camera * sum_m) / (sum_m * sum_m) / denominator();
    }
    double rest_part() const { return c / sum_m / denominator(); }
    // The bias's part, relative to the image as the estimate is (it has
    // no reference): (mu + b)^2 + 0.01, 2.5 % above mu^2 + 0.01 here.
    double bias_part() const {
        const double b = beta * sum_mx / sum_m;
        const double mu = kMuCaustic + kMuRest + b;
        return b * b / (mu * mu + 0.01);
    }
    static double denominator() {
        const double mu = kMuCaustic + kMuRest;
        return mu * mu + 0.01;
    }
    double measured() const {
        const ImageLayer img = film.combined_layer();
        double sum = 0.0;
        for (const float v : img.rgb) sum += relative_squared_error(v - (kMuCaustic + kMuRest), kMuCaustic + kMuRest);
        return sum / static_cast<double>(img.rgb.size());
    }

    std::vector<double> last_offset;
};

// Fireflies: one bright sample (200, against a pixel value of 1) in 4
// pixels of 4096, in the third of 8 rounds of 3 passes. Their squared error
// (200 / 24)^2 / 1.01 per channel is 94 % of the image's. The estimate
// weighs each pixel's variance by 1 / (mu^2 + 0.01), mu from the pixel
// without its largest sample or from its neighbours: it finds them. (By
// 1 / (F^2 + 0.01), F = 9.3 with the firefly, it counted them as 1 / 87 of
// their error and the whole estimate was 3 % of the measured error.) The
// firefly part is nearly exact (the pixel's variance from its 24 samples'
// squares is (200 / 24)^2 (1 - 1/24) plus the background's); the rest is
// the background's noise, estimated within a few per cent (above): 10 %.
TEST(RoundError, ALoneBrightSampleCountsAgainstThePixelWithoutIt) {
    SyntheticRounds s;
    s.firefly = 200.0;
    s.firefly_round = 2;
    s.firefly_pixels = {130, 1500, 2222, 4000};
    for (int i = 0; i < 8; ++i) s.round(2e5, 3);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    const double measured = s.measured();
    const double fireflies = 4.0 * 3.0 * (200.0 / 24.0) * (200.0 / 24.0) / 1.01 / (3.0 * 64 * 64);
    ASSERT_GT(fireflies, 0.9 * measured);
    EXPECT_NEAR(e.relmse, measured, 0.10 * measured);
}

TEST(RoundError, NoEstimateBeforeTwoRounds) {
    SyntheticRounds s;
    s.round(1e5, 2);
    EXPECT_FALSE(s.tracker.estimate(s.film).valid);
    s.round(1e5, 2);
    EXPECT_TRUE(s.tracker.estimate(s.film).valid);
}

// 12 rounds of unequal photons and passes over 64 x 64 pixels: the
// estimate's parts match the analytic variances, and their sum the squared
// error the image has. The caustic's estimate averages 12288 values with
// 7 degrees of freedom each (the differences of the last 8 rounds, which
// the tracker keeps), the remainder's 11: relative spreads of about
// sqrt(2 / 7 / 12288) = 0.5 % and 0.4 %; the noise's shape is fitted from
// 7 sums of 12288 values each (their spread about 1 %); the measured
// error's own spread is sqrt(2 / 12288) = 1.3 %, and 1/(F^2 + 0.01)
// against 1/(mu^2 + 0.01) adds a bias of about 3 var / mu^2 < 1 %: 6 %
// holds them with room.
TEST(RoundError, TheEstimateMatchesTheVarianceOfUnequalRounds) {
    SyntheticRounds s;
    const double photons[] = {1e5, 1e5, 2e5, 2e5, 4e5, 4e5, 4e5, 8e5, 8e5, 8e5, 8e5, 8e5};
    const int passes[] = {2, 3, 1, 4, 2, 2, 6, 1, 3, 2, 5, 1};
    for (int i = 0; i < 12; ++i) s.round(photons[i], passes[i]);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    EXPECT_EQ(e.rounds, 12);
    EXPECT_NEAR(e.caustic, s.caustic_part(), 0.06 * s.caustic_part());
    EXPECT_NEAR(e.remainder, s.rest_part(), 0.06 * s.rest_part());
    const double measured = s.measured();
    EXPECT_NEAR(e.relmse, measured, 0.06 * measured);
}

// A round that continues the last one with its caches adds samples, not
// photons: the caustic's variance falls less than the remainder's, and the
// estimate follows.
TEST(RoundError, AContinuedRoundAddsSamplesNotPhotons) {
    SyntheticRounds s;
    for (int i = 0; i < 10; ++i) s.round(2e5, 2);
    s.round(2e5, 20, true);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    EXPECT_EQ(e.rounds, 10);
    EXPECT_NEAR(e.caustic, s.caustic_part(), 0.08 * s.caustic_part());
    EXPECT_NEAR(e.remainder, s.rest_part(), 0.08 * s.rest_part());
}

// Rounds as balanced renders have them: photons doubling, the radius
// shrinking as progressive photon mapping's (alpha = 2/3) at each round's
// place in the photons traced, x_i = (r_i / r_1)^2 from 1 down to 0.28.
struct ShrinkingRounds {
    static constexpr int kRounds = 8;
    double photons[kRounds], x[kRounds];
    int passes[kRounds] = {2, 2, 4, 8, 16, 32, 64, 128};
    ShrinkingRounds() {
        double before = 0.0;
        for (int i = 0; i < kRounds; ++i) {
            photons[i] = 1e5 * std::pow(2.0, std::max(i - 1, 0));
            const double place = 1.0 + before / photons[0];
            // r_i^2 / r_1^2 = Gamma(place + alpha) / (Gamma(1 + alpha) Gamma(place + 1))
            const double alpha = 2.0 / 3.0;
            x[i] = std::exp(std::lgamma(place + alpha) - std::lgamma(1.0 + alpha) - std::lgamma(place + 1.0));
            before += photons[i];
        }
    }
    // The bias estimate's spread: per pixel and channel beta^2 - Var beta
    // has variance 4 beta^2 V + 2 V^2 (V = Var beta = a Sw / D, weights
    // N_i x_i), times x_image^4 / denominator^2, over 3 * 64 * 64 values.
    double bias_sd(const SyntheticRounds& s) const {
        double sw = 0.0, swx = 0.0, swxx = 0.0, sm = 0.0, smx = 0.0;
        for (int i = 0; i < kRounds; ++i) {
            const double w = photons[i] * x[i];
            sw += w;
            swx += w * x[i];
            swxx += w * x[i] * x[i];
            sm += passes[i];
            smx += passes[i] * x[i];
        }
        const double V = s.a * sw / (sw * swxx - swx * swx);
        const double xi = smx / sm;
        const double n = 3.0 * SyntheticRounds::kSize * SyntheticRounds::kSize;
        const double d = SyntheticRounds::denominator();
        return std::sqrt((4.0 * s.beta * s.beta * V + 2.0 * V * V) / n) * xi * xi / d;
    }
};

// A caustic whose mean drifts with the radius as a density estimate's bias
// does (beta x_i): the estimate's bias part matches (beta x_image)^2, its
// noise part the photon noise (the drift taken out of the successive
// differences), and their sum with the remainder the squared error the
// image has. Tolerances: the bias within 3 standard deviations
// (ShrinkingRounds::bias_sd, 0.7 % of it here) of its size less the three
// standard errors the estimate takes off (about 3 sd: the synthetic
// pixels are independent), 8 % for the noise part (7
// degrees of freedom less the fit's one per value, over 12288 values), and
// for the total the measured error's own spread (1.3 %, see above) and the
// parts'.
TEST(RoundError, TheBiasEstimateMatchesADriftOfKnownSize) {
    SyntheticRounds s;
    const ShrinkingRounds r;
    s.beta = 0.05;
    for (int i = 0; i < ShrinkingRounds::kRounds; ++i) s.round(r.photons[i], r.passes[i], false, r.x[i]);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    ASSERT_GT(s.bias_part(), s.caustic_part());  // the bias is the larger part here
    EXPECT_NEAR(e.caustic_bias, s.bias_part() - RoundErrorTracker::kBiasSignificance * r.bias_sd(s),
                3.0 * r.bias_sd(s));
    EXPECT_NEAR(e.caustic - e.caustic_bias, s.caustic_part(), 0.08 * s.caustic_part());
    // The total less the standard errors the bias gives up.
    const double measured = s.measured();
    EXPECT_NEAR(e.relmse, measured - RoundErrorTracker::kBiasSignificance * r.bias_sd(s), 0.06 * measured);
}

// Without a drift the bias part is 0 within its spread, and the noise part
// is what it was without a fit.
TEST(RoundError, NoDriftNoBias) {
    SyntheticRounds s;
    const ShrinkingRounds r;
    for (int i = 0; i < ShrinkingRounds::kRounds; ++i) s.round(r.photons[i], r.passes[i], false, r.x[i]);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    EXPECT_LE(e.caustic_bias, 4.0 * r.bias_sd(s));
    EXPECT_NEAR(e.caustic - e.caustic_bias, s.caustic_part(), 0.08 * s.caustic_part());
}

// Photon noise the model does not have: a part of each round's variance
// that does not fall with its photons (as a kernel of the k nearest
// photons holds k whatever the round's count), here 1e-4 per round on top
// of a / (N x). No drift, so no bias. The square of the fitted slope less
// its variance took its variance from the model, too low here for every
// pixel together, and found a bias of 3 times the noise (56 standard
// deviations); the product of alternate rounds' slopes is unbiased
// whatever the variance. Within 4 sd as above.
TEST(RoundError, NoiseOutsideTheModelIsNotTakenForABias) {
    SyntheticRounds s;
    s.round_variance = 1e-4;
    const ShrinkingRounds r;
    for (int i = 0; i < ShrinkingRounds::kRounds; ++i) s.round(r.photons[i], r.passes[i], false, r.x[i]);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    EXPECT_LE(e.caustic_bias, 4.0 * r.bias_sd(s));
}

// A caustic with camera noise as well as photon noise (Var C_i = a / N_i +
// b / m_i), in rounds whose samples per photon differ 20-fold, as a first
// round's few passes and the next rounds' balanced ones do: the noise's
// shape is fitted, the caustic part matches, and no drift is taken for a
// bias. 10 % for the shape fitted from 7 pairs of rounds.
TEST(RoundError, CameraNoiseInTheCausticIsNotTakenForPhotonNoise) {
    SyntheticRounds s;
    s.camera = 2e-3;
    const ShrinkingRounds r;
    const double photons[] = {1e5, 0.6e5, 0.7e5, 2.6e5, 5e5, 1.2e6, 2.4e6, 4.8e6};
    const int passes[] = {2, 6, 18, 16, 30, 50, 120, 200};
    for (int i = 0; i < 8; ++i) s.round(photons[i], passes[i], false, r.x[i]);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    EXPECT_NEAR(e.caustic, s.caustic_part(), 0.10 * s.caustic_part());
    EXPECT_LT(e.caustic_bias, 0.1 * s.caustic_part());  // none, or a small false positive
    EXPECT_GT(e.camera_share, 0.2);
    const double measured = s.measured();
    EXPECT_NEAR(e.relmse, measured, 0.06 * measured);
}

// The first rounds, before the noise's shape can be fitted, with photons
// and samples in proportion (the same in every round, as equal-time
// rounds keep them): the differences alone cannot tell the caustic's
// camera noise from its photon noise, and taken for photon noise it asked
// for photons that could not lower it. Each round measures its camera noise
// within itself (its caches are fixed): here 62.5 % of the caustic's
// variance. The split is checked: the camera part from 3 rounds' 12288
// pixel-channels of 2 degrees of freedom each (a spread of 0.5 %), the
// photon part from 2 sums of 12288 differences (1.3 % each) of which it is
// 38 %: the camera's share within 0.03 (about 2 sd). (With photons alone it
// was 0.) The caustic's whole estimate is low by 8-10 % at 3 rounds with
// or without camera noise (4 % at 8 rounds, as the tests above allow);
// 15 % bounds that.
TEST(RoundError, TheFirstRoundsMeasureTheCausticsCameraNoiseWithinThemselves) {
    SyntheticRounds s;
    s.camera = 2e-3;
    for (int i = 0; i < 3; ++i) s.round(1e5, 3);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    ASSERT_LT(e.rounds, RoundErrorTracker::kShapeRounds);
    const double camera = s.camera / s.sum_m / SyntheticRounds::denominator();
    EXPECT_NEAR(e.caustic_camera / e.caustic, camera / s.caustic_part(), 0.03);
    EXPECT_NEAR(e.camera_share, camera / s.caustic_part(), 0.03);
    EXPECT_NEAR(e.caustic, s.caustic_part(), 0.15 * s.caustic_part());
}

// A bias in rounds whose first ones have few samples per photon, as
// balanced renders' do (1 pass, then passes by the share), so that the
// noise's shape is fitted with samples and photons out of proportion: the
// bias is still found, at its size less the three standard errors the
// estimate takes off (about 3 sd here, the pixels being independent),
// within 3 sd.
TEST(RoundError, TheBiasIsFoundInRoundsOfFewFirstSamples) {
    SyntheticRounds s;
    const ShrinkingRounds r;
    s.beta = 0.05;
    const int passes[] = {1, 2, 6, 12, 26, 50, 110, 220};
    for (int i = 0; i < ShrinkingRounds::kRounds; ++i) s.round(r.photons[i], passes[i], false, r.x[i]);
    const ErrorEstimate e = s.tracker.estimate(s.film);
    ASSERT_TRUE(e.valid);
    const double sd = r.bias_sd(s);
    EXPECT_NEAR(e.caustic_bias, s.bias_part() - RoundErrorTracker::kBiasSignificance * sd, 3.0 * sd);
    const double measured = s.measured();
    EXPECT_NEAR(e.relmse, measured - RoundErrorTracker::kBiasSignificance * sd, 0.06 * measured);
}

// f minimises E_c T_c / (f T) + E_p T_p / ((1 - f) T) over f.
TEST(BalancedRounds, TheShareIsTheOptimumOfTheErrorModel) {
    ErrorEstimate e;
    e.valid = true;
    e.caustic = 0.004;
    e.remainder = 0.02;
    const double tc = 1.3, tp = 12.0;
    const double f = balanced_photon_share(e, tc, tp);
    const auto total = [&](double g) { return e.caustic * tc / g + e.remainder * tp / (1.0 - g); };
    for (double g = 0.03; g < 0.95; g += 0.01) EXPECT_LE(total(f), total(g) + 1e-12) << g;
    EXPECT_DOUBLE_EQ(balanced_photon_share(ErrorEstimate{}, tc, tp), 0.5);
}

// With a bias, which falls as T_c^-q (q = 2 (1 - alpha)), slower than the
// noise: f minimises the model with it, and is larger than without it.
TEST(BalancedRounds, TheShareWithABiasIsTheOptimumOfItsModel) {
    ErrorEstimate e;
    e.valid = true;
    e.caustic = 0.004;
    e.caustic_bias = 0.003;
    e.remainder = 0.02;
    const double tc = 1.3, tp = 12.0, T = 60.0, alpha = 2.0 / 3.0, q = 2.0 * (1.0 - alpha);
    const double f = balanced_photon_share(e, tc, tp, T, alpha);
    const auto total = [&](double g) {
        return (e.caustic - e.caustic_bias) * tc / (g * T) + e.caustic_bias * std::pow(tc / (g * T), q) +
               e.remainder * tp / ((1.0 - g) * T);
    };
    for (double g = 0.03; g < 0.95; g += 0.01) EXPECT_LE(total(f), total(g) + 1e-12) << g;
    ErrorEstimate noise_only = e;
    noise_only.caustic_bias = 0.0;
    EXPECT_GT(f, balanced_photon_share(noise_only, tc, tp, T, alpha));
}

BalanceInputs measured_after_three_rounds(double caustic, double remainder) {
    BalanceInputs in;
    in.time_limit = 60.0;
    in.elapsed = 6.0;
    in.rounds = 3;
    in.estimate.rounds = 3;
    in.estimate.valid = true;
    in.estimate.caustic = caustic;
    in.estimate.remainder = remainder;
    in.estimate.relmse = caustic + remainder;
    in.photon_seconds = 3.0;
    in.gather_seconds = 3.0;
    in.last_photon_seconds = 1.0;
    in.last_photons = 1e6;
    in.last_pass_seconds = 0.25;
    return in;
}

// A caustic that dominates the error gets more of the next round's time in
// photons (and fewer passes) than a faint one.
TEST(BalancedRounds, TheSplitFollowsTheMeasuredError) {
    const RoundChoice bright = next_balanced_round(measured_after_three_rounds(0.02, 0.0005));
    const RoundChoice faint = next_balanced_round(measured_after_three_rounds(0.0005, 0.02));
    ASSERT_EQ(bright.kind, RoundChoice::NewRound);
    ASSERT_EQ(faint.kind, RoundChoice::NewRound);
    EXPECT_GT(bright.photon_share, 0.5);
    EXPECT_LT(faint.photon_share, 0.5);
    EXPECT_GT(bright.photons, 4 * faint.photons);
    EXPECT_LT(4 * bright.passes, faint.passes);
    // The round lasts as long as the render so far (6 s): f of it photons.
    const BalanceInputs in = measured_after_three_rounds(0.02, 0.0005);
    const double seconds = double(bright.photons) * in.last_photon_seconds / in.last_photons +
                           bright.passes * in.last_pass_seconds;
    EXPECT_NEAR(seconds, in.elapsed, in.last_pass_seconds);
}

// One round's estimate moves the share at most halfway to either end.
TEST(BalancedRounds, OneEstimateMovesTheShareAtMostHalfway) {
    BalanceInputs in = measured_after_three_rounds(0.00001, 0.02);  // a faint caustic
    const double alone = next_balanced_round(in).photon_share;
    ASSERT_LT(alone, 0.3);
    in.last_share = 0.6;
    EXPECT_NEAR(next_balanced_round(in).photon_share, 0.3, 1e-9);
    in.last_share = 0.04;  // within reach: the estimate's own share
    EXPECT_NEAR(next_balanced_round(in).photon_share, alone, 1e-9);
    in = measured_after_three_rounds(0.02, 0.00001);  // a dominant caustic
    ASSERT_GT(next_balanced_round(in).photon_share, 0.8);
    in.last_share = 0.6;
    EXPECT_NEAR(next_balanced_round(in).photon_share, 0.8, 1e-9);
}

TEST(BalancedRounds, StopsAtTheTargetError) {
    BalanceInputs in = measured_after_three_rounds(0.001, 0.001);
    in.target_error = 0.003;
    // Not before 5 independent rounds, whose estimate has the noise's
    // shape with its drift term, and the bias: the smallest round first.
    const RoundChoice more = next_balanced_round(in);
    ASSERT_EQ(more.kind, RoundChoice::NewRound);
    EXPECT_LE(double(more.photons) * in.last_photon_seconds / in.last_photons + more.passes * in.last_pass_seconds,
              in.last_photon_seconds + 2.0 * in.last_pass_seconds);
    // After a long render, a round of about 5 % of it: the rounds still
    // needed move the error little.
    BalanceInputs late = in;
    late.elapsed = 100.0;
    late.time_limit = 1000.0;
    late.last_photon_seconds = 40.0;  // the last round's photons: 40 % of the render
    late.last_photons = 4e7;
    const RoundChoice small = next_balanced_round(late);
    ASSERT_EQ(small.kind, RoundChoice::NewRound);
    const double seconds = double(small.photons) * late.last_photon_seconds / late.last_photons +
                           small.passes * late.last_pass_seconds;
    EXPECT_LE(seconds, 0.05 * late.elapsed + 2.0 * late.last_pass_seconds);
    EXPECT_GE(small.photons, 16384u);
    in.rounds = 6;  // 4 independent, and a continued one
    in.estimate.rounds = 4;
    EXPECT_NE(next_balanced_round(in).kind, RoundChoice::Stop);
    in.estimate.rounds = 5;
    EXPECT_EQ(next_balanced_round(in).kind, RoundChoice::Stop);
    in.target_error = 0.001;
    EXPECT_NE(next_balanced_round(in).kind, RoundChoice::Stop);
    in.target_caustic_layer = true;
    in.estimate.caustic_layer_relmse = 0.0009;
    EXPECT_EQ(next_balanced_round(in).kind, RoundChoice::Stop);
}

// Towards a target half the estimate, a round as long as the error's
// 1 / time fall needs to reach 1.25 times the target (the small rounds
// after it end the render just below it): 0.6 of the time so far, whole
// passes and photons at the last rounds' rates, within a pass. Before the
// estimate may stop the render (5 rounds), at most half the time so far.
TEST(BalancedRounds, ARoundTowardsTheTargetAimsAQuarterAboveIt) {
    BalanceInputs in = measured_after_three_rounds(0.002, 0.002);
    in.target_error = 0.002;
    in.elapsed = 20.0;
    in.rounds = in.estimate.rounds = 5;
    auto seconds = [&](const RoundChoice& c) {
        return double(c.photons) * in.last_photon_seconds / in.last_photons + c.passes * in.last_pass_seconds;
    };
    const RoundChoice c = next_balanced_round(in);
    ASSERT_EQ(c.kind, RoundChoice::NewRound);
    EXPECT_NEAR(seconds(c), 20.0 * (2.0 / 1.25 - 1.0), in.last_pass_seconds);
    in.rounds = in.estimate.rounds = 3;
    const RoundChoice early = next_balanced_round(in);
    ASSERT_EQ(early.kind, RoundChoice::NewRound);
    EXPECT_NEAR(seconds(early), 0.5 * 20.0, in.last_pass_seconds);
}

// With a fixed photon count per round (the photon map), a round towards a
// target is as long as the target needs too: its passes are cut to fit,
// the share bent. (A share's passes alone made the gem's round due to be
// 5 % of the render 150 % of it, and ended it at 0.55 times the target.)
// Here the estimate is within the aim (the target times 1.25): a small
// round, 5 % of the time so far (1 s), is its photons and one pass, where
// the share (0.19, the caustic faint) asks for 17 passes, which it still
// gets without a target.
TEST(BalancedRounds, AFixedPhotonRoundTowardsTheTargetKeepsItsTime) {
    BalanceInputs in = measured_after_three_rounds(0.0002, 0.0038);
    in.fixed_photons = true;
    in.elapsed = 20.0;
    in.rounds = in.estimate.rounds = 3;
    const RoundChoice free = next_balanced_round(in);
    ASSERT_EQ(free.kind, RoundChoice::NewRound);
    EXPECT_EQ(free.passes, 17);
    in.target_error = 0.0035;
    const RoundChoice c = next_balanced_round(in);
    ASSERT_EQ(c.kind, RoundChoice::NewRound);
    EXPECT_EQ(c.photons, free.photons);
    EXPECT_EQ(c.passes, 1);
}

// Every round fits the time left; near the limit the last caches take the
// rest, and past it nothing more is begun.
TEST(BalancedRounds, NoRoundOverrunsTheTimeLimit) {
    for (double elapsed = 1.0; elapsed < 60.0; elapsed += 0.37) {
        for (const double caustic : {0.02, 0.001, 0.00001}) {
            BalanceInputs in = measured_after_three_rounds(caustic, 0.001);
            in.elapsed = elapsed;
            const RoundChoice c = next_balanced_round(in);
            if (c.kind != RoundChoice::NewRound || c.passes < 0) continue;
            const double photon_seconds = in.last_photon_seconds * double(c.photons) / in.last_photons;
            EXPECT_LE(elapsed + photon_seconds + c.passes * in.last_pass_seconds, in.time_limit)
                << elapsed << " " << caustic;
        }
    }
    BalanceInputs late = measured_after_three_rounds(0.001, 0.001);
    late.elapsed = 59.5;  // room for a few photons, then passes to the limit
    EXPECT_EQ(next_balanced_round(late).kind, RoundChoice::NewRound);
    EXPECT_EQ(next_balanced_round(late).passes, -1);
    late.estimate.caustic = 0.02;  // photons wanted, but no room for them
    late.elapsed = 59.7;
    EXPECT_EQ(next_balanced_round(late).kind, RoundChoice::Continue);
    late.elapsed = 59.9;
    EXPECT_EQ(next_balanced_round(late).kind, RoundChoice::Stop);
}

const char* kScene = R"(
    [camera]
    position = [0, 1.5, 3]
    look_at = [0, 0.3, 0]
    fov_y = 40
    resolution = [48, 36]
    [materials.white]
    type = "diffuse"
    albedo = 0.7
    [materials.glass]
    type = "dielectric"
    ior = 1.5
    [[shapes]]
    name = "floor"
    type = "quad"
    material = "white"
    vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
    [[shapes]]
    name = "ball"
    type = "sphere"
    material = "glass"
    center = [0, 0.6, 0]
    radius = 0.3
    [[lights]]
    type = "point"
    position = [0, 2.5, 0]
    intensity = 10.0
)";

// The same caustic from a light 20 times weaker, beside a small sphere
// light whose direct and indirect light (off a diffuse ball) the path
// tracer samples with noise: the caustic is then a faint part of the
// image's error.
std::string faint_caustic_scene() {
    std::string scene = kScene;
    scene.replace(scene.find("intensity = 10.0"), 16, "intensity = 0.5");
    return scene + R"(
    [[shapes]]
    name = "lamp"
    type = "sphere"
    material = "white"
    center = [1.2, 0.3, 0.5]
    radius = 0.3
    [[lights]]
    type = "sphere"
    center = [-1.5, 1.2, 0.8]
    radius = 0.05
    power = 60.0
)";
}

const char* kAutoPasses = "[shoot]\nphotons = \"auto\"\n[caustic]\nestimator = \"auto\"\n"
                          "[illummap]\ntexels_per_unit = \"auto\"\n";

// The photons' share of the time in stats.json: shooting, builds over the
// render's time.
double photon_time_share(const std::string& text) {
    const nlohmann::json stats = nlohmann::json::parse(text);
    const nlohmann::json& p = stats["passes"];
    const double build = p.contains("illummap") ? p["illummap"]["seconds"].get<double>() : 0.0;
    const double photons = p["shoot"]["seconds"].get<double>() + p["build_index"]["seconds"].get<double>() + build;
    return photons / (photons + p["gather"]["seconds"].get<double>());
}

// A round gathers photons per adaptive footprint in proportion to its
// photon paths (its radius the one all paths so far give), but never fewer
// than a quarter of illummap.adaptive_k: at k N / N_1 a round of 2 % of
// the first's paths gathered 2.
TEST(BalancedRounds, ARoundOfFewPathsKeepsAQuarterOfItsPhotonsPerFootprint) {
    EXPECT_EQ(round_adaptive_k(32, 34417.0, 475318.0), 8);
    EXPECT_EQ(round_adaptive_k(32, 16384.0, 2.0e6), 8);
    EXPECT_EQ(round_adaptive_k(32, 0.5 * 475318.0, 475318.0), 16);
    EXPECT_EQ(round_adaptive_k(32, 475318.0, 475318.0), 32);
    EXPECT_EQ(round_adaptive_k(32, 4.0 * 475318.0, 475318.0), 128);
    EXPECT_EQ(round_adaptive_k(64, 1.0e3, 1.0e6), 16);
    EXPECT_EQ(round_adaptive_k(1, 1.0e3, 1.0e6), 1);
    EXPECT_EQ(round_adaptive_k(32, 1.0e12, 1.0), 65536);  // IllumMapConfig::kMaxAdaptiveK
}

TEST(BalancedRounds, ARenderStopsAtItsTargetErrorAndRecordsIt) {
    testing::TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kScene);
    dir.write("glass/passes.toml", kAutoPasses);
    const testing::RunResult r = testing::run_caustica(
        "render " + scene + " --target-error 0.01 --time-limit 60 --out " + dir.file("out"));
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string stats = testing::read_text(dir.file("out/glass.stats.json"));
    EXPECT_NE(stats.find("\"stopped_because\": \"the error estimate reached the target\""),
              std::string::npos)
        << stats;
    EXPECT_LE(nlohmann::json::parse(stats)["error_estimate"]["relmse"].get<double>(), 0.01) << stats;
    EXPECT_NE(r.output.find("estimated relMSE"), std::string::npos) << r.output;
    // Each round's photon time: positive where it shot photons, 0 where it
    // continued the last round's caches, together within the render's time.
    const nlohmann::json json = nlohmann::json::parse(stats);
    double photon_seconds = 0.0;
    for (const nlohmann::json& round : json["rounds"]) {
        const double t = round["photon_seconds"].get<double>();
        if (round["continued"].get<bool>()) {
            EXPECT_EQ(t, 0.0) << stats;
        } else if (round["photon_paths"].get<uint64_t>() > 0) {
            EXPECT_GT(t, 0.0) << stats;
        }
        photon_seconds += t;
    }
    EXPECT_LE(photon_seconds, json["total_seconds"].get<double>()) << stats;
}

// The share the last round aimed at, and the photons' share of the time
// spent, from stats.json.
struct Shares {
    double aimed = 0.0, spent = 0.0;
};

Shares shares_of(const std::string& text) {
    const nlohmann::json stats = nlohmann::json::parse(text);
    Shares s;
    s.spent = photon_time_share(text);
    for (const nlohmann::json& r : stats["rounds"]) {
        if (r["photon_share"].get<double>() > 0.0) s.aimed = r["photon_share"].get<double>();
    }
    return s;
}

// Timed renders, so the shares move with the machine's load; the caustic's
// part of the error differs by two orders of magnitude between the scenes.
// At 96 x 72 pixels the last shares aimed at were 0.43 to 0.62 against 0.21
// to 0.24 (4 seeds, 2 cores); at 48 x 36 the image's estimate is too noisy
// for one round's share (0.15 to 0.59 for the bright caustic).
std::string at_96_by_72(std::string scene) {
    const std::string from = "resolution = [48, 36]";
    scene.replace(scene.find(from), from.size(), "resolution = [96, 72]");
    return scene;
}

TEST(BalancedRounds, ADominantCausticGetsMorePhotonTimeThanAFaintOne) {
    testing::TempDir dir;
    const std::string bright = dir.write("bright/scene.toml", at_96_by_72(kScene));
    const std::string faint = dir.write("faint/scene.toml", at_96_by_72(faint_caustic_scene()));
    dir.write("bright/passes.toml", kAutoPasses);
    dir.write("faint/passes.toml", kAutoPasses);
    Shares share[2];
    const std::string scenes[2] = {bright, faint};
    for (int i = 0; i < 2; ++i) {
        const testing::RunResult r = testing::run_caustica(
            "render " + scenes[i] + " --time-limit 4 --out " + dir.file("out" + std::to_string(i)));
        ASSERT_EQ(r.status, 0) << r.output;
        const std::string name = i == 0 ? "bright" : "faint";
        const std::string stats = testing::read_text(dir.file("out" + std::to_string(i) + "/" + name + ".stats.json"));
        share[i] = shares_of(stats);
        // Why it stopped, whether the deadline cut its last pass or no
        // round was begun after it.
        EXPECT_EQ(nlohmann::json::parse(stats).value("stopped_because", ""), "the time limit") << stats;
    }
    EXPECT_GT(share[0].aimed, 1.5 * share[1].aimed) << share[0].aimed << " " << share[1].aimed;
    EXPECT_GT(share[0].spent, share[1].spent) << share[0].spent << " " << share[1].spent;
}

TEST(BalancedRounds, BadTargetsAndReferencesAreRefused) {
    testing::TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kScene);
    dir.write("glass/passes.toml", kAutoPasses);
    const std::string out = " --out " + dir.file("out");
    for (const std::string bad : {"0", "-1", "caustic:", "caustic:abc", "1e400", "nan", "0.01x"}) {
        const testing::RunResult r = testing::run_caustica("render " + scene + " --target-error " + bad + out);
        EXPECT_NE(r.status, 0) << bad;
        EXPECT_NE(r.output.find("--target-error"), std::string::npos) << r.output;
    }
    // A hand-set photon count has no rounds to estimate from.
    const testing::RunResult fixed = testing::run_caustica(
        "render " + scene + " --target-error 0.01 --set shoot.photons=10000" + out);
    EXPECT_NE(fixed.status, 0);
    EXPECT_NE(fixed.output.find("needs shoot.photons = \"auto\""), std::string::npos) << fixed.output;
    // A reference of another size names itself.
    const testing::RunResult a = testing::run_caustica("render " + scene + " --preset preview --scale 0.5" +
                                                       " --out " + dir.file("half"));
    ASSERT_EQ(a.status, 0) << a.output;
    const testing::RunResult mismatch = testing::run_caustica(
        "render " + scene + " --time-limit 2 --reference " + dir.file("half/glass.exr") + out);
    EXPECT_NE(mismatch.status, 0);
    EXPECT_NE(mismatch.output.find("half/glass.exr"), std::string::npos) << mismatch.output;
    EXPECT_NE(mismatch.output.find("24x18"), std::string::npos) << mismatch.output;
}

// One converge render with --rounds gives a row per balanced round, each
// measured against the reference, the last at the render's own error.
TEST(BalancedRounds, ConvergeMeasuresEveryRound) {
    testing::TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kScene);
    dir.write("glass/passes.toml", kAutoPasses);
    const testing::RunResult ref = testing::run_caustica(
        "render " + scene + " --set shoot.photons=400000 --set gather.spp=64 --out " + dir.file("ref"));
    ASSERT_EQ(ref.status, 0) << ref.output;
    const testing::RunResult r = testing::run_caustica(
        "converge " + scene + " --reference " + dir.file("ref/glass.exr") +
        " --methods default --times 2 --rounds --no-chart --out " + dir.file("conv"));
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string csv = testing::read_text(dir.file("conv/convergence.csv"));
    size_t rounds = 0;
    for (size_t at = csv.find("\ndefault/rounds,"); at != std::string::npos;
         at = csv.find("\ndefault/rounds,", at + 1)) {
        ++rounds;
    }
    EXPECT_GE(rounds, 3u) << csv;
    EXPECT_NE(csv.find("\ndefault,2,"), std::string::npos) << csv;
}

}  // namespace
}  // namespace caustica
