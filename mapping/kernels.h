// Density estimation kernels on the disc of radius r, each normalised so that
// its integral over the disc is 1 (Silverman 1986, "Density Estimation for
// Statistics and Data Analysis", table 3.1, in two dimensions; the cone
// filter of Jensen 2001, "Realistic Image Synthesis Using Photon Mapping",
// eq. 7.8 with k = 1).
#pragma once

#include <string>
#include <vector>

#include "core/math.h"

namespace caustica {

enum class KernelType { Uniform, Cone, Epanechnikov, Biweight };

// Weight of a photon at distance d from the query, for search radius r.
inline float kernel_weight(KernelType k, float d, float r) {
    const float t = d / r;
    if (t >= 1.0f) return 0.0f;
    const float inv_area = 1.0f / (kPi * r * r);
    switch (k) {
        case KernelType::Uniform: return inv_area;
        case KernelType::Cone: return 3.0f * inv_area * (1.0f - t);
        case KernelType::Epanechnikov: return 2.0f * inv_area * (1.0f - t * t);
        case KernelType::Biweight: return 3.0f * inv_area * sqr(1.0f - t * t);
    }
    return 0.0f;
}

bool parse_kernel(const std::string& name, KernelType* out);
const char* kernel_name(KernelType k);
// Every kernel's name, for the `kernel` keys of the pass configuration.
std::vector<std::string> kernel_names();

}  // namespace caustica
