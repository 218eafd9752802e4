#include "core/sampler.h"

#include <algorithm>

#include <array>

#include "core/rng.h"

namespace caustica {

namespace {

// The bytes reversed by one instruction, then the bits within each byte.
constexpr uint32_t reverse_bits(uint32_t x) {
    x = __builtin_bswap32(x);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    return ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
}

// Laine-Karras style permutation, Burley's constants: an Owen scramble of the
// bit-reversed value.
uint32_t laine_karras_permutation(uint32_t x, uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

// Generator matrix columns of Sobol' dimension 1: v_0 = 2^31,
// v_i = v_{i-1} ^ (v_{i-1} >> 1).
constexpr std::array<uint32_t, 32> kSobol1 = [] {
    std::array<uint32_t, 32> v{};
    v[0] = 1u << 31;
    for (int i = 1; i < 32; ++i) v[i] = v[i - 1] ^ (v[i - 1] >> 1);
    return v;
}();

// The same matrix applied one byte of the index at a time.
constexpr std::array<std::array<uint32_t, 256>, 4> kSobol1Bytes = [] {
    std::array<std::array<uint32_t, 256>, 4> t{};
    for (int b = 0; b < 4; ++b) {
        for (uint32_t x = 0; x < 256; ++x) {
            uint32_t r = 0;
            for (int bit = 0; bit < 8; ++bit) {
                if (x & (1u << bit)) r ^= kSobol1[8 * b + bit];
            }
            t[b][x] = r;
        }
    }
    return t;
}();

// The same, each entry's bits reversed: reverse_bits(sobol_dim1(i)), the
// reversal being linear over XOR, without reversing the sum.
constexpr std::array<std::array<uint32_t, 256>, 4> kSobol1BytesReversed = [] {
    std::array<std::array<uint32_t, 256>, 4> t{};
    for (int b = 0; b < 4; ++b) {
        for (uint32_t x = 0; x < 256; ++x) t[b][x] = reverse_bits(kSobol1Bytes[b][x]);
    }
    return t;
}();

uint32_t sobol_dim1_reversed(uint32_t index) {
    return kSobol1BytesReversed[0][index & 0xffu] ^ kSobol1BytesReversed[1][(index >> 8) & 0xffu] ^
           kSobol1BytesReversed[2][(index >> 16) & 0xffu] ^ kSobol1BytesReversed[3][index >> 24];
}

}  // namespace

uint32_t sobol_dim0(uint32_t index) { return reverse_bits(index); }

uint32_t sobol_dim1(uint32_t index) {
    return kSobol1Bytes[0][index & 0xffu] ^ kSobol1Bytes[1][(index >> 8) & 0xffu] ^
           kSobol1Bytes[2][(index >> 16) & 0xffu] ^ kSobol1Bytes[3][index >> 24];
}

uint32_t owen_scramble(uint32_t x, uint32_t seed) {
    return reverse_bits(laine_karras_permutation(reverse_bits(x), seed));
}

float time_sample(uint32_t index, uint64_t key) {
    double inverse = 0.0, digit = 1.0 / 3.0;
    for (uint32_t i = index; i > 0; i /= 3, digit /= 3.0) inverse += (i % 3) * digit;
    const double offset = static_cast<double>(mix_bits(key) >> 11) * 0x1p-53;
    double t = inverse + offset;
    if (t >= 1.0) t -= 1.0;
    return std::min(static_cast<float>(t), kOneMinusEpsilon);
}

PixelSampler::PixelSampler(uint32_t px, uint32_t py, uint32_t sample_index, uint64_t seed)
    : pixel_key_(hash_values(seed, px, py)), index_(reverse_bits(sample_index)) {}

uint64_t PixelSampler::dimension_key() { return hash_combine(pixel_key_, dimension_++); }

// The sample index is shuffled by an Owen scramble per dimension (Burley 2020,
// section 4), then each coordinate is Owen-scrambled. Since
// sobol_dim0 = reverse_bits, owen_scramble(sobol_dim0(i)) reduces to
// reverse_bits(laine_karras_permutation(i)).
float PixelSampler::get1d() {
    const uint64_t key = dimension_key();
    const uint32_t shuffled =
        reverse_bits(laine_karras_permutation(index_, static_cast<uint32_t>(key)));
    const uint32_t x = laine_karras_permutation(shuffled, static_cast<uint32_t>(key >> 32));
    return u32_to_unit_float(reverse_bits(x));
}

Vec2 PixelSampler::get2d() {
    const uint64_t key = dimension_key();
    const uint32_t shuffled =
        reverse_bits(laine_karras_permutation(index_, static_cast<uint32_t>(key)));
    const uint32_t x = laine_karras_permutation(shuffled, static_cast<uint32_t>(key >> 32));
    // owen_scramble(sobol_dim1(shuffled), seed), one reversal saved.
    const uint32_t y =
        reverse_bits(laine_karras_permutation(sobol_dim1_reversed(shuffled), static_cast<uint32_t>(mix_bits(key))));
    return {u32_to_unit_float(reverse_bits(x)), u32_to_unit_float(y)};
}

}  // namespace caustica
