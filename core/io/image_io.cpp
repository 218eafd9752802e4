// Image files through OpenImageIO (the only file that includes it).
//
// Atomic writes: every file is first written to ".NAME.tmp-<pid>-<n>.<ext>"
// in the target's folder, then renamed over the target (rename(2) replaces
// atomically within one file system). OpenImageIO writes through an IOProxy
// of our own that checks every write(2) itself, because the libraries
// beneath it do not report every short write (a full disk gave truncated
// files that were renamed into place). Each temporary is fsync'ed before the
// rename, so that a file renamed over a good one is complete on disk. A Temp
// guard removes the temporary on every failure path, so a failed write
// leaves neither a partial target nor a stray temporary; a process killed
// mid-write leaves one, which remove_stale_temporaries() recognises by its
// target's name and its dead (or reused) PID.
#include "core/io/image_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <tbb/parallel_for.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string_view>

#include "core/error.h"
#include "core/io/file_read.h"

namespace caustica {

namespace fs = std::filesystem;

const ImageLayer* LayeredImage::find(const std::string& name) const {
    for (const ImageLayer& layer : layers) {
        if (layer.name == name) return &layer;
    }
    return nullptr;
}

namespace {

[[noreturn]] void fail(const std::string& what, const std::string& path,
                       const std::string& detail) {
    std::string message = what + " '" + path + "'";
    if (!detail.empty()) message += ": " + detail;
    throw std::runtime_error(message);
}

constexpr const char* kTempMarker = ".tmp-";

// Writes at explicit offsets to a file descriptor, checking every byte; the
// first failure (errno) is kept and reported after the library is done.
class CheckedOutput final : public OIIO::Filesystem::IOProxy {
  public:
    CheckedOutput(int fd, const std::string& name) : IOProxy(name, Write), fd_(fd) {}
    const char* proxytype() const override { return "caustica-checked"; }
    size_t write(const void* buf, size_t size) override {
        const size_t n = pwrite(buf, size, m_pos);
        m_pos += static_cast<int64_t>(n);
        return n;
    }
    size_t pwrite(const void* buf, size_t size, int64_t offset) override {
        std::lock_guard<std::mutex> lock(mutex_);
        const char* p = static_cast<const char*>(buf);
        size_t done = 0;
        while (done < size) {
            const ssize_t k = ::pwrite(fd_, p + done, size - done, offset + off_t(done));
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) {
                if (error_ == 0) error_ = k < 0 ? errno : EIO;
                break;
            }
            done += size_t(k);
        }
        end_ = std::max(end_, uint64_t(offset) + done);
        return done;
    }
    size_t read(void*, size_t) override { return 0; }
    size_t pread(void*, size_t, int64_t) override { return 0; }
    size_t size() const override { return size_t(end_); }
    int error() const { return error_; }

  private:
    int fd_;
    std::mutex mutex_;
    uint64_t end_ = 0;
    int error_ = 0;
};

std::string temp_name(const std::string& target, const std::string& extension) {
    static std::atomic<uint64_t> counter{0};
    const fs::path t(target);
    // Appended piece by piece: GCC 12 warns (falsely, -Wrestrict) on
    // "literal" + std::string chains.
    std::string name(".");
    name.append(t.filename().string())
        .append(kTempMarker)
        .append(std::to_string(::getpid()))
        .append("-")
        .append(std::to_string(counter.fetch_add(1)))
        .append(extension);
    return (t.parent_path() / name).string();
}

}  // namespace

// A temporary sibling of the target, created exclusively (never through a
// symlink or over another file); removed on destruction unless commit()
// renamed it over the target. A name already taken (a temporary left by an
// earlier process of the same PID: in containers PIDs repeat from run to
// run) is skipped for the next counter, a bounded number of times.
struct StagedFiles::Temp {
    Temp(const std::string& target_path, const std::string& extension, const char* failure)
        : target(target_path), what(failure) {
        constexpr int kTries = 100;
        for (int attempt = 0;; ++attempt) {
            path = temp_name(target_path, extension);
            fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
            if (fd >= 0) break;
            const int error = errno;
            if (error == EINTR || (error == EEXIST && attempt + 1 < kTries)) continue;
            fail(what, target, "cannot create temporary file " + path + ": " + std::strerror(error));
        }
    }
    Temp(const Temp&) = delete;
    Temp& operator=(const Temp&) = delete;
    ~Temp() {
        if (fd >= 0) ::close(fd);
        if (committed) return;
        std::error_code ec;
        fs::remove(path, ec);
    }

