// One render of a scene with a pass configuration: the light caches and
// the gathering pass, as rounds of the render schedule
// (passes/render_schedule.h), which owns the time limit (covering every
// phase, cache builds included), the stop rule, the interrupt checks, the
// progress reports and the counters. This file supplies what a round does
// and which rounds there are.
//
// Plain: one round: the shooting pass and the maps once, then gather.spp
// sample passes (or, under a time limit, sample passes until the budget is
// spent).
//
// Progressive (caustic.progressive = true): rounds (iterations) i = 1, 2,
// ... of a fresh shooting pass (shoot.photons paths, its own seed), fresh
// maps, and caustic.iteration_spp camera sample passes, accumulated into one
// film (caustic.iterations rounds, or rounds until the time limit); the
// caustic is the average of the iterations' estimates. The density
// estimation radius shrinks from one iteration to the next as in
// probabilistic progressive photon mapping (Knaus and Zwicker 2011, eq. 20),
//
//   r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1),
//
// so that r_i^2 ~ i^(alpha - 1) -> 0: the bias of iteration i falls as
// r_i^2 and that of the average of N iterations as N^(alpha - 1), while one
// iteration's variance grows as 1 / r_i^2 ~ i^(1 - alpha) and that of the
// average falls as N^(-alpha). The mean squared error of the average falls
// as N^(-2/3) at alpha = 2/3, where the two balance. The photon map's radius is per pixel at the
// first diffuse vertex (each pixel starts from its mean k-NN radius of the
// first iteration, or caustic.initial_radius) and one radius for later
// vertices (the median of the pixels' first radii); the illumination maps
// shrink every splat footprint by r_i / r_1 and refine their texels by the
// same factor (up to illummap.max_texels), so that their own resolution
// does not become the bias that remains.
//
// With output.noise_estimate the render is made twice, seeds s and s + 1,
// each with half the samples, iterations or time, and the films merged;
// the relative MSE between the two halves' combined images measures the
// noise of the average (about a quarter of it).
//
// An interrupt (RenderControl::interrupt) stops the shooting pass, the map
// builds and the gathering pass within milliseconds (FLANN's kd-tree build
// excepted, which is checked right before and after); the result keeps the
// samples taken so far and says what was rendered: `interrupted`, the phase,
// and the seeds whose samples it holds. Interrupted during the second half
// of a noise estimate, the halves' difference is weighed by their per-pixel
// sample counts, so the noise layer still estimates the error of the merged
// image; interrupted during the first half, there is no noise estimate and
// the result holds the first seed only.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/scene.h"
#include "mapping/illumination_map.h"
#include "passes/film.h"
#include "passes/gathering_pass.h"
#include "passes/pass_config.h"
#include "passes/render_control.h"
#include "passes/render_plan.h"
#include "passes/shooting_pass.h"

namespace caustica {

struct NoiseEstimate {
    double halves_relmse = 0.0;     // relMSE between the halves' combined images
    double estimated_relmse = 0.0;  // of their average against the converged image: 1/4 of it
    // Per pixel and channel |a - b| / 2 of the halves' combined images: its
    // square estimates the squared error of their average, so the noise of
    // any region follows (written as the layer "noise").
    std::vector<float> half_difference;
    uint64_t half_samples[2] = {0, 0};  // camera samples of each half (fewer in an interrupted one)
};

// A render's counters: summed over its rounds and over the halves of a
// noise estimate, in one place (accumulate).
struct RenderCounters {
    GatherStats gather;
    ShootStats shoot;                // summed over iterations
    double index_seconds = 0.0;      // kd-tree builds, summed
    double illummap_seconds = 0.0;   // illumination-map builds, summed
    size_t photon_map_bytes = 0;     // largest over iterations
    size_t illum_map_bytes = 0;      // largest over iterations
    std::optional<IllumMapStats> illum_stats;  // of the last iteration
    int iterations = 0;              // progressive iterations (1 when plain)

    // Adds a later round's or half's counters.
    void accumulate(const RenderCounters& later);
};

struct RenderResult : RenderCounters {
    explicit RenderResult(Film f) : film(std::move(f)) {}

    Film film;  // with its layers: film.to_image() is the image to write
    float final_radius_scale = 1.0f; // r_N / r_1 (progressive)
    std::optional<NoiseEstimate> noise;
    bool interrupted = false;
    std::string interrupted_during;  // "the shooting pass", "the gathering pass", ...
    std::vector<uint64_t> seeds;     // of the renders whose samples the film holds
    std::optional<RenderPlan> plan;  // when the planner decided a key ("auto")
    // Balanced rounds: each round's record (the last holds the final
    // error estimate) and why the render stopped.
    std::vector<RoundRecord> rounds;
    std::string stopped_because;
    PassConfig config;               // the configuration rendered, the plan's choices laid in
};

// Renders `scene`. `control` gives the time limit (covering every pass, the
// pilot included), the interrupt flag and the progress callbacks. When a key
// of `config` is "auto", a pilot runs first and the planner decides it
// (passes/render_plan.h); the result holds the plan and the configuration
// rendered.
RenderResult render_scene(const Scene& scene, const PassConfig& config, uint64_t seed,
                          const RenderControl& control);

// The radius factor r_i / r_1 of iteration i (1-based) for alpha; a
// fractional i for rounds of unequal photon counts (passes/render_job.cpp).
double progressive_radius_scale(double iteration, double alpha);

// The illumination maps' photons per adaptive footprint in a balanced round
// of round_paths photon paths after a first round of first_paths, for
// illummap.adaptive_k = k: k N / N_1 (its radius the one the paths traced
// so far give), but at least k / 4, so that a round of few paths gathers a
// few photons per footprint and its radius grows instead, to at most twice
// that (docs/planner.md, "Balanced rounds").
int round_adaptive_k(int k, double round_paths, double first_paths);

// Bytes the film and image buffers of a width x height render with
// `config` take at their peak (films, the written layers, the noise
// estimate's halves) and `light_groups` light groups: what must fit in
// memory before any pass starts.
uint64_t render_buffer_bytes(int width, int height, const PassConfig& config, size_t light_groups = 0);

// The image layers a render with `config` writes: the combined image, the
// combined classes, the compared estimators, two per light group and the
// diagnostics (and the noise estimate's "noise" layer besides).
int written_layer_count(const PassConfig& config, size_t light_groups = 0);

}  // namespace caustica
