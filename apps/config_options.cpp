#include "apps/config_options.h"

#include <filesystem>

#include "apps/presets.h"

namespace caustica {

std::optional<std::string> ConfigOptions::passes_file() const {
    if (!passes.empty()) return passes;
    const auto beside = std::filesystem::path(scene).parent_path() / "passes.toml";
    if (std::filesystem::exists(beside)) return beside.string();
    return std::nullopt;
}

PassConfig ConfigOptions::resolve() const {
    std::vector<PassConfig::ConfigLayer> layers;
    for (const std::string& p : presets) layers.push_back(resolve_preset(p));
    return PassConfig::load(passes_file(), layers, overrides);
}

void add_config_options(CLI::App* cmd, ConfigOptions& o) {
    cmd->add_option("--passes", o.passes,
                    "pass configuration (default: passes.toml beside the scene, else defaults)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--preset", o.presets,
                    "lay a preset over the pass configuration: " + builtin_preset_names() +
                        ", or a TOML file (repeatable; applied in order, before --set)")
        ->type_name("NAME");
    cmd->add_option("--set", o.overrides,
                    "override a pass configuration key, e.g. --set gather.spp=16 or\n"
                    "--set caustic.compare=[photonmap,pathtraced] (repeatable)")
        ->type_name("SECTION.KEY=VALUE");
}

}  // namespace caustica
