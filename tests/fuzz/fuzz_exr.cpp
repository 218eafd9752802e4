// libFuzzer target for the OpenEXR reader (core/io/image_io.h: read_image,
// read_image_attribute, read_chromaticities): the input is written to a
// file named .exr and read back. A read may return an image or throw
// std::runtime_error (InputError is one) naming the file; anything else (a
// crash, a sanitizer report, a hang, memory beyond the budget) is a finding.
// Every layer returned holds width * height RGB values.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "core/io/file_read.h"
#include "core/io/image_io.h"

namespace {

std::string g_path;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    // Well under the fuzzer's own memory limit (-rss_limit_mb, 2 GB by
    // default), and small enough that a tiny file declaring an image as
    // large as the budget decodes in well under a second.
    caustica::set_input_memory_budget(uint64_t(64) << 20);
    g_path = (std::filesystem::temp_directory_path() / ("caustica-fuzz-exr-" + std::to_string(::getpid()) + ".exr"))
                 .string();
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    {
        std::ofstream out(g_path, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
    }
    try {
        const caustica::LayeredImage image = caustica::read_image(g_path);
        const size_t values = size_t(image.width) * size_t(image.height) * 3;
        if (image.width <= 0 || image.height <= 0) std::abort();
        for (const caustica::ImageLayer& layer : image.layers) {
            if (layer.rgb.size() != values) std::abort();
        }
        if (!image.alpha.empty() && image.alpha.size() != values / 3) std::abort();
        (void)caustica::read_image_attribute(g_path, "caustica:seeds");
        (void)caustica::read_chromaticities(g_path);
    } catch (const std::runtime_error& e) {
        if (std::string(e.what()).find(g_path) == std::string::npos) std::abort();
    }
    return 0;
}
