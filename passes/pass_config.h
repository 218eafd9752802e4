// The pass configuration (passes.toml), parsed in one place: one section per
// pass, every key checked, unknown keys rejected with a suggestion, and
// `--set section.key=value` overrides applied with the same checks. The
// sections' structs stay plain (values and defaults, in the headers of the
// passes and maps that use them); pass_config.cpp holds one table of fields
// per section that reads, range-checks and prints them, and lists the keys.
// Formats and defaults: scenes/README.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/gathering_pass.h"
#include "passes/shooting_pass.h"

namespace caustica {

// [caustic]: which estimator provides L S+ D paths, which others are
// computed alongside on the same camera paths, where lookups happen, and
// whether the caustic is rendered progressively (passes/render_job.h).
//
// | key            | default      | meaning                                           |
// |----------------|--------------|---------------------------------------------------|
// | estimator      | "photonmap"  | "photonmap": density estimation in the photon map;|
// |                |              | "illummap": per-surface illumination maps (O(1)   |
// |                |              | lookups, diffuse part); "pathtraced": brute force |
// | receivers      | {}           | the estimator of particular receivers, by shape   |
// |                |              | name or "#N": { cloth = "photonmap" } (every other|
// |                |              | shape takes `estimator`)                          |
// | compare        | []           | other estimators computed on the same camera paths|
// |                |              | into layers caustic_<name>                        |
// | lookup_depth   | "all"        | "first": the map at the first diffuse vertex only |
// |                |              | (the path tracer finds caustics at later ones);   |
// |                |              | "all": at every diffuse vertex                    |
// | depth_budget   | "photon"     | "photon": photon paths have their own budget,     |
// |                |              | shoot.max_depth bounces; "path": a photon-map     |
// |                |              | lookup after d scattering events uses photons of  |
// |                |              | at most gather.max_depth - d bounces (every path  |
// |                |              | within gather.max_depth events, CausticSetup)     |
// | progressive    | false        | alternate shooting and gathering iterations with a|
// |                |              | shrinking radius (consistent caustics)            |
// | alpha          | 2/3          | radius reduction, in (0, 1): r_{i+1}^2 =          |
// |                |              | r_i^2 (i + alpha) / (i + 1)                       |
// | iterations     | 64           | progressive iterations, >= 1 (--time-limit: until |
// |                |              | the time is spent)                                |
// | iteration_spp  | 1            | camera samples per pixel per iteration, >= 1      |
// | initial_radius | 0            | first radius of the photon map, scene units; 0:   |
// |                |              | each pixel's k-NN radius in the first iteration   |
//
//   [caustic]
//   estimator = "photonmap"
//   compare = ["pathtraced"]
//   progressive = true
struct CausticConfig {
    CausticEstimator estimator = CausticEstimator::PhotonMap;
    bool estimator_auto = false;  // "auto": the planner chooses (passes/render_plan.h)
    // The estimator of particular receivers (`receivers`), by shape name or
    // "#N" as [illummap] receivers names them (core/scene.h, ShapeNames);
    // `file` and `line` name the entry in errors (estimators_by_shape).
    struct Receiver {
        std::string name;
        CausticEstimator estimator = CausticEstimator::PhotonMap;
        std::string file;
        int line = 0;
        bool operator==(const Receiver&) const = default;
    };
    std::vector<Receiver> receivers;
    std::vector<CausticEstimator> compare;
    bool lookup_all = true;
    bool path_depth_budget = false;  // depth_budget = "path"
    bool progressive = false;
    double alpha = 2.0 / 3.0;
    int iterations = 64;
    int iteration_spp = 1;
    float initial_radius = 0.0f;

