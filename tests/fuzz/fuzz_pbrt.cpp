// libFuzzer target: pbrt-v4 text through the importer (core/io/pbrt_import.h)
// and what it accepts through the scene loader and the pass configuration,
// as `caustica render scene.pbrt` reads it. The imported table goes to the
// loader as TOML text (the importer's table serialised, as `caustica
// convert` writes it), and a loader error is mapped back to its directive as
// load_pbrt_scene does. Include, Import, plymesh and imagemap names resolve
// into an empty folder, so they fail cleanly. Bad input must end in an
// InputError; any other exception, a crash, a sanitizer report or an origin
// that names no entry is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/pbrt_import.h"
#include "core/io/scene_loader.h"
#include "core/log.h"
#include "passes/pass_config.h"

using namespace caustica;

namespace {

void require(bool ok) {
    if (!ok) std::abort();
}

// An empty folder, the same for every run and process (nothing writes into
// it; it is left behind, empty, for the next run).
const std::string& empty_dir() {
    static const std::string dir = [] {
        const std::filesystem::path p = std::filesystem::temp_directory_path() / "caustica-fuzz-pbrt-empty";
        std::filesystem::create_directories(p);
        return p.string();
    }();
    return dir;
}

// "shapes[3]" -> 3 when the key has that form and `prefix`, else nullopt.
std::optional<size_t> index_of(const std::string& key, const std::string& prefix) {
    if (key.compare(0, prefix.size(), prefix) != 0 || key.size() < prefix.size() + 2 || key.back() != ']') return std::nullopt;
    size_t i = 0;
    for (size_t k = prefix.size(); k + 1 < key.size(); ++k) {
        if (key[k] < '0' || key[k] > '9') return std::nullopt;
        i = 10 * i + size_t(key[k] - '0');
    }
    return i;
}

// Every origin names an entry of the imported table.
void check_origins(const PbrtImport& imported) {
    const toml::table& scene = imported.scene;
    const auto* shapes = scene["shapes"].as_array();
    const auto* lights = scene["lights"].as_array();
    const auto* materials = scene["materials"].as_table();
    require(scene["camera"].as_table() && shapes && lights && materials);
    for (const PbrtImport::Origin& o : imported.origins) {
        require(!o.file.empty() && o.line >= 0);
        if (o.key == "camera") continue;
        if (const auto i = index_of(o.key, "shapes[")) {
            require(*i < shapes->size());
        } else if (const auto j = index_of(o.key, "lights[")) {
            require(*j < lights->size());
        } else if (o.key.rfind("meshes.", 0) == 0) {
            // An object's mesh, which its instances share.
            const auto* meshes = scene["meshes"].as_table();
            require(meshes && meshes->contains(o.key.substr(7)));
        } else {
            require(o.key.rfind("materials.", 0) == 0 && materials->contains(o.key.substr(10)));
        }
    }
    for (const std::string& w : imported.warnings) require(!w.empty());
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    set_log_level(LogLevel::Warning);
    // Inputs (meshes, images, instances) held to 256 MiB, under the
    // fuzzer's own 2 GiB limit.
    set_input_memory_budget(uint64_t(256) << 20);
    empty_dir();
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    const std::string& dir = empty_dir();
    PbrtImport imported;
    try {
        imported = import_pbrt_string(text, "fuzz.pbrt", dir);
    } catch (const InputError&) {
        return 0;
    }
    check_origins(imported);
    std::optional<Scene> scene;
    try {
        std::ostringstream toml_text;
        toml_text << imported.scene;
        scene = load_scene_from_string(toml_text.str(), "fuzz.pbrt", dir);
    } catch (const InputError& e) {
        // As load_pbrt_scene: the error at the directive the entry came from.
        if (const PbrtImport::Origin* o = imported.origin_of(e.key())) {
            const InputError mapped(o->file, o->line, e.key(), e.message());
            require(mapped.line() == o->line);
        }
    }
    try {
        const PassConfig config =
            PassConfig::load(std::nullopt, {PassConfig::ConfigLayer{"fuzz.pbrt (Integrator, Sampler)", imported.passes}}, {});
        if (scene) check_receivers(*scene, config);
    } catch (const InputError&) {
    }
    return 0;
}
