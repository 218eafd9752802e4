// glTF 2.0 files (.gltf, .glb) through Assimp, read into the table a
// scene.toml would hold (as core/io/pbrt_import.h does for pbrt-v4), so that
// the scene loader checks and builds them like any scene: `caustica render
// model.glb` directly, or `[[import]]` from a scene.toml (docs/gltf.md).
//
// Read: the node hierarchy and its transforms (a mesh shared by several
// nodes becomes one of the scene's [meshes], each node an instance of it;
// an emitting one is copied per node), perspective cameras, triangle meshes
// with normals and UVs, KHR_lights_punctual (point, spot, directional),
// metallic-roughness materials mapped to the nearest caustica material with
// their base-colour textures, KHR_materials_transmission + _ior + _volume
// (attenuation colour and distance as Beer-Lambert absorption) as glass,
// KHR_materials_dispersion (its Abbe number), emission with
// KHR_materials_emissive_strength. Everything else the file uses is listed
// in one warning naming each feature and where it is used.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "core/math.h"

namespace caustica {

struct GltfImport {
    toml::table scene;  // camera (if the file has one), materials, meshes, shapes, lights
    bool has_camera = false;
    std::string warning;  // "" or one line listing what is not modelled
    // Materials by their glTF names (unnamed: "material N"), as keys of
    // scene["materials"] (for [[import]] overrides).
    std::vector<std::pair<std::string, std::string>> material_keys;
    // The world bounds of every triangle the shapes place (instances and
    // meshes read from a file included), for a camera that frames them;
    // lo > hi: none.
    DVec3 bounds_lo{std::numeric_limits<double>::max()}, bounds_hi{-std::numeric_limits<double>::max()};
};

// Throws InputError(path, 0, "", message) for a file Assimp cannot read, a
// glTF file whose JSON is malformed, or a mesh with NaN vertices.
// `temp_dir`: where embedded images are written for the texture system
// (removed by the caller).
GltfImport import_gltf(const std::string& path, const std::string& temp_dir);

bool is_gltf_file(const std::string& path);

}  // namespace caustica
