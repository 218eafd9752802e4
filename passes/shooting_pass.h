// The shooting pass: emits photon paths from the luminaires, follows them
// through specular surfaces (mirror, conductor, dielectric) and stores a
// photon where a path that has been specularly scattered at least once first
// reaches a non-specular surface: the L S+ D paths of docs/design.md, "The
// transport split".
//
//   emit   a luminaire in proportion to its power (Scene::light_selection),
//          then a ray from its true emission (sample_le), or, with
//          target_specular, a direction inside the cones toward the bounding
//          spheres of the specular shapes (TargetCones);
//   trace  specular scattering with bsdf_sample(..., Importance): the
//          Fresnel-weighted choice of reflection or refraction, Beer-Lambert
//          absorption inside dielectrics, Russian roulette after rr_depth
//          bounces, at most max_depth bounces;
//   store  one Photon per stored path, power = weight * throughput / N with N
//          the paths emitted (stored or not; docs/design.md, "Data flow"; fewer
//          than shoot.photons when a deadline stopped the pass), and the
//          number of specular bounces before it (1 .. max_depth), so that a
//          lookup can keep the whole path within a depth budget.
//
// Every photon path draws its numbers from PixelSampler(0, 0, index, seed'),
// an Owen-scrambled Sobol' stream keyed by the path's global index, and the
// paths are split into fixed-size chunks whose photon lists are concatenated
// in chunk order, so the result is bit-identical for any thread count.
//
// Targeting does not change the expected caustic flux: a direction outside
// every cone misses every specular shape, so its photon could only land on a
// non-specular surface first and would not be stored. It only removes those
// wasted paths, and with them most of the variance of the stored flux.
//
// Parameters ([shoot] in passes.toml):
//
// | key             | default   | meaning                                            |
// |-----------------|-----------|----------------------------------------------------|
// | photons         | 1000000   | photon paths emitted N, in [1, kMaxPhotons]        |
// |                 |           | (570 425 344: 17 GiB of 32-byte photon records)    |
// | target_specular | true      | aim photons only at the specular shapes' bounding  |
// |                 |           | spheres (same flux, far less noise)                |
// | max_depth       | 16        | specular bounces per path, in [1, 1024]            |
// | rr_depth        | 4         | specular bounces before Russian roulette, >= 1     |
// | time_slices     | 16        | motion blur: the shutter's slices, each with       |
// |                 |           | caches of its own, in [1, 128] (docs/motion.md)    |
//
//   [shoot]
//   photons = 2_000_000
//   target_specular = true
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "mapping/photons.h"
#include "passes/emission_targets.h"
#include "passes/ray_counters.h"

namespace caustica {

struct ShootingConfig {
    // Cap on the memory the stored photons may take; a path stores at most
    // one photon, so N photon paths need at most N * sizeof(PhotonRecord)
    // bytes (twice that for a moment, while the chunks are concatenated):
    // 17 GiB, 2^29.1 photons of 32 bytes.
    static constexpr uint64_t kMaxPhotonBytes = uint64_t{17} << 30;
    // Both the memory cap and the 32-bit Sobol' sample index bound N.
    static constexpr uint64_t kMaxPhotons =
        std::min<uint64_t>(kMaxPhotonBytes / sizeof(PhotonRecord), uint64_t{1} << 32);

    uint64_t photons = 1'000'000;  // photon paths emitted
    bool photons_auto = false;     // "auto": the planner chooses (passes/render_plan.h)
    bool target_specular = true;
    int max_depth = 16;  // specular bounces
    int rr_depth = 4;
    // Motion blur (docs/motion.md): when something moves, each photon path
    // has a time over the shutter (a dimension of its own), and its photon
    // belongs to the slice of the shutter that holds it; each slice has
    // caches of its own. Unused in a scene that holds still.
    int time_slices = 16;
    static constexpr int kMaxTimeSlices = 128;  // the photon record's group field
    // Spectral transport (core/spectral.h): not a key of [shoot], set from
    // [render] spectral for the render (render_scene).
    bool spectral = false;

