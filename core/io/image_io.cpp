// Image files: OpenEXR's files through OpenEXR, PNG previews through
// libpng, and every other format through OpenImageIO in its module
// (core/io/image_module.h), loaded only when such a file is read.
//
// Atomic writes: every file is first written to ".NAME.tmp-<pid>-<n>.<ext>"
// in the target's folder, then renamed over the target (rename(2) replaces
// atomically within one file system). The libraries write through a stream
// of our own that checks every write(2) itself (an image library that
// did not report every short write once gave, on a full disk, truncated
// files that were renamed into place). Each temporary is fsync'ed before the
// rename, so that a file renamed over a good one is complete on disk. A Temp
// guard removes the temporary on every failure path, so a failed write
// leaves neither a partial target nor a stray temporary; a process killed
// mid-write leaves one, which remove_stale_temporaries() recognises by its
// target's name and its dead (or reused) PID.
#include "core/io/image_io.h"

#include <ImfChannelList.h>
#include <ImfChromaticities.h>
#include <ImfCompressionAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>
#include <png.h>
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
#include <thread>

#include "core/error.h"
#include "core/io/exr_header.h"
#include "core/io/file_read.h"
#include "core/io/image_module.h"
#include "core/io/rgbe.h"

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
// first failure (errno) is kept, and reported as errno once the library
// is done (clearer than the library's text).
class CheckedOutput {
  public:
    explicit CheckedOutput(int fd) : fd_(fd) {}
    size_t write(const void* buf, size_t size) {
        const size_t n = pwrite(buf, size, pos_);
        pos_ += n;
        return n;
    }
    size_t pwrite(const void* buf, size_t size, uint64_t offset) {
        std::lock_guard<std::mutex> lock(mutex_);
        const char* p = static_cast<const char*>(buf);
        size_t done = 0;
        while (done < size) {
            const ssize_t k = ::pwrite(fd_, p + done, size - done, off_t(offset + done));
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) {
                if (error_ == 0) error_ = k < 0 ? errno : EIO;
                break;
            }
            done += size_t(k);
        }
        end_ = std::max(end_, offset + done);
        return done;
    }
    uint64_t position() const { return pos_; }
    void seek(uint64_t pos) { pos_ = pos; }
    uint64_t size() const { return end_; }
    int error() const { return error_; }

  private:
    int fd_;
    std::mutex mutex_;
    uint64_t pos_ = 0, end_ = 0;
    int error_ = 0;
};

// OpenEXR's output stream over a CheckedOutput: a failed write throws (the
// library stops), and the errno is the CheckedOutput's.
class ExrStream final : public Imf::OStream {
  public:
    ExrStream(CheckedOutput& out, const char* name) : Imf::OStream(name), out_(out) {}
    void write(const char c[], int n) override {
        if (n > 0 && out_.write(c, size_t(n)) != size_t(n)) throw std::runtime_error("write failed");
    }
    uint64_t tellp() override { return out_.position(); }
    void seekp(uint64_t pos) override { out_.seek(pos); }

