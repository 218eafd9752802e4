// caustica: a two-pass hybrid renderer for caustics through glass and mirrors.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <exception>
#include <string>
#include <string_view>
#include <thread>

#include "apps/commands.h"
#include "apps/version.h"
#include "core/distributed.h"
#include "core/error.h"

namespace {

// An error, and across ranks the others ended too. Rank 0 says its error
// and ends every rank at once; another rank waits a second first, so that
// an error every rank meets alike (the same input) is said once, by rank
// 0, and one of its own alone is said with its rank.
int fail(int status, const char* what) {
    if (caustica::dist::root()) {
        std::fprintf(stderr, "caustica: error: %s\n", what);
    } else {
        std::this_thread::sleep_for(std::chrono::seconds(1));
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
    if (caustica::dist::active() && (argc < 2 || std::string_view(argv[1]) != "render")) {
        return fail(2, "command line: only 'caustica render' runs across ranks (mpirun); run the others alone");
    }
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
        const std::string rank =
            caustica::dist::root() ? std::string() : "rank " + std::to_string(caustica::dist::rank()) + ": ";
        return "caustica: error: " + rank + "command line: " + CLI::FailureMessage::simple(a, e);
    });
    try {
        app.parse(argc, argv);
    } catch (const caustica::ExitStatus& e) {
        return e.code;
    } catch (const CLI::ParseError& e) {
        // A command-line error (a scene file missing on one node) ends
        // every rank: the others would wait for this one forever. As in
        // fail(), a rank other than 0 waits a second before saying it, so
        // that an error every rank meets alike is said once, by rank 0.
        if (caustica::dist::active() && !caustica::dist::root() && e.get_exit_code() != 0) {
            std::this_thread::sleep_for(std::chrono::seconds(1));
        }
        const int status = app.exit(e) == 0 ? 0 : 2;
        if (status != 0) caustica::dist::abort_all(status);
        return status;
    } catch (const caustica::InputError& e) {
        return fail(2, e.what());
    } catch (const std::exception& e) {
        return fail(1, e.what());
    }
    return 0;
}