    [[noreturn]] void fail_errno(int error, const std::string& doing) const {
        fail(what, target, std::string(std::strerror(error)) + " (" + doing + " " + path + ")");
    }

    // After the library closed its writer: every byte written (`expected`
    // of them), on disk, the descriptor closed.
    void finish(const CheckedOutput* proxy, uint64_t expected) {
        if (proxy && proxy->error() != 0) fail_errno(proxy->error(), "writing");
        // A signal during the sync (a first Ctrl-C lets the writes finish)
        // interrupts it without failing it: sync again.
        int synced;
        do {
            synced = ::fsync(fd);
        } while (synced != 0 && errno == EINTR);
        if (synced != 0) fail_errno(errno, "syncing");
        struct stat st {};
        if (::fstat(fd, &st) != 0) fail_errno(errno, "checking");
        if (uint64_t(st.st_size) != expected) {
            fail(what, target,
                 "short write: " + std::to_string(st.st_size) + " of " + std::to_string(expected) +
                     " bytes in " + path);
        }
        const int closing = fd;
        fd = -1;
        // On Linux the descriptor is released even when close() reports
        // EINTR (retrying could close another thread's new descriptor), and
        // the data is already synced: only other errors fail the write.
        if (::close(closing) != 0 && errno != EINTR) fail_errno(errno, "closing");
    }

    // Before any of a set is renamed: the target must be absent, a regular
    // file, or a symlink to a regular file (the link is replaced, the file it
    // points to is kept). A folder (or FIFO, device, socket, a link to one
    // of those or to nothing) in its place would make the rename fail after
    // others had been replaced.
    void check_target() const {
        struct stat st {};
        if (::lstat(target.c_str(), &st) != 0) {
            if (errno == ENOENT) return;
            fail(what, target, std::string(std::strerror(errno)) + " (checking it before renaming)");
        }
        if (S_ISREG(st.st_mode)) return;
        const char* kind = S_ISDIR(st.st_mode)    ? "a folder"
                           : S_ISLNK(st.st_mode)  ? "a symlink to no regular file"
                           : S_ISFIFO(st.st_mode) ? "a FIFO"
                                                  : "not a regular file";
        if (S_ISLNK(st.st_mode)) {
            struct stat to {};
            if (::stat(target.c_str(), &to) == 0 && S_ISREG(to.st_mode)) return;
        }
        fail(what, target, std::string("the target is ") + kind + "; nothing was renamed");
    }

    void commit() {
        check_target();
        std::error_code ec;
        fs::rename(path, target, ec);
        if (ec) fail(what, target, "cannot rename temporary file: " + ec.message());
        committed = true;
        // The rename itself on disk: sync the folder (best effort; some file
        // systems refuse fsync on directories).
        const fs::path dir = fs::path(target).parent_path();
        const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (dfd >= 0) {
            ::fsync(dfd);
            ::close(dfd);
        }
    }

    std::string target, path;
    const char* what;
    int fd = -1;
    bool committed = false;
};

