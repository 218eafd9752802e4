// The named pass-configuration presets shipped with caustica (apps/presets/,
// compiled into the binary): `--preset NAME` lays one over the scene's
// passes.toml. A NAME that is not built in is read as a TOML file.
#pragma once

#include <string>
#include <vector>

#include "passes/pass_config.h"

namespace caustica {

struct Preset {
    const char* name;
    const char* text;  // the file's contents
};
const std::vector<Preset>& builtin_presets();
// Their names, comma-separated ("preview, final, ...").
std::string builtin_preset_names();

// The preset `name_or_file` as a configuration layer; throws InputError
// naming the built-in presets when it is neither built in nor a file.
PassConfig::ConfigLayer resolve_preset(const std::string& name_or_file);

}  // namespace caustica
