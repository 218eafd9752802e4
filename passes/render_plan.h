// The planner: from the pilot (passes/scene_pilot.h), the pass
// configuration and the time given, how much of each pass a render runs —
// whether photons are shot at all and by which lights, which caustic
// estimator reads them, how many photon paths, how fine the illumination
// maps' texels. Every choice has its reason, printed by `caustica plan` and
// recorded in stats.json; the rules and their derivation are in
// docs/planner.md. A key set in passes.toml (or by --set) is honoured: the
// planner decides only what is left "auto".
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "passes/caustic_estimators.h"
#include "passes/pass_config.h"
#include "passes/scene_pilot.h"

namespace caustica {

// What the planner may decide (true: "auto", false: the configuration's value).
struct PlanFreedom {
    bool estimator = true;
    bool photons = true;
    bool texels_per_unit = true;
    // A hand-set texel density under a time limit: kept unless the build it
    // makes would not fit the time, then lowered (render_scene sets it).
    bool texel_budget = false;

    bool any() const { return estimator || photons || texels_per_unit || texel_budget; }
};

// The keys of `config` left "auto".
PlanFreedom plan_freedom(const PassConfig& config);
// What a render of `config` under a time limit of time_limit_seconds (0:
// none) plans: the keys left "auto", and a hand-set texel density's budget
// under a limit.
PlanFreedom plan_freedom(const PassConfig& config, double time_limit_seconds);

struct PlanRow {
    std::string subject;  // "shooting", "estimator", "light 0", "receiver floor", ...
    std::string choice;
    std::string reason;
};

struct RenderPlan {
    bool shoot = false;  // false: no shooting pass, the path tracer finds every caustic
    // The estimator of every shape but those below.
    CausticEstimator estimator = CausticEstimator::PathTraced;
    // The main receivers whose estimator differs ([caustic] receivers):
    // a glossy or a small curved one among large diffuse ones.
    std::vector<CausticConfig::Receiver> caustic_receivers;
    uint64_t photons = 0;              // photon paths (per iteration or round, if any)
    // Balanced rounds (passes/balanced_rounds.h): the render runs in
    // progressive rounds sized by the measured error; photons and
    // first_passes size the first.
    bool rounds = false;
    int first_passes = 0;
    float texels_per_unit = 0.0f;      // illumination maps (where `receivers` set none)
    // Each receiver's own density by name ([illummap] receivers, "#N" where
    // names repeat): the planned ones, or with a hand-set density lowered
    // to the time limit, the configuration's receivers lowered alike.
    std::vector<IllumMapConfig::Receiver> receivers;
    // A hand-set density lowered to what the time limit's builds afford.
    bool texels_lowered = false;
    uint32_t max_texels = 0;           // per surface side, with a planned density
    float max_radius = 0.0f;           // > 0: the photon map's search radius (a planned photon map)
    std::vector<float> light_weights;  // emission by light: the pilot's caustic flux
    PlanFreedom decided;               // the keys it decided (light_weights go with photons)
    std::vector<PlanRow> rows;
    std::vector<std::string> warnings;  // a hand-set value the plan had to change
    // The pilot the plan was made from (plan_scene).
    double pilot_seconds = 0.0;
    uint64_t pilot_paths = 0;
    double pilot_paths_per_second = 0.0;
    // One sample pass of the whole image, as the pilot's camera samples
    // (path traced, without caches) time it at the render's threads.
    double pass_seconds = 0.0;
    // The fewest photon paths a round shoots, at the pilot's rate (0
    // without shooting).
    double least_shoot_seconds() const;

    // The configuration with the plan's choices laid over the keys it decided.
    PassConfig apply(const PassConfig& config) const;
    // The plan's estimators laid over a [caustic] configuration, as apply
    // does: `estimator` and the planned receivers before the configuration's
    // own, where the plan decided the estimator.
    void lay_estimators(CausticConfig& c) const;
    // The estimator of each shape that a render of apply(config) selects.
    std::vector<CausticEstimator> estimators(const Scene& scene, const PassConfig& config) const;
    // The rows as an aligned text table.
    std::string table() const;
};

struct PlanInputs {
    double time_limit_seconds = 0.0;  // 0: none
    double target_error = 0.0;        // > 0: the render stops at an error estimate
    double threads_inverse = 1.0;     // 1 / worker threads (the camera samples' wall time)
    PlanFreedom free;
};

RenderPlan make_plan(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                     const PlanInputs& inputs);

// The pilot (seed `seed`), then the plan for a render of `time_limit_seconds`
// (0: none) or to `target_error` (0: none) on the threads the caller
// allows, deciding the keys `free`. Under a time limit the pilot's timings
// are scaled by `slowdown` (scale_pilot_timings: how many times slower than
// its CPU time the process has run, the same on every rank).
RenderPlan plan_scene(const Scene& scene, const PassConfig& config, uint64_t seed,
                      double time_limit_seconds, const PlanFreedom& free,
                      double target_error = 0.0, double slowdown = 1.0);

}  // namespace caustica
