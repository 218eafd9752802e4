#include "apps/config_options.h"

#include <filesystem>

#include "apps/cli_checks.h"
#include "apps/presets.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/pbrt_import.h"

namespace caustica {

std::optional<std::string> ConfigOptions::passes_file() const {
    if (!passes.empty()) return passes;
    const auto beside = std::filesystem::path(scene).parent_path() / "passes.toml";
    // Anything of that name counts, a dangling symlink too: a folder or a
    // FIFO called passes.toml is an error, not a configuration to skip.
    std::error_code ec;
    if (!std::filesystem::exists(std::filesystem::symlink_status(beside, ec))) return std::nullopt;
    require_regular_file(beside.string(), "pass configuration file");
    return beside.string();
}

PassConfig ConfigOptions::resolve() const {
    std::vector<PassConfig::ConfigLayer> layers;
    // A pbrt file's Integrator depth and Sampler count, under everything
    // else, when no passes file is given or beside it.
    if (is_pbrt_file(scene) && !passes_file()) {
        try {
            layers.push_back({scene + " (Integrator, Sampler)", import_pbrt(scene).passes});
        } catch (const InputError&) {
            // The scene's own load reports it.
        }
    }
    for (const std::string& p : presets) layers.push_back(resolve_preset(p));
    return PassConfig::load(passes_file(), layers, overrides);
}

void add_config_options(CLI::App* cmd, ConfigOptions& o) {
    cmd->add_option("--passes", o.passes,
                    "pass configuration (default: passes.toml beside the scene, else defaults)")
        ->check(cli::regular_file("pass configuration file"));
    cmd->add_option("--preset", o.presets,
                    "lay a preset over the pass configuration: " + builtin_preset_names() +
                        ", or a TOML file (repeatable; applied in order, before --set)")
        ->type_name("NAME");
    cmd->add_option("--set", o.overrides,
                    "override a pass configuration key, e.g. --set gather.spp=16 or\n"
                    "--set caustic.compare=[photonmap,pathtraced] (repeatable; one line, no control\n"
                    "characters)")
        ->type_name("SECTION.KEY=VALUE")
        ->check(cli::config_override());
}

}  // namespace caustica
