// Image files: the only place that talks to OpenEXR and libpng, and, through
// the image module (core/io/image_module.h), to OpenImageIO.
// Every write goes to a temporary file in the target's folder, every byte of
// it checked, is synced to disk and only then renamed over the target, so an
// interrupted run or a full disk never leaves a truncated file behind and
// never replaces a good one.
#pragma once

#include <cstdint>
#include <functional>
#include <array>
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <vector>

namespace caustica {

// One RGB layer of width * height pixels, rows top to bottom, interleaved RGB
// floats (linear Rec.709). A scalar layer (a depth, a radius, a density)
// holds its value in all three and is stored as one channel.
struct ImageLayer {
    std::string name;  // "" is the combined image, stored as plain R, G, B
    std::vector<float> rgb;
    bool scalar = false;
};

struct LayeredImage {
    int width = 0, height = 0;
    std::vector<ImageLayer> layers;
    // The combined image's coverage, width * height values in [0, 1], stored
    // as the channel A; empty: none.
    std::vector<float> alpha{};
    const ImageLayer* find(const std::string& name) const;
};

// Writes one multi-layer OpenEXR: the layer named "" as R,G,B (and A with an
// alpha), every other layer as <name>.R, <name>.G, <name>.B, a scalar layer
// as the one channel <name>.Y, or Z for the scalar layer "depth" (32-bit
// float, ZIP compression).
// `attributes` become string attributes in the header. Throws
// std::runtime_error naming the path on failure; the target is untouched then.
void write_exr(const std::string& path, const LayeredImage& image,
               const std::map<std::string, std::string>& attributes = {});

// Reads every RGB layer of an EXR (or any format OpenImageIO reads; a plain
// RGB(A) file gives one layer "", its A the alpha), and as scalar layers
// each <name>.Y without R, G, B of that name, a Z as "depth", and the
// one channel of a single-channel image as "". Channels that do not form an R,G,B triple
// are ignored. Throws std::runtime_error naming the path.
LayeredImage read_image(const std::string& path);
// A string attribute of the file's header, "" when absent.
std::string read_image_attribute(const std::string& path, const std::string& name);
// The primaries and white point every EXR caustica writes carries in its
// `chromaticities` attribute (x, y of R, G, B and white): Rec. 709 / sRGB
// with D65.
inline constexpr std::array<float, 8> kRec709Chromaticities = {0.64f, 0.33f, 0.30f, 0.60f,
                                                               0.15f, 0.06f, 0.3127f, 0.3290f};
// A file's `chromaticities` attribute, or nullopt.
std::optional<std::array<float, 8>> read_chromaticities(const std::string& path);

// The exact sRGB EOTF (IEC 61966-2-1): encoded [0, 1] -> linear [0, 1]
// (clamped to [0, 1] first): how 8-bit images become linear colours.
float srgb_decode(float encoded);

// Writes an 8-bit sRGB PNG preview: value * exposure, clamped to [0, 1],
// then the sRGB transfer function. NaN/inf pixels are written as magenta so
// that they are visible. Atomic like write_exr.
void write_png_preview(const std::string& path, int width, int height,
                       const std::vector<float>& rgb, float exposure = 1.0f);

// Writes an 8-bit RGB PNG of already encoded values (width * height * 3,
// rows top to bottom), e.g. a false-colour diagram. Atomic like write_exr.
void write_png_rgb8(const std::string& path, int width, int height,
                    const std::vector<uint8_t>& rgb);

// Writes `text` to `path` atomically (temporary file + rename).
void write_text_file_atomic(const std::string& path, const std::string& text);

// Several files written as one: each add_* writes a complete, synced
// temporary beside its target (throwing std::runtime_error naming the target
// on any failure, e.g. a full disk), and commit() renames them all over
// their targets. When any write fails no target has been touched; the
// destructor removes the temporaries that were not committed.
class StagedFiles {
  public:
    StagedFiles();
    ~StagedFiles();
    StagedFiles(const StagedFiles&) = delete;
    StagedFiles& operator=(const StagedFiles&) = delete;

    void add_exr(const std::string& path, const LayeredImage& image,
                 const std::map<std::string, std::string>& attributes = {});
    void add_png_preview(const std::string& path, int width, int height,
                         const std::vector<float>& rgb, float exposure = 1.0f);
    void add_text(const std::string& path, const std::string& text);
    // Each job's add_* calls staged on a StagedFiles of its own, the jobs
    // side by side on the worker threads (an EXR's and each preview's
    // compression are serial streams), then kept in the jobs' order. The
    // first failure is thrown once every job has ended; no temporary is
    // left of any.
    void add_side_by_side(const std::vector<std::function<void(StagedFiles&)>>& jobs);
    void commit();

    struct Temp;

  private:
    std::vector<std::unique_ptr<Temp>> staged_;
};

// Temporaries of the naming above (".TARGET.tmp-PID-N", optionally followed
// by ".exr" or ".png") in `dir` whose TARGET (a file name) `ours` accepts and
// whose process no longer runs (e.g. one killed during a write) or had this
// process's PID (PIDs repeat; call this before writing any of those
// targets) are removed. A live process's are left alone, and so is every
// other file. Returns the paths removed.
std::vector<std::string> remove_stale_temporaries(
    const std::string& dir, const std::function<bool(const std::string&)>& ours);

}  // namespace caustica
