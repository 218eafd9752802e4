// The pilot: a short look at a scene before the main passes, from which the
// planner (passes/render_plan.h) decides how much of each pass to run.
//
//   photons  every light shoots its own small batch of photon paths (the
//            shooting pass, aimed at the specular shapes): what caustic flux
//            each light puts through specular surfaces, onto which diffuse
//            receivers, how densely, and at what rate paths are traced;
//   camera   a coarse grid of camera rays, followed through specular
//            surfaces to their first diffuse vertex: which receivers the
//            camera sees and how large a pixel is on each (its footprint);
//            and the same grid path traced (the gathering pass without
//            caches) to time one camera sample.
//
// The pilot's choices are deterministic for a seed (its timings are not);
// it costs a fraction of a second on the shipped scenes (docs/planner.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/color.h"
#include "core/scene.h"
#include "passes/gathering_pass.h"
#include "passes/shooting_pass.h"

namespace caustica {

struct PilotConfig {
    uint64_t paths_per_light = 1u << 15;  // photon paths each light traces
    int camera_grid = 48;                 // camera rays along the image's longer side
    int max_depth = 16;                   // specular bounces (photons and camera rays)
    // Time illumination-map builds of the pilot's photons over about
    // kTimedTexels and 4 kTimedTexels texels (ScenePilot::texel_seconds): for a plan under a
    // time limit, whose texel density must fit it.
    bool time_texels = false;
    static constexpr double kTimedTexels = 2.5e5;
};

// One diffuse shape as the pilot saw it.
struct ReceiverPilot {
    uint32_t shape = 0;
    uint64_t photons = 0;     // pilot photons stored on it
    double flux = 0.0;        // their power, luminance (W, for one full render's worth)
    double area = 0.0;        // the shape's area (m^2)
    double lit_area = 0.0;    // the part of it the photons covered (m^2): cells of about 1/4096 of it
    double lit_face_area = 0.0;  // meshes: the faces holding photons, whole (m^2); else lit_area
    // Photons per m^2 around a typical photon, per pilot photon path: the
    // density of a render of N paths is N times this.
    double density_per_path = 0.0;
    uint64_t camera_hits = 0;     // camera rays whose first diffuse vertex is on it
    double pixel_footprint = 0.0; // side of a pixel on it (m), a low percentile; 0: unseen
    size_t lit_faces = 0;         // meshes: faces holding pilot photons
    bool curved = false;          // sphere, cylinder or a mesh not in one plane
};

struct LightPilot {
    double power = 0.0;         // emitted power, luminance (W)
    double caustic_flux = 0.0;  // of it reaching a diffuse receiver after specular bounces
    uint64_t photons = 0;       // its pilot photons stored
};

struct ScenePilot {
    bool has_specular = false;
    std::vector<LightPilot> lights;
    std::vector<ReceiverPilot> receivers;  // shapes with pilot photons or camera hits
    uint64_t paths = 0;              // pilot photon paths traced, all lights
    double shoot_seconds = 0.0;
    double paths_per_second = 0.0;   // shooting rate measured
    double photons_per_path = 0.0;   // stored photons per path (lights by the plan's selection)
    double sample_seconds = 0.0;     // CPU seconds of one camera sample (path traced, one thread)
    // Rays (intersection and shadow) per photon path and per camera sample:
    // counts, so that a plan made from them is the same on any machine.
    double rays_per_path = 0.0;
    double rays_per_sample = 0.0;
    // An illumination-map build's cost, texel_build_seconds + texel_seconds
    // per texel (PilotConfig::time_texels; 0: not timed), from two timed
    // builds of the pilot's photons. The lattice's own work (density
    // pyramid, zeroing, tables) grows with the texels whatever the photon
    // count; the per-build part holds the splats of the pilot's photons.
    double texel_seconds = 0.0;
    double texel_build_seconds = 0.0;
    double seconds = 0.0;            // the whole pilot

    double caustic_flux() const;
    double light_power() const;
    const ReceiverPilot* receiver(uint32_t shape) const;
};

ScenePilot run_pilot(const Scene& scene, const ShootingConfig& shoot, const GatherConfig& gather,
                     uint64_t seed, const PilotConfig& config = {});

// The pilot's timings as a process running `slowdown` times slower than its
// own CPU time will see them (a loaded machine): each time that many times
// longer, each rate that many times lower. The pilot's own timings are of a
// few milliseconds, which a time-shared core gives whole as often as not
// (on a third of a core its one sample pass was estimated at 0.6 s and took
// 2 s); the process's wall time over its CPU time since it started is the
// steadier figure.
void scale_pilot_timings(ScenePilot& pilot, double slowdown);

// Wall seconds of a sample pass over `camera`'s image at `sample_seconds`
// of CPU per camera sample (ScenePilot::sample_seconds), on 1 /
// `threads_inverse` workers.
double sample_pass_seconds(double sample_seconds, const Camera& camera, double threads_inverse);

// Wall seconds of one sample pass over the whole image on `threads`
// workers, from the camera pilot's grid of samples path traced once each
// before any cache exists: a lower bound (the caches' lookups and the
// film's first touch add to a real pass's time).
double estimate_sample_pass_seconds(const Scene& scene, const GatherConfig& gather, uint64_t seed,
                                    int threads, const PilotConfig& config = {});

}  // namespace caustica
