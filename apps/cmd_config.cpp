// `caustica config`: prints the fully resolved pass configuration of a
// scene as TOML, loadable as a passes.toml.
#include <cstdio>
#include <memory>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/config_options.h"

namespace caustica {

void add_config_command(CLI::App& app) {
    auto o = std::make_shared<ConfigOptions>();
    CLI::App* cmd = app.add_subcommand(
        "config",
        "Print the resolved pass configuration of SCENE (its passes.toml or --passes, then\n"
        "each --preset, then each --set, over the defaults) as TOML: every key of every\n"
        "section, loadable as a passes.toml. The same text goes into a render's stats.json\n"
        "and EXR header.");
    cmd->add_option("scene", o->scene, "scene file (scene.toml); only its folder is used")
        ->required()
        ->check(cli::regular_file("scene file"));
    add_config_options(cmd, *o);
    cmd->callback([o] { std::fputs(o->resolve().to_toml().c_str(), stdout); });
}

}  // namespace caustica
