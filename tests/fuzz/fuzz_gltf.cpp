// libFuzzer target: glTF 2.0 files through the importer (core/io/gltf_import.h,
// Assimp and the file's JSON) and the scene loader, as `caustica render
// model.gltf` reads them: the input is written to a file in a folder of this
// process's own (fuzz.gltf when it starts with '{' or white space, as a JSON
// glTF does, fuzz.glb otherwise) and loaded with load_scene. The folder holds
// only that file, so external buffers and images fail cleanly. Bad input must
// end in an InputError; any other exception, a crash or a sanitizer report is
// a bug (ours, or Assimp's when the stack is inside it). Two findings inside
// the libraries are left out (__asan_default_options below): OpenImageIO
// 2.4's TextureSystem::destroy deletes its object with the wrong size (each
// time a scene with a texture is freed), and Assimp 5.2 leaks what it
// allocated when it gives up on a file (a data URI with a bad base64
// character).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include <unistd.h>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/scene_loader.h"
#include "core/log.h"

using namespace caustica;

namespace {

void require(bool ok) {
    if (!ok) std::abort();
}

// A folder of this process's own, removed at exit (left behind by a crash).
const std::filesystem::path& work_dir() {
    static const std::filesystem::path dir = [] {
        const std::filesystem::path p =
            std::filesystem::temp_directory_path() / ("caustica-fuzz-gltf-" + std::to_string(::getpid()));
        std::filesystem::create_directories(p);
        return p;
    }();
    return dir;
}

void remove_work_dir() {
    std::error_code ec;
    std::filesystem::remove_all(work_dir(), ec);
}

}  // namespace

// Read by the sanitizers (the fuzz build, CAUSTICA_SANITIZE) before
// ASAN_OPTIONS and LSAN_OPTIONS, which can still turn the checks back on.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
extern "C" const char* __lsan_default_suppressions() { return "leak:libassimp.so\nleak:libOpenImageIO\n"; }

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    set_log_level(LogLevel::Warning);
    // Inputs (meshes, images, instances) held to 256 MiB, under the
    // fuzzer's own 2 GiB limit.
    set_input_memory_budget(uint64_t(256) << 20);
    work_dir();
    std::atexit(remove_work_dir);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const bool json = size > 0 && (data[0] == '{' || data[0] == ' ' || data[0] == '\t' || data[0] == '\n' ||
                                   data[0] == '\r');
    const std::filesystem::path& dir = work_dir();
    const std::filesystem::path file = dir / (json ? "fuzz.gltf" : "fuzz.glb");
    // Only this input in the folder: nothing of the previous one to refer to.
    std::error_code ec;
    std::filesystem::remove(dir / (json ? "fuzz.glb" : "fuzz.gltf"), ec);
    {
        std::ofstream out(file, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
        require(bool(out));
    }
    try {
        const Scene scene = load_scene(file.string());
        require(scene.material_names.size() == scene.materials.size());
        for (const auto& s : scene.shapes) require(s.material < scene.materials.size());
    } catch (const InputError&) {
    }
    return 0;
}
