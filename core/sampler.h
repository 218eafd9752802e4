// Low-discrepancy pixel samples: Sobol' (0,2)-sequence points, padded across
// dimensions, with hash-based Owen scrambling keyed by pixel, dimension and
// seed (Burley 2020, "Practical Hash-based Owen Scrambling", JCGT 9(4)).
// Every value depends only on (pixel, sample index, dimension, seed), so an
// image is the same for any thread count and tile order.
#pragma once

#include <cstdint>

#include "core/math.h"

namespace caustica {

// The first two Sobol' dimensions of `index`, as 32-bit fixed point.
uint32_t sobol_dim0(uint32_t index);
uint32_t sobol_dim1(uint32_t index);
// Nested uniform (Owen) scramble of a 32-bit fixed-point value.
uint32_t owen_scramble(uint32_t x, uint32_t seed);

// Motion blur's time of sample `index` in [0, 1) (docs/motion.md): the
// base-3 radical inverse of the index, rotated by an offset hashed from
// `key` (Cranley-Patterson). Base 3 keeps the times of a pixel's samples,
// or of a shooting pass's paths, stratified, and uncorrelated with the
// base-2 Sobol' dimensions by construction: a padded Sobol' dimension
// takes the same sample index, so a slice of the shutter (the samples whose
// times share their leading bits) could favour strata of the other
// dimensions.
float time_sample(uint32_t index, uint64_t key);

// One pixel sample's stream of dimensions. get1d()/get2d() consume the next
// dimension; a path vertex draws its numbers in a fixed order.
class PixelSampler {
public:
    PixelSampler(uint32_t px, uint32_t py, uint32_t sample_index, uint64_t seed);
    float get1d();
    Vec2 get2d();

private:
    uint64_t dimension_key();
    uint64_t pixel_key_;
    uint32_t index_;  // bit-reversed sample index
    uint32_t dimension_ = 0;
};

}  // namespace caustica