  private:
    CheckedOutput& out_;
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

std::unique_ptr<Temp> stage_text(const std::string& path, const std::string& text) {
    auto temp = std::make_unique<Temp>(path, "", "cannot write");
    CheckedOutput proxy(temp->fd);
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
std::vector<LayerChannels> group_rgb_channels(const ForeignImageSpec& spec,
                                              const std::string& part_name) {
    std::vector<LayerChannels> groups;
    for (int c = 0; c < spec.nchannels; ++c) {
        std::string layer;
        const int component = rgb_component(spec.channels[size_t(c)], layer);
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
        const std::string& ch = spec.channels[size_t(c)];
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
    if (!has_combined && part_name.empty() &&
        (spec.nchannels == 1 || (spec.nchannels == 2 && (spec.alpha_channel == 0 || spec.alpha_channel == 1)))) {
        const int grey = spec.nchannels == 2 && spec.alpha_channel == 0 ? 1 : 0;
        groups.push_back(LayerChannels{"", {grey, grey, grey}, true});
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

// OpenEXR's worker threads (it compresses and decompresses blocks of
// scanlines on them), one per hardware thread, set once.
void set_exr_threads() {
    static std::once_flag once;
    std::call_once(once, [] { Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency()))); });
}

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
    const char* what = "cannot write EXR";
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    // The primaries and white of the values: linear sRGB (Rec. 709, D65),
    // what the film holds in RGB and in spectral rendering alike.
    const auto& c = kRec709Chromaticities;
    Imf::addChromaticities(header, Imf::Chromaticities(Imath::V2f(c[0], c[1]), Imath::V2f(c[2], c[3]),
                                                       Imath::V2f(c[4], c[5]), Imath::V2f(c[6], c[7])));
    // The caller's string attributes; a name the header has already
    // (compression, chromaticities, the windows) keeps the header's value.
    for (const auto& [name, value] : attributes) {
        if (!name.empty() && header.find(name) == header.end()) {
            header.insert(name, Imf::StringAttribute(value));
        }
    }
    // Every channel a slice of its layer's interleaved RGB in place: no
    // interleaved copy of the whole image.
    const size_t w = size_t(image.width);
    Imf::FrameBuffer frame;
    const auto add = [&](const std::string& name, const float* base, size_t stride) {
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
        frame.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(base)),
                                      stride * sizeof(float), stride * w * sizeof(float)));
    };
    for (const ImageLayer* layer : order) {
        if (layer->scalar && !layer->name.empty()) {
            add(scalar_channel_name(layer->name), layer->rgb.data(), 3);
            continue;
        }
        const std::string prefix = layer->name.empty() ? std::string() : layer->name + ".";
        for (int k = 0; k < 3; ++k) add(prefix + "RGB"[k], layer->rgb.data() + k, 3);
        if (layer->name.empty() && alpha) add("A", image.alpha.data(), 1);
    }
    auto temp = std::make_unique<Temp>(path, ".exr", what);
    CheckedOutput out(temp->fd);
    try {
        set_exr_threads();
        ExrStream stream(out, temp->path.c_str());
        Imf::OutputFile file(stream, header);
        file.setFrameBuffer(frame);
        file.writePixels(image.height);
    } catch (const std::exception& e) {
        if (out.error() != 0) temp->fail_errno(out.error(), "writing");
        fail(what, path, e.what());
    }
    if (out.error() != 0) temp->fail_errno(out.error(), "writing");
    temp->finish(&out, out.size());
    return temp;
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
void check_declared_size(const std::string& path, const std::vector<ForeignImageSpec>& specs) {
    double bytes = 0.0;
    for (const ForeignImageSpec& spec : specs) {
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
}

// A regular file opened for reading (a FIFO would block: it is refused,
// and opened without blocking), closed on destruction.
class InputFile {
  public:
    explicit InputFile(const std::string& path) : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK)) {
        if (fd_ < 0) fail("cannot read image", path, std::strerror(errno));
        struct stat st {};
        if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
            ::close(fd_);
            fail("cannot read image", path, "not a regular file");
        }
        size_ = uint64_t(st.st_size);
    }
    InputFile(const InputFile&) = delete;
    InputFile& operator=(const InputFile&) = delete;
    ~InputFile() { ::close(fd_); }
    uint64_t size() const { return size_; }
    // Up to `n` bytes at `offset` (fewer only at the end of the file or on
    // an error).
    size_t read(uint64_t offset, size_t n, char* out) const {
        size_t done = 0;
        while (done < n) {
            const ssize_t k = ::pread(fd_, out + done, n - done, off_t(offset + done));
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) break;
            done += size_t(k);
        }
        return done;
    }

  private:
    int fd_;
    uint64_t size_ = 0;
};

// Whether the file is an OpenEXR (its magic number).
bool has_exr_magic(const InputFile& file) {
    unsigned char magic[4] = {0, 0, 0, 0};
    return file.read(0, 4, reinterpret_cast<char*>(magic)) == 4 && magic[0] == 0x76 && magic[1] == 0x2f &&
           magic[2] == 0x31 && magic[3] == 0x01;
}

bool has_exr_extension(const std::string& path) { return lowercase_extension(path) == ".exr"; }

// The alpha channel as image libraries name it: A (or a, Alpha), of no layer.
int exr_alpha_channel(const std::vector<std::string>& channels) {
    for (size_t c = 0; c < channels.size(); ++c) {
        const std::string& n = channels[c];
        if (n == "A" || n == "a" || n == "Alpha" || n == "alpha") return int(c);
    }
    return -1;
}

