// What stability cases 3 and 4 (docs/stability.md) share: noise against
// blur, measured on the mirrored point light's caustic
// (scenes/tests/mirror_point.toml) at fixed query points over independent
// photon sets.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "core/scene.h"
#include "passes/shooting_pass.h"

namespace caustica::stability {

// scenes/tests/mirror_point.toml: E = R I / d'^3 in front of the mirror.
double mirrored_irradiance(double x, double z);

// Where the estimates are compared with E: interior points (the nearest
// 0.4 from the mirror's foot) and one point 0.08 in front of it, where a
// kernel of radius above 0.08 reaches into the dark behind the mirror.
struct QueryPoints {
    std::vector<Vec2> interior;
    Vec2 edge{0.92f, 0.0f};
    QueryPoints();
    // The interior points, then the edge.
    std::vector<Vec2> all() const;
};

// Estimates at the query points, one row per independent photon set
// (seed): est[seed][point], the edge point last.
using SeedTable = std::vector<std::vector<double>>;

// The statistics of a SeedTable against the truth: relative variance
// pooled over the interior points and relative biases, with jackknife
// standard errors over the seeds (which keeps the points' correlation in).
struct SweepStats {
    double rel_var = 0.0, rel_var_se = 0.0;
    double bias = 0.0, bias_se = 0.0;            // interior, pooled, relative
    double edge_bias = 0.0, edge_bias_se = 0.0;  // relative
    bool finite = true;
};

SweepStats sweep_stats(const SeedTable& est, const std::vector<double>& truth);

// `seeds` independent photon sets of the scene, `photons` paths each.
std::vector<PhotonList> mirror_photons(const Scene& scene, int seeds, uint64_t photons);

// E at the query points, in the order of QueryPoints::all().
std::vector<double> mirror_truth(const QueryPoints& q);

}  // namespace caustica::stability
