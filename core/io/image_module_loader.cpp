// Finding and loading libcaustica_oiio.so (core/io/image_module.h): beside
// the executable (the build tree, where every program is in bin/), else in
// ../lib/caustica/ from it (as installed). Loaded once per process, never
// unloaded (the libraries beneath it register exit handlers).
#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <system_error>

#include "core/io/image_module.h"

namespace caustica {

namespace fs = std::filesystem;

namespace {

constexpr const char* kModuleName = "libcaustica_oiio.so";

const ImageModule* load() {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec) throw std::runtime_error("cannot find the image module " + std::string(kModuleName) +
                                     ": the executable's path is unknown (" + ec.message() + ")");
    const fs::path dir = exe.parent_path();
    std::string tried, errors;
    for (const fs::path& candidate : {dir / kModuleName, dir / ".." / "lib" / "caustica" / kModuleName}) {
        tried += (tried.empty() ? "" : ", ") + candidate.lexically_normal().string();
        if (!fs::exists(candidate, ec)) continue;
        void* handle = ::dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* e = ::dlerror();
            errors += std::string("; ") + (e ? e : "dlopen failed");
            continue;
        }
        using Entry = const ImageModule* (*)();
        const auto entry = reinterpret_cast<Entry>(::dlsym(handle, "caustica_image_module"));
        if (!entry) {
            errors += "; " + candidate.string() + " has no entry point caustica_image_module";
            continue;
        }
        return entry();
    }
    throw std::runtime_error("cannot load the image module " + std::string(kModuleName) +
                             " (OpenImageIO: image formats other than OpenEXR, and textures); looked for " +
                             tried + errors);
}

}  // namespace

const ImageModule& image_module() {
    // A failure is not kept: each caller gets the message.
    static std::mutex mutex;
    static const ImageModule* module = nullptr;
    std::lock_guard<std::mutex> lock(mutex);
    if (!module) module = load();
    return *module;
}

}  // namespace caustica
