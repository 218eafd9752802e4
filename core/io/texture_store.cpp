#include "core/io/texture_store.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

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

namespace caustica {

namespace fs = std::filesystem;

namespace {

OIIO::TextureOpt::Wrap wrap_of(TextureStore::Wrap w) {
    switch (w) {
        case TextureStore::Wrap::Clamp: return OIIO::TextureOpt::WrapClamp;
        case TextureStore::Wrap::Mirror: return OIIO::TextureOpt::WrapMirror;
        default: return OIIO::TextureOpt::WrapPeriodic;
    }
}

std::atomic<int> g_store_count{0};

}  // namespace

struct TextureStore::Impl {
    OIIO::TextureSystem* system = nullptr;
    fs::path folder;
    struct Entry {
        OIIO::TextureSystem::TextureHandle* handle = nullptr;
        OIIO::TextureOpt::Wrap wrap = OIIO::TextureOpt::WrapPeriodic;
        int channels = 3;
    };
    std::vector<Entry> entries;
    std::map<std::tuple<std::string, int, int>, uint32_t> by_key;
    std::mutex mutex;
};

TextureStore::TextureStore() : impl_(std::make_unique<Impl>()) {
    // A system of its own (not the shared one), so that stores do not see
    // each other's files and its cache goes with it.
    impl_->system = OIIO::TextureSystem::create(false);
    impl_->system->attribute("automip", 1);
    impl_->system->attribute("max_memory_MB", 1024.0f);
    impl_->folder = fs::temp_directory_path() /
                    ("caustica-textures-" + std::to_string(::getpid()) + "-" + std::to_string(g_store_count++));
}

TextureStore::~TextureStore() {
    // With its private image cache (destroy() alone keeps the cache, its
    // open files and tiles: about 150 KB a scene, which a process loading
    // scenes one after another accumulated).
    OIIO::TextureSystem::destroy(impl_->system, true);
    std::error_code ec;
    fs::remove_all(impl_->folder, ec);
}

size_t TextureStore::size() const { return impl_->entries.size(); }

uint32_t TextureStore::add(const std::string& path, Encoding encoding, Wrap wrap) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    const auto key = std::make_tuple(fs::absolute(path).lexically_normal().string(), int(encoding), int(wrap));
    if (const auto it = impl_->by_key.find(key); it != impl_->by_key.end()) return it->second;
    require_regular_file(path, "texture");
    {
        // The declared size first: a small file may declare a huge image.
        auto probe = OIIO::ImageInput::open(path);
        if (!probe) throw std::runtime_error(path + ": cannot read the texture: " + OIIO::geterror());
        const OIIO::ImageSpec& d = probe->spec();
        if (d.width < 1 || d.height < 1 || d.nchannels < 1) throw std::runtime_error(path + ": the texture has no pixels");
        // The decoded channels, the linear copy, its RGB and the mip chain
        // (4/3 of the top level), in floats.
        const uint64_t bytes = uint64_t(d.width) * uint64_t(d.height) * (uint64_t(d.nchannels) * 8 + 12 + 16);
        if (bytes > input_memory_budget()) {
            throw std::runtime_error(path + ": the texture (" + std::to_string(d.width) + " x " + std::to_string(d.height) +
                                     ") would need more than half the physical memory");
        }
    }
    // Colour as stored, not multiplied by alpha (an RGBA PNG's albedo where
    // alpha < 1 is its colour).
    OIIO::ImageSpec read_config;
    read_config.attribute("oiio:UnassociatedAlpha", 1);
    OIIO::ImageBuf in(path, 0, 0, nullptr, &read_config);
    if (!in.read(0, 0, true, OIIO::TypeDesc::FLOAT)) throw std::runtime_error(path + ": cannot read the texture: " + in.geterror());
    const OIIO::ImageSpec spec = in.spec();
    // The file's own pixel format (the buffer holds floats).
    const bool integer = !in.nativespec().format.is_floating_point();
    const std::string declared = in.nativespec().get_string_attribute("oiio:ColorSpace");
    const bool linear_declared = declared == "Linear" || declared == "linear" || declared == "scene_linear";
    const bool srgb = encoding == Encoding::Srgb || (encoding == Encoding::Auto && integer && !linear_declared);
    // RGB of the first three channels (grey: one channel repeated), linear.
    const int nc = spec.nchannels;
    OIIO::ImageSpec out_spec(spec.width, spec.height, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf linear(out_spec);
    std::vector<float> px(size_t(spec.width) * spec.height * nc);
    in.get_pixels(in.roi(), OIIO::TypeDesc::FLOAT, px.data());
    std::vector<float> rgb(size_t(spec.width) * spec.height * 3);
    for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i) {
        for (int k = 0; k < 3; ++k) {
            float v = px[i * nc + std::min(k, nc >= 3 ? k : 0)];
            if (!std::isfinite(v)) {
                throw std::runtime_error(path + ": pixel (" + std::to_string(i % spec.width) + ", " +
                                         std::to_string(i / spec.width) + ") is not finite");
            }
            rgb[i * 3 + k] = srgb ? srgb_decode(v) : v;
        }
    }
    linear.set_pixels(linear.roi(), OIIO::TypeDesc::FLOAT, rgb.data());
    fs::create_directories(impl_->folder);
    const fs::path tx = impl_->folder / (std::to_string(impl_->entries.size()) + ".exr");
    OIIO::ImageSpec config;
    config.attribute("maketx:filtername", "box");
    config.attribute("compression", "zip");
    config.format = OIIO::TypeDesc::FLOAT;
    if (!OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, linear, tx.string(), config)) {
        throw std::runtime_error(path + ": cannot make its mip-mapped texture: " + OIIO::geterror());
    }
    Impl::Entry e;
    e.handle = impl_->system->get_texture_handle(OIIO::ustring(tx.string()));
    if (!e.handle) throw std::runtime_error(path + ": cannot open its mip-mapped texture");
    e.wrap = wrap_of(wrap);
    impl_->entries.push_back(e);
    const uint32_t id = uint32_t(impl_->entries.size() - 1);
    impl_->by_key[key] = id;
    return id;
}

Color TextureStore::lookup(uint32_t texture, Vec2 uv, float width) const {
    const Impl::Entry& e = impl_->entries[texture];
    // The calling thread's state in this store's system (OpenImageIO keeps
    // it per thread and system).
    OIIO::TextureSystem::Perthread* thread_info = impl_->system->get_perthread_info();
    OIIO::TextureOpt opt;
    opt.swrap = opt.twrap = e.wrap;
    opt.mipmode = OIIO::TextureOpt::MipModeTrilinear;
    opt.interpmode = OIIO::TextureOpt::InterpBilinear;
    float result[3] = {0, 0, 0};
    const float w = std::isfinite(width) ? std::max(0.0f, width) : 0.0f;
    // OpenImageIO's t runs down the image; uv's v up it.
    if (!impl_->system->texture(e.handle, thread_info, opt, uv.x, 1.0f - uv.y, w, 0.0f, 0.0f, w, 3, result)) {
        return Color(0.0f);
    }
    return Color(result[0], result[1], result[2]);
}

}  // namespace caustica
