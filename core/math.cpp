#include "core/math.h"

#include <bit>

namespace caustica {

Vec3 offset_ray_origin(const Vec3& p, const Vec3& n) {
    constexpr float kOrigin = 1.0f / 32.0f;
    constexpr float kFloatScale = 1.0f / 65536.0f;
    constexpr float kIntScale = 256.0f;
    Vec3 result;
    for (int i = 0; i < 3; ++i) {
        const int of_i = static_cast<int>(kIntScale * n[i]);
        const int32_t bits = std::bit_cast<int32_t>(p[i]);
        const float p_i = std::bit_cast<float>(bits + (p[i] < 0 ? -of_i : of_i));
        result[i] = std::abs(p[i]) < kOrigin ? p[i] + kFloatScale * n[i] : p_i;
    }
    return result;
}

}  // namespace caustica