// An OpenEXR file's parts as specs, and their pixels. `file` is the same
// file open, for the check of its headers (core/io/exr_header.h) before
// OpenEXR trusts what they declare.
class ExrReader {
  public:
    ExrReader(const std::string& path, const InputFile& file) : path_(path) {
        (void)check_exr_headers(path_, file.size(), [&](uint64_t offset, size_t n, char* out) {
            return file.read(offset, n, out);
        });
        set_exr_threads();  // its blocks decoded side by side
        try {
            file_ = std::make_unique<Imf::MultiPartInputFile>(path.c_str());
        } catch (const std::exception& e) {
            fail("cannot read image", path, e.what());
        }
        for (int i = 0; i < file_->parts(); ++i) {
            // A file cut short (a partial copy, a writer killed before it
            // closed the file) has an incomplete chunk offset table;
            // OpenEXR rebuilds what it can by scanning the chunks and
            // leaves the pixels of missing ones as they were: zeros, read
            // as black. Refused, even where every chunk is there after all
            // (the table alone zeroed): the file was not closed.
            if (!file_->partComplete(i)) {
                fail("cannot read image", path,
                     "part " + std::to_string(i) +
                         "'s chunk offset table is incomplete (a file cut short, or not closed by its writer)");
            }
            specs_.push_back(spec_of(file_->header(i)));
        }
    }
    const std::vector<ForeignImageSpec>& specs() const { return specs_; }
    const Imf::Header& header(int part) const { return file_->header(part); }

    // Every channel of part `part`, as floats, interleaved.
    std::vector<float> pixels(int part) const {
        const ForeignImageSpec& spec = specs_[size_t(part)];
        const size_t nch = size_t(spec.nchannels);
        std::vector<float> values(size_t(spec.width) * size_t(spec.height) * nch);
        try {
            Imf::InputPart in(*file_, part);
            const Imath::Box2i dw = in.header().dataWindow();
            Imf::FrameBuffer frame;
            for (size_t c = 0; c < nch; ++c) {
                frame.insert(spec.channels[c],
                             Imf::Slice::Make(Imf::FLOAT, values.data() + c, dw, nch * sizeof(float),
                                              nch * size_t(spec.width) * sizeof(float)));
            }
            in.setFrameBuffer(frame);
            in.readPixels(dw.min.y, dw.max.y);
        } catch (const std::exception& e) {
            fail("cannot read image", path_, e.what());
        }
        return values;
    }

  private:
    ForeignImageSpec spec_of(const Imf::Header& h) const {
        ForeignImageSpec s;
        const Imath::Box2i dw = h.dataWindow();
        const int64_t width = int64_t(dw.max.x) - dw.min.x + 1, height = int64_t(dw.max.y) - dw.min.y + 1;
        if (width <= 0 || height <= 0 || width > INT32_MAX || height > INT32_MAX) {
            throw InputError(path_, 0, "", "the image declares an empty or impossible data window");
        }
        s.width = int(width);
        s.height = int(height);
        s.deep = h.hasType() && Imf::isDeepData(h.type());
        s.floating = true;
        if (h.hasName()) s.name = h.name();
        // (Subsampled channels were refused by check_exr_headers.)
        for (auto it = h.channels().begin(); it != h.channels().end(); ++it) s.channels.push_back(it.name());
        s.nchannels = int(s.channels.size());
        s.alpha_channel = exr_alpha_channel(s.channels);
        return s;
    }

    std::string path_;
    std::unique_ptr<Imf::MultiPartInputFile> file_;
    std::vector<ForeignImageSpec> specs_;
};

// The file read as an OpenEXR, or null when it is not one (by its magic
// number): one regular file opened once for the probe and the header check.
std::unique_ptr<ExrReader> open_exr(const std::string& path) {
    const InputFile file(path);
    if (!has_exr_magic(file)) return nullptr;
    return std::make_unique<ExrReader>(path, file);
}

// OpenImageIO's names of OpenEXR's compressions (its "compression"
// attribute, which caustica's EXRs have always been read by).
std::string compression_name(Imf::Compression c) {
    switch (c) {
        case Imf::NO_COMPRESSION: return "none";
        case Imf::RLE_COMPRESSION: return "rle";
        case Imf::ZIPS_COMPRESSION: return "zips";
        case Imf::ZIP_COMPRESSION: return "zip";
        case Imf::PIZ_COMPRESSION: return "piz";
        case Imf::PXR24_COMPRESSION: return "pxr24";
        case Imf::B44_COMPRESSION: return "b44";
        case Imf::B44A_COMPRESSION: return "b44a";
        case Imf::DWAA_COMPRESSION: return "dwaa";
        case Imf::DWAB_COMPRESSION: return "dwab";
        default: return "";
    }
}

