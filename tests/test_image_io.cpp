// Tests of core/io/image_io: multi-layer EXR round trip, header attributes, the
// 8-bit sRGB preview, and atomic writes; other tools' multi-part EXRs; and
// the image module (OpenImageIO), loaded only for other formats.
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <gtest/gtest.h>
#include <half.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/io/image_io.h"
#include "core/io/image_module.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class ImageIoTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("caustica_image_io_" + std::to_string(::getpid()) + "_" + info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string path(const std::string& name) const { return (dir_ / name).string(); }

    std::vector<std::string> files() const {
        std::vector<std::string> names;
        for (const auto& entry : fs::directory_iterator(dir_)) {
            names.push_back(entry.path().filename().string());
        }
        std::sort(names.begin(), names.end());
        return names;
    }

    fs::path dir_;
};

using testing::read_text;

// Writes a minimal uncompressed scanline OpenEXR by hand (OpenEXR file
// layout, version 2): channels A, B, G, R, Z as 32-bit float, the way another
// renderer's output looks, without going through image_io itself.
void write_foreign_rgba_exr(const std::string& path, int width, int height,
                            const std::vector<float>& rgb) {
    std::string out;
    const auto put_bytes = [&](const void* p, size_t n) {
        out.append(static_cast<const char*>(p), n);
    };
    const auto put_i32 = [&](int32_t v) { put_bytes(&v, 4); };  // little-endian host
    const auto put_f32 = [&](float v) { put_bytes(&v, 4); };
    const auto put_str = [&](const std::string& v) { out.append(v).push_back('\0'); };
    const auto attribute = [&](const std::string& name, const std::string& type,
                               const std::string& value) {
        put_str(name);
        put_str(type);
        put_i32(int32_t(value.size()));
        out += value;
    };
    const auto bytes_of = [](std::initializer_list<int32_t> ints) {
        return std::string(reinterpret_cast<const char*>(ints.begin()), ints.size() * 4);
    };
    const std::vector<std::string> channels = {"A", "B", "G", "R", "Z"};  // sorted
    std::string chlist;
    for (const std::string& c : channels) {
        chlist += c;
        chlist.push_back('\0');
        chlist += bytes_of({2, 0, 1, 1});  // FLOAT; pLinear + reserved; x, y sampling
    }
    chlist.push_back('\0');

    put_i32(20000630);  // magic
    put_i32(2);         // version 2, single-part scanline
    attribute("channels", "chlist", chlist);
    attribute("compression", "compression", std::string(1, '\0'));
    attribute("dataWindow", "box2i", bytes_of({0, 0, width - 1, height - 1}));
    attribute("displayWindow", "box2i", bytes_of({0, 0, width - 1, height - 1}));
    attribute("lineOrder", "lineOrder", std::string(1, '\0'));
    const float one = 1.0f, zero = 0.0f;
    attribute("pixelAspectRatio", "float", std::string(reinterpret_cast<const char*>(&one), 4));
    std::string center(reinterpret_cast<const char*>(&zero), 4);
    attribute("screenWindowCenter", "v2f", center + center);
    attribute("screenWindowWidth", "float", std::string(reinterpret_cast<const char*>(&one), 4));
    out.push_back('\0');  // end of header

    const size_t line_bytes = size_t(width) * channels.size() * 4;
    const uint64_t first_block = out.size() + size_t(height) * 8;
    for (int y = 0; y < height; ++y) {
        const uint64_t offset = first_block + uint64_t(y) * (8 + line_bytes);
        put_bytes(&offset, 8);
    }
    for (int y = 0; y < height; ++y) {
        put_i32(y);
        put_i32(int32_t(line_bytes));
        for (int c : {-1, 2, 1, 0, -2}) {  // A, B, G, R, Z
            for (int x = 0; x < width; ++x) {
                const size_t p = size_t(y) * size_t(width) + size_t(x);
                put_f32(c >= 0 ? rgb[p * 3 + size_t(c)] : (c == -1 ? 0.5f : 7.0f));
            }
        }
    }
    std::ofstream(path, std::ios::binary) << out;
}

