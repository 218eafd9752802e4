// Image textures as the passes see them: an interface the scene holds (the
// OpenImageIO TextureSystem behind it is core/io/texture_store.h, so that
// nothing outside core/io talks to OpenImageIO), and which material
// parameters read one.
//
//   [materials.wood]
//   type = "diffuse"
//   albedo = { texture = "wood.png", scale = 0.9, uv_scale = [4, 4] }
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/color.h"
#include "core/math.h"

namespace caustica {

class TextureLookup {
  public:
    virtual ~TextureLookup() = default;
    // The texture's linear RGB at surface coordinates uv (v = 0 the image's
    // bottom row, wrapping as the texture was added), filtered over a
    // footprint `width` wide in uv units (0: the finest level, bilinear).
    virtual Color lookup(uint32_t texture, Vec2 uv, float width) const = 0;
};

// One textured material parameter: the texture's value at the hit's uv
// times `scale`.
struct TextureRef {
    int32_t texture = -1;  // -1: not textured
    Color scale{1.0f};
    Vec2 uv_scale{1.0f}, uv_offset{0.0f};
    bool textured() const { return texture >= 0; }
    Vec2 uv(Vec2 surface) const { return surface * uv_scale + uv_offset; }
};

// A material's textured parameters (by material, Scene::material_textures):
// a diffuse albedo; a Phong material's kd, ks and exponent (the exponent
// is the luminance of the texel times `scale`).
struct MaterialTextures {
    TextureRef a, b, exponent;  // diffuse: a = albedo; phong: a = kd, b = ks
    bool any() const { return a.textured() || b.textured() || exponent.textured(); }
};

}  // namespace caustica
