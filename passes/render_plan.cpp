#include "passes/render_plan.h"

#include "core/distributed.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <unordered_map>

#include <tbb/task_arena.h>

#include "core/distributed.h"
#include "core/math.h"
#include "passes/caustic_caches.h"
#include "passes/light_groups.h"

namespace caustica {

namespace {

// Thresholds of the rules (docs/planner.md says why each is where it is).
constexpr double kNegligibleShare = 1e-3;   // caustic flux / light power: path tracing suffices
constexpr double kMainShare = 0.9;          // the receivers holding this share of the caustic
constexpr size_t kManyReceivers = 8;        // more: a photon map, one structure for all
constexpr double kSmallCurvedPixels = 48.0; // a curved receiver narrower than this many pixels
constexpr double kGlossyShare = 0.02;       // of the caustic reflected by glossy lobes: texels miss it
constexpr double kFootprintsPerRadius = 1.5;  // the density estimate's radius, in pixel footprints
constexpr double kRoundsPerLimit = 64.0;    // a time limit's first round: this fraction of it
constexpr double kFirstRoundShare = 0.25;   // a time limit's first round: at most this share of its paths
constexpr double kRoundSeconds = 0.25;      // a target error's first round
constexpr uint64_t kMinPhotons = uint64_t{1} << 16;
constexpr uint32_t kPlannedTexels = 32'000'000;  // 384 MB of texels
constexpr double kLatticeShare = 0.1;  // of a time limit, for the texel lattices' own work
constexpr double kRoundsBuilt = 8.0;   // rounds under a time limit (they double from 1/64 of it)
constexpr double kOneBuildShare = 0.25;  // of a time limit, for a hand-set density's one build
constexpr double kTexelsPerFootprint = 0.4;  // texel spacing, in pixel footprints
// texel spacing in splat radii (the coarser counts): the same spacing at the radius wanted
constexpr double kTexelsPerRadius = kTexelsPerFootprint / kFootprintsPerRadius;
constexpr double kTexelShortfall = 4.0;   // texels needed / affordable beyond which: the photon map
constexpr double kMaxRadiusPerRadius = 1.0;  // the planned photon map's search radius, in radii wanted
constexpr uint64_t kMaxPlannedPhotons = uint64_t{1} << 27;

std::string fmt(double v, int digits = 3) {
    std::ostringstream s;
    s << std::setprecision(digits) << v;
    return s.str();
}

// "100 %", "8.5 %", "0.032 %": two significant digits, never an exponent
// above 1 %.
std::string percent(double share) {
    const double p = 100.0 * share;
    if (p < 1.0) return fmt(p, 2) + " %";
    std::ostringstream s;
    s << std::fixed << std::setprecision(p < 10.0 ? 1 : 0) << p << " %";
    return s.str();
}

// Lights whose caustic the path tracer cannot find, or finds poorly:
// delta lights; a sun, whose disc (0.53 degrees: 7e-5 sr) a path through
// glass reaches once in tens of thousands of samples; an environment,
// whose bright texels (a sky's glow, an HDR's sun) do the same. Their
// share of the lights' power says little besides: an infinite light's is
// what crosses the whole scene's bounding sphere.
bool light_is_pointlike(const Scene& scene, size_t l) {
    return is_delta(scene.lights[l]) || is_infinite(scene.lights[l]);
}

// The receivers that hold kMainShare of the caustic flux, brightest first.
std::vector<const ReceiverPilot*> main_receivers(const ScenePilot& pilot) {
    std::vector<const ReceiverPilot*> out;
    const double total = pilot.caustic_flux();
    double sum = 0.0;
    for (const ReceiverPilot& r : pilot.receivers) {
        if (r.photons == 0 || sum >= kMainShare * total) break;
        out.push_back(&r);
        sum += r.flux;
    }
    return out;
}

// The side of a pixel where the caustic is seen: the receiver's own, else
// (not seen directly: only through glass, or not at all) the scene's size
// at the image's resolution.
double footprint_of(const Scene& scene, const ReceiverPilot& r) {
    if (r.pixel_footprint > 0.0) return r.pixel_footprint;
    const Vec3 d = scene.bounds.hi - scene.bounds.lo;
    return glm::length(d) * 2.0 * scene.camera.tan_half_fov / scene.camera.height;
}

// True when a point-like light (point, spot, IES, sun, environment) puts
// light into the caustic: the path tracer cannot find that part, or badly.
bool has_delta_caustic(const Scene& scene, const ScenePilot& pilot) {
    for (size_t l = 0; l < pilot.lights.size(); ++l) {
        if (light_is_pointlike(scene, l) && pilot.lights[l].caustic_flux > 0.0) return true;
    }
    return false;
}

struct Decision {
    bool shoot = false;
    std::string reason;
};

Decision decide_shooting(const Scene& scene, const ScenePilot& pilot) {
    if (!pilot.has_specular) return {false, "no specular shape in the scene"};
    const double flux = pilot.caustic_flux(), power = pilot.light_power();
    if (!(flux > 0.0)) {
        return {false, "none of the pilot's " + std::to_string(pilot.paths) +
                           " photon paths reached a diffuse surface through a specular one"};
    }
    const bool delta_caustic = has_delta_caustic(scene, pilot);
    const double share = power > 0.0 ? flux / power : 0.0;
    if (!delta_caustic && share < kNegligibleShare) {
        return {false, "the caustic carries " + percent(share) + " of the lights' power (below " +
                           percent(kNegligibleShare) + "): the path tracer's own estimate suffices"};
    }
    return {true, "the caustic carries " + percent(share) + " of the lights' power" +
                      (delta_caustic ? ", some of it from point-like lights, a sun or an environment, which the path tracer finds poorly"
                                     : "")};
}

void plan_lights(const Scene& scene, const ScenePilot& pilot, RenderPlan& plan) {
    const double flux = pilot.caustic_flux();
    plan.light_weights.assign(pilot.lights.size(), 0.0f);
    for (size_t l = 0; l < pilot.lights.size(); ++l) {
        const LightPilot& lp = pilot.lights[l];
        plan.light_weights[l] = static_cast<float>(lp.caustic_flux);
        // By its index, and the name the scene gave it (a glTF light's).
        std::string subject = "light " + std::to_string(l);
        if (l < scene.light_names.size() && !scene.light_names[l].empty()) subject += " \"" + scene.light_names[l] + "\"";
        if (lp.caustic_flux > 0.0) {
            plan.rows.push_back({subject, percent(lp.caustic_flux / flux) + " of the photons",
                                 "its share of the caustic flux (" + std::to_string(lp.photons) +
                                     " pilot photons)"});
        } else {
            plan.rows.push_back({subject, "no photons",
                                 "none of its pilot paths reached a diffuse surface through a "
                                 "specular one"});
        }
    }
}

// The share of receiver r's reflectance in lobes other than the Lambertian
// one (a Phong material's ks): what an illumination map, which holds
// irradiance and reflects it by rho / pi, cannot give back.
double glossy_share(const Scene& scene, const ReceiverPilot& r) {
    const Material& m = scene.materials[scene.shapes[r.shape].material];
    const double all = material_albedo(m).luminance();
    if (!(all > 0.0)) return 0.0;
    return std::clamp(1.0 - double(diffuse_reflectance(m).luminance()) / all, 0.0, 1.0);
}

// The share of the main receivers' caustic that their glossy lobes reflect,
// weighted by each receiver's flux, and the receiver with the most of it.
struct GlossyCaustic {
    double share = 0.0;
    const ReceiverPilot* most = nullptr;
};
GlossyCaustic glossy_caustic(const Scene& scene, const std::vector<const ReceiverPilot*>& main) {
    GlossyCaustic out;
    double flux = 0.0, glossy = 0.0, most = 0.0;
    for (const ReceiverPilot* r : main) {
        const double g = glossy_share(scene, *r) * r->flux;
        flux += r->flux;
        glossy += g;
        if (g > most) most = g, out.most = r;
    }
    out.share = flux > 0.0 ? glossy / flux : 0.0;
    return out;
}

std::string glossy_text(const Scene& scene, const GlossyCaustic& g) {
    return percent(g.share) + " of the caustic is reflected by glossy lobes (" +
           receiver_name(scene, g.most->shape) + "'s most), which texels do not hold";
}

// A glossy receiver's caustic: the texels hold the Lambertian part only
// and leave the rest to the path tracer, which from a point-like light
// never finds it and from any other finds it with a path-traced caustic's
// noise. The photon map evaluates the whole BSDF. Why receiver r needs it
// for that, or "" when r is not glossy.
std::string glossy_reason(const Scene& scene, const ReceiverPilot& r) {
    const double g = glossy_share(scene, r);
    if (!(g > kGlossyShare)) return "";
    return receiver_name(scene, r.shape) + " reflects " + percent(g) +
           " of its light by a glossy lobe, which texels do not hold";
}

// Why receiver r needs the photon map rather than texels of its own, or "".
std::string receiver_photon_map_reason(const Scene& scene, const ReceiverPilot& r) {
    if (std::string why = glossy_reason(scene, r); !why.empty()) return why;
    if (r.curved) {
        const double width_px = std::sqrt(std::max(r.lit_area, 0.0)) / footprint_of(scene, r);
        if (width_px < kSmallCurvedPixels) {
            return receiver_name(scene, r.shape) + " is curved and its caustic spans about " +
                   fmt(width_px, 2) + " pixels: too small for texels of its own";
        }
    }
    return "";
}

// The shapes named in [caustic] receivers (their estimator is the
// configuration's).
std::vector<bool> hand_set_estimators(const Scene& scene, const PassConfig& config) {
    std::vector<bool> out(scene.shapes.size(), false);
    if (config.caustic.receivers.empty()) return out;
    ShapeNames(scene).each(config.caustic.receivers, "caustic.receivers",
                           [&](uint32_t shape, const CausticConfig::Receiver&) { out[shape] = true; });
    return out;
}

// The estimator of every shape but `own`'s, and the main receivers that
// take the photon map among receivers that take texels: each main receiver
// not set by hand gets the photon map when it is glossy or small and curved
// (receiver_photon_map_reason), texels otherwise; with more than
// kManyReceivers of them, one photon map serves all.
struct EstimatorChoice {
    CausticEstimator estimator = CausticEstimator::IllumMap;
    std::string reason;
    std::vector<std::pair<const ReceiverPilot*, std::string>> own;  // the photon map, with why
};
EstimatorChoice choose_among(const Scene& scene, const std::vector<const ReceiverPilot*>& planned);

EstimatorChoice choose_estimator(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                                 const std::vector<const ReceiverPilot*>& main) {
    const std::vector<bool> by_hand = hand_set_estimators(scene, config);
    std::vector<const ReceiverPilot*> planned;
    for (const ReceiverPilot* r : main) {
        if (!by_hand[r->shape]) planned.push_back(r);
    }
    // Every main receiver set by hand: `estimator` (for the other shapes)
    // as the main receivers would have it, and no receiver of its own.
    const bool all_by_hand = planned.empty();
    if (all_by_hand) planned = main;
    EstimatorChoice out = choose_among(scene, planned);
    if (all_by_hand) {
        out.own.clear();
        out.reason = "elsewhere (every main receiver is set in caustic.receivers): " + out.reason;
    }
    // A faint glossy receiver beside texels: from a point-like light its
    // glossy caustic is found by photons only, so it takes the photon map
    // too (its photons are few: the kd-tree is small).
    if (out.estimator == CausticEstimator::IllumMap && has_delta_caustic(scene, pilot)) {
        const double flux = pilot.caustic_flux();
        for (const ReceiverPilot& r : pilot.receivers) {
            const bool is_main = std::find(main.begin(), main.end(), &r) != main.end();
            if (r.photons == 0 || is_main || by_hand[r.shape]) continue;
            if (const std::string why = glossy_reason(scene, r); !why.empty()) {
                out.own.emplace_back(&r, why + " (" + percent(r.flux / flux) +
                                             " of the caustic, some from point-like lights)");
            }
        }
    }
    return out;
}

EstimatorChoice choose_among(const Scene& scene, const std::vector<const ReceiverPilot*>& planned) {
    EstimatorChoice out;
    if (planned.size() > kManyReceivers) {
        out.estimator = CausticEstimator::PhotonMap;
        out.reason = std::to_string(planned.size()) +
                     " receivers share 90 % of the caustic: one photon map serves them all";
        return out;
    }
    std::vector<std::pair<const ReceiverPilot*, std::string>> photon_map;
    for (const ReceiverPilot* r : planned) {
        std::string why = receiver_photon_map_reason(scene, *r);
        if (!why.empty()) photon_map.emplace_back(r, std::move(why));
    }
    if (photon_map.size() == planned.size()) {
        out.estimator = CausticEstimator::PhotonMap;
        out.reason = photon_map.front().second;
        if (photon_map.size() > 1) {
            out.reason += ", and " + std::to_string(photon_map.size() - 1) + " more receiver(s) alike";
        }
        return out;
    }
    const size_t texels = planned.size() - photon_map.size();
    out.reason = "the caustic falls on " + std::to_string(texels) +
                 " large receiver(s): O(1) texel lookups";
    out.own = std::move(photon_map);
    return out;
}

// The density estimate's radius at N paths on receiver r.
double radius_at(const ReceiverPilot& r, double k, double paths) {
    const double rho = r.density_per_path * paths;
    return rho > 0.0 ? std::sqrt(k / (kPi * rho)) : 0.0;
}

// The photons per estimate of estimator e.
double estimate_k(const PassConfig& config, CausticEstimator e) {
    return e == CausticEstimator::IllumMap ? config.illummap.adaptive_k : config.photonmap.k;
}

// The photon paths at which the density estimate's radius on receiver r is
// kFootprintsPerRadius of its pixel footprints: rho N = k / (pi r^2).
double paths_wanted(const Scene& scene, const PassConfig& config, const ReceiverPilot& r, CausticEstimator e) {
    const double r_target = kFootprintsPerRadius * footprint_of(scene, r);
    return r.density_per_path > 0.0 ? estimate_k(config, e) / (kPi * r_target * r_target * r.density_per_path)
                                    : 0.0;
}

// The receiver whose radius sets the photon count: of the brightest main
// receiver of each estimator (texels, photon map), the one that wants the
// most paths.
const ReceiverPilot& photon_receiver(const Scene& scene, const PassConfig& config,
                                     const std::vector<const ReceiverPilot*>& main,
                                     const std::vector<CausticEstimator>& by_shape) {
    const ReceiverPilot* best = main.front();
    double most = paths_wanted(scene, config, *best, by_shape[best->shape]);
    for (const CausticEstimator e : {CausticEstimator::PhotonMap, CausticEstimator::IllumMap}) {
        const auto first = std::find_if(main.begin(), main.end(),
                                        [&](const ReceiverPilot* r) { return by_shape[r->shape] == e; });
        if (first == main.end()) continue;
        const double n = paths_wanted(scene, config, **first, e);
        if (n > most) best = *first, most = n;
    }
    return *best;
}

uint64_t plan_photons(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                      const ReceiverPilot& main, CausticEstimator estimator,
                      const PlanInputs& in, RenderPlan& plan) {
    const double r_target = kFootprintsPerRadius * footprint_of(scene, main);
    // Motion blur: the radius in each slice of the shutter, from its share.
    const int slices = time_slices(scene, config);
    const double wanted = paths_wanted(scene, config, main, estimator) * slices;
    double n = std::clamp(wanted, double(kMinPhotons), double(kMaxPlannedPhotons));
    std::string reason = "a density-estimation radius of " + fmt(kFootprintsPerRadius, 2) +
                         " pixel footprints (" + fmt(r_target * 1e3, 3) + " mm) on " +
                         receiver_name(scene, main.shape) +
                         (slices > 1 ? " in each of " + std::to_string(slices) + " slices of the shutter" : "");
    if ((in.time_limit_seconds > 0.0 || in.target_error > 0.0) && !config.caustic.progressive) {
        // Balanced rounds: the first round's photons, at least those the
        // radius wants and about 1/64 of the time limit's worth (a quarter
        // of a second's with a target error alone), so that the rounds are
        // many and their overheads small.
        const double round_seconds = in.time_limit_seconds > 0.0 ? in.time_limit_seconds / kRoundsPerLimit
                                                                 : kRoundSeconds;
        n = std::max(n, round_seconds * pilot.paths_per_second);
        // A time limit caps it at kFirstRoundShare of the limit's photon
        // paths at the pilot's rate (a pilot's small batches trace more
        // slowly than a pass's): the first round's shooting, map build and
        // sample passes then fit, and the rounds after it, which the time
        // left sizes, add paths as the measured error asks. Uncapped, a
        // turntable's 16 slices asked 17 s of shooting at any limit, and
        // an image got one sample per pixel.
        const double most = in.time_limit_seconds * kFirstRoundShare * pilot.paths_per_second;
        if (in.time_limit_seconds > 0.0 && n > most) {
            n = std::max(most, double(kMinPhotons));
            reason += "; capped at " + percent(kFirstRoundShare) + " of the time limit's paths at the pilot's rate (" +
                      fmt(pilot.paths_per_second / 1e6, 3) + " M/s), the rounds after it adding more";
        }
        plan.rounds = true;
        const double pass_seconds = sample_pass_seconds(pilot.sample_seconds, scene.camera, in.threads_inverse);
        const double shoot_seconds = pilot.paths_per_second > 0.0 ? n / pilot.paths_per_second : 0.0;
        plan.first_passes = pass_seconds > 0.0
                                ? static_cast<int>(std::clamp(std::round(shoot_seconds / pass_seconds), 1.0, 4.0))
                                : 1;
        reason += "; rounds balanced by the measured error, the first of " +
                  std::to_string(plan.first_passes) + " sample pass(es)";
    } else if (pilot.rays_per_path > 0.0 && pilot.rays_per_sample > 0.0) {
        // As many rays as the camera samples trace, when that is more:
        // equal work for the two passes, counted in rays (not seconds), so
        // that the plan and the image are the same on any machine.
        const double sample_rays = pilot.rays_per_sample * scene.camera.width *
                                   scene.camera.height * config.gather.spp;
        const double equal = sample_rays / pilot.rays_per_path;
        if (equal > n) {
            n = std::min(equal, double(kMaxPlannedPhotons));
            reason = "as many rays as the " + std::to_string(config.gather.spp) +
                     " samples per pixel trace (about " + fmt(sample_rays / 1e6, 3) +
                     " M); more than the radius wanted needs (" + fmt(wanted / 1e6, 3) + " M)";
        }
    }
    // The stored photons must fit: at most the cap of the shooting pass.
    const double per_path = std::max(pilot.photons_per_path, 1e-9);
    const double cap = double(ShootingConfig::kMaxPhotonBytes / sizeof(PhotonRecord)) / per_path;
    if (n > cap) {
        n = cap;
        reason += "; capped by the photons' memory";
    }
    n = std::min(n, double(ShootingConfig::kMaxPhotons));  // the shooting pass's own bound
    if (config.caustic.progressive && !plan.rounds) {
        n = std::max(4096.0, n / std::max(1, config.caustic.iterations));
        reason += ", spread over " + std::to_string(config.caustic.iterations) + " iterations";
    }
    const uint64_t photons = static_cast<uint64_t>(n);
    plan.rows.push_back({"photon paths", std::to_string(photons), reason});
    return photons;
}

// The surface a receiver's maps cover: a mesh's charts only on the faces
// where photons land (at most 1.5 times their area), an analytic shape's
// whole area.
double texel_area(const Scene& scene, const ReceiverPilot& r) {
    const bool mesh = is_triangle_shape(scene.shapes[r.shape].geometry);
    return mesh ? std::min(r.area, 1.5 * r.lit_face_area) : r.area;
}

// Seconds of one build of `texels` texels, by the pilot's timed builds.
double build_seconds(const ScenePilot& pilot, double texels) {
    return pilot.texel_build_seconds + texels * pilot.texel_seconds;
}

// The texels a time limit's builds afford at the pilot's cost per build and
// per texel: kRoundsBuilt lattices within kLatticeShare of it with balanced
// rounds, one within kOneBuildShare without. 0: not timed.
double affordable_texels(const PlanInputs& in, const ScenePilot& pilot, bool rounds) {
    if (!(in.time_limit_seconds > 0.0) || !(pilot.texel_seconds > 0.0)) return 0.0;
    const double per_build = rounds ? kLatticeShare * in.time_limit_seconds / kRoundsBuilt
                                    : kOneBuildShare * in.time_limit_seconds;
    return std::max(0.0, per_build - pilot.texel_build_seconds) / pilot.texel_seconds;
}

// The estimator of each shape under the plan so far: the plan's where it
// decides the estimator, the configuration's receivers' where they are set.
std::vector<CausticEstimator> plan_estimators(const Scene& scene, const PassConfig& config,
                                              const RenderPlan& plan) {
    CausticConfig c = config.caustic;
    plan.lay_estimators(c);
    std::vector<CausticEstimator> out = estimators_by_shape(scene, c);
    if (out.empty()) out.assign(scene.shapes.size(), c.estimator);
    return out;
}

// Whether shape `shape` gets texels: it looks them up, or every shape's
// caustic_illummap layer or illummap_texels diagnostic does (the maps then
// splat every photon, passes/caustic_caches.h).
bool gets_texels(const PassConfig& config, const std::vector<CausticEstimator>& by_shape, uint32_t shape) {
    return by_shape[shape] == CausticEstimator::IllumMap || config.caustic.compares(CausticEstimator::IllumMap) ||
           config.output.layers.has(Diagnostic::IllumTexels);
}

// Whether some shape's selected estimator looks a map up (compared layers
// aside: they get the configuration's photons).
bool reads_a_map(const std::vector<CausticEstimator>& by_shape) {
    for (const CausticEstimator e : by_shape) {
        if (estimator_info(e).cache != CausticCache::None) return true;
    }
    return false;
}

// The densities set by hand per receiver ([illummap] receivers), by shape;
// 0 where none is. Throws for a name no shape has.
std::vector<float> hand_set_texels(const Scene& scene, const PassConfig& config) {
    IllumMapConfig c;
    c.texels_per_unit = 0.0f;
    c.receivers = config.illummap.receivers;
    return texels_by_shape(scene, c);
}

// The names a plan records shapes' choices under ([illummap] receivers):
// a shape's own when no other shape has it, else "#N".
std::vector<std::string> plan_names(const Scene& scene) {
    std::unordered_map<std::string, int> count;
    std::vector<std::string> names;
    for (uint32_t shape = 0; shape < scene.shapes.size(); ++shape) {
        names.push_back(receiver_name(scene, shape));
        ++count[names.back()];
    }
    for (uint32_t shape = 0; shape < scene.shapes.size(); ++shape) {
        if (count[names[shape]] > 1) names[shape] = "#" + std::to_string(shape);
    }
    return names;
}

// The hand-set receivers' densities lowered by f (at least 1 per unit),
// recorded in plan.receivers; returns them as "NAME tpu, ...".
std::string lower_receivers(const PassConfig& config, double f, RenderPlan& plan) {
    std::string list;
    for (IllumMapConfig::Receiver r : config.illummap.receivers) {
        r.texels_per_unit = static_cast<float>(std::max(1.0, r.texels_per_unit * f));
        list += (list.empty() ? "" : ", ") + r.name + " " + fmt(r.texels_per_unit, 4);
        plan.receivers.push_back(r);
    }
    return list;
}

// The hand-set receivers' texels under a time limit that cannot afford
// them: each lowered by one factor (a warning says so), recorded in
// plan.receivers after the configuration's own, which they override.
void lower_hand_set(const PassConfig& config, double texels, double affordable, RenderPlan& plan) {
    const std::string list = lower_receivers(config, std::sqrt(affordable / texels), plan);
    plan.warnings.push_back("illummap.receivers make " + fmt(texels / 1e6, 3) +
                            " M texels, more than the time limit's builds afford (" +
                            fmt(affordable / 1e6, 3) + " M): lowered to " + list);
}

// Each receiver's texels: 0.4 pixel footprints on it, or 0.27 splat radii
// at its own photon density when that is coarser (a backdrop's faint
// caustic needs no texels as fine as the floor's bright one). The lookup
// interpolates bilinearly, a tent two texels wide: at half a footprint it
// blurred ring-caustic's caustic lines, at a quarter the larger maps,
// looked up at every diffuse vertex on six walls, cost cornell-glass about
// 12 % of its samples in 15 s (docs/planner.md, rule 5). The shapes the
// pilot found no photons on get the coarsest receiver's density. A
// receiver set by hand keeps its density (lowered only when a time limit
// cannot afford the hand-set ones alone) and counts toward the cap.
float plan_texels(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                  uint64_t photons, const PlanInputs& in, RenderPlan& plan, double& shortfall) {
    const double k = config.illummap.adaptive_k;
    const std::vector<float> hand = hand_set_texels(scene, config);
    struct Choice {
        const ReceiverPilot* r;
        double tpu;
        double by_footprint;  // the spacing of 0.4 pixel footprints
        bool footprint_bound;
    };
    std::vector<Choice> planned;
    std::vector<const ReceiverPilot*> by_hand;
    std::vector<double> hand_sides;  // each hand-set receiver's texels at its density
    double planned_texels = 0.0;
    // illummap.max_texels guards a hand-set density; a planned one may use
    // up to kPlannedTexels (per surface side, and over the receivers), and
    // under a time limit no more than the rounds' builds can afford: each
    // round rebuilds its texels, so about kRoundsBuilt lattices of
    // texel_seconds a texel, within kLatticeShare of the time.
    double cap = std::max(static_cast<double>(config.illummap.max_texels), double(kPlannedTexels));
    // Motion blur: the maps of every slice of the shutter share the cap.
    cap /= time_slices(scene, config);
    const std::vector<CausticEstimator> by_shape = plan_estimators(scene, config, plan);
    for (const ReceiverPilot& r : pilot.receivers) {
        if (r.photons == 0 || !gets_texels(config, by_shape, r.shape)) continue;
        if (hand[r.shape] > 0.0f) {
            hand_sides.push_back(texel_area(scene, r) * double(hand[r.shape]) * hand[r.shape]);
            by_hand.push_back(&r);
            continue;
        }
        const double by_footprint = kTexelsPerFootprint * footprint_of(scene, r);
        const double by_radius = radius_at(r, k, static_cast<double>(photons)) * kTexelsPerRadius;
        const double spacing = std::max(by_footprint, by_radius);
        const double tpu = std::clamp(1.0 / spacing, 1.0, IllumMapConfig::kMaxTexelsPerUnit);
        planned.push_back({&r, tpu, by_footprint, by_footprint >= by_radius});
        planned_texels += texel_area(scene, r) * tpu * tpu;
    }
    bool timed_cap = false;
    if (const double affordable = affordable_texels(in, pilot, true); affordable > 0.0 && affordable < cap) {
        cap = std::max(affordable, 1e4);
        timed_cap = true;
    }
    // A side holds at most the cap (the build lowers it to fit).
    double hand_texels = 0.0, hand_raw = 0.0;
    for (const double n : hand_sides) hand_texels += std::min(cap, n), hand_raw += n;
    if (timed_cap && hand_texels > 0.5 * cap) {
        lower_hand_set(config, hand_raw, 0.5 * cap, plan);
        hand_texels = 0.5 * cap;
    }
    const double texels = planned_texels + hand_texels;
    if (affordable_texels(in, pilot, true) > 0.0) shortfall = std::max(1.0, texels / cap);
    // Over the cap, every planned density is lowered by one factor (to a
    // tenth of the cap at most when the hand-set ones take the rest).
    double f = 1.0;
    if (texels > cap && planned_texels > 0.0) {
        f = std::min(1.0, std::sqrt(std::max(cap - hand_texels, 0.1 * cap) / planned_texels));
    }
    // Balanced rounds refine the texels as their radius shrinks (by r_1 / r_i,
    // passes/render_job.cpp): up to the cap, not the first round's count.
    plan.max_texels = static_cast<uint32_t>(
        plan.rounds ? cap : std::min(cap, std::max(texels, double(config.illummap.max_texels))));
    const std::vector<std::string> names = plan_names(scene);
    double coarsest = 0.0, built = hand_texels;
    for (const Choice& c : planned) {
        const double tpu = std::clamp(c.tpu * f, 1.0, IllumMapConfig::kMaxTexelsPerUnit);
        plan.receivers.push_back({names[c.r->shape], static_cast<float>(tpu), "(plan)", 0});
        coarsest = coarsest > 0.0 ? std::min(coarsest, tpu) : tpu;
        const double n = texel_area(scene, *c.r) * tpu * tpu;
        built += n;
        std::string reason = c.footprint_bound
                                 ? "0.4 pixel footprints (" + fmt(c.by_footprint * 1e3, 3) + " mm)"
                                 : "0.27 splat radii at its photons' density (" +
                                       fmt(1e3 / c.tpu, 3) + " mm), coarser than 0.4 pixel footprints";
        if (f < 1.0) {
            reason += "; lowered " + fmt(1.0 / f, 3) + " times to " + fmt(cap / 1e6, 3) + " M texels in all" +
                      (timed_cap ? ", what the time limit's builds afford" : "");
        }
        plan.rows.push_back({"texels on " + receiver_name(scene, c.r->shape), fmt(tpu, 4) + " per unit",
                             reason + " (" + fmt(n / 1e6, 3) + " M texels)"});
    }
    IllumMapConfig kept_config;  // the hand-set densities, as lowered
    kept_config.texels_per_unit = 0.0f;
    kept_config.receivers = config.illummap.receivers;
    kept_config.receivers.insert(kept_config.receivers.end(), plan.receivers.begin(), plan.receivers.end());
    const std::vector<float> kept = texels_by_shape(scene, kept_config);
    for (const ReceiverPilot* r : by_hand) {
        plan.rows.push_back({"texels on " + receiver_name(scene, r->shape), fmt(kept[r->shape], 4) + " per unit",
                             "set in the configuration (illummap.receivers)"});
    }
    if (!(coarsest > 0.0)) {
        plan.rows.push_back({"texels per unit", fmt(config.illummap.texels_per_unit, 4),
                             "elsewhere: illummap.texels_per_unit's value beneath \"auto\" (every receiver is set by hand)"});
        return config.illummap.texels_per_unit;
    }
    plan.rows.push_back({"texels per unit", fmt(coarsest, 4),
                         "elsewhere: the coarsest receiver's (" + fmt(built / 1e6, 3) +
                             " M texels on the receivers)"});
    return static_cast<float>(coarsest);
}

// A hand-set texel density under a time limit: kept when its builds fit,
// else lowered (with a warning) to what the time affords
// (affordable_texels), the receivers set by hand alike. The maps cover
// every receiver photons reach, as the pilot's timed build does.
void budget_texels(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                   const PlanInputs& in, RenderPlan& plan) {
    const double tpu = config.illummap.texels_per_unit;
    const std::vector<float> by_shape = texels_by_shape(scene, config.illummap);
    // At the densities set: lowered by one factor to fit, no side exceeds
    // its share (a side the build lowers to max_texels only falls further).
    double texels = 0.0;
    const std::vector<CausticEstimator> estimators = plan_estimators(scene, config, plan);
    for (const ReceiverPilot& r : pilot.receivers) {
        if (r.photons > 0 && gets_texels(config, estimators, r.shape)) {
            texels += texel_area(scene, r) * double(by_shape[r.shape]) * by_shape[r.shape];
        }
    }
    const double affordable = affordable_texels(in, pilot, plan.rounds);
    if (!(affordable > 0.0) || texels <= affordable) {
        plan.rows.push_back({"texels per unit", fmt(tpu, 4),
                             "set in the configuration (" + fmt(texels / 1e6, 3) + " M texels" +
                                 (pilot.texel_seconds > 0.0 ? ", built in about " +
                                                                  fmt(build_seconds(pilot, texels), 2) + " s)"
                                                            : ")")});
        return;
    }
    const double f = std::sqrt(affordable / texels);
    const float lowered = static_cast<float>(std::max(1.0, tpu * f));
    plan.texels_per_unit = lowered;
    plan.texels_lowered = true;
    // The receivers set by hand by the same factor (after the
    // configuration's entries, which they override).
    lower_receivers(config, f, plan);
    const bool receivers = !config.illummap.receivers.empty();
    const std::string why = "illummap.texels_per_unit = " + fmt(tpu, 4) +
                            (receivers ? " and illummap.receivers make " : " makes ") +
                            fmt(texels / 1e6, 3) + " M texels, whose build would take about " +
                            fmt(build_seconds(pilot, texels), 2) + " s of the " +
                            fmt(in.time_limit_seconds, 3) + " s left: lowered to " + fmt(lowered, 4) +
                            (receivers ? ", the receivers " + fmt(1.0 / f, 3) + " times alike" : "") +
                            " (" + fmt(affordable / 1e6, 3) + " M texels)";
    plan.rows.push_back({"texels per unit", fmt(lowered, 4), why});
    plan.warnings.push_back(why);
}

void add_receiver_rows(const Scene& scene, const ScenePilot& pilot, RenderPlan& plan) {
    const double flux = pilot.caustic_flux();
    for (const ReceiverPilot& r : pilot.receivers) {
        if (r.photons == 0) continue;
        std::string seen = r.camera_hits > 0
                               ? "pixel " + fmt(r.pixel_footprint * 1e3, 3) + " mm"
                               : "not seen directly";
        plan.rows.push_back({"receiver " + receiver_name(scene, r.shape),
                             percent(r.flux / flux) + " of the caustic",
                             std::to_string(r.photons) + " pilot photons over " +
                                 fmt(r.lit_area, 3) + " m^2 of " + fmt(r.area, 3) + " m^2, " + seen});
    }
}

// The photon paths and the texels of an estimator chosen; the texels'
// shortfall: how many times fewer the time limit affords than the image
// needs (1: none).
double plan_cache(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                  const std::vector<const ReceiverPilot*>& main, const PlanInputs& in, RenderPlan& plan) {
    const std::vector<CausticEstimator> by_shape = plan_estimators(scene, config, plan);
    if (in.free.photons) {
        const ReceiverPilot& r = photon_receiver(scene, config, main, by_shape);
        plan.photons = plan_photons(scene, config, pilot, r, by_shape[r.shape], in, plan);
    } else {
        plan.rows.push_back({"photon paths", std::to_string(plan.photons), "set in the configuration"});
    }
    double shortfall = 1.0;
    plan.receivers.clear();
    if (std::find(by_shape.begin(), by_shape.end(), CausticEstimator::IllumMap) != by_shape.end() ||
        config.caustic.compares(CausticEstimator::IllumMap)) {
        if (in.free.texels_per_unit) {
            // Motion blur: each slice of the shutter has maps of its own,
            // from its share of the photons.
            plan.texels_per_unit = plan_texels(scene, config, pilot, plan.photons / time_slices(scene, config), in,
                                               plan, shortfall);
        } else if (in.free.texel_budget) {
            budget_texels(scene, config, pilot, in, plan);
        } else {
            plan.rows.push_back({"texels per unit", fmt(plan.texels_per_unit, 4),
                                 "set in the configuration"});
        }
    }
    return shortfall;
}

}  // namespace

PlanFreedom plan_freedom(const PassConfig& config) {
    PlanFreedom f;
    // depth_budget = "path" holds for the photon map only (pass_config.cpp).
    f.estimator = config.caustic.estimator_auto && !config.caustic.path_depth_budget;
    f.photons = config.shoot.photons_auto;
    f.texels_per_unit = config.illummap.texels_per_unit_auto;
    return f;
}

PlanFreedom plan_freedom(const PassConfig& config, double time_limit_seconds) {
    PlanFreedom free = plan_freedom(config);
    // A hand-set texel density under a time limit: the pilot times a build,
    // and the density is lowered if its build would not fit the time.
    free.texel_budget = time_limit_seconds > 0.0 && !free.texels_per_unit &&
                        (free.estimator || config.caustic.needs(CausticCache::IllumMaps));
    return free;
}

RenderPlan make_plan(const Scene& scene, const PassConfig& config, const ScenePilot& pilot,
                     const PlanInputs& in) {
    RenderPlan plan;
    plan.decided = in.free;
    plan.estimator = config.caustic.estimator;
    plan.photons = config.shoot.photons;
    plan.texels_per_unit = config.illummap.texels_per_unit;
    const Decision shooting = decide_shooting(scene, pilot);
    plan.shoot = shooting.shoot;
    plan.rows.push_back({"shooting pass", shooting.shoot ? "yes" : "no", shooting.reason});
    if (!plan.shoot) {
        if (in.free.estimator) plan.estimator = CausticEstimator::PathTraced;
        if (in.target_error > 0.0 && !reads_a_map(plan_estimators(scene, config, plan))) {
            // Rounds of sample passes, whose spread estimates the error.
            plan.rounds = true;
            plan.first_passes = 2;
            plan.rows.push_back({"rounds", "sample passes only", "the target error is measured between rounds"});
        }
        plan.rows.push_back({"estimator", estimator_name(plan.estimator),
                             in.free.estimator ? "nothing to look up" : "set in the configuration"});
        return plan;
    }
    if (in.free.photons) {
        plan_lights(scene, pilot, plan);
    } else {
        plan.rows.push_back({"lights", "by power", "shoot.photons is set in the configuration"});
    }
    add_receiver_rows(scene, pilot, plan);
    const std::vector<const ReceiverPilot*> main = main_receivers(pilot);
    if (in.free.estimator) {
        const EstimatorChoice choice = choose_estimator(scene, config, pilot, main);
        plan.estimator = choice.estimator;
        plan.rows.push_back({"estimator", estimator_name(plan.estimator), choice.reason});
        const std::vector<std::string> names = plan_names(scene);
        for (const auto& [r, why] : choice.own) {
            plan.caustic_receivers.push_back({names[r->shape], CausticEstimator::PhotonMap, "(plan)", 0});
            plan.rows.push_back({"estimator on " + receiver_name(scene, r->shape),
                                 estimator_name(CausticEstimator::PhotonMap), why});
        }
        // A moving receiver (motion blur) takes the photon map, which holds
        // photons where they landed at their time: texels hold a surface
        // still (docs/motion.md).
        if (plan.estimator == CausticEstimator::IllumMap && scene.shapes_move()) {
            const std::vector<bool> by_hand = hand_set_estimators(scene, config);
            std::vector<bool> own(scene.shapes.size(), false);
            for (const auto& [r, why] : choice.own) own[r->shape] = true;
            for (uint32_t i = 0; i < scene.shapes.size(); ++i) {
                const Shape& shape = scene.shapes[i];
                if (!shape.motion || own[i] || by_hand[i] || is_specular(scene.materials[shape.material])) continue;
                plan.caustic_receivers.push_back({names[i], CausticEstimator::PhotonMap, "(plan)", 0});
                plan.rows.push_back({"estimator on " + receiver_name(scene, i), estimator_name(CausticEstimator::PhotonMap),
                                     "it moves (motion blur): texels would hold it still"});
            }
        }
    } else {
        plan.rows.push_back({"estimator", estimator_name(plan.estimator), "set in the configuration"});
        // The main receivers that read texels (not those set otherwise in caustic.receivers).
        const std::vector<CausticEstimator> by_shape = plan_estimators(scene, config, plan);
        std::vector<const ReceiverPilot*> on_texels;
        for (const ReceiverPilot* r : main) {
            if (by_shape[r->shape] == CausticEstimator::IllumMap) on_texels.push_back(r);
        }
        const GlossyCaustic g = glossy_caustic(scene, on_texels);
        if (!on_texels.empty() && g.share > kGlossyShare &&
            has_delta_caustic(scene, pilot)) {
            plan.warnings.push_back("caustic.estimator = \"illummap\": " + glossy_text(scene, g) +
                                    "; the part from point-like lights is missing from the "
                                    "image (\"photonmap\" evaluates the whole BSDF)");
        }
    }
    if (!reads_a_map(plan_estimators(scene, config, plan))) return plan;
    const size_t rows = plan.rows.size();
    const double shortfall = plan_cache(scene, config, pilot, main, in, plan);
    if (in.free.estimator && plan.estimator == CausticEstimator::IllumMap && shortfall > kTexelShortfall) {
        // The texels the image needs cost more than the time allows: the
        // photon map, whose cost does not grow with the receivers' area.
        plan.rows.resize(rows);
        plan.estimator = CausticEstimator::PhotonMap;
        plan.caustic_receivers.clear();
        std::erase_if(plan.rows, [](const PlanRow& r) { return r.subject.starts_with("estimator on "); });
        for (PlanRow& r : plan.rows) {
            if (r.subject != "estimator") continue;
            r.choice = estimator_name(plan.estimator);
            r.reason = "the texels the image needs are " + fmt(shortfall, 2) +
                       " times what the time limit's builds afford: no texels";
        }
        plan_cache(scene, config, pilot, main, in, plan);
    }
    const std::vector<CausticEstimator> by_shape = plan_estimators(scene, config, plan);
    const auto photon_mapped = std::find_if(main.begin(), main.end(), [&](const ReceiverPilot* r) {
        return by_shape[r->shape] == CausticEstimator::PhotonMap;
    });
    if (in.free.estimator && photon_mapped != main.end()) {
        // The search radius where the caustic is sparse: a few times the
        // radius wanted on the brightest receiver that looks it up, not the
        // default's scene-wide reach.
        const double r = kMaxRadiusPerRadius * kFootprintsPerRadius * footprint_of(scene, **photon_mapped);
        plan.max_radius = static_cast<float>(std::min(double(config.photonmap.max_radius), r));
        plan.rows.push_back({"photon map radius", fmt(plan.max_radius * 1e3, 3) + " mm at most",
                             fmt(kMaxRadiusPerRadius, 2) + " times the radius wanted"});
    }
    return plan;
}

std::vector<CausticEstimator> RenderPlan::estimators(const Scene& scene, const PassConfig& config) const {
    return plan_estimators(scene, config, *this);
}

void RenderPlan::lay_estimators(CausticConfig& c) const {
    if (!decided.estimator) return;
    c.estimator = estimator;
    // The planned receivers first: the configuration's own, which the plan
    // did not decide, hold (estimators_by_shape: the last entry).
    c.receivers.insert(c.receivers.begin(), caustic_receivers.begin(), caustic_receivers.end());
}

PassConfig RenderPlan::apply(const PassConfig& config) const {
    const PlanFreedom& free = decided;
    PassConfig c = config;
    lay_estimators(c.caustic);
    // Nothing to shoot: no progressive caustic either (it needs a map).
    if (c.caustic.estimator == CausticEstimator::PathTraced && !c.caustic.needs_photons()) {
        c.caustic.progressive = false;
    }
    if (free.photons && shoot) c.shoot.photons = photons;
    // Rounds are progressive: the configuration rendered says so.
    if (rounds && shoot) c.caustic.progressive = true;
    if (free.estimator && max_radius > 0.0f) c.photonmap.max_radius = max_radius;
    const bool lowered = free.texel_budget && texels_lowered;
    if ((free.texels_per_unit && texels_per_unit > 0.0f) || lowered) {
        c.illummap.texels_per_unit = texels_per_unit;
        c.illummap.max_texels = std::max(c.illummap.max_texels, max_texels);
        // By name, so that the configuration printed (stats.json) renders
        // the same densities again; after the configuration's own, which a
        // lowered one overrides (texels_by_shape: the last entry holds).
        c.illummap.receivers.insert(c.illummap.receivers.end(), receivers.begin(), receivers.end());
    }
    // The values are decided: the configuration rendered says which.
    c.caustic.estimator_auto = false;
    c.shoot.photons_auto = false;
    c.illummap.texels_per_unit_auto = false;
    return c;
}

RenderPlan plan_scene(const Scene& scene, const PassConfig& config, uint64_t seed,
                      double time_limit_seconds, const PlanFreedom& free, double target_error,
                      double slowdown) {
    check_receivers(scene, config);  // a receiver named is in the scene: before the pilot
    PilotConfig pc;
    pc.time_texels = time_limit_seconds > 0.0 && (free.texels_per_unit || free.texel_budget);
    ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, seed, pc);
    double threads_inverse = 1.0 / std::max(1, tbb::this_task_arena::max_concurrency());
    if (dist::active()) {
        // Across ranks (core/distributed.h) every rank plans from the same
        // figures, the slowest rank's, so that the plans agree (checked in
        // render_scene). The pilot's photon paths were already shot across
        // the ranks (its rate is theirs together); its camera samples were
        // timed on each rank alone, and a render's divide among the ranks;
        // the caches do not (every rank builds them whole).
        double t[6] = {pilot.shoot_seconds,
                       pilot.paths_per_second > 0.0 ? 1.0 / pilot.paths_per_second : 0.0,
                       pilot.sample_seconds,
                       pilot.texel_seconds,
                       pilot.texel_build_seconds,
                       threads_inverse};
        dist::allreduce_max(t, 6);
        const double ranks = static_cast<double>(dist::size());
        pilot.shoot_seconds = t[0];
        pilot.paths_per_second = t[1] > 0.0 ? 1.0 / t[1] : 0.0;
        pilot.sample_seconds = t[2] / ranks;
        pilot.texel_seconds = t[3];
        pilot.texel_build_seconds = t[4];
        threads_inverse = t[5];
    }
    if (time_limit_seconds > 0.0) scale_pilot_timings(pilot, slowdown);
    // With light groups the illumination maps are built once per group
    // (passes/light_groups.h), each a whole build's work at most.
    const size_t groups = resolve_light_groups(scene, config.output.light_groups).count();
    if (groups > 1) {
        pilot.texel_seconds *= static_cast<double>(groups);
        pilot.texel_build_seconds *= static_cast<double>(groups);
    }
    PlanInputs in;
    in.time_limit_seconds = time_limit_seconds;
    in.target_error = target_error;
    in.threads_inverse = threads_inverse;
    in.free = free;
    RenderPlan plan = make_plan(scene, config, pilot, in);
    plan.pilot_seconds = pilot.seconds;
    plan.pilot_paths = pilot.paths;
    plan.pilot_paths_per_second = pilot.paths_per_second;
    plan.pass_seconds = sample_pass_seconds(pilot.sample_seconds, scene.camera, threads_inverse);
    return plan;
}

double RenderPlan::least_shoot_seconds() const {
    return shoot && pilot_paths_per_second > 0.0 ? static_cast<double>(kMinPhotons) / pilot_paths_per_second : 0.0;
}

std::string RenderPlan::table() const {
    size_t w0 = 0, w1 = 0;
    for (const PlanRow& r : rows) {
        w0 = std::max(w0, r.subject.size());
        w1 = std::max(w1, r.choice.size());
    }
    std::ostringstream out;
    for (const PlanRow& r : rows) {
        out << std::left << std::setw(static_cast<int>(w0)) << r.subject << "  "
            << std::setw(static_cast<int>(w1)) << r.choice << "  " << r.reason << "\n";
    }
    return out.str();
}

}  // namespace caustica
