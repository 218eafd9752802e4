// The gathering pass: a unidirectional path tracer from the camera with
// next-event estimation (one sample of every light when there are at most
// kEveryLightLimit, else one light chosen by power) and multiple importance
// sampling (power heuristic, Veach 1997, ch. 9), Russian roulette,
// Owen-scrambled Sobol' pixel samples
// and a one-pixel box filter. Every contribution is tagged with its path
// class (passes/film.h).
//
// Parameters ([gather] in passes.toml):
//
// | key         | default | meaning                                              |
// |-------------|---------|------------------------------------------------------|
// | spp         | 16      | samples per pixel, >= 1 (ignored under --time-limit) |
// | max_depth   | 10      | scattering events per path, >= 1                     |
// | rr_depth    | 3       | scattering events before Russian roulette starts     |
// | tile_size   | 16      | pixels per tile side (parallel work unit), 4..256    |
//
//   [gather]
//   spp = 64
//   max_depth = 10
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/sampler.h"
#include "core/scene.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/film.h"

namespace caustica {

struct GatherConfig {
    int spp = 16;
    int max_depth = 10;
    int rr_depth = 3;
    int tile_size = 16;

    void validate() const;  // throws InputError for impossible values
};

// Estimators of the caustic paths L S+ D.
enum class CausticEstimator { PathTraced, PhotonMap, IllumMap };
inline constexpr CausticEstimator kCausticEstimators[] = {
    CausticEstimator::PhotonMap, CausticEstimator::IllumMap, CausticEstimator::PathTraced};
const char* estimator_name(CausticEstimator e);

// How the gathering pass obtains caustics. With a map estimator, emission
// reached from a diffuse vertex through specular vertices is not counted by
// the path tracer at the vertices where the map is looked up: the map holds
// exactly those paths (L S+ D). Compared estimators go into their own layers
// (PathClass::CausticPhotonMap, CausticIllumMap, CausticPathTraced) on the
// same camera paths.
//
// The photon map's depth budget: by default a lookup uses every stored photon
// (the photon paths have their own budget, shoot.max_depth bounces). With
// path_depth_budget, a lookup at a camera vertex reached after d scattering
// events (the vertex itself included) uses only photons of at most
// max_depth - d specular bounces, so that every caustic path, like every other
// path, has at most max_depth scattering events: the depth convention of a
// unidirectional reference. The illumination maps sum photons of every depth
// in their texels and cannot do this.
struct CausticSetup {
    CausticEstimator estimator = CausticEstimator::PathTraced;
    bool lookup_all = true;  // look the map up at every diffuse vertex, else the first only
    bool path_depth_budget = false;  // photon map: photon bounces <= max_depth - camera depth
    bool compare_photon_map = false;
    bool compare_illum_map = false;
    bool compare_path_traced = false;
    const PhotonMap* photon_map = nullptr;
    PhotonMapConfig photon_map_config;
    const IlluminationMaps* illum_maps = nullptr;
    // Progressive photon mapping (passes/progressive.h): the fixed radius of
    // the photon-map estimate at each pixel's first diffuse vertex
    // (row-major, one per pixel; 0: k nearest there) and at later diffuse
    // vertices (0: k nearest). Null and 0 outside progressive rendering.
    const std::vector<float>* pixel_radius = nullptr;
    float deep_radius = 0.0f;

