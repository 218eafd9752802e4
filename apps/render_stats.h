// A render's statistics, NAME.stats.json (README, "Outputs"): what
// `caustica render` writes beside its EXR, and `caustica converge --keep`
// beside each render it keeps.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/scene.h"
#include "passes/pass_config.h"
#include "passes/render_job.h"

namespace caustica {

// What the render was asked for, beside its result.
struct RenderIdentity {
    std::string scene;        // the scene file as given
    uint64_t seed = 1;
    double time_limit = 0.0;  // seconds; 0: none
    double load_seconds = 0.0;
    int threads = 0;
};

// The statistics of render r of `scene` with the resolved configuration
// `config`; `measured`: each balanced round's relMSE against a reference
// (and its caustic layer's, -1 for none), empty without one.
nlohmann::json render_stats(const RenderIdentity& o, const Scene& scene, const PassConfig& config,
                            const RenderResult& r, const std::vector<std::pair<double, double>>& measured);

// The pixels the last pass reached hold a sample more than gather.spp:
// the deadline cut it, or an interrupt stopped it (between tiles, or after
// its last tile, when it is not counted as a whole pass); its samples are
// then more than the whole passes' (of both halves, with the noise
// estimate: `passes` and `samples` are their sums).
bool last_pass_partial(const RenderResult& r, const Camera& camera);

}  // namespace caustica