    void validate() const;  // throws InputError for impossible values
};

struct ShootStats {
    double seconds = 0.0;
    uint64_t paths_planned = 0;  // config.photons
    uint64_t paths_emitted = 0;  // photon paths traced, stored or not (fewer at a deadline)
    uint64_t photons_stored = 0;
    uint64_t paths_specular = 0;  // paths whose first hit was a specular surface
    uint64_t rays = 0;            // intersection rays traced
};

// A photon path's first ray and its weight: E[weight], over all emitted rays,
// is the total power of the luminaires (restricted, with targeting, to the
// directions toward the specular shapes).
struct EmittedPhoton {
    Ray ray;
    Color weight;  // Le cos / (pmf_light pdf_position pdf_direction), in W
    // Spectral rendering: the path's wavelengths, and `weight` is the
    // luminance of the RGB weight, the spectrum of luminaire `light` applied
    // when the photon is stored (emitted_xyz, core/spectral.h).
    std::optional<PathWavelengths> wl;
    uint32_t light = 0;  // the luminaire emitting it
    // Spectral: `weight` is RGB that varies from photon to photon (an
    // environment's texel), not the luminance of a luminaire's spectrum.
    bool rgb_varying = false;
    // Motion blur: the shutter's slice holding the path's time (ray.time).
    uint16_t slice = 0;
};

// How a shooting pass may end early, and how it reports.
struct ShootControl {
    // Set: stop before the first batch of paths that would end past it. The
    // photons are then those of the paths traced (a prefix of the path
    // indices), with power divided by that count, so the estimate stays
    // unbiased; at least one batch is always traced.
    std::optional<std::chrono::steady_clock::time_point> deadline;
    const std::atomic<bool>* interrupt = nullptr;  // set: throws Interrupted
    // Called between batches (about 4 a second) with (paths traced, paths
    // planned, seconds so far).
    std::function<void(uint64_t, uint64_t, double)> progress;
};

class ShootingPass {
  public:
    ShootingPass(const Scene& scene, const ShootingConfig& config, uint64_t seed);
    // Emitting the lights by `light_selection` (one weight per light; 0: the
    // light emits no photon) instead of by power, e.g. by the caustic flux
    // a pilot measured for each (passes/scene_pilot.h). The photon weights
    // divide by the selection's probability, so the caustic of every light
    // with weight > 0 keeps its expected value.
    ShootingPass(const Scene& scene, const ShootingConfig& config, uint64_t seed,
                 Distribution1D light_selection);

    // Traces config.photons paths. Returns an empty list (no path emitted)
    // when the scene has no specular shape or no light. Polls `interrupt`
    // between chunks of paths and throws Interrupted when it is set.
    PhotonList run(ShootStats* stats, const std::atomic<bool>* interrupt = nullptr) const;
    // The same under a deadline and with progress reports (ShootControl).
    PhotonList run(ShootStats* stats, const ShootControl& control) const;

    // Phase "emit" for one path: the first ray, or nullopt when it carries no
    // power. `cones` is scratch space, reused across calls.
    // `path`: the path's index (its time under motion blur, time_sample).
    std::optional<EmittedPhoton> emit(PixelSampler& sampler, TargetCones& cones, uint32_t path) const;
    // Every intersection ray of paths [0, paths), in path order, traced on
    // the calling thread (`caustica bench shoot` replays them through the
    // bare ray engine).
    std::vector<RecordedRay> record_rays(uint64_t paths) const;
    // The photons of paths [0, paths), in path order, traced on the calling
    // thread, as the pass finds them, before the list quantises them
    // (mapping/photons.h): for checks of the transport to float precision.
    std::vector<Photon> exact_photons(uint64_t paths) const;
    // Light groups (passes/light_groups.h): by light, its group, which each
    // photon stores (Photon::group); empty: every photon's is 0.
    void set_light_groups(std::vector<uint16_t> group_of_light) { group_of_light_ = std::move(group_of_light); }