namespace {

using Temp = StagedFiles::Temp;

std::string oiio_error(const OIIO::ImageOutput* out) {
    std::string message = out ? out->geterror() : std::string();
    if (message.empty()) message = OIIO::geterror();
    return message.empty() ? std::string("unknown OpenImageIO error") : message;
}

std::string oiio_error(const OIIO::ImageInput* in) {
    std::string message = in ? in->geterror() : std::string();
    if (message.empty()) message = OIIO::geterror();
    return message.empty() ? std::string("unknown OpenImageIO error") : message;
}

// Writes `spec` with pixels produced row band by row band by
// `fill(y0, y1, band)` (interleaved, spec.format, rows y0..y1-1) into a new
// temporary beside `path`, so that a many-layer image never needs a second
// full-size interleaved copy. Returns the complete, synced temporary.
template <typename T, typename Fill>
std::unique_ptr<Temp> stage_image(const std::string& path, const char* format,
                                  const char* extension, const char* what,
                                  const OIIO::ImageSpec& spec, Fill fill) {
    auto temp = std::make_unique<Temp>(path, extension, what);
    CheckedOutput proxy(temp->fd, temp->path);
    {
        std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(format);
        if (!out) fail(what, path, oiio_error(out.get()));
        if (!out->supports("ioproxy") || !out->set_ioproxy(&proxy)) {
            fail(what, path, std::string("OpenImageIO cannot write ") + format + " through a proxy");
        }
        if (!out->open(temp->path, spec)) {
            if (proxy.error() != 0) temp->fail_errno(proxy.error(), "writing");
            fail(what, path, oiio_error(out.get()));
        }
        constexpr int kBandRows = 64;
        const size_t row_values = size_t(spec.width) * size_t(spec.nchannels);
        std::vector<T> band(row_values * kBandRows);
        for (int y0 = 0; y0 < spec.height; y0 += kBandRows) {
            const int y1 = std::min(spec.height, y0 + kBandRows);
            fill(y0, y1, band.data());
            const bool ok = out->write_scanlines(y0, y1, 0, spec.format, band.data());
            // A failing disk is named by errno, clearer than the library's text.
            if (proxy.error() != 0) temp->fail_errno(proxy.error(), "writing");
            if (!ok) fail(what, path, oiio_error(out.get()));
        }
        const bool closed = out->close();
        if (proxy.error() != 0) temp->fail_errno(proxy.error(), "writing");
        if (!closed) fail(what, path, oiio_error(out.get()));
    }
    temp->finish(&proxy, proxy.size());
    return temp;
}

std::unique_ptr<Temp> stage_text(const std::string& path, const std::string& text) {
    auto temp = std::make_unique<Temp>(path, "", "cannot write");
    CheckedOutput proxy(temp->fd, temp->path);
    proxy.write(text.data(), text.size());
    temp->finish(&proxy, text.size());
    return temp;
}

// Exact sRGB OETF (IEC 61966-2-1), linear [0, 1] -> encoded [0, 1].
float srgb_oetf(float linear) {
    if (linear <= 0.0031308f) return 12.92f * linear;
    return 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

// Splits "diffuse.R" into layer "diffuse" and component 0; plain "R" is the
// combined layer "". Returns -1 when the channel is not R, G or B.
int rgb_component(const std::string& channel, std::string& layer) {
    const size_t dot = channel.rfind('.');
    const std::string suffix = dot == std::string::npos ? channel : channel.substr(dot + 1);
    layer = dot == std::string::npos ? std::string() : channel.substr(0, dot);
    if (suffix == "R" || suffix == "r") return 0;
    if (suffix == "G" || suffix == "g") return 1;
    if (suffix == "B" || suffix == "b") return 2;
    return -1;
}

struct LayerChannels {
    std::string name;
    std::array<int, 3> channel{-1, -1, -1};
    bool scalar = false;  // one channel, channel[0]
};

// The file's channel for a scalar layer: Z for "depth", else <name>.Y.
std::string scalar_channel_name(const std::string& layer) {
    return layer == "depth" ? std::string("Z") : layer + ".Y";
}

// Groups the channels of one subimage into complete R,G,B triples, the
// combined layer "" first, the others in file order.
std::vector<LayerChannels> group_rgb_channels(const OIIO::ImageSpec& spec,
                                              const std::string& part_name) {
    std::vector<LayerChannels> groups;
    for (int c = 0; c < spec.nchannels; ++c) {
        std::string layer;
        const int component = rgb_component(spec.channel_name(c), layer);
        if (component < 0) continue;
        // A later part of a multi-part EXR may store its layer as plain R,G,B
        // with the layer name as the part name.
        if (layer.empty()) layer = part_name;
        auto it = std::find_if(groups.begin(), groups.end(),
                               [&](const LayerChannels& g) { return g.name == layer; });
        if (it == groups.end()) it = groups.insert(groups.end(), LayerChannels{layer});
        if (it->channel[component] < 0) it->channel[component] = c;
    }
    std::erase_if(groups, [](const LayerChannels& g) {
        return std::find(g.channel.begin(), g.channel.end(), -1) != g.channel.end();
    });
    // Scalar layers: <name>.Y where <name> has no R, G, B, and Z as "depth".
    for (int c = 0; c < spec.nchannels; ++c) {
        const std::string& ch = spec.channel_name(c);
        std::string layer;
        if (ch == "Z") {
            layer = "depth";
        } else if (ch.size() > 2 && ch.ends_with(".Y")) {
            layer = ch.substr(0, ch.size() - 2);
        } else {
            continue;
        }
        const bool taken = std::any_of(groups.begin(), groups.end(), [&](const LayerChannels& g) { return g.name == layer; });
        if (!taken) groups.push_back(LayerChannels{layer, {c, c, c}, true});
    }
    // A single-channel image (grey, or grey and alpha): the combined layer.
    const bool has_combined = std::any_of(groups.begin(), groups.end(), [](const LayerChannels& g) { return g.name.empty(); });
    if (!has_combined && part_name.empty() && (spec.nchannels == 1 || (spec.nchannels == 2 && spec.alpha_channel == 1))) {
        groups.push_back(LayerChannels{"", {0, 0, 0}, true});
    }
    std::stable_partition(groups.begin(), groups.end(),
                          [](const LayerChannels& g) { return g.name.empty(); });
    return groups;
}

void check_layers(const std::string& path, const LayeredImage& image) {
    if (image.width <= 0 || image.height <= 0) fail("cannot write EXR", path, "empty image");
    if (image.layers.empty()) fail("cannot write EXR", path, "no layers");
    const size_t expected = size_t(image.width) * size_t(image.height) * 3;
    for (size_t i = 0; i < image.layers.size(); ++i) {
        const ImageLayer& layer = image.layers[i];
        if (layer.rgb.size() != expected) {
            fail("cannot write EXR", path,
                 "layer '" + layer.name + "' has " + std::to_string(layer.rgb.size()) +
                     " values, expected " + std::to_string(expected));
        }
        for (size_t j = 0; j < i; ++j) {
            if (image.layers[j].name == layer.name) {
                fail("cannot write EXR", path, "duplicate layer '" + layer.name + "'");
            }
        }
    }
    if (!image.alpha.empty() && !image.find("")) fail("cannot write EXR", path, "an alpha without the combined layer");
    if (!image.alpha.empty() && image.alpha.size() != expected / 3) {
        fail("cannot write EXR", path, "the alpha has " + std::to_string(image.alpha.size()) + " values, expected " +
                                           std::to_string(expected / 3));
    }
}

}  // namespace

namespace {

std::unique_ptr<Temp> stage_exr(const std::string& path, const LayeredImage& image,
                                const std::map<std::string, std::string>& attributes) {
    check_layers(path, image);
    // Channel order: the combined layer's R,G,B first, then each other layer
    // as <name>.R, <name>.G, <name>.B in the given order. (OpenEXR itself
    // stores channels sorted by name; read_image() groups by name.)
    std::vector<const ImageLayer*> order;
    if (const ImageLayer* combined = image.find("")) order.push_back(combined);
    for (const ImageLayer& layer : image.layers) {
        if (!layer.name.empty()) order.push_back(&layer);
    }
    // A scalar layer is one channel (its first); the combined layer's alpha
    // follows its R, G, B as A.
    const bool alpha = !image.alpha.empty();
    int nchannels = alpha ? 1 : 0;
    for (const ImageLayer* layer : order) nchannels += layer->scalar && !layer->name.empty() ? 1 : 3;
    OIIO::ImageSpec spec(image.width, image.height, nchannels, OIIO::TypeDesc::FLOAT);
    spec.channelnames.clear();
    spec.alpha_channel = -1;
    spec.z_channel = -1;
    for (const ImageLayer* layer : order) {
        if (layer->scalar && !layer->name.empty()) {
            if (layer->name == "depth") spec.z_channel = int(spec.channelnames.size());
            spec.channelnames.push_back(scalar_channel_name(layer->name));
            continue;
        }
        const std::string prefix = layer->name.empty() ? std::string() : layer->name + ".";
        for (const char* c : {"R", "G", "B"}) spec.channelnames.push_back(prefix + c);
        if (layer->name.empty() && alpha) {
            spec.alpha_channel = int(spec.channelnames.size());
            spec.channelnames.push_back("A");
        }
    }
    for (const auto& [name, value] : attributes) spec.attribute(name, value);
    spec.attribute("compression", "zip");  // after the map: ours wins
    // The primaries and white of the values: linear sRGB (Rec. 709, D65),
    // what the film holds in RGB and in spectral rendering alike.
    spec.attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), kRec709Chromaticities.data());