// Values that a lossy or half-float path would not keep bit for bit.
LayeredImage make_layered_image(int width, int height) {
    LayeredImage image;
    image.width = width;
    image.height = height;
    for (const std::string name : {"", "caustic", "direct.diffuse"}) {
        ImageLayer layer{name, {}};
        for (int i = 0; i < width * height * 3; ++i) {
            const float salt = float(name.size()) * 0.1234567f;
            layer.rgb.push_back(std::ldexp(1.0f + 1e-7f * float(i), (i % 40) - 20) + salt);
        }
        image.layers.push_back(layer);
    }
    image.layers[1].rgb[5] = -3.25e-30f;  // a negative and a tiny value survive too
    image.layers[2].rgb[0] = 6.5e30f;
    return image;
}

TEST_F(ImageIoTest, ExrRoundTripIsExact) {
    const LayeredImage image = make_layered_image(7, 5);
    write_exr(path("out.exr"), image);
    const LayeredImage back = read_image(path("out.exr"));
    EXPECT_EQ(back.width, 7);
    EXPECT_EQ(back.height, 5);
    ASSERT_EQ(back.layers.size(), image.layers.size());
    EXPECT_EQ(back.layers[0].name, "");  // the combined layer comes first
    for (const ImageLayer& layer : image.layers) {
        const ImageLayer* read = back.find(layer.name);
        ASSERT_NE(read, nullptr) << "layer '" << layer.name << "'";
        ASSERT_EQ(read->rgb.size(), layer.rgb.size());
        for (size_t i = 0; i < layer.rgb.size(); ++i) {
            ASSERT_EQ(read->rgb[i], layer.rgb[i]) << "layer '" << layer.name << "' value " << i;
        }
    }
}

TEST_F(ImageIoTest, ExrWithoutCombinedLayerKeepsNamedLayers) {
    LayeredImage image = make_layered_image(3, 2);
    image.layers.erase(image.layers.begin());
    write_exr(path("named.exr"), image);
    const LayeredImage back = read_image(path("named.exr"));
    EXPECT_EQ(back.find(""), nullptr);
    ASSERT_NE(back.find("caustic"), nullptr);
    ASSERT_NE(back.find("direct.diffuse"), nullptr);
    EXPECT_EQ(back.find("direct.diffuse")->rgb, image.layers[1].rgb);
}

TEST_F(ImageIoTest, ExrAttributesRoundTrip) {
    const std::string config = "[shooting]\nphotons = 1000000\nname = \"caustic \\\"test\\\"\"\n" +
                               std::string(20000, 'x');
    write_exr(path("attr.exr"), make_layered_image(2, 2),
              {{"caustica:config", config}, {"caustica:version", "0.1.0"}});
    EXPECT_EQ(read_image_attribute(path("attr.exr"), "caustica:config"), config);
    EXPECT_EQ(read_image_attribute(path("attr.exr"), "caustica:version"), "0.1.0");
    EXPECT_EQ(read_image_attribute(path("attr.exr"), "caustica:absent"), "");
    EXPECT_EQ(read_image_attribute(path("attr.exr"), "compression"), "zip");
    // The values' primaries: linear sRGB, in every EXR (RGB and spectral
    // rendering alike).
    const auto c = read_chromaticities(path("attr.exr"));
    ASSERT_TRUE(c.has_value());
    for (size_t i = 0; i < 8; ++i) EXPECT_FLOAT_EQ((*c)[i], kRec709Chromaticities[i]) << i;
}

TEST_F(ImageIoTest, ReadsRgbaExrWrittenByAnotherTool) {
    // A single-part EXR as pbrt writes it: R, G, B, A (plus a lone Z here),
    // with no layer prefix: the combined layer, its alpha, and Z as the
    // scalar layer "depth".
    const int width = 3, height = 2;
    std::vector<float> rgb(width * height * 3);
    for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = 0.25f * float(i) - 1.0f;
    write_foreign_rgba_exr(path("pbrt.exr"), width, height, rgb);

    const LayeredImage back = read_image(path("pbrt.exr"));
    EXPECT_EQ(back.width, width);
    EXPECT_EQ(back.height, height);
    ASSERT_EQ(back.layers.size(), 2u);
    EXPECT_EQ(back.layers[0].name, "");
    EXPECT_EQ(back.layers[0].rgb, rgb);
    EXPECT_EQ(back.alpha, std::vector<float>(width * height, 0.5f));
    EXPECT_EQ(back.layers[1].name, "depth");
    EXPECT_TRUE(back.layers[1].scalar);
    EXPECT_EQ(back.layers[1].rgb, std::vector<float>(width * height * 3, 7.0f));
}

