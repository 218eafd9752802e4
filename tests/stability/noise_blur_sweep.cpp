#include "tests/stability/noise_blur_sweep.h"

#include <cmath>

#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {

using testing::RunningStats;

double mirrored_irradiance(double x, double z) {
    if (x >= 1.0) return 0.0;
    const double d2 = sq(x - 1.5) + 1.0 + sq(z);
    return 0.9 * 10.0 / (d2 * std::sqrt(d2));
}

QueryPoints::QueryPoints() {
    for (const float x : {-0.3f, 0.0f, 0.3f, 0.6f}) {
        for (const float z : {-0.4f, 0.0f, 0.4f}) interior.emplace_back(x, z);
    }
}

std::vector<Vec2> QueryPoints::all() const {
    std::vector<Vec2> all = interior;
    all.push_back(edge);
    return all;
}

SweepStats sweep_stats(const SeedTable& est, const std::vector<double>& truth) {
    const size_t n = est.size(), points = truth.size(), interior = points - 1;
    SweepStats s;
    for (const auto& row : est) {
        for (double v : row) s.finite = s.finite && std::isfinite(v);
    }
    // Pooled relative variance over the seeds other than `skip`.
    const auto rel_var = [&](size_t skip) {
        double sum = 0.0;
        for (size_t p = 0; p < interior; ++p) {
            RunningStats r;
            for (size_t i = 0; i < n; ++i) {
                if (i != skip) r.add(est[i][p] / truth[p]);
            }
            sum += r.variance();
        }
        return sum / static_cast<double>(interior);
    };
    s.rel_var = rel_var(n);
    RunningStats jack;
    for (size_t i = 0; i < n; ++i) jack.add(rel_var(i));
    s.rel_var_se = std::sqrt((n - 1.0) / n * jack.m2);
    RunningStats bias, edge;
    for (size_t i = 0; i < n; ++i) {
        double b = 0.0;
        for (size_t p = 0; p < interior; ++p) b += (est[i][p] - truth[p]) / truth[p] / interior;
        bias.add(b);
        edge.add((est[i][interior] - truth[interior]) / truth[interior]);
    }
    s.bias = bias.mean;
    s.bias_se = bias.standard_error();
    s.edge_bias = edge.mean;
    s.edge_bias_se = edge.standard_error();
    return s;
}

std::vector<PhotonList> mirror_photons(const Scene& scene, int seeds, uint64_t photons) {
    std::vector<PhotonList> out;
    for (int s = 0; s < seeds; ++s) {
        ShootingConfig shoot;
        shoot.photons = photons;
        out.push_back(ShootingPass(scene, shoot, 500 + s).run(nullptr));
    }
    return out;
}

std::vector<double> mirror_truth(const QueryPoints& q) {
    std::vector<double> t;
    for (const Vec2& p : q.interior) t.push_back(mirrored_irradiance(p.x, p.y));
    t.push_back(mirrored_irradiance(q.edge.x, q.edge.y));
    return t;
}

}  // namespace caustica::stability
