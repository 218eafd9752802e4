// caustica: a two-pass hybrid renderer for caustics through glass and mirrors.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "apps/version.h"
#include "core/error.h"

int main(int argc, char** argv) {
    CLI::App app{
        "caustica - a two-pass hybrid renderer for scenes where light reaches diffuse surfaces\n"
        "through glass and mirrors. Run 'caustica COMMAND --help' for a command's options."};
    app.require_subcommand(1);
    app.set_version_flag("--version", caustica::caustica_version_line());
    caustica::add_render_command(app);
    caustica::add_bench_command(app);
    caustica::add_compare_command(app);
    caustica::add_config_command(app);
    caustica::add_convert_command(app);
    caustica::add_converge_command(app);
    caustica::add_mesh_command(app);
    caustica::add_plan_command(app);
    caustica::add_view_command(app);
    // Command-line errors in the shape of every other input error.
    app.failure_message([](const CLI::App* a, const CLI::Error& e) {
        return "caustica: error: command line: " + CLI::FailureMessage::simple(a, e);
    });
    try {
        app.parse(argc, argv);
    } catch (const caustica::ExitStatus& e) {
        return e.code;
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    } catch (const caustica::InputError& e) {
        std::fprintf(stderr, "caustica: error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "caustica: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
