// libFuzzer target: TOML text through every reader of it — the guarded
// parse (checked against toml++'s own tree), the scene loader's getters and
// the pass configuration. Bad input must end in an InputError; any
// other exception, a crash or a sanitizer report is a bug.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>

#include "core/error.h"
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

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    set_log_level(LogLevel::Warning);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const toml::table root = parse_toml_string(text, "fuzz.toml");
        // The lexical scan that guards toml++ must never count less nesting
        // than toml++ builds.
        if (key_depth(root) > toml_key_nesting(text)) std::abort();
    } catch (const InputError&) {
        return 0;
    }
    std::optional<Scene> scene;
    try {
        // Mesh and IES paths resolve into a folder that does not exist.
        scene = load_scene_from_string(text, "fuzz.toml", "/nonexistent-fuzz-dir");
    } catch (const InputError&) {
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