  private:
    struct PathCounters {
        uint64_t photons_stored = 0;
        uint64_t paths_specular = 0;
        uint64_t rays = 0;
        std::vector<RecordedRay>* record = nullptr;  // benchmarking: every ray traced
        std::vector<Photon>* exact = nullptr;        // exact_photons: each photon unquantised
    };
    struct Chunk {
        PhotonRecords photons;
        PathCounters counters;
    };

    // Phase "trace": follows one emitted ray; appends at most one photon.
    void trace(const EmittedPhoton& emitted, PixelSampler& sampler, PhotonRecords& out,
               PathCounters& counters) const;
    // `record`, when given, receives every ray traced (record_rays).
    Chunk shoot_chunk(uint64_t first, uint64_t end, std::vector<RecordedRay>* record = nullptr,
                      std::vector<Photon>* exact = nullptr) const;
    // There are specular targets and a light that emits photons: run()
    // traces paths.
    bool emits() const;
    // Spectral: the reflectance a photon landing on `m` stores
    // (store_reflectance), its texture's at the hit when it has one.
    Color receiver_reflectance(const SurfaceInteraction& si, const Material& m, const MaterialSpectrum& s,
                               const PathWavelengths& w) const;
    // Chunks [begin, end) traced in parallel; throws Interrupted.
    void trace_batch(std::vector<Chunk>& chunks, size_t begin, size_t end,
                     const ShootControl& control) const;
    // Reserves the list's room after the first batch (shooting_pass.cpp).
    static void reserve(PhotonList& list, const std::vector<Chunk>& chunks, size_t first, size_t first_batch,
                        double first_seconds, const ShootControl& control);
    // Phase "store": chunks [begin, end) appended to the list in chunk
    // order (and freed), their counters added to `stats`; once every chunk
    // is in, the powers are divided by the paths emitted (normalise).
    static void append(std::vector<Chunk>& chunks, size_t begin, size_t end, PhotonList& list,
                       ShootStats& stats);
    static void gather_ranks(PhotonList& list, ShootStats& stats);
    static void normalise(PhotonList& list, uint64_t paths_emitted);

    const Scene& scene_;
    ShootingConfig config_;
    uint64_t seed_;  // of the photon streams, decorrelated from the gathering pass's
    // The specular shapes' bounding spheres (specular_bounding_spheres) in
    // their hierarchy, for the cones and the disks.
    std::shared_ptr<const TargetTree> target_tree_;
    // With more than TargetCones::kMaxCones targets, by light, the cut of the
    // tree its cones come from (empty for infinite lights); else empty.
    std::vector<std::vector<uint32_t>> light_cuts_;
    TargetDisks disks_;  // the targets seen along an infinite light's direction
    Distribution1D light_selection_;
    std::vector<uint16_t> group_of_light_;
    // Some shape moves (Scene::shapes_move): paths carry times, and each
    // photon's group is its slice of the shutter, not its light's group.
    bool motion_ = false;
    // Motion blur: path i's slice of the shutter is (i / slice_block_) mod
    // shoot.time_slices (see the constructor).
    uint64_t slice_block_ = 1;
    uint16_t slice_of(uint64_t path) const {
        return static_cast<uint16_t>((path / slice_block_) % static_cast<uint64_t>(config_.time_slices));
    }
    // Path i's index among its slice's paths: its slice's blocks laid end
    // to end, so that the paths of a slice traced so far are a prefix of
    // its indices.
    uint64_t index_in_slice(uint64_t path) const {
        const uint64_t k = static_cast<uint64_t>(config_.time_slices);
        return (path / (slice_block_ * k)) * slice_block_ + path % slice_block_;
    }
    // Motion blur: path i's sampler, its slice's own sequence, so that a
    // slice's photons are a low-discrepancy set of their own count rather
    // than a thinning of one sequence.
    PixelSampler path_sampler(uint64_t path) const {
        return PixelSampler(0, 0, static_cast<uint32_t>(index_in_slice(path)), hash_combine(seed_, slice_of(path)));
    }
};

}  // namespace caustica
