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

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/sampler.h"
#include "core/scene.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/caustic_estimators.h"
#include "passes/film.h"
#include "passes/ray_counters.h"
#include "passes/render_control.h"

namespace caustica {

struct GatherConfig {
    int spp = 16;
    int max_depth = 10;
    int rr_depth = 3;
    int tile_size = 16;
    // Spectral transport (core/spectral.h): not a key of [gather], set from
    // [render] spectral for the render (render_scene).
    bool spectral = false;

    void validate() const;  // throws InputError for impossible values
};

// How the gathering pass obtains caustics. With a map estimator, emission
// reached from a diffuse vertex through specular vertices is not counted by
// the path tracer at the vertices where the map is looked up: the map holds
// exactly those paths (L S+ D). Compared estimators go into their own layers
// (caustic_layer in passes/film.h) on the same camera paths.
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
    // The estimator of each shape where receivers have their own
    // ([caustic] receivers, estimators_by_shape); empty: `estimator` for all.
    std::vector<CausticEstimator> by_shape;
    bool lookup_all = true;  // look the map up at every diffuse vertex, else the first only
    bool path_depth_budget = false;  // photon map: photon bounces <= max_depth - camera depth
    EstimatorSet compare;  // the estimators computed alongside, into their own layers
    const PhotonMap* photon_map = nullptr;
    PhotonMapConfig photon_map_config;
    const IlluminationMaps* illum_maps = nullptr;
    // Progressive photon mapping (passes/render_job.h): the fixed radius of
    // the photon-map estimate at each pixel's first diffuse vertex
    // (row-major, one per pixel; 0: k nearest there) and at later diffuse
    // vertices (0: k nearest). Null and 0 outside progressive rendering.
    const std::vector<float>* pixel_radius = nullptr;
    float deep_radius = 0.0f;
    // Light groups (passes/light_groups.h): by light, its group; the number
    // of groups (0: none); with the illumination maps, each group's maps
    // (null: a group whose photons deposited nothing), whose sum is
    // illum_maps.
    std::vector<uint16_t> group_of_light;
    size_t group_count = 0;
    std::vector<const IlluminationMaps*> illum_by_group;
    // Motion blur (docs/motion.md): each slice of the shutter's photon map
    // and illumination maps (empty: one of each, photon_map and
    // illum_maps); a camera path at time t looks up the slice holding t.
    std::vector<const PhotonMap*> photon_by_time;
    std::vector<const IlluminationMaps*> illum_by_time;

    // The estimator selected on `shape`.
    CausticEstimator selected(uint32_t shape) const {
        return by_shape.empty() ? estimator : by_shape[shape];
    }
    // The estimator selected on some shape, or a compared one.
    bool uses(CausticEstimator e) const;
    // Some estimator used looks cache c up.
    bool uses(CausticCache c) const;
};

// What one task reuses across camera samples: counters and query buffers.
struct GatherScratch {
    RayCounters counters;
    PhotonQuery photon_query;
    uint64_t samples = 0;    // camera samples taken
    uint64_t nonfinite = 0;  // camera samples with a NaN or infinite value, dropped
    // Light groups: a sample's shares (PathContributions::groups) and one
    // lookup's or light sample's shares by group.
    std::vector<Color> group_sums, group_parts;
    // The first n of group_parts, zeroed, for one lookup's or light sample's shares.
    std::span<Color> zeroed_parts(size_t n) {
        const std::span<Color> parts = std::span<Color>(group_parts).first(n);
        std::fill(parts.begin(), parts.end(), Color(0.0f));
        return parts;
    }
};

struct GatherStats {
    double seconds = 0.0;
    int passes = 0;          // whole sample passes completed
    uint64_t samples = 0;    // camera samples taken (all pixels)
    uint64_t rays = 0;       // intersection + shadow rays
    uint64_t shadow_rays = 0;
    uint64_t nonfinite_samples = 0;  // dropped (set to zero) before reaching the film
    bool interrupted = false;
    bool cut = false;  // the deadline left tiles of a pass unrendered

    // Adds the counts of a later run (progressive iterations, halves).
    void accumulate(const GatherStats& later);
};

