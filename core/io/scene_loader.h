// Loads scene.toml (format: scenes/README.md) into a finalized Scene.
// Every mistake is an InputError naming the file, line and key.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/scene.h"

namespace caustica {

// What one instance of a shared mesh takes besides the mesh: its shape
// record, the ray engine's instance and its share of the top-level
// hierarchy, and the passes' per-shape tables. Measured: 622 bytes per
// instance in the peak memory of a render of 10^6 instances against 10^3
// (of which the ray engine's, by Embree's memory monitor, 93). The loader
// and the pbrt import count instances against the input budget by it.
inline constexpr uint64_t kInstanceBytes = 640;

// A path ending in .pbrt is a pbrt-v4 file (core/io/pbrt_import.h): its
// warnings are logged, and what the loader refuses in it names the pbrt
// file and the line of the directive the entry came from.
Scene load_scene(const std::string& path);
Scene load_pbrt_scene(const std::string& path);
// A .gltf or .glb (core/io/gltf_import.h): the file as the one [[import]]
// of a scene, with its camera (or one looking at its bounds).
Scene load_gltf_scene(const std::string& path);
// Loads from TOML text; relative mesh and IES paths resolve against `base_dir`.
Scene load_scene_from_string(const std::string& text, const std::string& source_name,
                             const std::string& base_dir);

// Removes the folders this process made for glTF files' embedded images,
// for a process that ends without unwinding (apps/time_limit_watchdog.h);
// otherwise each goes with its import.
void remove_import_temporaries();

// The line of a dotted key ("camera.resolution") in the scene file `path`,
// for messages about a scene that has loaded; 0 when the key is absent or
// the file can no longer be read.
int scene_key_line(const std::string& path, std::string_view dotted_key);

}  // namespace caustica