    return stage_image<float>(
        path, "openexr", ".exr", "cannot write EXR", spec, [&](int y0, int y1, float* band) {
            const size_t w = size_t(image.width);
            for (int y = y0; y < y1; ++y) {
                for (size_t x = 0; x < w; ++x) {
                    const size_t src = (size_t(y) * w + x) * 3;
                    float* dst = band + ((size_t(y - y0) * w + x) * size_t(nchannels));
                    for (const ImageLayer* layer : order) {
                        *dst++ = layer->rgb[src + 0];
                        if (layer->scalar && !layer->name.empty()) continue;
                        *dst++ = layer->rgb[src + 1];
                        *dst++ = layer->rgb[src + 2];
                        if (layer->name.empty() && alpha) *dst++ = image.alpha[size_t(y) * w + x];
                    }
                }
            }
        });
}

}  // namespace

void write_exr(const std::string& path, const LayeredImage& image,
               const std::map<std::string, std::string>& attributes) {
    stage_exr(path, image, attributes)->commit();
}

namespace {

// An image file declares its own size: refuse, before anything is allocated,
// one whose pixels could not fit in half the physical memory (a 1 KB file
// may claim 100000 x 100000 pixels). Counted in double: the product of
// declared sizes may not fit in 64 bits.
void check_declared_size(const std::string& path, OIIO::ImageInput& in) {
    double bytes = 0.0;
    for (int subimage = 0; in.seek_subimage(subimage, 0); ++subimage) {
        const OIIO::ImageSpec& spec = in.spec();
        if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
            throw InputError(path, 0, "", "the image declares an empty size (" +
                                              std::to_string(spec.width) + "x" +
                                              std::to_string(spec.height) + ")");
        }
        // The channels as read, and as many again for the RGB layers made of them.
        bytes += 2.0 * double(spec.width) * double(spec.height) * double(spec.nchannels) *
                 sizeof(float);
    }
    const double budget = double(input_memory_budget());
    if (bytes > budget) {
        char text[160];
        std::snprintf(text, sizeof text,
                      "the image's declared size needs about %.1f GiB to read, more than the "
                      "%.1f GiB an input may take (half the physical memory)",
                      bytes / double(1ull << 30), budget / double(1ull << 30));
        throw InputError(path, 0, "", text);
    }
    in.seek_subimage(0, 0);
}

}  // namespace

