// Steps of a path that camera paths (passes/gathering_pass.cpp) and photon
// paths (passes/shooting_pass.cpp) share.
#pragma once

#include "core/bsdf.h"

namespace caustica {

// Beer-Lambert transmittance exp(-sigma_a t) of a segment of length t that
// ended on `material` coming from inside it (dot(d, ng) > 0 with ng the
// outward normal); 1 for every other segment.
inline Color segment_transmittance(const Material& material, const Vec3& d, const Vec3& ng,
                                   float t) {
    if (const auto* glass = std::get_if<DielectricBsdf>(&material)) {
        if (!glass->absorption.is_black() && glm::dot(d, ng) > 0.0f) {
            return exp(glass->absorption * -t);
        }
    }
    return Color(1.0f);
}

// A sampled reflection must leave on the side the path arrived from (wo), a
// transmission on the other; with shading normals a sample can violate this,
// and following it would leak light through the surface.
inline bool leaves_on_its_side(const Vec3& wo, const Vec3& wi, const Vec3& ng,
                               bool transmission) {
    const bool same_side = glm::dot(wi, ng) * glm::dot(wo, ng) > 0.0f;
    return same_side != transmission;
}

// Russian roulette: ends the path with probability 1 - max(weight) (weight
// the throughput, with any radiance scaling by eta^2 removed), else divides
// beta by the survival probability. Returns false when the path ends.
inline bool survive_roulette(const Color& weight, float u, Color* beta) {
    const float q = std::max(0.0f, 1.0f - weight.max_component());
    if (u < q) return false;
    *beta /= 1.0f - q;
    return true;
}

}  // namespace caustica
