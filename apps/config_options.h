// The options every command that resolves a pass configuration shares:
// --passes, --preset and --set, resolved in that order over the defaults.
#pragma once

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

#include "passes/pass_config.h"

namespace caustica {

struct ConfigOptions {
    std::string scene;
    std::string passes;                  // "" : passes.toml beside the scene, if any
    std::vector<std::string> presets;    // names or files, laid over in order
    std::vector<std::string> overrides;  // section.key=value

    // The passes file: --passes, else passes.toml beside the scene.
    std::optional<std::string> passes_file() const;
    PassConfig resolve() const;
};

// Adds --passes, --preset and --set to `cmd`.
void add_config_options(CLI::App* cmd, ConfigOptions& o);

}  // namespace caustica
