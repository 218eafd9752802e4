// libFuzzer target: TOML text through every reader of it — the guarded
// parse (checked against toml++'s own tree), the scene loader's getters and
// the pass configuration. Bad input must end in an InputError; any
// other exception, a crash or a sanitizer report is a bug. Scenes load
// from a folder of this process's own holding small files a scene can name
// (sky.exr, beam.exr, tex.png, lamp.ies, tri.obj, model.gltf:
// tests/fuzz/toml_seeds uses them), so that what the loader does after
// reading them (an environment's scale and rotation, textures' keys, an
// import's placement and materials) is reached too.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/image_io.h"
#include "core/io/scene_loader.h"
#include "core/io/toml_reader.h"
#include "core/log.h"
#include "passes/pass_config.h"

using namespace caustica;

namespace {

// Keys along the deepest path of a parsed document (arrays add none).
size_t key_depth(const toml::node& node) {
    size_t d = 0;
    if (const auto* t = node.as_table()) {
        for (const auto& [k, v] : *t) d = std::max(d, 1 + key_depth(v));
    } else if (const auto* a = node.as_array()) {
        for (const auto& v : *a) d = std::max(d, key_depth(v));
    }
    return d;
}

const std::filesystem::path& asset_dir() {
    static const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / ("caustica-fuzz-toml-" + std::to_string(::getpid()));
    return dir;
}

void remove_asset_dir() {
    std::error_code ec;
    std::filesystem::remove_all(asset_dir(), ec);
}

void write_text(const std::string& name, const std::string& text) {
    write_text_file_atomic((asset_dir() / name).string(), text);
}

void write_image(const std::string& name, int w, int h) {
    LayeredImage image;
    image.width = w;
    image.height = h;
    ImageLayer layer{"", std::vector<float>(size_t(w) * h * 3)};
    for (size_t i = 0; i < layer.rgb.size(); ++i) layer.rgb[i] = 0.25f + 0.5f * float((i * 7) % 5) / 4.0f;
    image.layers.push_back(std::move(layer));
    write_exr((asset_dir() / name).string(), image);
}

// The files a fuzzed scene can name (the seeds do).
void write_assets() {
    std::filesystem::create_directories(asset_dir());
    write_image("sky.exr", 8, 4);
    write_image("beam.exr", 8, 8);
    std::vector<uint8_t> png(4 * 4 * 3);
    for (size_t i = 0; i < png.size(); ++i) png[i] = uint8_t((i * 37) % 256);
    write_png_rgb8((asset_dir() / "tex.png").string(), 4, 4, png);
    write_text("lamp.ies",
               "IESNA:LM-63-2002\nTILT=NONE\n1 1000 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n100 80 10\n");
    write_text("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n");
    // One triangle, material "Glass" (transmission, ior), a camera and a
    // point light: the buffer is 3 floats x 3 vertices.
    write_text("model.gltf",
               R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1,2]}],)"
               R"("nodes":[{"mesh":0,"name":"pane"},{"camera":0,"translation":[0,0,3]},)"
               R"({"extensions":{"KHR_lights_punctual":{"light":0}},"translation":[0,2,0]}],)"
               R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"material":0}]}],)"
               R"("materials":[{"name":"Glass","extensions":{"KHR_materials_transmission":{"transmissionFactor":1},)"
               R"("KHR_materials_ior":{"ior":1.5}}}],)"
               R"("extensionsUsed":["KHR_materials_transmission","KHR_materials_ior","KHR_lights_punctual"],)"
               R"("extensions":{"KHR_lights_punctual":{"lights":[{"type":"point","intensity":10}]}},)"
               R"("cameras":[{"type":"perspective","perspective":{"yfov":0.7,"znear":0.01}}],)"
               R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
               R"("min":[0,0,0],"max":[1,1,0]}],)"
               R"("bufferViews":[{"buffer":0,"byteLength":36}],)"
               R"("buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,)"
               R"(AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}]})");
}

}  // namespace

// OpenImageIO 2.4's TextureSystem::destroy deletes its object with the
// wrong size (each scene with a texture), and leaks of its own: theirs,
// left out as fuzz_gltf leaves them out.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
extern "C" const char* __lsan_default_suppressions() { return "leak:libOpenImageIO\n"; }

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    set_log_level(LogLevel::Warning);
    // Inputs (meshes, images, instances) held to 256 MiB, under the
    // fuzzer's own 2 GiB limit.
    set_input_memory_budget(uint64_t(256) << 20);
    write_assets();
    std::atexit(remove_asset_dir);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    toml::table root;
    try {
        root = parse_toml_string(text, "fuzz.toml");
        // The lexical scan that guards toml++ must never count less nesting
        // than toml++ builds.
        if (key_depth(root) > toml_key_nesting(text)) std::abort();
    } catch (const InputError&) {
        return 0;
    }
    // One document holds both files: the scene is read without the pass
    // configuration's tables (so that a seed's receivers and light groups
    // are resolved against its shapes and lights), the configuration from
    // the whole (where the scene's tables are unknown keys, or not).
    std::string scene_text = text;
    bool has_passes = false;
    for (const char* section : {"gather", "caustic", "shoot", "photonmap", "illummap", "output", "render"}) {
        has_passes |= root.erase(section) > 0;
    }
    if (has_passes) {
        std::ostringstream out;
        out << root;
        scene_text = out.str();
    }
    std::optional<Scene> scene;
    try {
        // File names resolve into the folder of assets.
        scene = load_scene_from_string(scene_text, "fuzz.toml", asset_dir().string());
    } catch (const InputError& e) {
        // For checking seeds: CAUSTICA_FUZZ_PRINT_ERRORS=1 fuzz_toml_replay DIR.
        if (std::getenv("CAUSTICA_FUZZ_PRINT_ERRORS")) std::fprintf(stderr, "%s\n", e.what());
    }
    try {
        const PassConfig config =
            PassConfig::load(std::nullopt, {PassConfig::ConfigLayer{"fuzz.toml", text}}, {});
        // [illummap] and [caustic] receivers named against the document's
        // own shapes.
        if (scene) check_receivers(*scene, config);
    } catch (const InputError&) {
    }
    return 0;
}
