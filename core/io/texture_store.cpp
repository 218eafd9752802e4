#include "core/io/texture_store.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <tuple>
#include <vector>

#include <unistd.h>

#include "core/io/file_read.h"
#include "core/io/image_io.h"
#include "core/io/image_module.h"

namespace caustica {

namespace fs = std::filesystem;

namespace {

ForeignTextures::Wrap wrap_of(TextureStore::Wrap w) {
    switch (w) {
        case TextureStore::Wrap::Clamp: return ForeignTextures::Wrap::Clamp;
        case TextureStore::Wrap::Mirror: return ForeignTextures::Wrap::Mirror;
        default: return ForeignTextures::Wrap::Repeat;
    }
}

std::atomic<int> g_store_count{0};

}  // namespace

struct TextureStore::Impl {
    // Made with the first texture: a scene without any never loads the
    // image module.
    std::unique_ptr<ForeignTextures> system;
    fs::path folder;
    size_t count = 0;
    std::map<std::tuple<std::string, int, int>, uint32_t> by_key;
    std::mutex mutex;
};

TextureStore::TextureStore() : impl_(std::make_unique<Impl>()) {
    impl_->folder = fs::temp_directory_path() /
                    ("caustica-textures-" + std::to_string(::getpid()) + "-" + std::to_string(g_store_count++));
}

TextureStore::~TextureStore() {
    impl_->system.reset();
    std::error_code ec;
    fs::remove_all(impl_->folder, ec);
}

size_t TextureStore::size() const { return impl_->count; }

uint32_t TextureStore::add(const std::string& path, Encoding encoding, Wrap wrap) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    const auto key = std::make_tuple(fs::absolute(path).lexically_normal().string(), int(encoding), int(wrap));
    if (const auto it = impl_->by_key.find(key); it != impl_->by_key.end()) return it->second;
    require_regular_file(path, "texture");
    const auto fail = [&](const std::string& detail) { throw std::runtime_error(path + ": " + detail); };
    const ImageModule* loaded = nullptr;
    try {
        loaded = &image_module();
    } catch (const std::runtime_error& e) {
        fail(std::string("cannot read the texture: ") + e.what());
    }
    const ImageModule& module = *loaded;
    // The declared size first: a small file may declare a huge image.
    // Colour as stored, not multiplied by alpha (an RGBA PNG's albedo
    // where alpha < 1 is its colour).
    std::vector<ForeignImageSpec> specs;
    try {
        specs = module.specs(path, true);
    } catch (const std::runtime_error& e) {
        fail(std::string("cannot read the texture: ") + e.what());
    }
    if (specs.empty()) fail("cannot read the texture: it has no image");
    const ForeignImageSpec& d = specs.front();
    if (d.width < 1 || d.height < 1 || d.nchannels < 1) fail("the texture has no pixels");
    // The decoded channels, the linear copy, its RGB and the mip chain
    // (4/3 of the top level), in floats.
    const uint64_t bytes = uint64_t(d.width) * uint64_t(d.height) * (uint64_t(d.nchannels) * 8 + 12 + 16);
    if (bytes > input_memory_budget()) {
        fail("the texture (" + std::to_string(d.width) + " x " + std::to_string(d.height) +
             ") would need more than half the physical memory");
    }
    std::vector<float> px;
    try {
        px = module.pixels(path, 0, true);
    } catch (const std::runtime_error& e) {
        fail(std::string("cannot read the texture: ") + e.what());
    }
    // The file's own pixel format (the values are floats now).
    const bool linear_declared = d.color_space == "Linear" || d.color_space == "linear" || d.color_space == "scene_linear";
    const bool srgb = encoding == Encoding::Srgb || (encoding == Encoding::Auto && !d.floating && !linear_declared);
    // RGB of the first three channels (grey: one channel repeated), linear.
    const int nc = d.nchannels;
    const size_t pixels = size_t(d.width) * size_t(d.height);
    std::vector<float> rgb(pixels * 3);
    for (size_t i = 0; i < pixels; ++i) {
        for (int k = 0; k < 3; ++k) {
            const float v = px[i * nc + std::min(k, nc >= 3 ? k : 0)];
            if (!std::isfinite(v)) {
                fail("pixel (" + std::to_string(i % d.width) + ", " + std::to_string(i / d.width) + ") is not finite");
            }
            rgb[i * 3 + k] = srgb ? srgb_decode(v) : v;
        }
    }
    px = {};
    fs::create_directories(impl_->folder);
    const fs::path tx = impl_->folder / (std::to_string(impl_->count) + ".exr");
    if (!impl_->system) impl_->system = module.textures();
    uint32_t id = 0;
    try {
        id = impl_->system->add(tx.string(), d.width, d.height, rgb, wrap_of(wrap));
    } catch (const std::runtime_error& e) {
        fail(e.what());
    }
    ++impl_->count;
    impl_->by_key[key] = id;
    return id;
}

Color TextureStore::lookup(uint32_t texture, Vec2 uv, float width) const {
    float result[3] = {0, 0, 0};
    const float w = std::isfinite(width) ? std::max(0.0f, width) : 0.0f;
    // The library's t runs down the image; uv's v up it.
    if (!impl_->system->lookup(texture, uv.x, 1.0f - uv.y, w, result)) return Color(0.0f);
    return Color(result[0], result[1], result[2]);
}

}  // namespace caustica