TEST_F(ImageIoTest, PngPreviewUsesExactSrgbCurve) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    // 4 x 2 pixels; expected bytes computed from the piecewise sRGB OETF:
    // 0.5 -> 187.516, 0.18 -> 117.646, 0.002 -> 6.589 (linear segment; a pure
    // 2.2 gamma would give 15), 0.0031308 -> 10.315, 0.25 -> 136.960.
    const std::vector<float> rgb = {
        0.5f,   0.18f,      0.002f,  // (0, 0)
        0.0f,   1.0f,       3.0f,    // (1, 0): clamped to [0, 1]
        -1.0f,  0.0031308f, 0.25f,   // (2, 0): negative clamps to 0
        nan,    0.5f,       0.5f,    // (3, 0): NaN -> magenta
        0.5f,   inf,        0.5f,    // (0, 1): inf -> magenta
        -inf,   0.0f,       0.0f,    // (1, 1): -inf -> magenta
        0.125f, 0.09f,      0.001f,  // (2, 1): times exposure 2 below
        1.0f,   1.0f,       1.0f,    // (3, 1)
    };
    write_png_preview(path("preview.png"), 4, 2, rgb, 2.0f);
    write_png_preview(path("unit.png"), 4, 2, rgb);
    const auto bytes = [](const LayeredImage& image) {
        std::vector<int> out;
        for (float v : image.layers.at(0).rgb) out.push_back(int(std::lround(v * 255.0f)));
        return out;
    };
    const std::vector<int> unit = bytes(read_image(path("unit.png")));
    const std::vector<int> expected_unit = {
        188, 118, 7,   0,   255, 255, 0,  10, 137, 255, 0,   255,
        255, 0,   255, 255, 0,   255, 99, 85, 3,   255, 255, 255,
    };
    // 0.125 -> 99.086, 0.09 -> 84.617, 0.001 -> 3.295
    EXPECT_EQ(unit, expected_unit);

    const std::vector<int> doubled = bytes(read_image(path("preview.png")));
    // exposure 2: 0.125 -> 0.25 -> 137, 0.09 -> 0.18 -> 118, 0.001 -> 0.002 -> 7,
    // 0.5 -> 1 -> 255, 0.18 -> 0.36 -> 161.734, 0.002 -> 0.004 -> 12.931
    EXPECT_EQ(doubled[0], 255);
    EXPECT_EQ(doubled[1], 162);
    EXPECT_EQ(doubled[2], 13);
    EXPECT_EQ(doubled[9], 255);  // NaN stays magenta whatever the exposure
    EXPECT_EQ(doubled[10], 0);
    EXPECT_EQ(doubled[11], 255);
    EXPECT_EQ(doubled[18], 137);
    EXPECT_EQ(doubled[19], 118);
    EXPECT_EQ(doubled[20], 7);
}

TEST_F(ImageIoTest, PngPreviewRejectsWrongSize) {
    EXPECT_THROW(write_png_preview(path("bad.png"), 2, 2, std::vector<float>(11)),
                 std::runtime_error);
    EXPECT_TRUE(files().empty());
}

TEST_F(ImageIoTest, WriteIntoMissingDirectoryThrowsAndLeavesNothing) {
    const std::string target = path("missing/out.exr");
    try {
        write_exr(target, make_layered_image(2, 2));
        FAIL() << "write_exr into a missing directory did not throw";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(target), std::string::npos) << e.what();
    }
    EXPECT_THROW(write_png_preview(path("missing/out.png"), 1, 1, {0, 0, 0}), std::runtime_error);
    EXPECT_THROW(write_text_file_atomic(path("missing/out.txt"), "x"), std::runtime_error);
    EXPECT_TRUE(files().empty());
}

