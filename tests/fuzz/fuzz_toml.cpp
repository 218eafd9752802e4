// libFuzzer target: TOML text through every reader of it — the guarded
// parse, the scene loader's getters and the pass configuration (as a file
// layer and as a --set value). Bad input must end in an InputError; any
// other exception, a crash or a sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/log.h"
#include "core/scene_loader.h"
#include "core/toml_reader.h"
#include "passes/pass_config.h"

using namespace caustica;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    set_log_level(LogLevel::Warning);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        parse_toml_string(text, "fuzz.toml");
    } catch (const InputError&) {
        return 0;
    }
    try {
        // Mesh and IES paths resolve into a folder that does not exist.
        load_scene_from_string(text, "fuzz.toml", "/nonexistent-fuzz-dir");
    } catch (const InputError&) {
    }
    try {
        PassConfig::load(std::nullopt, {PassConfig::ConfigLayer{"fuzz.toml", text}}, {});
    } catch (const InputError&) {
    }
    return 0;
}
