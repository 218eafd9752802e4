// Subcommands of the caustica command line.
#pragma once

#include <CLI/CLI.hpp>

namespace caustica {

// Thrown by a command that ends without an error but with a status other
// than 0 (an interrupt after writing what it had: 130); main returns `code`
// once every destructor has run.
struct ExitStatus {
    int code;
};

void add_render_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_compare_command(CLI::App& app);
void add_config_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_converge_command(CLI::App& app);
void add_mesh_command(CLI::App& app);
void add_plan_command(CLI::App& app);
void add_view_command(CLI::App& app);

}  // namespace caustica