TEST_F(ImageIoTest, WriteReplacesExistingFilesAndLeavesNoTemporaries) {
    write_text_file_atomic(path("out.exr"), "not an image");
    write_text_file_atomic(path("out.png"), "not an image");
    write_text_file_atomic(path("notes.txt"), "first version, longer than the second");

    LayeredImage image = make_layered_image(3, 3);
    write_exr(path("out.exr"), image);
    write_png_preview(path("out.png"), 1, 1, {1.0f, 0.0f, 0.0f});
    write_text_file_atomic(path("notes.txt"), "second");

    EXPECT_EQ(read_image(path("out.exr")).find("caustic")->rgb, image.layers[1].rgb);
    EXPECT_EQ(read_image(path("out.png")).layers.at(0).rgb, (std::vector<float>{1, 0, 0}));
    EXPECT_EQ(read_text(path("notes.txt")), "second");
    EXPECT_EQ(files(), (std::vector<std::string>{"notes.txt", "out.exr", "out.png"}));
}

TEST_F(ImageIoTest, ExrWriteFailureKeepsTarget) {
    write_text_file_atomic(path("keep.exr"), "old");
    LayeredImage image = make_layered_image(2, 2);
    image.layers[1].rgb.pop_back();  // wrong size
    EXPECT_THROW(write_exr(path("keep.exr"), image), std::runtime_error);
    EXPECT_EQ(read_text(path("keep.exr")), "old");
    EXPECT_EQ(files(), std::vector<std::string>{"keep.exr"});
}

TEST_F(ImageIoTest, ReadMissingFileThrowsNamingPath) {
    const std::string missing = path("nothing.exr");
    try {
        read_image(missing);
        FAIL() << "read_image of a missing file did not throw";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    }
    EXPECT_THROW(read_image_attribute(missing, "x"), std::runtime_error);
}

// A multi-part EXR as compositing tools write it: part 0 the beauty (R and G
// as half floats, B as float, A), part 1 a layer stored as plain R, G, B
// under the part's name, part 2 a depth Z, part 3 of another size (left
// out); every part's data window offset from the origin.
void write_multipart_exr(const std::string& path, int width, int height) {
    const Imath::Box2i window(Imath::V2i(2, 3), Imath::V2i(2 + width - 1, 3 + height - 1));
    const Imath::Box2i other(Imath::V2i(0, 0), Imath::V2i(width, height));
    std::vector<Imf::Header> headers;
    const auto part = [&](const char* name, const Imath::Box2i& dw,
                          std::vector<std::pair<const char*, Imf::PixelType>> channels) {
        Imf::Header h(window, dw);  // one display window for every part
        h.setName(name);
        h.setType(Imf::SCANLINEIMAGE);
        h.compression() = Imf::PIZ_COMPRESSION;
        for (const auto& [c, type] : channels) h.channels().insert(c, Imf::Channel(type));
        headers.push_back(h);
    };
    part("beauty", window, {{"R", Imf::HALF}, {"G", Imf::HALF}, {"B", Imf::FLOAT}, {"A", Imf::FLOAT}});
    part("caustic", window, {{"R", Imf::FLOAT}, {"G", Imf::FLOAT}, {"B", Imf::FLOAT}});
    part("depthpass", window, {{"Z", Imf::FLOAT}});
    part("thumbnail", other, {{"R", Imf::FLOAT}, {"G", Imf::FLOAT}, {"B", Imf::FLOAT}});
    Imf::MultiPartOutputFile file(path.c_str(), headers.data(), int(headers.size()));
    // Values exact in half floats: v(p, k) = (p * 3 + k) / 4 + part.
    const auto value = [](size_t p, int k, int part_index) { return float(p * 3 + size_t(k)) * 0.25f + float(part_index); };
    for (int i = 0; i < 4; ++i) {
        Imf::OutputPart out(file, i);
        const Imath::Box2i dw = headers[size_t(i)].dataWindow();
        const size_t w = size_t(dw.max.x - dw.min.x + 1), h = size_t(dw.max.y - dw.min.y + 1);
        std::vector<std::vector<float>> planes;
        std::vector<std::vector<half>> halves;
        Imf::FrameBuffer frame;
        for (auto it = headers[size_t(i)].channels().begin(); it != headers[size_t(i)].channels().end(); ++it) {
            const std::string name = it.name();
            const int k = name == "R" ? 0 : name == "G" ? 1 : name == "B" ? 2 : -1;
            std::vector<float> plane(w * h);
            for (size_t p = 0; p < w * h; ++p) plane[p] = name == "A" ? 0.5f : name == "Z" ? 7.0f + float(p) : value(p, k, i);
            if (it.channel().type == Imf::HALF) {
                halves.emplace_back(plane.begin(), plane.end());
                frame.insert(name, Imf::Slice::Make(Imf::HALF, halves.back().data(), dw, sizeof(half), w * sizeof(half)));
            } else {
                planes.push_back(std::move(plane));
                frame.insert(name, Imf::Slice::Make(Imf::FLOAT, planes.back().data(), dw, sizeof(float), w * sizeof(float)));
            }
        }
        // (Moving an inner vector as the outer one grows keeps its buffer.)
        out.setFrameBuffer(frame);
        out.writePixels(int(h));
    }
}

