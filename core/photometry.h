// Photometric to radiometric conversion — the one place it happens.
//
// caustica transports linear Rec.709 RGB radiometric quantities. A photometric
// quantity X_v (lumens, candela, nits) with a colour c is converted to the
// RGB radiometric quantity whose luminance Y equals X_v / 683:
//
//     X_e = (X_v / 683) * c / Y(c),   Y(c) = 0.2126 c_r + 0.7152 c_g + 0.0722 c_b,
//
// i.e. 683 lm/W, the luminous efficacy that defines the candela at 540 THz
// (555 nm), applied to the luminance channel. A white (c = 1) source of 683 lm
// has a radiometric power of [1, 1, 1] W.
#pragma once

#include "core/color.h"

namespace caustica {

inline constexpr float kLumensPerWatt = 683.0f;

inline Color photometric_to_radiometric(float photometric, const Color& color) {
    const float y = color.luminance();
    return y > 0.0f ? color * (photometric / (kLumensPerWatt * y)) : Color(0.0f);
}

inline float radiometric_to_photometric(const Color& radiometric) {
    return radiometric.luminance() * kLumensPerWatt;
}

}  // namespace caustica