LayeredImage read_image(const std::string& path) {
    std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::open(path);
    if (!in) fail("cannot read image", path, oiio_error(in.get()));
    check_declared_size(path, *in);
    LayeredImage image;
    image.width = in->spec().width;
    image.height = in->spec().height;
    // Every subimage (EXR part) of the first one's size contributes its RGB
    // layers; a layer name seen in an earlier part wins. Sizes are those of
    // the data window.
    for (int subimage = 0; in->seek_subimage(subimage, 0); ++subimage) {
        const OIIO::ImageSpec spec = in->spec();
        if (spec.deep) fail("cannot read image", path, "deep images are not supported");
        if (spec.width != image.width || spec.height != image.height) continue;
        const std::string part_name =
            subimage == 0 ? std::string()
                          : std::string(spec.get_string_attribute("oiio:subimagename"));
        std::vector<LayerChannels> groups = group_rgb_channels(spec, part_name);
        std::erase_if(groups, [&](const LayerChannels& g) { return image.find(g.name); });
        if (groups.empty()) continue;

        const size_t pixels = size_t(spec.width) * size_t(spec.height);
        const size_t nch = size_t(spec.nchannels);
        std::vector<float> pixels_in(pixels * nch);
        if (!in->read_image(subimage, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT,
                            pixels_in.data())) {
            fail("cannot read image", path, oiio_error(in.get()));
        }
        for (const LayerChannels& g : groups) {
            ImageLayer layer{g.name, std::vector<float>(pixels * 3), g.scalar};
            for (size_t p = 0; p < pixels; ++p) {
                for (int k = 0; k < 3; ++k) {
                    layer.rgb[p * 3 + k] = pixels_in[p * nch + size_t(g.channel[k])];
                }
            }
            // The combined layer's alpha: the channel A (or the spec's alpha).
            if (g.name.empty() && image.alpha.empty()) {
                int a = -1;
                for (int c = 0; c < spec.nchannels; ++c) {
                    if (spec.channel_name(c) == "A") a = c;
                }
                if (a < 0 && spec.alpha_channel >= 0 && spec.alpha_channel < spec.nchannels &&
                    spec.channel_name(spec.alpha_channel).find('.') == std::string::npos) {
                    a = spec.alpha_channel;
                }
                if (a >= 0) {
                    image.alpha.resize(pixels);
                    for (size_t p = 0; p < pixels; ++p) image.alpha[p] = pixels_in[p * nch + size_t(a)];
                }
            }
            image.layers.push_back(std::move(layer));
        }
    }
    std::stable_partition(image.layers.begin(), image.layers.end(),
                          [](const ImageLayer& l) { return l.name.empty(); });
    return image;
}