TEST_F(ImageIoTest, ReadsMultiPartExrOfAnotherTool) {
    const int width = 4, height = 3;
    write_multipart_exr(path("parts.exr"), width, height);
    const LayeredImage back = read_image(path("parts.exr"));
    EXPECT_EQ(back.width, width);
    EXPECT_EQ(back.height, height);
    std::vector<std::string> names;
    for (const ImageLayer& l : back.layers) names.push_back(l.name);
    EXPECT_EQ(names, (std::vector<std::string>{"", "caustic", "depth"}));
    const size_t n = size_t(width) * size_t(height);
    for (size_t p = 0; p < n; ++p) {
        for (int k = 0; k < 3; ++k) {
            ASSERT_EQ(back.find("")->rgb[p * 3 + size_t(k)], float(p * 3 + size_t(k)) * 0.25f) << p << " " << k;
            ASSERT_EQ(back.find("caustic")->rgb[p * 3 + size_t(k)], float(p * 3 + size_t(k)) * 0.25f + 1.0f);
            ASSERT_EQ(back.find("depth")->rgb[p * 3 + size_t(k)], 7.0f + float(p));
        }
    }
    EXPECT_TRUE(back.find("depth")->scalar);
    EXPECT_EQ(back.alpha, std::vector<float>(n, 0.5f));
    // No string attribute, and no chromaticities, in such a file.
    EXPECT_EQ(read_image_attribute(path("parts.exr"), "caustica:seeds"), "");
    EXPECT_EQ(read_image_attribute(path("parts.exr"), "compression"), "piz");
    EXPECT_FALSE(read_chromaticities(path("parts.exr")).has_value());
}

TEST_F(ImageIoTest, RefusesBrokenExrNamingThePath) {
    write_exr(path("whole.exr"), make_layered_image(40, 40));
    std::ifstream in(path("whole.exr"), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // Cut short (after the magic number), and text named .exr.
    for (const size_t keep : {size_t(4), size_t(40), bytes.size() / 2, bytes.size() - 1}) {
        std::ofstream(path("cut.exr"), std::ios::binary) << bytes.substr(0, keep);
        try {
            (void)read_image(path("cut.exr"));
            ADD_FAILURE() << "a file cut to " << keep << " bytes was read";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(path("cut.exr")), std::string::npos) << e.what();
        }
    }
    std::ofstream(path("text.exr")) << "not an image\n";
    try {
        (void)read_image(path("text.exr"));
        ADD_FAILURE() << "text was read as an EXR";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("not an OpenEXR file"), std::string::npos) << e.what();
    }
}

