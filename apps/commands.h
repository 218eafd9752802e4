// Subcommands of the caustica command line.
#pragma once

#include <CLI/CLI.hpp>

namespace caustica {

void add_render_command(CLI::App& app);

}  // namespace caustica
