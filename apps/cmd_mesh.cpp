// `caustica mesh KIND --out FILE.ply`: writes one of the project's own
// crystal meshes (apps/meshgen) as binary PLY and prints a one-line summary.
// The glassware are solids of revolution whose --segments is the number of
// flat segments around the axis; the brilliant is a polyhedron whose
// --segments is the number of girdle sides (a multiple of 16).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "apps/commands.h"
#include "apps/meshgen/gem.h"
#include "apps/meshgen/glassware.h"
#include "apps/meshgen/ply_write.h"
#include "core/error.h"

namespace caustica {

namespace {

using namespace meshgen;

constexpr const char* kCommandLine = "command line";
constexpr const char* kBrilliant = "brilliant";

struct MeshOptions {
    std::string kind;
    std::string out;
    int segments = LatheParams{}.segments;  // also BrilliantCut{}.girdle_sides
    double scale = 1.0;
    double lift = LatheParams{}.lift;
};

std::string kind_list() {
    std::string names;
    for (const GlasswareKind& kind : glassware_kinds()) names += std::string(kind.name) + ", ";
    return names + kBrilliant;
}

std::string kinds_help() {
    std::string help;
    for (const GlasswareKind& kind : glassware_kinds()) {
        help += "  " + std::string(kind.name) + ": " + kind.description + "\n";
    }
    const BrilliantCut cut;
    char line[256];
    std::snprintf(line, sizeof line,
                  "  brilliant: round brilliant, 57 facets and a %d-sided girdle %g %% thick, "
                  "table %g %%,\n    crown %g deg, pavilion %g deg, stars %g %%, lower girdles "
                  "%g %%, %g cm across (times --scale)",
                  cut.girdle_sides, 100 * cut.girdle, 100 * cut.table, cut.crown_angle,
                  cut.pavilion_angle, 100 * cut.star, 100 * cut.lower_girdle, 100 * cut.diameter);
    return help + line;
}

// The argument of `--option`, for messages: %g, with "nan" for NaN.
std::string number(double v) {
    std::ostringstream out;
    out << v;
    return out.str();
}

void check_output_path(const std::string& out) {
    const std::filesystem::path path(out);
    if (path.extension() != ".ply") {
        throw InputError(kCommandLine, 0, "--out",
                         "expected a .ply file name, got \"" + out + "\"");
    }
    const std::filesystem::path folder = path.parent_path();
    std::error_code ec;
    if (!folder.empty() && !std::filesystem::is_directory(folder, ec)) {
        throw InputError(kCommandLine, 0, "--out", "folder " + folder.string() + " does not exist");
    }
    if (std::filesystem::is_directory(path, ec)) {
        throw InputError(kCommandLine, 0, "--out", out + " is a folder");
    }
}

// The checks common to every kind; --segments means something else for each
// and is checked by the generators' problem().
void check_numbers(const MeshOptions& o) {
    if (!(o.scale > 0.0) || !std::isfinite(o.scale)) {
        throw InputError(kCommandLine, 0, "--scale",
                         "expected a finite number > 0, got " + number(o.scale));
    }
    if (!std::isfinite(o.lift)) {
        throw InputError(kCommandLine, 0, "--lift",
                         "expected a finite number, got " + number(o.lift));
    }
}

TriMesh make_brilliant(const MeshOptions& o, std::string& detail) {
    BrilliantCut cut;
    cut.diameter *= o.scale;
    cut.girdle_sides = o.segments;
    cut.lift = o.lift;
    const std::string problem = cut.problem();
    if (!problem.empty()) throw InputError(kCommandLine, 0, "--segments", problem);
    Gem gem = brilliant(cut);
    detail = ", " + std::to_string(gem.facets.size() - size_t(cut.girdle_sides)) + " facets + " +
             std::to_string(cut.girdle_sides) + " girdle faces";
    return std::move(gem.mesh);
}

TriMesh make_mesh(const MeshOptions& o, std::string& detail) {
    if (o.kind == kBrilliant) return make_brilliant(o, detail);
    for (const GlasswareKind& kind : glassware_kinds()) {
        if (o.kind != kind.name) continue;
        LatheParams params;
        params.segments = o.segments;
        params.scale = o.scale;
        params.lift = o.lift;
        const std::string problem = params.problem();
        if (!problem.empty()) throw InputError(kCommandLine, 0, "--segments", problem);
        return glassware_mesh(kind.profile, params);
    }
    throw InputError(kCommandLine, 0, "KIND",
                     "unknown mesh \"" + o.kind + "\" (kinds: " + kind_list() + ")");
}

void run_mesh(const MeshOptions& o) {
    check_numbers(o);
    check_output_path(o.out);
    std::string detail;
    const TriMesh mesh = make_mesh(o, detail);
    const std::string command = "caustica mesh " + o.kind + " --segments " +
                                std::to_string(o.segments) + " --scale " + number(o.scale) +
                                " --lift " + number(o.lift);
    try {
        write_ply(o.out, mesh, "made by " + command);
    } catch (const std::runtime_error& e) {
        throw InputError(o.out, 0, "--out", e.what());
    }
    std::printf("%s: %s: %s%s\n", o.out.c_str(), o.kind.c_str(), summary(mesh).c_str(),
                detail.c_str());
}

}  // namespace

void add_mesh_command(CLI::App& app) {
    auto o = std::make_shared<MeshOptions>();
    CLI::App* cmd = app.add_subcommand(
        "mesh",
        "Write one of caustica's crystal meshes (glassware, a round brilliant) as binary PLY\n"
        "and print a summary line: triangles, vertices, bounding box, volume, watertightness.");
    cmd->footer(
        "Meshes are in metres, +y up, standing at y = --lift; triangles counter-clockwise seen\n"
        "from outside; \"watertight yes\" means a closed 2-manifold (every edge shared by two\n"
        "triangles in opposite directions, no pinched, degenerate or duplicate ones). Kinds:\n" +
        kinds_help());
    cmd->add_option("KIND", o->kind, "tumbler, wineglass, decanter, bowl or brilliant")->required();
    cmd->add_option("--out", o->out, "the PLY file to write (atomically)")
        ->type_name("FILE.ply")
        ->required();
    cmd->add_option("--segments", o->segments,
                    "flat segments around the axis (glassware, >= 3; its arcs are split as "
                    "finely), or girdle sides (brilliant, a multiple of 16); default 64")
        ->type_name("N");
    cmd->add_option("--scale", o->scale, "uniform scale, > 0 (default 1: real size)")
        ->type_name("S");
    cmd->add_option("--lift", o->lift,
                    "height in metres the mesh rests at (default 0.001: 1 mm above a table at "
                    "y = 0)")
        ->type_name("L");
    cmd->callback([o] { run_mesh(*o); });
}

}  // namespace caustica
