#include "core/sampler.h"

#include "core/rng.h"

namespace caustica {

namespace {

uint32_t reverse_bits(uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}

// Laine-Karras style permutation, Burley's constants.
uint32_t laine_karras_permutation(uint32_t x, uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

}  // namespace

uint32_t sobol_dim0(uint32_t index) { return reverse_bits(index); }

uint32_t sobol_dim1(uint32_t index) {
    uint32_t result = 0;
    uint32_t v = 1u << 31;
    for (; index != 0; index >>= 1, v ^= v >> 1) {
        if (index & 1u) result ^= v;
    }
    return result;
}

uint32_t owen_scramble(uint32_t x, uint32_t seed) {
    return reverse_bits(laine_karras_permutation(reverse_bits(x), seed));
}

PixelSampler::PixelSampler(uint32_t px, uint32_t py, uint32_t sample_index, uint64_t seed)
    : pixel_key_(hash_values(seed, px, py)), index_(sample_index) {}

uint32_t PixelSampler::dimension_seed() {
    return static_cast<uint32_t>(hash_combine(pixel_key_, dimension_++));
}

float PixelSampler::get1d() {
    const uint32_t seed = dimension_seed();
    const uint32_t shuffled = owen_scramble(index_, static_cast<uint32_t>(mix_bits(seed)));
    return u32_to_unit_float(owen_scramble(sobol_dim0(shuffled), seed));
}

Vec2 PixelSampler::get2d() {
    const uint32_t seed = dimension_seed();
    const uint32_t shuffled = owen_scramble(index_, static_cast<uint32_t>(mix_bits(seed)));
    const uint32_t x = owen_scramble(sobol_dim0(shuffled), static_cast<uint32_t>(hash_values(seed, 1)));
    const uint32_t y = owen_scramble(sobol_dim1(shuffled), static_cast<uint32_t>(hash_values(seed, 2)));
    return {u32_to_unit_float(x), u32_to_unit_float(y)};
}

}  // namespace caustica
