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

#include "apps/cli_checks.h"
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

// Limits of the command-line values. The coordinates are stored as 32-bit
// floats, which keep about 7 significant digits: a 10 um stone (--scale
// 0.001) still has its facets, and --lift stays where the mesh's own detail
// survives the offset (checked after generating; see check_representable).
constexpr double kMinScale = 1e-3, kMaxScale = 1e3;
constexpr double kMaxLift = 1e3;  // m
constexpr int kMaxSegments = 4096;
// The glassware's arcs are split as finely as the circle, so its vertex
// count grows with the square of --segments; 2^22 vertices (8 M triangles,
// about 150 MB of PLY) is far beyond any render's need.
constexpr size_t kMaxVertices = size_t(1) << 22;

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

// A mesh whose float coordinates no longer form a closed solid: the lift
// is too large for its size (its detail falls below the floats' precision
// there).
void check_representable(const MeshOptions& o, const TriMesh& mesh) {
    if (check_mesh(mesh).closed_manifold()) return;
    throw InputError(kCommandLine, 0, "--lift",
                     "at --lift " + number(o.lift) + " and --scale " + number(o.scale) + " the " +
                         o.kind +
                         "'s detail is lost in 32-bit float coordinates (the mesh is no longer "
                         "closed); lift it less or scale it up");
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
        // lathe()'s vertex count, known from the profile before any is made.
        const Profile profile = placed_profile(kind.profile, params);
        const size_t vertices = (profile.points.size() - 2) * size_t(o.segments) + 2;
        if (profile.points.size() < 3 || vertices > kMaxVertices) {
            throw InputError(kCommandLine, 0, "--segments",
                             std::to_string(o.segments) + " segments make a " + o.kind + " of " +
                                 std::to_string(vertices) + " vertices, more than the " +
                                 std::to_string(kMaxVertices) + " allowed");
        }
        return lathe(profile, params.segments);
    }
    throw InputError(kCommandLine, 0, "KIND",
                     "unknown mesh \"" + o.kind + "\" (kinds: " + kind_list() + ")");
}

void run_mesh(const MeshOptions& o) {
    check_output_path(o.out);
    std::string detail;
    const TriMesh mesh = make_mesh(o, detail);
    check_representable(o, mesh);
    const std::string command = "caustica mesh " + o.kind + " --segments " +
                                std::to_string(o.segments) + " --scale " + number(o.scale) +
                                " --lift " + number(o.lift);
    // A failed write (a full disk) is an I/O error, exit 1, naming the file;
    // bad --out values were refused above.
    write_ply(o.out, mesh, "made by " + command);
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
    cmd->add_option("KIND", o->kind, "tumbler, wineglass, decanter, bowl, drop or brilliant")->required();
    cmd->add_option("--out", o->out, "the PLY file to write (atomically)")
        ->type_name("FILE.ply")
        ->required();
    cmd->add_option("--segments", o->segments,
                    "flat segments around the axis (glassware, 3 to 4096 and at most " +
                        std::to_string(kMaxVertices) +
                        " vertices; its arcs are split as finely), or girdle sides (brilliant, a "
                        "multiple of 16 up to 4096); default 64")
        ->type_name("N")
        ->transform(cli::integer_in(3, kMaxSegments));
    cmd->add_option("--scale", o->scale,
                    "uniform scale, 0.001 to 1000 (default 1: real size)")
        ->type_name("S")
        ->check(cli::number_in(kMinScale, kMaxScale));
    cmd->add_option("--lift", o->lift,
                    "height in metres the mesh rests at, -1000 to 1000 (default 0.001: 1 mm "
                    "above a table at y = 0); refused where 32-bit floats would lose the mesh's "
                    "detail")
        ->type_name("L")
        ->check(cli::number_in(-kMaxLift, kMaxLift));
    cmd->callback([o] { run_mesh(*o); });
}

}  // namespace caustica
