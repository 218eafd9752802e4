// Photon records as the shooting pass stores them (docs/design.md, "Data
// flow"): one per caustic photon that reached a non-specular surface after at
// least one specular bounce. The photon map and the illumination maps build
// their own compact structures from this list.
#pragma once

#include <cstdint>
#include <vector>

#include "core/color.h"
#include "core/math.h"

namespace caustica {

struct Photon {
    Vec3 position;
    Vec3 wi;        // unit direction toward where the photon came from
    Vec3 normal;    // unit geometric normal on the side the photon arrived from
    Color power;    // flux Phi in W, already divided by the paths emitted
    uint32_t surface = 0;    // shape index
    uint32_t primitive = 0;  // triangle index for meshes, 0 otherwise
    Vec2 uv;                 // surface coordinates (core/shapes.h, SurfacePoint::uv)
    uint16_t bounces = 0;    // specular scattering events on the path before arrival (>= 1)
    uint16_t group = 0;      // light group of the light that emitted it (passes/light_groups.h); 0 without
};

// The power a cache takes from each photon: every photon's, or only that of
// the photons of one light group (passes/light_groups.h), the others' zero
// while they still count where a cache counts photons (the illumination
// maps' adaptive footprints), so that every group's map has the footprints
// of the whole.
struct PowerMask {
    bool masked = false;  // false: every photon's power
    uint16_t group = 0;   // masked: only the photons of this group (Photon::group)
    Color power(const Photon& p) const { return !masked || p.group == group ? p.power : Color(0.0f); }
};

struct PhotonList {
    std::vector<Photon> photons;
    uint64_t paths_emitted = 0;  // photon paths traced, stored or not
    // Summed in double: a float sum of 10^6 small powers drifts by percents.
    Color total_power() const {
        double sum[3] = {0.0, 0.0, 0.0};
        for (const Photon& p : photons) {
            for (int c = 0; c < 3; ++c) sum[c] += p.power[c];
        }
        return Color(static_cast<float>(sum[0]), static_cast<float>(sum[1]),
                     static_cast<float>(sum[2]));
    }
};

}  // namespace caustica
