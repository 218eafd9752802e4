// caustica: a two-pass hybrid renderer for caustics through glass and mirrors.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "apps/version.h"
#include "core/distributed.h"
#include "core/error.h"

namespace {

// An error, and across ranks the others ended too. An input error every
// rank meets alike is said once, by rank 0; any other by the rank it befell.
int fail(int status, const char* what) {
    if (caustica::dist::root()) {
        std::fprintf(stderr, "caustica: error: %s\n", what);
    } else if (status != 2) {
        std::fprintf(stderr, "caustica: error: rank %d: %s\n", caustica::dist::rank(), what);
    }
    std::fflush(stderr);
    caustica::dist::abort_all(status);
    return status;
}

}  // namespace

int main(int argc, char** argv) {
    // Under mpirun, one rank of a distributed render (core/distributed.h).
    caustica::dist::init(&argc, &argv);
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
        return fail(2, e.what());
    } catch (const std::exception& e) {
        return fail(1, e.what());
    }
    return 0;
}