// Where the deadline may cut a sample pass: no tile begins after `at`.
// `spread`: the pass may well end there, so it renders its tiles in
// kPassSweeps sweeps, sweep s the pixels (x, y) whose pass_sweep_of(x, y)
// is s (a 4 x 4 ordered dither): cut short, it leaves its samples spread
// evenly over the image, not a block of whole tiles. (Sweeps cost 3-7 %
// of a pass's rays per second, as each pixel's film entries are fetched
// once per sweep: only a pass likely to be cut takes them.)
struct PassCut {
    std::chrono::steady_clock::time_point at;
    bool spread = false;
};
inline constexpr int kPassSweeps = 16;
int pass_sweep_of(int x, int y);

class GatheringPass {
public:
    // Next-event estimation samples every light up to this many lights, one
    // light chosen by power beyond (estimate_direct).
    static constexpr size_t kEveryLightLimit = 8;

    // `diagnostics`: the diagnostic layers the samples report (passes/film.h).
    GatheringPass(const Scene& scene, const GatherConfig& config, const CausticSetup& caustics,
                  uint64_t seed, DiagnosticSet diagnostics = {});
    // Renders the sample passes control asks for (gather.spp, or until its
    // time limit) through the render schedule (passes/render_schedule.h).
    GatherStats render(Film& film, const RenderControl& control) const;
    // One sample pass: sample `index` of every pixel, into `film`; its
    // counters (passes left 0: the schedule counts whole passes). An
    // interrupt stops it between tiles, leaving it partial; so does
    // `cut`, if given: no tile begins after cut->at (the pass's stats say
    // `cut`). Each pixel keeps its own sample count, so a partial pass
    // leaves a valid image when every pixel had a sample before.
    GatherStats render_pass(Film& film, int index, const std::atomic<bool>* interrupt,
                            std::optional<PassCut> cut = {}) const;
    // Radiance of one camera sample (pixel px, py; sample index i).
    PathContributions sample_pixel(int px, int py, uint32_t index, GatherScratch& scratch) const;

private:
    // The samples `index` of the pixels of the tile at (x0, y0).
    // The pixels of the tile at (x0, y0) whose pass_sweep_of is `sweep`
    // (-1: all).
    void render_tile(Film& film, int x0, int y0, uint32_t index, int sweep, GatherScratch& scratch) const;
    // One camera path as it is traced (gathering_pass.cpp).
    struct PathState;
    // The sample dimensions every path vertex draws, in order.
    struct VertexSamples;

