// Subcommands of the caustica command line.
#pragma once

#include <CLI/CLI.hpp>

namespace caustica {

void add_render_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_compare_command(CLI::App& app);
void add_config_command(CLI::App& app);
void add_converge_command(CLI::App& app);
void add_mesh_command(CLI::App& app);

}  // namespace caustica
