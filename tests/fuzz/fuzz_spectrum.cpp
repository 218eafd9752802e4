// libFuzzer target: the CSV reader of measured spectra and the emitter
// spectrum made from what it accepts. Bad input must end in an InputError;
// a crash, a sanitizer report or a non-finite number in an accepted
// spectrum is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/io/spectrum_csv.h"
#include "core/log.h"
#include "core/spectral.h"

using namespace caustica;

namespace {

void require(bool ok) {
    if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    set_log_level(LogLevel::Warning);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    MeasuredSpectrum s;
    try {
        s = parse_spectrum_csv(text, "fuzz.csv");
    } catch (const InputError&) {
        return 0;
    }
    require(s.lambda.size() >= 2 && s.lambda.size() == s.value.size());
    for (size_t i = 0; i < s.lambda.size(); ++i) {
        require(std::isfinite(s.lambda[i]) && std::isfinite(s.value[i]) && s.value[i] >= 0.0);
        if (i > 0) require(s.lambda[i] > s.lambda[i - 1]);
    }
    for (double l = 300.0; l <= 900.0; l += 7.0) require(std::isfinite(s(l)) && s(l) >= 0.0);
    const EmitterSpectrum e = emitter_spectrum([&](double l) { return s(l); });
    if (!e.empty()) {
        for (float v : e.per_nm) require(std::isfinite(v) && v >= 0.0f);
        require(e.xyz.is_finite() && e.rgb.is_finite());
    }
    return 0;
}
