// `caustica convert`: a pbrt-v4 scene (core/io/pbrt_import.h) written out
// as the scene.toml it imports to, with a passes.toml of its Integrator's
// depth and Sampler's count beside it.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/meshgen/ply_write.h"
#include "core/error.h"
#include "core/io/image_io.h"
#include "core/io/pbrt_import.h"
#include "core/io/scene_loader.h"
#include "core/log.h"

namespace caustica {

namespace {

namespace fs = std::filesystem;

struct ConvertOptions {
    std::string input, out;
    bool force = false;
};

// Mesh shapes of more than this many vertices, with no normals or uvs, go
// to a PLY file beside the scene: scene files are at most 8 MiB.
constexpr size_t kInlineVertices = 20000;

void convert(const ConvertOptions& o) {
    if (!is_pbrt_file(o.input)) throw InputError(o.input, 0, "", "expected a .pbrt file");
    PbrtImport imported = import_pbrt(o.input);
    // It must load as a scene: the same checks a render makes.
    const Scene check = load_pbrt_scene(o.input);
    const fs::path out = o.out.empty() ? fs::path(o.input).replace_extension(".toml") : fs::path(o.out);
    const fs::path dir = fs::absolute(out).parent_path();
    const fs::path passes = dir / "passes.toml";
    for (const fs::path& p : {out, passes}) {
        if (fs::exists(p) && !o.force) {
            throw InputError(p.string(), 0, "", "exists; give --force to replace it");
        }
    }
    // Each mesh shape's and each shared mesh's ([meshes]) geometry.
    int ply = 0;
    const auto write_mesh = [&](toml::table& s) {
        if (const auto* f = s["file"].as_string()) {
            // Paths relative to the scene.toml.
            s.insert_or_assign("file", fs::path(f->get()).lexically_relative(dir).string());
            return;
        }
        const auto* pos = s["positions"].as_array();
        if (!pos || pos->size() / 3 <= kInlineVertices || s.contains("normals") || s.contains("uvs")) return;
        meshgen::TriMesh m;
        for (size_t k = 0; k + 2 < pos->size(); k += 3) {
            m.positions.emplace_back(float((*pos)[k].value_or(0.0)), float((*pos)[k + 1].value_or(0.0)),
                                     float((*pos)[k + 2].value_or(0.0)));
        }
        const auto* idx = s["indices"].as_array();
        for (size_t k = 0; k + 2 < idx->size(); k += 3) {
            m.triangles.emplace_back(uint32_t((*idx)[k].value_or(0.0)), uint32_t((*idx)[k + 1].value_or(0.0)),
                                     uint32_t((*idx)[k + 2].value_or(0.0)));
        }
        const std::string name = out.stem().string() + ".mesh" + std::to_string(ply++) + ".ply";
        if (fs::exists(dir / name) && !o.force) {
            throw InputError((dir / name).string(), 0, "", "exists; give --force to replace it");
        }
        meshgen::write_ply((dir / name).string(), m, "caustica convert " + fs::path(o.input).filename().string());
        s.erase("positions");
        s.erase("indices");
        s.insert_or_assign("file", name);
    };
    if (toml::array* shapes = imported.scene["shapes"].as_array()) {
        for (auto& node : *shapes) write_mesh(*node.as_table());
    }
    if (toml::table* meshes = imported.scene["meshes"].as_table()) {
        for (auto& [key, node] : *meshes) write_mesh(*node.as_table());
    }
    // Environment images and texture files relative to the scene.toml too.
    if (toml::array* lights = imported.scene["lights"].as_array()) {
        for (auto& node : *lights) {
            toml::table* l = node.as_table();
            if (!l) continue;
            if (const auto* f = (*l)["file"].as_string()) {
                l->insert_or_assign("file", fs::path(f->get()).lexically_relative(dir).string());
            }
        }
    }
    if (toml::table* materials = imported.scene["materials"].as_table()) {
        for (auto& [name, node] : *materials) {
            toml::table* m = node.as_table();
            if (!m) continue;
            for (auto& [key, value] : *m) {
                toml::table* t = value.as_table();
                if (!t) continue;
                if (const auto* f = (*t)["texture"].as_string()) {
                    t->insert_or_assign("texture", fs::path(f->get()).lexically_relative(dir).string());
                }
            }
        }
    }
    std::ostringstream text;
    text << "# Converted by caustica convert from " << fs::path(o.input).filename().string() << " (pbrt-v4).\n";
    if (!imported.warnings.empty()) {
        text << "# What the import could not model:\n";
        for (const std::string& w : imported.warnings) text << "#   " << w << "\n";
    }
    text << "\n" << imported.scene << "\n";
    // A scene file is at most 8 MiB (scenes/README.md): meshes with normals
    // or uvs stay in it, and a large one would not load.
    if (text.str().size() > (uint64_t(8) << 20)) {
        throw InputError(o.input, 0, "",
                         "the scene.toml would exceed 8 MiB (large meshes with normals or uvs stay inline); "
                         "give such meshes as plymesh files");
    }
    write_text_file_atomic(out.string(), text.str());
    if (!imported.passes.empty()) write_text_file_atomic(passes.string(), imported.passes);
    log_info("wrote " + out.string() + (imported.passes.empty() ? "" : " and " + passes.string()) + " (" +
             std::to_string(check.shapes.size()) + " shapes, " + std::to_string(check.lights.size()) + " lights, " +
             std::to_string(imported.warnings.size()) + " warnings)");
}

}  // namespace

void add_convert_command(CLI::App& app) {
    auto o = std::make_shared<ConvertOptions>();
    CLI::App* cmd = app.add_subcommand(
        "convert",
        "Write a pbrt-v4 scene file as the scene.toml it imports to (every warning of the\n"
        "import as a comment at its top), and its Integrator's maxdepth and Sampler's\n"
        "pixelsamples as a passes.toml beside it; large plain meshes become PLY files there.\n"
        "The scene is loaded and checked first. docs/pbrt.md lists what is imported.");
    cmd->add_option("scene", o->input, "pbrt-v4 scene file (.pbrt)")->required()->check(cli::regular_file("scene file"));
    cmd->add_option("--out", o->out, "the scene.toml to write (default: the .pbrt's path with .toml)");
    cmd->add_flag("--force", o->force, "replace the output files if they exist");
    cmd->callback([o] { convert(*o); });
}

}  // namespace caustica