// What an EXR's header declares is checked before OpenEXR reads it
// (core/io/exr_header.h): each case patches one field of a valid file.
TEST_F(ImageIoTest, RefusesHeadersThatDeclareMoreThanTheFileHolds) {
    write_exr(path("ok.exr"), make_layered_image(4, 4), {{"caustica:version", "0.1.0"}});
    std::ifstream in(path("ok.exr"), std::ios::binary);
    const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto patched = [&](const std::string& after, size_t skip, const std::string& bytes) {
        std::string b = good;
        const size_t at = b.find(after);
        EXPECT_NE(at, std::string::npos) << after;
        b.replace(at + after.size() + skip, bytes.size(), bytes);
        return b;
    };
    const auto le32 = [](uint32_t v) {
        return std::string{char(v & 0xff), char((v >> 8) & 0xff), char((v >> 16) & 0xff), char(v >> 24)};
    };
    struct Case {
        std::string bytes, message;
    };
    const std::string window = std::string("dataWindow") + '\0' + "box2i" + '\0';
    const std::vector<Case> cases = {
        // A string attribute of 2 GB in a file of a few KB.
        {patched(std::string("caustica:version") + '\0' + "string" + '\0', 0, le32(0x7fffff00u)),
         "the attribute caustica:version declares 2147483392 bytes, more than the"},
        // 2^30 scanlines: as many chunk offsets as the file has no room for.
        {patched(window, 4 + 12, le32(1u << 30)), "chunks, more than a file of"},
        // 2^30 columns: pixels beyond the input memory budget.
        {patched(window, 4 + 8, le32(1u << 30)), "more than an input may take"},
        // An empty data window (xmax < xmin = 0).
        {patched(window, 4 + 8, le32(0xfffffff0u)), "the data window is empty"},
        // The chunk offset table zeroed, every chunk there (a writer
        // killed before it closed the file): the table of this file's one
        // chunk is the 8 bytes before it, holding its offset.
        {[&] {
             std::string b = good;
             for (size_t p = 8; p + 16 <= b.size(); ++p) {
                 uint64_t v = 0;
                 for (int k = 7; k >= 0; --k) v = v << 8 | uint8_t(b[p + size_t(k)]);
                 if (v == p + 8) {
                     b.replace(p, 8, std::string(8, '\0'));
                     break;
                 }
             }
             EXPECT_NE(b, good);
             return b;
         }(),
         "chunk offset table is incomplete"},
        // No magic number.
        {std::string("\x76\x2f\x31\x01", 4) + "\x02", "the file ends inside the version"},
    };
    // Attribute names longer than 31 characters in a file without the
    // long-names flag (0x400 of the version): read, as OpenEXR reads them.
    write_exr(path("long.exr"), make_layered_image(2, 2), {{"caustica:an_attribute_name_of_forty_chars", "x"}});
    {
        std::ifstream long_in(path("long.exr"), std::ios::binary);
        std::string b((std::istreambuf_iterator<char>(long_in)), std::istreambuf_iterator<char>());
        ASSERT_TRUE(b[5] & 0x04) << "OpenEXR sets the flag";
        b[5] = char(b[5] & ~0x04);
        std::ofstream(path("long.exr"), std::ios::binary | std::ios::trunc) << b;
        EXPECT_EQ(read_image_attribute(path("long.exr"), "caustica:an_attribute_name_of_forty_chars"), "x");
        EXPECT_EQ(read_image(path("long.exr")).layers.size(), 3u);
    }
    for (const Case& c : cases) {
        std::ofstream(path("bad.exr"), std::ios::binary | std::ios::trunc) << c.bytes;
        try {
            (void)read_image(path("bad.exr"));
            ADD_FAILURE() << "read: " << c.message;
        } catch (const std::runtime_error& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find(path("bad.exr")), std::string::npos) << m;
            EXPECT_NE(m.find(c.message), std::string::npos) << m;
        }
    }
}

