// Light groups (output.light_groups in passes.toml, passes/pass_config.h):
// the image and its caustic split by luminaire, like Cycles' light groups
// and LuxCore's radiance groups. Transport is linear in the emitters, so
// each group's layers are the render with only its lights switched on,
// made from the same paths and photons as the whole:
//
// - the path tracer's terms (emission seen, next-event estimation,
//   emitters found by BSDF sampling, the environment) each come from one
//   light, whose group takes them;
// - a photon carries the group of the light that emitted it (Photon::group,
//   in the two bytes beside its bounce count): a photon-map
//   estimate sums each group's photons with the kernel and radius of the
//   whole estimate (the k nearest of every light), so the groups' terms
//   add up to it;
// - illumination maps are built once per group, each from every photon
//   (the adaptive footprints, the density pyramid and the charts are those
//   of the whole) depositing only its group's power; the whole map is their
//   sum, texel by texel.
//
// So the layers group_NAME sum to the combined image and caustic_group_NAME
// to the caustic layer, pixel by pixel, to float rounding. A render with
// groups costs one illumination-map build and one map's memory per group
// more, and 2 x 24 bytes of film and 2 x 12 of image per pixel per group;
// a photon-map lookup costs a few additions per photon.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/scene.h"
#include "passes/pass_config.h"

namespace caustica {

struct LightGroups {
    std::vector<std::string> names;  // the groups, in order: layer group_NAME
    std::vector<uint16_t> of_light;  // by light, its group
    // By group, the names of its lights (for the log and stats.json).
    std::vector<std::vector<std::string>> lights;
    size_t count() const { return names.size(); }
    bool empty() const { return names.empty(); }
};

// The groups of `config` over `scene`'s lights: none when it asks for none.
// "each" gives every light its own group, named by its name (light_name:
// characters other than letters, digits, '_' and '-' become '_'; a name
// that repeats gets "_N", N the light's index). A table's groups come in its
// key order, then "ungrouped" for the lights it does not list. Throws
// InputError naming the entry's file and line for a light name no light
// has, a light listed in two groups, or more than kMaxLightGroups groups.
LightGroups resolve_light_groups(const Scene& scene, const LightGroupConfig& config);

// The layer names of group g: its share of the combined image, and of the
// caustic.
std::string group_layer(const std::string& group);
std::string group_caustic_layer(const std::string& group);

}  // namespace caustica
