// The image formats caustica does not read itself (everything but OpenEXR:
// PNG, JPEG, Radiance HDR, TIFF, ...) and the filtered texture lookups,
// through OpenImageIO, which lives in a module of its own
// (libcaustica_oiio.so, core/io/image_module.cpp) loaded on first use.
//
// Why a module: OpenImageIO brings some 260 shared libraries with it (its
// codecs: FFmpeg, OpenCV, DCMTK, OpenVDB, ...), bound at load time; a process
// linked with it spent about 0.33 s in the dynamic loader before main, where
// one without it takes 0.02 s. The EXR and PNG files every render writes and
// the EXRs it reads are OpenEXR's and libpng's (core/io/image_io.cpp), so a
// render of a scene without textures, a comparison of EXRs, and the tests
// never load it.
//
// Only this interface crosses the module's boundary: plain values, and
// std::runtime_error for failures (its message the library's detail; the
// caller names the file).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace caustica {

// One subimage of a file as the library reads it.
struct ForeignImageSpec {
    int width = 0, height = 0, nchannels = 0;
    int alpha_channel = -1;  // -1: none
    bool deep = false;
    bool floating = false;     // the file's own pixels are floating point
    std::string name;          // the subimage's name ("oiio:subimagename")
    std::string color_space;   // "oiio:ColorSpace"
    std::vector<std::string> channels;
};

// A set of mip-mapped textures and their filtered lookups (OpenImageIO's
// TextureSystem, one of its own per set).
class ForeignTextures {
  public:
    enum class Wrap { Repeat, Clamp, Mirror };
    virtual ~ForeignTextures() = default;
    // Makes a tiled, mip-mapped EXR of `rgb` (width * height linear RGB
    // floats, rows top to bottom) at `tx_path` and opens it; returns its id.
    virtual uint32_t add(const std::string& tx_path, int width, int height, const std::vector<float>& rgb,
                         Wrap wrap) = 0;
    // Trilinear lookup at (s, t) (t down the image) over a footprint of
    // `width`; false when the library failed.
    virtual bool lookup(uint32_t id, float s, float t, float width, float rgb[3]) const = 0;
};

class ImageModule {
  public:
    virtual ~ImageModule() = default;
    // Every subimage's spec. `unassociated`: colour as stored, not
    // multiplied by alpha.
    virtual std::vector<ForeignImageSpec> specs(const std::string& path, bool unassociated) const = 0;
    // Subimage `subimage`'s pixels, every channel, as floats, interleaved.
    virtual std::vector<float> pixels(const std::string& path, int subimage, bool unassociated) const = 0;
    // A string attribute of the first subimage, "" when absent.
    virtual std::string string_attribute(const std::string& path, const std::string& name) const = 0;
    virtual std::optional<std::array<float, 8>> chromaticities(const std::string& path) const = 0;
    virtual std::unique_ptr<ForeignTextures> textures() const = 0;
};

// The module, loaded once; throws std::runtime_error when it cannot be
// found or loaded (beside the executable, or in ../lib/caustica/ as
// installed).
const ImageModule& image_module();

}  // namespace caustica

// The module's one entry point.
extern "C" const caustica::ImageModule* caustica_image_module();