std::optional<std::array<float, 8>> read_chromaticities(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) return std::nullopt;
    const OIIO::ParamValue* p = in->spec().find_attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8));
    if (!p) return std::nullopt;
    std::array<float, 8> c;
    std::copy_n(static_cast<const float*>(p->data()), 8, c.begin());
    return c;
}

std::string read_image_attribute(const std::string& path, const std::string& name) {
    std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::open(path);
    if (!in) fail("cannot read image", path, oiio_error(in.get()));
    return std::string(in->spec().get_string_attribute(name));
}

namespace {

// The spec of an 8-bit sRGB PNG, after checking that `values` fill it.
OIIO::ImageSpec png_spec(const std::string& path, int width, int height, size_t values) {
    if (width <= 0 || height <= 0) fail("cannot write PNG", path, "empty image");
    if (values != size_t(width) * size_t(height) * 3) {
        fail("cannot write PNG", path,
             std::to_string(values) + " values for a " + std::to_string(width) + "x" +
                 std::to_string(height) + " RGB image");
    }
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ColorSpace", "sRGB");
    // zlib's fastest level: previews are written at the end of every render
    // (inside its time limit), and level 1 writes them several times faster
    // than the default 6 for files about a fifth larger.
    spec.attribute("png:compressionLevel", 1);
    return spec;
}

std::unique_ptr<Temp> stage_png_preview(const std::string& path, int width, int height,
                                        const std::vector<float>& rgb, float exposure) {
    const OIIO::ImageSpec spec = png_spec(path, width, height, rgb.size());
    return stage_image<uint8_t>(
        path, "png", ".png", "cannot write PNG", spec, [&](int y0, int y1, uint8_t* band) {
            const size_t begin = size_t(y0) * size_t(width) * 3;
            const size_t end = size_t(y1) * size_t(width) * 3;
            for (size_t i = begin; i < end; i += 3) {
                uint8_t* dst = band + (i - begin);
                const bool finite =
                    std::isfinite(rgb[i]) && std::isfinite(rgb[i + 1]) && std::isfinite(rgb[i + 2]);
                if (!finite) {
                    dst[0] = 255, dst[1] = 0, dst[2] = 255;  // magenta marks NaN/inf
                    continue;
                }
                for (int k = 0; k < 3; ++k) {
                    // A NaN product (0 * inf exposure) clamps to 0 via the ! test.
                    const float v = rgb[i + k] * exposure;
                    const float linear = !(v > 0.0f) ? 0.0f : std::min(v, 1.0f);
                    dst[k] = uint8_t(std::lround(srgb_oetf(linear) * 255.0f));
                }
            }
        });
}

}  // namespace

void write_png_preview(const std::string& path, int width, int height,
                       const std::vector<float>& rgb, float exposure) {
    stage_png_preview(path, width, height, rgb, exposure)->commit();
}

void write_png_rgb8(const std::string& path, int width, int height,
                    const std::vector<uint8_t>& rgb) {
    const OIIO::ImageSpec spec = png_spec(path, width, height, rgb.size());
    stage_image<uint8_t>(path, "png", ".png", "cannot write PNG", spec,
                         [&](int y0, int y1, uint8_t* band) {
                             const size_t row = size_t(width) * 3;
                             std::copy(rgb.begin() + std::ptrdiff_t(size_t(y0) * row),
                                       rgb.begin() + std::ptrdiff_t(size_t(y1) * row), band);
                         })
        ->commit();
}

