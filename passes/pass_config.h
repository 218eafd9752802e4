// The pass configuration (passes.toml), parsed in one place: one section per
// pass, every key checked, unknown keys rejected with a suggestion, and
// `--set section.key=value` overrides applied with the same checks.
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
// computed alongside on the same camera paths, and where lookups happen.
//
// | key          | default      | meaning                                            |
// |--------------|--------------|----------------------------------------------------|
// | estimator    | "photonmap"  | "photonmap": density estimation in the photon map; |
// |              |              | "illummap": per-surface illumination maps (O(1)     |
// |              |              | lookups, diffuse part); "pathtraced": brute force  |
// | compare      | []           | other estimators computed on the same camera paths |
// |              |              | into layers caustic_<name>                         |
// | lookup_depth | "all"        | "first": the map at the first diffuse vertex only  |
// |              |              | (the path tracer finds caustics at later ones);    |
// |              |              | "all": at every diffuse vertex                     |
// | depth_budget | "photon"     | "photon": photon paths have their own budget,      |
// |              |              | shoot.max_depth bounces; "path": a photon-map      |
// |              |              | lookup after d scattering events uses photons of   |
// |              |              | at most gather.max_depth - d bounces (every path   |
// |              |              | within gather.max_depth events, CausticSetup)      |
//
//   [caustic]
//   estimator = "photonmap"
//   compare = ["pathtraced"]
//   depth_budget = "path"
struct CausticConfig {
    CausticEstimator estimator = CausticEstimator::PhotonMap;
    std::vector<CausticEstimator> compare;
    bool lookup_all = true;
    bool path_depth_budget = false;  // depth_budget = "path"

    void parse(const TomlTable& t);
    std::string to_toml() const;
    // True when the selected or a compared estimator needs the photon map.
    bool needs_photon_map() const;
    bool needs_illum_maps() const;
    // Either map: the shooting pass runs.
    bool needs_photons() const { return needs_photon_map() || needs_illum_maps(); }
    bool compares(CausticEstimator e) const;
};

struct PassConfig {
    ShootingConfig shoot;
    GatherConfig gather;
    CausticConfig caustic;
    PhotonMapConfig photonmap;
    IllumMapConfig illummap;
    std::string source;  // the passes.toml read, or "(defaults)"

    // Reads `file` (if any), applies the overrides ("section.key=value") in
    // order, and validates everything.
    static PassConfig load(const std::optional<std::string>& file,
                           const std::vector<std::string>& overrides);
    // The fully resolved configuration as TOML, loadable as a passes.toml.
    std::string to_toml() const;
};

// Applies one "section.key=value" override to a parsed TOML document. The
// value is TOML ("16", "0.5", "\"x\"", "[1, 2]"); a bare word is a string,
// and a bracketed list of bare words is a list of strings.
void apply_override(toml::table& root, const std::string& assignment);

}  // namespace caustica