    // True when the selected, a receiver's or a compared estimator looks
    // cache c up.
    bool needs(CausticCache c) const;
    // Either map: the shooting pass runs.
    bool needs_photons() const {
        return needs(CausticCache::PhotonMap) || needs(CausticCache::IllumMaps);
    }
    bool compares(CausticEstimator e) const;
    // Whether `estimator` or some receiver's entry is e.
    bool selects(CausticEstimator e) const;
};

// The estimator of every shape of `scene`: the last `receivers` entry naming
// it, else `estimator`; empty when there are no receivers' entries (every
// shape takes `estimator`). Throws InputError naming the entry's file and
// line for a name no shape of the scene has.
std::vector<CausticEstimator> estimators_by_shape(const Scene& scene, const CausticConfig& config);

// [output]: what a render writes beside the combined image and its layers.
//
// | key            | default | meaning                                              |
// |----------------|---------|------------------------------------------------------|
// | layers         | []      | diagnostic layers (passes/film.h): "illummap_texels",|
// |                |         | "photon_density", "radius", "albedo", "variance",    |
// |                |         | "normal", "depth"                                    |
// | png            | true    | write a PNG preview of every layer                   |
// | exposure       | 0       | stops applied to the radiance layers' PNG previews,  |
// |                |         | in [-20, 20] (diagnostic previews scale themselves)  |
// | auto_exposure  | false   | each radiance layer's preview scaled by itself (its  |
// |                |         | 99th-percentile value white), exposure then ignored  |
// | noise_estimate | false   | render two independent halves (seeds s and s + 1,    |
// |                |         | half the samples or time each), write their average  |
// |                |         | and record the relative MSE between the halves in    |
// |                |         | stats.json ("noise")                                 |
//
// | light_groups   | {}      | split the image and its caustic by luminaire:      |
// |                |         | "each" (one group per light) or a table of group   |
// |                |         | names, each a list of light names ("#N": light N); |
// |                |         | the lights no group lists form group "ungrouped"   |
//
//   [output]
//   layers = ["illummap_texels", "radius"]
//   light_groups = { lamps = ["desk", "floor"], sky = ["#0", "#1"] }
//
// Each group writes the layers group_NAME (its share of the combined
// image) and caustic_group_NAME (of the caustic layer); the groups' layers
// sum to the combined image and to the caustic (passes/light_groups.h).
inline constexpr size_t kMaxLightGroups = 64;           // most groups, "ungrouped" included
inline constexpr const char* kUngroupedLights = "ungrouped";  // the lights no group lists

struct LightGroupConfig {
    bool each = false;  // "each": one group per light
    struct Group {
        std::string name;
        std::vector<std::string> lights;  // light names (light_name) or "#N"
        std::string file;                 // where the entry is, for errors
        int line = 0;
        bool operator==(const Group& o) const { return name == o.name && lights == o.lights; }
    };
    std::vector<Group> groups;  // in key order
    std::string file;           // where light_groups is, for errors
    int line = 0;
    bool any() const { return each || !groups.empty(); }
    bool operator==(const LightGroupConfig& o) const { return each == o.each && groups == o.groups; }
};

struct OutputConfig {
    DiagnosticSet layers;
    LightGroupConfig light_groups;
    bool png = true;
    float exposure = 0.0f;
    bool auto_exposure = false;
    bool noise_estimate = false;
};

// [render]: how light is represented.
//
// | key      | default | meaning                                             |
// |----------|---------|-----------------------------------------------------|
// | spectral | "auto"  | true: spectral transport, three hero wavelengths per|
// |          |         | camera and photon path (core/spectral.h); false:    |
// |          |         | linear sRGB triples; "auto": spectral when a        |
// |          |         | dielectric of the scene disperses (an index that    |
// |          |         | varies with wavelength), else RGB                   |
//
//   [render]
//   spectral = true
struct RenderConfig {
    bool spectral = false;
    bool spectral_auto = true;
    // The choice for `scene`: spectral, or "auto" and the scene disperses.
    bool spectral_for(bool scene_disperses) const { return spectral_auto ? scene_disperses : spectral; }
};

struct PassConfig {
    ShootingConfig shoot;
    GatherConfig gather;
    CausticConfig caustic;
    PhotonMapConfig photonmap;
    IllumMapConfig illummap;
    OutputConfig output;
    RenderConfig render;
    std::string source;  // the passes.toml read, or "(defaults)"

    // A configuration text laid over the file's (a preset): its keys replace
    // the file's, section by section. `source` names it in errors.
    struct ConfigLayer {
        std::string source;
        std::string text;
        // The layer in a file (a preset file), read as configuration files
        // are: a regular file within the TOML size limit. `source` is `path`.
        static ConfigLayer from_file(const std::string& path, const std::string& what);
    };
    // Reads `file` (if any), lays the presets over it in order, applies the
    // overrides ("section.key=value") in order, and validates everything.
    static PassConfig load(const std::optional<std::string>& file,
                           const std::vector<ConfigLayer>& presets,
                           const std::vector<std::string>& overrides);
    static PassConfig load(const std::optional<std::string>& file,
                           const std::vector<std::string>& overrides);
    // The fully resolved configuration as TOML, loadable as a passes.toml.
    std::string to_toml() const;
};

// Every receiver named in `config` ([illummap] receivers, [caustic]
// receivers) is a shape of `scene`, and every light output.light_groups
// names one of its lights; else the InputError of the first that is not. Called before any pass (and before an output folder is made).
void check_receivers(const Scene& scene, const PassConfig& config);

// A configuration text as PassConfig::to_toml prints it, as JSON text with
// the same tables and values (for stats.json).
std::string config_toml_to_json(const std::string& config_toml);

// One section as `caustica config` prints it ("[photonmap]\nk = 64\n..."),
// loadable as a passes.toml.
std::string to_toml(const ShootingConfig& c);
std::string to_toml(const GatherConfig& c);
std::string to_toml(const CausticConfig& c);
std::string to_toml(const PhotonMapConfig& c);
std::string to_toml(const IllumMapConfig& c);
std::string to_toml(const OutputConfig& c);
std::string to_toml(const RenderConfig& c);

// The sections of passes.toml and their keys, in the order `caustica config`
// prints them (for the check that scenes/README.md documents every key).
struct PassConfigSection {
    std::string name;
    std::vector<std::string> keys;
};
std::vector<PassConfigSection> pass_config_sections();

}  // namespace caustica