void write_text_file_atomic(const std::string& path, const std::string& text) {
    stage_text(path, text)->commit();
}

StagedFiles::StagedFiles() = default;
StagedFiles::~StagedFiles() = default;

void StagedFiles::add_exr(const std::string& path, const LayeredImage& image,
                          const std::map<std::string, std::string>& attributes) {
    staged_.push_back(stage_exr(path, image, attributes));
}

void StagedFiles::add_png_preview(const std::string& path, int width, int height,
                                  const std::vector<float>& rgb, float exposure) {
    staged_.push_back(stage_png_preview(path, width, height, rgb, exposure));
}

void StagedFiles::add_text(const std::string& path, const std::string& text) {
    staged_.push_back(stage_text(path, text));
}

void StagedFiles::add_side_by_side(const std::vector<std::function<void(StagedFiles&)>>& jobs) {
    std::vector<StagedFiles> parts(jobs.size());
    tbb::parallel_for(size_t(0), jobs.size(), [&](size_t i) { jobs[i](parts[i]); });
    for (StagedFiles& part : parts) {
        for (std::unique_ptr<Temp>& t : part.staged_) staged_.push_back(std::move(t));
        part.staged_.clear();
    }
}

void StagedFiles::commit() {
    // Every target checked first, so that a folder in the way of one fails
    // the set before any file is replaced.
    for (const std::unique_ptr<Temp>& t : staged_) t->check_target();
    for (const std::unique_ptr<Temp>& t : staged_) t->commit();
    staged_.clear();
}

namespace {

// A temporary's name ".TARGET.tmp-PID-N[.exr|.png]" split into its
// target's file name and PID; false when the name is not one of ours.
bool parse_temporary(const std::string& name, std::string& target, pid_t& pid) {
    if (name.size() < 2 || name[0] != '.') return false;
    std::string_view rest(name);
    for (const char* ext : {".exr", ".png"}) {
        if (rest.ends_with(ext)) {
            rest.remove_suffix(std::strlen(ext));
            break;
        }
    }
    const size_t marker = rest.rfind(kTempMarker);
    if (marker == std::string_view::npos || marker < 2) return false;
    const std::string_view numbers = rest.substr(marker + std::strlen(kTempMarker));
    const size_t dash = numbers.find('-');
    if (dash == std::string_view::npos || dash == 0 || dash + 1 == numbers.size()) return false;
    const auto digits = [](std::string_view v) {
        return !v.empty() && v.size() <= 18 &&
               std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
    };
    const std::string_view pid_text = numbers.substr(0, dash);
    if (!digits(pid_text) || !digits(numbers.substr(dash + 1))) return false;
    const long long value = std::stoll(std::string(pid_text));
    if (value <= 0 || value > std::numeric_limits<pid_t>::max()) return false;
    target = std::string(rest.substr(1, marker - 1));
    pid = static_cast<pid_t>(value);
    return true;
}

}  // namespace

std::vector<std::string> remove_stale_temporaries(
    const std::string& dir, const std::function<bool(const std::string&)>& ours) {
    std::vector<std::string> removed;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        std::string target;
        pid_t pid = 0;
        if (!parse_temporary(name, target, pid) || !ours(target)) continue;
        // Only regular files (never a symlink or a folder of that name).
        std::error_code type_ec;
        if (!fs::is_regular_file(it->symlink_status(type_ec)) || type_ec) continue;
        // Our own PID: an earlier process's that had the same PID (PIDs
        // repeat, in containers from run to run); nothing of this process
        // is being written yet. Another PID: only a dead one (EPERM means
        // the process exists under another user).
        if (pid != ::getpid() && (::kill(pid, 0) == 0 || errno != ESRCH)) continue;
        std::error_code remove_ec;
        if (fs::remove(it->path(), remove_ec)) removed.push_back(it->path().string());
    }
    return removed;
}

float srgb_decode(float encoded) {
    const float v = std::clamp(encoded, 0.0f, 1.0f);
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

}  // namespace caustica