// The image module (OpenImageIO, core/io/image_module.h) is loaded by a
// process that reads a PNG, and by none that only writes and reads EXRs
// and writes PNGs: what every render and comparison of renders does. The
// dynamic loader names every object it loads under LD_DEBUG=files.
TEST_F(ImageIoTest, OnlyOtherFormatsLoadTheImageModule) {
    write_exr(path("a.exr"), make_layered_image(4, 4));
    write_png_preview(path("a.png"), 1, 1, {0.5f, 0.25f, 1.0f});
    const auto loads_module = [](const std::string& args) {
        const testing::RunResult r = testing::run_command("LD_DEBUG=files " + std::string(CAUSTICA_BINARY) + " " + args);
        EXPECT_EQ(r.status, 0) << r.output;
        return r.output.find("libcaustica_oiio.so") != std::string::npos;
    };
    EXPECT_FALSE(loads_module("compare " + path("a.exr") + " " + path("a.exr")));
    EXPECT_FALSE(loads_module("--version"));
    EXPECT_TRUE(loads_module("compare " + path("a.png") + " " + path("a.png")));
    // Without the module beside it, a copy of the binary still reads EXRs,
    // and names the module it lacks for a PNG.
    fs::copy_file(CAUSTICA_BINARY, path("caustica"));
    EXPECT_EQ(testing::run_command(path("caustica") + " compare " + path("a.exr") + " " + path("a.exr")).status, 0);
    const testing::RunResult r = testing::run_command(path("caustica") + " compare " + path("a.png") + " " + path("a.png"));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("cannot load the image module libcaustica_oiio.so"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(path("a.png")), std::string::npos) << r.output;
    // A scene with a texture: the texture's file named too, nothing written.
    std::ofstream(path("scene.toml")) << "[camera]\nposition = [0, 4, 0]\nlook_at = [0, 0, 0]\nup = [0, 0, -1]\n"
                                         "fov_y = 20\nresolution = [8, 8]\n"
                                         "[materials.tex]\ntype = \"diffuse\"\nalbedo = { texture = \"a.png\" }\n"
                                         "[[shapes]]\ntype = \"quad\"\nmaterial = \"tex\"\n"
                                         "vertices = [[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]]\n"
                                         "[[lights]]\ntype = \"environment\"\nradiance = [1, 1, 1]\n";
    const testing::RunResult t =
        testing::run_command(path("caustica") + " render " + path("scene.toml") + " --out " + path("out"));
    EXPECT_NE(t.status, 0);
    EXPECT_NE(t.output.find("cannot load the image module"), std::string::npos) << t.output;
    EXPECT_NE(t.output.find("a.png"), std::string::npos) << t.output;
    EXPECT_FALSE(fs::exists(path("out/scene.exr")));
    // With the module, the same scene renders.
    EXPECT_EQ(testing::run_command(std::string(CAUSTICA_BINARY) + " render " + path("scene.toml") + " --out " + path("out") +
                                   " --set gather.spp=1")
                  .status,
              0);
}

}  // namespace
}  // namespace caustica

// ---- Radiance HDR (core/io/rgbe.h) ------------------------------------------

