// The rays a task traced, counted for the statistics and, when
// benchmarking, recorded for replay.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"

namespace caustica {

// A ray as the gathering pass traced it, for replaying through the bare ray
// engine in `caustica bench`.
struct RecordedRay {
    Vec3 o, d;
    float tmax;
    bool shadow;
    uint32_t origin_shape;  // Ray::origin_shape
    float time = 0.0f;      // Ray::time (motion blur)
};

// Per-task ray counters; `record` is null except when benchmarking.
struct RayCounters {
    uint64_t rays = 0;
    uint64_t shadow_rays = 0;
    std::vector<RecordedRay>* record = nullptr;
    void count(const Vec3& o, const Vec3& d, float tmax, bool shadow, uint32_t origin_shape, float time) {
        ++rays;
        shadow_rays += shadow;
        if (record) record->push_back({o, d, tmax, shadow, origin_shape, time});
    }
};

}  // namespace caustica
