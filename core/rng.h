// Random numbers: a PCG32 generator and integer hashes used to seed streams
// from global indices (pixel, sample, photon), never from a thread.
#pragma once

#include <cstdint>

#include "core/math.h"

namespace caustica {

// 64-bit mixing hash (MurmurHash3 finaliser).
inline uint64_t mix_bits(uint64_t v) {
    v ^= v >> 33;
    v *= 0xff51afd7ed558ccdULL;
    v ^= v >> 33;
    v *= 0xc4ceb9fe1a85ec53ULL;
    v ^= v >> 33;
    return v;
}

inline uint64_t hash_combine(uint64_t seed, uint64_t v) {
    return mix_bits(seed ^ (v + 0x9e3779b97f4a7c15ULL + (seed << 6) + (seed >> 2)));
}

template <typename... Args>
uint64_t hash_values(uint64_t first, Args... rest) {
    uint64_t h = mix_bits(first);
    ((h = hash_combine(h, static_cast<uint64_t>(rest))), ...);
    return h;
}

// Uniform float in [0, 1) from the top 24 bits of a 32-bit word.
inline float u32_to_unit_float(uint32_t x) {
    return std::min(static_cast<float>(x >> 8) * 0x1p-24f, kOneMinusEpsilon);
}

// PCG32 (O'Neill 2014), the XSH-RR variant.
class Rng {
public:
    explicit Rng(uint64_t seed = 0, uint64_t stream = 0x853c49e6748fea9bULL) {
        state_ = 0;
        inc_ = (stream << 1u) | 1u;
        next_u32();
        state_ += seed;
        next_u32();
    }
    uint32_t next_u32() {
        const uint64_t old = state_;
        state_ = old * 6364136223846793005ULL + inc_;
        const uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = static_cast<uint32_t>(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
    }
    float uniform() { return u32_to_unit_float(next_u32()); }
    Vec2 uniform2() {
        const float a = uniform();
        return {a, uniform()};
    }

private:
    uint64_t state_;
    uint64_t inc_;
};

}  // namespace caustica