namespace caustica {
namespace {

// An RGBE file of w x h pixels, pixel (x, y) = (x, y, x + y, 128 + (x % 3))
// as bytes; each scanline run-length encoded (a run, then literals, in
// each plane) when `rle`, flat otherwise.
std::string rgbe_file(int w, int h, bool rle, const std::string& header = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n") {
    std::string out = header + "EXPOSURE=2.0\n\n-Y " + std::to_string(h) + " +X " + std::to_string(w) + "\n";
    const auto byte = [](int x, int y, int c) {
        const int v[4] = {x, y, x + y, 128 + x % 3};
        return static_cast<char>(v[c] & 0xff);
    };
    for (int y = 0; y < h; ++y) {
        if (!rle) {
            for (int x = 0; x < w; ++x) {
                for (int c = 0; c < 4; ++c) out += byte(x, y, c);
            }
            continue;
        }
        out += '\x02';
        out += '\x02';
        out += static_cast<char>(w >> 8);
        out += static_cast<char>(w & 0xff);
        for (int c = 0; c < 4; ++c) {
            // Plane c: its first pixel as a run of 1 when it differs from
            // the second, else the literal spans; the blue plane of row 0
            // as a run over x < 3 of its value there only where equal.
            int x = 0;
            while (x < w) {
                int run = 1;
                while (x + run < w && run < 127 && byte(x + run, y, c) == byte(x, y, c)) ++run;
                if (run >= 3) {
                    out += static_cast<char>(128 + run);
                    out += byte(x, y, c);
                    x += run;
                    continue;
                }
                int lit = 1;
                while (x + lit < w && lit < 128) ++lit;
                out += static_cast<char>(lit);
                for (int k = 0; k < lit; ++k) out += byte(x + k, y, c);
                x += lit;
            }
        }
    }
    return out;
}

float rgbe_value(int mantissa, int exponent) { return static_cast<float>(std::ldexp(double(mantissa), exponent - 136)); }

}  // namespace

// Flat and run-length encoded scanlines decode to mantissa x 2^(E - 136),
// without loading the image module, and exactly as the module reads them.
TEST_F(ImageIoTest, ReadsRadianceHdrWithoutTheModuleAsTheModuleDoes) {
    for (const bool rle : {false, true}) {
        const std::string file = path(rle ? "rle.hdr" : "flat.hdr");
        std::ofstream(file, std::ios::binary) << rgbe_file(40, 5, rle);
        const LayeredImage image = read_image(file);
        ASSERT_EQ(image.width, 40);
        ASSERT_EQ(image.height, 5);
        ASSERT_EQ(image.layers.size(), 1u);
        const std::vector<float>& rgb = image.layers[0].rgb;
        for (int y = 0; y < 5; ++y) {
            for (int x = 0; x < 40; ++x) {
                const int e = 128 + x % 3;
                const size_t i = (size_t(y) * 40 + x) * 3;
                EXPECT_EQ(rgb[i], rgbe_value(x, e)) << x << "," << y;
                EXPECT_EQ(rgb[i + 1], rgbe_value(y, e));
                EXPECT_EQ(rgb[i + 2], rgbe_value(x + y, e));
            }
        }
        const std::vector<float> module = image_module().pixels(file, 0, false);
        ASSERT_EQ(module.size(), rgb.size());
        for (size_t i = 0; i < rgb.size(); ++i) ASSERT_EQ(module[i], rgb[i]) << i;
    }
    // The shipped sky, as the module reads it.
    const std::string sky = std::string(CAUSTICA_SOURCE_DIR) + "/scenes/sunlit-glass/sky.hdr";
    const LayeredImage mine = read_image(sky);
    const std::vector<float> module = image_module().pixels(sky, 0, false);
    ASSERT_EQ(module.size(), mine.layers.at(0).rgb.size());
    EXPECT_TRUE(module == mine.layers[0].rgb);
    // Not loaded for one by the command line either.
    std::ofstream(path("a.hdr"), std::ios::binary) << rgbe_file(8, 2, true);
    const testing::RunResult r = testing::run_command("LD_DEBUG=files " + std::string(CAUSTICA_BINARY) + " compare " +
                                                      path("a.hdr") + " " + path("a.hdr"));
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(r.output.find("libcaustica_oiio.so"), std::string::npos) << r.output;
}

// Truncated, overflowing and ill-declared files are refused naming the
// file; other orientations and XYZE pixels are left to the module.
TEST_F(ImageIoTest, RefusesBrokenRadianceHdrNamingThePath) {
    const std::string good = rgbe_file(16, 4, true);
    struct Case {
        std::string name, bytes, expect;
    };
    std::string overflow = rgbe_file(16, 1, true);
    overflow[overflow.find("\x02\x02") + 4] = static_cast<char>(128 + 100);  // a run of 100 in a row of 16
    const std::vector<Case> cases = {
        {"truncated.hdr", good.substr(0, good.size() - 5), "its pixels end at row 3 of 4"},
        {"short.hdr", "#?RADIANCE\n\n-Y 4096 +X 4096\n\x02\x02\x10\x00", "cannot hold 4096 rows of 4096"},
        {"noend.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", "its header has no end"},
        {"format.hdr", "#?RADIANCE\nFORMAT=16-bit\n\n-Y 1 +X 1\n\x80\x80\x80\x80", "unknown FORMAT"},
        {"resolution.hdr", "#?RADIANCE\n\n-Y 1 +X\n", "its resolution line is not"},
        {"zero.hdr", "#?RADIANCE\n\n-Y 0 +X 4\n", "it declares an image of 4 x 0 pixels"},
        {"huge.hdr", "#?RADIANCE\n\n-Y 16000000 +X 16000000\n", "the image's declared size (16000000 x 16000000) needs"},
        {"overflow.hdr", overflow, "overflows it"},
        {"width.hdr", rgbe_file(16, 1, true).replace(rgbe_file(16, 1, true).find("\x02\x02") + 3, 1, "\x11"),
         "row 0 declares 17 pixels, the image 16"},
        {"magic.hdr", "P6\n1 1\n255\n", "it does not begin with"},
    };
    for (const Case& c : cases) {
        std::ofstream(path(c.name), std::ios::binary) << c.bytes;
        try {
            (void)read_image(path(c.name));
            ADD_FAILURE() << c.name << " was read";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(path(c.name)), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << c.name << ": " << e.what();
        }
    }
    // Rows from the bottom: left to the module, which reads them.
    std::string up = rgbe_file(16, 4, false);
    up.replace(up.find("-Y 4"), 4, "+Y 4");
    std::ofstream(path("up.hdr"), std::ios::binary) << up;
    const LayeredImage a = read_image(path("up.hdr"));
    EXPECT_EQ(a.width, 16);
    EXPECT_EQ(a.height, 4);
}

}  // namespace caustica
