// libFuzzer target: the IES LM-63 reader and the goniometric distribution
// built from what it accepts. Bad input must end in an InputError; a crash,
// a sanitizer report or a non-finite number in an accepted profile is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/io/ies.h"
#include "core/log.h"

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
    IesProfile p;
    try {
        p = parse_ies(text, "fuzz.ies");
    } catch (const InputError&) {
        return 0;
    }
    require(!p.vertical_deg.empty() && !p.horizontal_deg.empty());
    require(p.candela.size() == p.vertical_deg.size() * p.horizontal_deg.size());
    for (float c : p.candela) require(std::isfinite(c) && c >= 0.0f);
    require(std::isfinite(p.total_lumens()) && p.total_lumens() >= 0.0);
    for (float g = 0.0f; g <= 180.0f; g += 22.5f) {
        for (float c = -90.0f; c <= 450.0f; c += 45.0f) require(std::isfinite(p.intensity(g, c)));
    }
    // A coarse table keeps each run fast; the construction is the same.
    if (p.candela.size() > 4096) return 0;
    const GoniometricDistribution d(p, 16, 32);
    require(std::isfinite(d.integral()) && std::isfinite(d.max_intensity()));
    if (d.integral() > 0.0) {
        for (int i = 0; i < 16; ++i) {
            float pdf = 0.0f;
            const Vec3 w = d.sample(Vec2((i + 0.5f) / 16.0f, (i * 7 % 16 + 0.5f) / 16.0f), &pdf);
            require(std::isfinite(w.x) && std::isfinite(w.y) && std::isfinite(w.z));
            require(std::isfinite(pdf) && pdf >= 0.0f);
            require(std::isfinite(d.intensity(w)));
        }
    }
    return 0;
}