// An image format other than OpenEXR: through the image module; its
// failures name the file.
template <typename F>
auto through_module(const std::string& path, F f) {
    if (has_exr_extension(path)) fail("cannot read image", path, "not an OpenEXR file");
    try {
        return f(image_module());
    } catch (const InputError&) {
        throw;
    } catch (const std::runtime_error& e) {
        fail("cannot read image", path, e.what());
    }
}

// A Radiance HDR file, by its extension.
bool has_rgbe_extension(const std::string& path) {
    const std::string ext = lowercase_extension(path);
    return ext == ".hdr" || ext == ".pic" || ext == ".rgbe";
}

// A Radiance HDR file read here (core/io/rgbe.h); nullopt for another
// file, or a variant the image module reads.
std::optional<LayeredImage> read_rgbe_file(const std::string& path) {
    if (!has_rgbe_extension(path)) return std::nullopt;
    const std::string bytes = read_input_file(path, "image", input_memory_budget());
    std::optional<RgbeImage> hdr = decode_rgbe(
        path, std::span(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()), input_memory_budget());
    if (!hdr) return std::nullopt;
    LayeredImage image;
    image.width = hdr->width;
    image.height = hdr->height;
    image.layers.push_back(ImageLayer{"", std::move(hdr->rgb)});
    return image;
}

}  // namespace

