// libcaustica_oiio.so: the image formats and texture lookups of
// core/io/image_module.h through OpenImageIO. The only file that includes
// it; linked into nothing, loaded by image_module() (image_module_loader.cpp).
#include "core/io/image_module.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

#include <algorithm>
#include <mutex>
#include <stdexcept>

namespace caustica {
namespace {

std::string error_of(const OIIO::ImageInput* in) {
    std::string message = in ? in->geterror() : std::string();
    if (message.empty()) message = OIIO::geterror();
    return message.empty() ? std::string("unknown OpenImageIO error") : message;
}

std::unique_ptr<OIIO::ImageInput> open(const std::string& path, bool unassociated) {
    OIIO::ImageSpec config;
    if (unassociated) config.attribute("oiio:UnassociatedAlpha", 1);
    std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::open(path, &config);
    if (!in) throw std::runtime_error(error_of(in.get()));
    return in;
}

OIIO::TextureOpt::Wrap wrap_of(ForeignTextures::Wrap w) {
    switch (w) {
        case ForeignTextures::Wrap::Clamp: return OIIO::TextureOpt::WrapClamp;
        case ForeignTextures::Wrap::Mirror: return OIIO::TextureOpt::WrapMirror;
        default: return OIIO::TextureOpt::WrapPeriodic;
    }
}

class Textures final : public ForeignTextures {
  public:
    // A system of its own (not the shared one), so that sets do not see
    // each other's files and its cache goes with it.
    Textures() : system_(OIIO::TextureSystem::create(false)) {
        system_->attribute("automip", 1);
        system_->attribute("max_memory_MB", 1024.0f);
    }
    // With its private image cache (destroy() alone keeps the cache, its
    // open files and tiles: about 150 KB a scene, which a process loading
    // scenes one after another accumulated).
    ~Textures() override { OIIO::TextureSystem::destroy(system_, true); }

    uint32_t add(const std::string& tx_path, int width, int height, const std::vector<float>& rgb,
                 Wrap wrap) override {
        std::lock_guard<std::mutex> lock(mutex_);
        OIIO::ImageBuf linear(OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::FLOAT));
        linear.set_pixels(linear.roi(), OIIO::TypeDesc::FLOAT, rgb.data());
        OIIO::ImageSpec config;
        config.attribute("maketx:filtername", "box");
        config.attribute("compression", "zip");
        config.format = OIIO::TypeDesc::FLOAT;
        if (!OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, linear, tx_path, config)) {
            throw std::runtime_error("cannot make its mip-mapped texture: " + OIIO::geterror());
        }
        Entry e;
        e.handle = system_->get_texture_handle(OIIO::ustring(tx_path));
        if (!e.handle) throw std::runtime_error("cannot open its mip-mapped texture");
        e.wrap = wrap_of(wrap);
        entries_.push_back(e);
        return static_cast<uint32_t>(entries_.size() - 1);
    }

    bool lookup(uint32_t id, float s, float t, float width, float rgb[3]) const override {
        const Entry& e = entries_[id];
        // The calling thread's state in this system (OpenImageIO keeps it
        // per thread and system).
        OIIO::TextureSystem::Perthread* thread_info = system_->get_perthread_info();
        OIIO::TextureOpt opt;
        opt.swrap = opt.twrap = e.wrap;
        opt.mipmode = OIIO::TextureOpt::MipModeTrilinear;
        opt.interpmode = OIIO::TextureOpt::InterpBilinear;
        return system_->texture(e.handle, thread_info, opt, s, t, width, 0.0f, 0.0f, width, 3, rgb);
    }

  private:
    struct Entry {
        OIIO::TextureSystem::TextureHandle* handle = nullptr;
        OIIO::TextureOpt::Wrap wrap = OIIO::TextureOpt::WrapPeriodic;
    };
    OIIO::TextureSystem* system_;
    std::vector<Entry> entries_;
    std::mutex mutex_;
};

class Module final : public ImageModule {
  public:
    std::vector<ForeignImageSpec> specs(const std::string& path, bool unassociated) const override {
        std::unique_ptr<OIIO::ImageInput> in = open(path, unassociated);
        std::vector<ForeignImageSpec> out;
        for (int subimage = 0; in->seek_subimage(subimage, 0); ++subimage) {
            const OIIO::ImageSpec& spec = in->spec();
            ForeignImageSpec s;
            s.width = spec.width;
            s.height = spec.height;
            s.nchannels = spec.nchannels;
            s.alpha_channel = spec.alpha_channel;
            s.deep = spec.deep;
            s.floating = spec.format.is_floating_point();
            s.name = std::string(spec.get_string_attribute("oiio:subimagename"));
            s.color_space = std::string(spec.get_string_attribute("oiio:ColorSpace"));
            for (int c = 0; c < spec.nchannels; ++c) s.channels.push_back(spec.channel_name(c));
            out.push_back(std::move(s));
        }
        return out;
    }

    std::vector<float> pixels(const std::string& path, int subimage, bool unassociated) const override {
        std::unique_ptr<OIIO::ImageInput> in = open(path, unassociated);
        if (!in->seek_subimage(subimage, 0)) throw std::runtime_error(error_of(in.get()));
        const OIIO::ImageSpec spec = in->spec();
        std::vector<float> values(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
        if (!in->read_image(subimage, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, values.data())) {
            throw std::runtime_error(error_of(in.get()));
        }
        return values;
    }

    std::string string_attribute(const std::string& path, const std::string& name) const override {
        return std::string(open(path, false)->spec().get_string_attribute(name));
    }

    std::optional<std::array<float, 8>> chromaticities(const std::string& path) const override {
        std::unique_ptr<OIIO::ImageInput> in = open(path, false);
        const OIIO::ParamValue* p =
            in->spec().find_attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8));
        if (!p) return std::nullopt;
        std::array<float, 8> c;
        std::copy_n(static_cast<const float*>(p->data()), 8, c.begin());
        return c;
    }

    std::unique_ptr<ForeignTextures> textures() const override { return std::make_unique<Textures>(); }
};

}  // namespace
}  // namespace caustica

extern "C" __attribute__((visibility("default"))) const caustica::ImageModule* caustica_image_module() {
    static const caustica::Module module;
    return &module;
}