    bool shadow_ray_blocked(const SurfaceInteraction& si, const LightLiSample& ls,
                            RayCounters& counters) const;
    // A path vertex at a surface, with what lookups and shading there need.
    struct LookupVertex {
        const SurfaceInteraction& si;
        const Vec3& ng;
        const Frame& frame;
        const Vec3& wo;  // local
        const Material& material;  // at the path's wavelengths when spectral
        // What the caches' lookups apply: the scene's material, or in
        // spectral rendering its MaterialSpectrum::lookup_material.
        const Material& lookup_material;
        const PathWavelengths* wl;  // the path's wavelengths; null in RGB rendering
        const Color& beta;          // the path's throughput up to this vertex
        int diffuse_vertices;  // this one included
        int events;            // scattering events up to this vertex, itself included
        size_t pixel;          // y * width + x
    };
    // Emission that the path reached (camera ray or BSDF sample), into its
    // path class.
    void add_emission(const PathState& s, const SurfaceInteraction& si,
                      PathContributions& out) const;
    // Emission of the infinite lights (environment, sun) along a ray that
    // left the scene, into its path class.
    void add_escaped(const PathState& s, PathContributions& out) const;
    // Radiance Le of luminaire `light` reached by the path, with MIS weight w.
    void add_emitted(const PathState& s, size_t light, const Color& Le, float w,
                     PathContributions& out) const;
    // Scatters the path at its current vertex: the lookups and next-event
    // estimation at a diffuse vertex, then the BSDF sample. False when the
    // path ends there.
    bool extend_path(PathState& s, const SurfaceInteraction& si, const Material& material,
                     int depth, PixelSampler& sampler, GatherScratch& scratch, PathContributions& out) const;
    void shade_diffuse_vertex(PathState& s, const LookupVertex& v, const VertexSamples& u,
                              PixelSampler& sampler, GatherScratch& scratch,
                              PathContributions& out) const;
    // Continues the path by sampling the BSDF, with Russian roulette.
    bool continue_path(PathState& s, const LookupVertex& v, const VertexSamples& u,
                       bool diffuse_vertex) const;
    // The caustic from the caches at a diffuse vertex, from the estimator
    // `selected` there (caustics_.selected of its shape) into the caustic
    // layer and the compared ones into theirs; returns the estimators whose
    // cache was looked up.
    EstimatorSet add_map_caustics(const LookupVertex& v, CausticEstimator selected, const Color& beta,
                                  GatherScratch& scratch, PathContributions& out) const;
    // One estimator's cache lookup, times beta; nullopt for no lookup (no
    // cache, or a depth budget that leaves no photon).
    // `parts`, when not empty, receives each light group's share of it
    // (the same times beta), one entry per group.
    std::optional<Color> map_caustic(CausticCache cache, const LookupVertex& v, const Color& beta,
                                     GatherScratch& scratch, SampleDiagnostics& diag,
                                     std::span<Color> parts) const;
    std::optional<Color> photon_map_caustic(const LookupVertex& v, const Color& beta,
                                            GatherScratch& scratch, SampleDiagnostics& diag,
                                            std::span<Color> parts) const;
    Color illum_map_caustic(const LookupVertex& v, const Color& beta, std::span<Color> parts) const;
    // The light group of light `l` (light groups only).
    uint32_t group_of(size_t l) const { return caustics_.group_of_light[l]; }
    // Next-event estimation at a diffuse vertex (in spectral rendering
    // times the throughput v.beta and as the film's linear sRGB; in RGB
    // without the throughput): with at most
    // kEveryLightLimit lights one sample of each, so that a bright small
    // light is not starved by a faint large one; with more, one light
    // chosen by power. `u_select` and `u_light` serve the first sample;
    // further lights draw their own dimensions from `sampler`.
    // `by_group`, when not empty, receives each light group's share.
    Color estimate_direct(const LookupVertex& v, const Vec3& wo_world, float u_select, Vec2 u_light,
                          PixelSampler& sampler, RayCounters& counters,
                          std::span<Color> by_group = {}) const;
    Color light_sample(const LookupVertex& v, const Vec3& wo_world, size_t light,
                       float select_pmf, float uc, Vec2 u, RayCounters& counters) const;
    // A cache's XYZ estimate in spectral rendering (computed with beta 1)
    // continued along the path's throughput beta, as the film's linear
    // sRGB: exactly when beta is the same at the three wavelengths, else
    // through a smooth metamer of the estimate (xyz_metamer).
    static Color cache_to_film(const Color& beta, const PathWavelengths& wl, const Color& estimate);
    // The probability that next-event estimation samples `light` at a vertex.
    float nee_selection_pmf(size_t light) const;
    // The diagnostic layers' values at the first diffuse vertex.
    void record_diagnostics(const LookupVertex& v, GatherScratch& scratch,
                            SampleDiagnostics& diag) const;
    Color path_traced_share(const EstimatorSet& looked_up, CausticEstimator e,
                            const Material& material, const BsdfSample& bs) const;
    const Scene& scene_;
    GatherConfig config_;
    CausticSetup caustics_;
    uint64_t seed_;
    DiagnosticSet diagnostics_;
    bool motion_ = false;  // the scene moves: camera samples carry times (Scene::has_motion)
    // Motion blur: the caches of the slice of the shutter holding normalised time t.
    size_t time_slice(float time, size_t slices) const {
        return std::min(slices - 1, static_cast<size_t>(time * static_cast<float>(slices)));
    }
    const PhotonMap* photon_map_at(float time) const {
        const auto& by_time = caustics_.photon_by_time;
        return by_time.empty() ? caustics_.photon_map : by_time[time_slice(time, by_time.size())];
    }
    const IlluminationMaps* illum_maps_at(float time) const {
        const auto& by_time = caustics_.illum_by_time;
        return by_time.empty() ? caustics_.illum_maps : by_time[time_slice(time, by_time.size())];
    }
    std::vector<uint32_t> infinite_lights_;  // indices of the environment and distant lights
    float pixel_angle_ = 0.0f;  // a pixel's angle: a camera ray cone's width per unit of length
};

}  // namespace caustica
