// The light caches a render needs: the shooting pass's photons, the photon
// map (FLANN kd-tree) and the illumination maps, built only when the pass
// configuration asks for them and the scene can produce caustics
// (docs/design.md, "Data flow": only the caches a configuration reads).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "core/scene.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/gathering_pass.h"
#include "passes/pass_config.h"
#include "passes/shooting_pass.h"

namespace caustica {

struct CausticCaches {
    CausticSetup setup;  // what the gathering pass reads; points into the maps below
    ShootStats shoot;
    double index_seconds = 0.0;  // kd-tree build
    std::unique_ptr<PhotonMap> photon_map;
    std::unique_ptr<IlluminationMaps> illum_maps;
    // With two or more light groups (passes/light_groups.h), each group's
    // maps (null: none of its photons), illum_maps their sum.
    std::vector<std::unique_ptr<IlluminationMaps>> illum_group_maps;
    // Motion blur (docs/motion.md): each slice of the shutter's caches
    // (none in a scene that holds still); photon_map and illum_maps are
    // then the first slice's.
    std::vector<CausticCaches> time_slices;

    size_t photon_map_bytes() const {
        size_t bytes = time_slices.empty() && photon_map ? photon_map->memory_bytes() : 0;
        for (const CausticCaches& s : time_slices) bytes += s.photon_map_bytes();
        return bytes;
    }
    size_t illum_map_bytes() const {
        size_t bytes = time_slices.empty() && illum_maps ? illum_maps->memory_bytes() : 0;
        for (const auto& m : illum_group_maps) bytes += m ? m->memory_bytes() : 0;
        for (const CausticCaches& s : time_slices) bytes += s.illum_map_bytes();
        return bytes;
    }
};

// How the caches of a round are built: the interrupt flag, the shooting
// pass's deadline and light selection (from the plan, passes/render_plan.h)
// and its progress report.
struct CacheControl {
    const std::atomic<bool>* interrupt = nullptr;
    std::optional<std::chrono::steady_clock::time_point> shoot_deadline;
    std::vector<float> light_weights;  // empty: the lights by power
    std::function<void(uint64_t, uint64_t, double)> shoot_progress;  // ShootControl::progress
};

// Builds the caches `config` asks for. The photon map is needed by the
// photonmap estimator and by the photon_density diagnostic; the
// illumination maps by the illummap estimator and by illummap_texels. With
// no specular shape the shooting pass is skipped and the maps are empty
// (every lookup is zero; the requested layers are still written). `notices`
// says once per render what was skipped (false inside progressive
// iterations after the first). Throws Interrupted when `interrupt` is set
// during the shooting pass or a build.
CausticCaches build_caustic_caches(const Scene& scene, const PassConfig& config, uint64_t seed,
                                   bool notices, const CacheControl& control);
CausticCaches build_caustic_caches(const Scene& scene, const PassConfig& config, uint64_t seed,
                                   bool notices = true,
                                   const std::atomic<bool>* interrupt = nullptr);

// Where receivers have estimators of their own ([caustic] receivers), a
// cache holds only the photons of the shapes that look it up: a glossy
// cloth's photons build no texels, a floor's none of the kd-tree. Those
// photons of `photons` for `cache`, or nullopt for every photon: no
// receivers' entries, or a compared estimator's layer or a diagnostic
// layer (photon_density, illummap_texels) that reads the cache everywhere.
std::optional<PhotonList> photons_read_by(const Scene& scene, const PassConfig& config,
                                          CausticCache cache, const PhotonList& photons);

// Motion blur: the slices of the shutter with caches of their own
// (shoot.time_slices when some shape moves, else 1).
int time_slices(const Scene& scene, const PassConfig& config);

// Whether the configuration asks for cache c (estimators and diagnostics).
bool wants_cache(const PassConfig& config, CausticCache c);
// Either cache: the shooting pass runs (when the scene has a specular shape).
bool wants_photons(const PassConfig& config);

}  // namespace caustica