LayeredImage read_image(const std::string& path) {
    if (std::optional<LayeredImage> hdr = read_rgbe_file(path)) return std::move(*hdr);
    const std::unique_ptr<ExrReader> exr = open_exr(path);
    std::vector<ForeignImageSpec> specs;
    if (exr) {
        specs = exr->specs();
    } else {
        specs = through_module(path, [&](const ImageModule& m) { return m.specs(path, false); });
    }
    if (specs.empty()) fail("cannot read image", path, "it holds no image");
    check_declared_size(path, specs);
    const auto read_pixels = [&](int subimage) {
        if (exr) return exr->pixels(subimage);
        return through_module(path, [&](const ImageModule& m) { return m.pixels(path, subimage, false); });
    };
    LayeredImage image;
    image.width = specs[0].width;
    image.height = specs[0].height;
    // Every subimage (EXR part) of the first one's size contributes its RGB
    // layers; a layer name seen in an earlier part wins. Sizes are those of
    // the data window.
    for (int subimage = 0; subimage < int(specs.size()); ++subimage) {
        const ForeignImageSpec& spec = specs[size_t(subimage)];
        if (spec.deep) fail("cannot read image", path, "deep images are not supported");
        if (spec.width != image.width || spec.height != image.height) continue;
        const std::string part_name = subimage == 0 ? std::string() : spec.name;
        std::vector<LayerChannels> groups = group_rgb_channels(spec, part_name);
        std::erase_if(groups, [&](const LayerChannels& g) { return image.find(g.name); });
        if (groups.empty()) continue;

        const size_t pixels = size_t(spec.width) * size_t(spec.height);
        const size_t nch = size_t(spec.nchannels);
        const std::vector<float> pixels_in = read_pixels(subimage);
        if (pixels_in.size() != pixels * nch) fail("cannot read image", path, "the pixels read do not fill the image");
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
                    if (spec.channels[size_t(c)] == "A") a = c;
                }
                if (a < 0 && spec.alpha_channel >= 0 && spec.alpha_channel < spec.nchannels &&
                    spec.channels[size_t(spec.alpha_channel)].find('.') == std::string::npos) {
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
    if (has_rgbe_extension(path)) return std::nullopt;  // Rec. 709, as the module reads a Radiance file
    try {
        const std::unique_ptr<ExrReader> exr = open_exr(path);
        if (!exr) return through_module(path, [&](const ImageModule& m) { return m.chromaticities(path); });
        if (exr->specs().empty() || !Imf::hasChromaticities(exr->header(0))) return std::nullopt;
        const Imf::Chromaticities& c = Imf::chromaticities(exr->header(0));
        return std::array<float, 8>{c.red.x, c.red.y, c.green.x, c.green.y, c.blue.x, c.blue.y, c.white.x, c.white.y};
    } catch (const std::runtime_error&) {
        return std::nullopt;
    }
}

std::string read_image_attribute(const std::string& path, const std::string& name) {
    if (has_rgbe_extension(path)) return "";  // a Radiance file's are not read (core/io/rgbe.h)
    const std::unique_ptr<ExrReader> exr = open_exr(path);
    if (!exr) return through_module(path, [&](const ImageModule& m) { return m.string_attribute(path, name); });
    if (exr->specs().empty()) return "";
    const Imf::Header& h = exr->header(0);
    if (name == "compression") return compression_name(h.compression());
    const auto* a = h.findTypedAttribute<Imf::StringAttribute>(name);
    return a ? a->value() : std::string();
}

namespace {

// Checks that `values` fill an 8-bit RGB PNG of width x height.
void check_png_size(const std::string& path, int width, int height, size_t values) {
    if (width <= 0 || height <= 0) fail("cannot write PNG", path, "empty image");
    if (values != size_t(width) * size_t(height) * 3) {
        fail("cannot write PNG", path,
             std::to_string(values) + " values for a " + std::to_string(width) + "x" +
                 std::to_string(height) + " RGB image");
    }
}

// libpng's writes go to the CheckedOutput; its errors (png_error) come back
// here by longjmp, so nothing with a destructor lives in png_encode's frame.
struct PngSink {
    CheckedOutput* out;
    char message[200];
};

void png_write_data(png_structp png, png_bytep data, png_size_t size) {
    auto* sink = static_cast<PngSink*>(png_get_io_ptr(png));
    if (sink->out->write(data, size) != size) png_error(png, "write failed");
}

void png_flush_data(png_structp) {}

void png_error_message(png_structp png, png_const_charp message) {
    auto* sink = static_cast<PngSink*>(png_get_error_ptr(png));
    std::snprintf(sink->message, sizeof sink->message, "%s", message ? message : "libpng error");
    png_longjmp(png, 1);
}

void png_warning_message(png_structp, png_const_charp) {}

// An 8-bit sRGB PNG of `rows` (height pointers to width * 3 bytes); false
// with sink->message on failure.
bool png_encode(PngSink* sink, int width, int height, png_bytep* rows) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, sink, png_error_message, png_warning_message);
    if (!png) {
        std::snprintf(sink->message, sizeof sink->message, "out of memory");
        return false;
    }
    png_infop info = png_create_info_struct(png);
    if (!info) {
        std::snprintf(sink->message, sizeof sink->message, "out of memory");
        png_destroy_write_struct(&png, nullptr);
        return false;
    }
    // setjmp alone as the condition of an if: where the C standard allows it.
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_set_write_fn(png, sink, png_write_data, png_flush_data);
    // zlib's fastest level: previews are written at the end of every render
    // (inside its time limit), and level 1 writes them several times faster
    // than the default 6 for files about a fifth larger.
    png_set_compression_level(png, 1);
    png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_ABSOLUTE);
    png_set_rows(png, info, rows);
    png_write_png(png, info, PNG_TRANSFORM_IDENTITY, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

// Stages the PNG of `pixels` (width * height * 3 bytes, rows top to bottom).
std::unique_ptr<Temp> stage_png(const std::string& path, int width, int height, const std::vector<uint8_t>& pixels) {
    const char* what = "cannot write PNG";
    auto temp = std::make_unique<Temp>(path, ".png", what);
    CheckedOutput out(temp->fd);
    std::vector<png_bytep> rows(static_cast<size_t>(height));
    for (size_t y = 0; y < rows.size(); ++y) {
        rows[y] = const_cast<png_bytep>(pixels.data() + y * size_t(width) * 3);
    }
    PngSink sink{&out, {0}};
    const bool ok = png_encode(&sink, width, height, rows.data());
    if (out.error() != 0) temp->fail_errno(out.error(), "writing");
    if (!ok) fail(what, path, sink.message);
    temp->finish(&out, out.size());
    return temp;
}

std::unique_ptr<Temp> stage_png_preview(const std::string& path, int width, int height,
                                        const std::vector<float>& rgb, float exposure) {
    check_png_size(path, width, height, rgb.size());
    std::vector<uint8_t> encoded(rgb.size());
    for (size_t i = 0; i < rgb.size(); i += 3) {
        uint8_t* dst = encoded.data() + i;
        const bool finite = std::isfinite(rgb[i]) && std::isfinite(rgb[i + 1]) && std::isfinite(rgb[i + 2]);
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
    return stage_png(path, width, height, encoded);
}

}  // namespace

void write_png_preview(const std::string& path, int width, int height,
                       const std::vector<float>& rgb, float exposure) {
    stage_png_preview(path, width, height, rgb, exposure)->commit();
}

void write_png_rgb8(const std::string& path, int width, int height,
                    const std::vector<uint8_t>& rgb) {
    check_png_size(path, width, height, rgb.size());
    stage_png(path, width, height, rgb)->commit();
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
