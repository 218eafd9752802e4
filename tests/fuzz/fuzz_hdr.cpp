// libFuzzer target for the Radiance HDR decoder (core/io/rgbe.h:
// decode_rgbe), on the input's bytes. A decode may return an image, return
// nullopt (a variant left to the image module) or throw std::runtime_error
// (InputError is one) naming the file; anything else (a crash, a sanitizer
// report, a hang, memory beyond the budget) is a finding. An image holds
// width * height finite RGB values.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <stdexcept>

#include "core/io/rgbe.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        // 64 MiB of floats: a tiny file declaring more is refused at once.
        const auto image = caustica::decode_rgbe("fuzz.hdr", std::span(data, size), uint64_t(64) << 20);
        if (image) {
            if (image->width < 1 || image->height < 1 ||
                image->rgb.size() != size_t(image->width) * size_t(image->height) * 3) {
                std::abort();
            }
            for (const float v : image->rgb) {
                if (!std::isfinite(v) || v < 0.0f) std::abort();
            }
        }
    } catch (const std::runtime_error&) {
    }
    return 0;
}
