// Image textures through OpenImageIO's TextureSystem: mip-mapped, filtered
// lookups (trilinear, over the footprint the caller gives). Each image is
// read once, decoded to linear RGB (8- and 16-bit integer images are sRGB
// unless they say they are linear; float images are linear), and turned
// into a tiled, mip-mapped EXR in a private temporary folder, removed when
// the store is destroyed, which the TextureSystem then reads.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "core/texture.h"

namespace caustica {

class TextureStore : public TextureLookup {
  public:
    enum class Encoding { Auto, Srgb, Linear };
    enum class Wrap { Repeat, Clamp, Mirror };
    TextureStore();
    ~TextureStore() override;
    TextureStore(const TextureStore&) = delete;
    TextureStore& operator=(const TextureStore&) = delete;

    // The texture of `path` (added once per path, encoding and wrap);
    // throws std::runtime_error naming the file when it cannot be read, has
    // no colour channels, or a pixel that is not finite.
    uint32_t add(const std::string& path, Encoding encoding, Wrap wrap);
    Color lookup(uint32_t texture, Vec2 uv, float width) const override;
    size_t size() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace caustica