    bool uses_photon_map() const {
        return estimator == CausticEstimator::PhotonMap || compare_photon_map;
    }
    bool uses_illum_maps() const {
        return estimator == CausticEstimator::IllumMap || compare_illum_map;
    }
    // The comparison layers this setup fills.
    std::vector<PathClass> extra_layers() const;
};

// How long to run and how to report, set by the command line.
struct RenderControl {
    double time_limit_seconds = 0.0;  // > 0: sample passes until the time is spent
    // The sample passes to render: indices first_pass, first_pass + 1, ...;
    // pass_count 0 means gather.spp (or, time-limited, until the time is spent).
    int first_pass = 0;
    int pass_count = 0;
    const std::atomic<bool>* interrupt = nullptr;
    // Called after each sample pass with (passes done, planned passes or 0
    // when time-limited, elapsed seconds, fraction done in [0, 1]).
    std::function<void(int, int, double, double)> progress;
};

// A ray as the gathering pass traced it, for replaying through the bare ray
// engine in `caustica bench`.
struct RecordedRay {
    Vec3 o, d;
    float tmax;
    bool shadow;
    uint32_t origin_shape;  // Ray::origin_shape
};

// Per-task ray counters; `record` is null except when benchmarking.
struct RayCounters {
    uint64_t rays = 0;
    uint64_t shadow_rays = 0;
    std::vector<RecordedRay>* record = nullptr;
    void count(const Vec3& o, const Vec3& d, float tmax, bool shadow, uint32_t origin_shape) {
        ++rays;
        shadow_rays += shadow;
        if (record) record->push_back({o, d, tmax, shadow, origin_shape});
    }
};

// What one task reuses across camera samples: counters and query buffers.
struct GatherScratch {
    RayCounters counters;
    PhotonQuery photon_query;
    uint64_t nonfinite = 0;  // camera samples with a NaN or infinite value, dropped
};

struct GatherStats {
    double seconds = 0.0;
    int passes = 0;          // whole sample passes completed
    uint64_t samples = 0;    // camera samples taken (all pixels)
    uint64_t rays = 0;       // intersection + shadow rays
    uint64_t shadow_rays = 0;
    uint64_t nonfinite_samples = 0;  // dropped (set to zero) before reaching the film
    bool interrupted = false;

    // Adds the counts of a later run (progressive iterations, halves).
    void accumulate(const GatherStats& later);
};

class GatheringPass {
public:
    // Next-event estimation samples every light up to this many lights, one
    // light chosen by power beyond (estimate_direct).
    static constexpr size_t kEveryLightLimit = 8;

    // `diagnostics`: the diagnostic layers the samples report (passes/film.h).
    GatheringPass(const Scene& scene, const GatherConfig& config, const CausticSetup& caustics,
                  uint64_t seed, DiagnosticSet diagnostics = {});
    GatherStats render(Film& film, const RenderControl& control) const;
    // Radiance of one camera sample (pixel px, py; sample index i).
    PathContributions sample_pixel(int px, int py, uint32_t index, GatherScratch& scratch) const;

private:
    bool shadow_ray_blocked(const SurfaceInteraction& si, const LightLiSample& ls,
                            RayCounters& counters) const;
    // Which maps were looked up at a diffuse vertex.
    struct MapLookup {
        bool photon_map = false;
        bool illum_map = false;
    };
    // The caustic from the maps at a diffuse vertex, into the selected and
    // the compared layers.
    struct LookupVertex {
        const SurfaceInteraction& si;
        const Vec3& ng;
        const Frame& frame;
        const Vec3& wo;  // local
        const Material& material;
        int diffuse_vertices;  // this one included
        int events;            // scattering events up to this vertex, itself included
        size_t pixel;          // y * width + x
    };
    MapLookup add_map_caustics(const LookupVertex& v, const Color& beta, GatherScratch& scratch,
                               PathContributions& out) const;
    // Next-event estimation at a diffuse vertex: with at most
    // kEveryLightLimit lights one sample of each, so that a bright small
    // light is not starved by a faint large one; with more, one light
    // chosen by power. `u_select` and `u_light` serve the first sample;
    // further lights draw their own dimensions from `sampler`.
    Color estimate_direct(const LookupVertex& v, const Vec3& wo_world, float u_select, Vec2 u_light,
                          PixelSampler& sampler, RayCounters& counters) const;
    Color light_sample(const LookupVertex& v, const Vec3& wo_world, const Light& light,
                       float select_pmf, float uc, Vec2 u, RayCounters& counters) const;
    // The probability that next-event estimation samples `light` at a vertex.
    float nee_selection_pmf(size_t light) const;
    // The diagnostic layers' values at the first diffuse vertex.
    void record_diagnostics(const LookupVertex& v, GatherScratch& scratch,
                            SampleDiagnostics& diag) const;
    Color path_traced_share(const MapLookup& lookup, CausticEstimator e, const Material& material,
                            const BsdfSample& bs) const;
    const Scene& scene_;
    GatherConfig config_;
    CausticSetup caustics_;
    uint64_t seed_;
    DiagnosticSet diagnostics_;
};

}  // namespace caustica
