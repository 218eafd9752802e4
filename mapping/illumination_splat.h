// The splatting of an analytic surface side (mapping/illumination_map.h,
// "Splatting" and "The build"): its photons sorted by bands of texel rows
// and tiles of texel columns, so that the density pyramid's counts and the
// deposits of consecutive photons fall on the same few cache lines of the
// side's texels, then each footprint visited once for both its
// normalisation and its deposit. Internal to the illumination maps.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include "core/color.h"
#include "core/interrupt.h"
#include "core/math.h"
#include "mapping/illumination_charts.h"
#include "mapping/illumination_density.h"
#include "mapping/illumination_footprint.h"
#include "mapping/kernels.h"
#include "mapping/photons.h"
#include "mapping/zeroed_allocator.h"

namespace caustica::illum_detail {

constexpr int64_t kBandRows = 16;      // texel rows per band (even: whole density cells)
constexpr uint32_t kTileColumns = 64;  // texel columns per tile within a band

// Blocks a list of n photons is split into for the parallel counting
// sorts: a few per thread, of at least 65536 photons each.
inline size_t list_blocks(size_t n) { return std::clamp<size_t>(n / 65536, 1, 64); }

// f(b, lo, hi) for n_blocks contiguous blocks [lo, hi) of [0, n), in
// parallel; polls `interrupt` once per block.
template <class F>
void for_each_block(size_t n, size_t n_blocks, const std::atomic<bool>* interrupt,
                    const char* phase, F&& f) {
    const size_t per_block = (n + n_blocks - 1) / n_blocks;
    tbb::parallel_for(
        size_t(0), n_blocks,
        [&](size_t b) {
            throw_if_interrupted(interrupt, phase);
            f(b, std::min(n, b * per_block), std::min(n, (b + 1) * per_block));
        },
        tbb::simple_partitioner());
}

// A photon of the side while it is splatted.
struct SideSplat {
    Vec3 x;
    float r = 0.0f;  // footprint radius, once known
    Color power;
    Vec2 st;  // chart coordinates (photon_st)
};

// The side's photons by band of their own texel row, within a band by tile
// of their own texel column, then in list order: the same order whatever
// the threads.
struct SortedSplats {
    std::vector<SideSplat, ZeroedAllocator<SideSplat>> splats;
    std::vector<size_t> band_first;  // band -> its first splat; one more at the end
    float max_radius = 0.0f;         // the largest splat radius, once the radii are set

    size_t bands() const { return band_first.size() - 1; }
};

// The photons `ids` of chart c's side, sorted. Polls `interrupt` and throws
// Interrupted naming `phase` when it is set.
// Each splat's power is mask.power of its photon.
SortedSplats sort_splats(const BuildChart& c, const PhotonRecords& photons,
                         std::span<const uint32_t> ids, const PowerMask& mask,
                         const std::atomic<bool>* interrupt, const char* phase);

// Adds every splat's position to the pyramid, band by band in parallel (a
// band's density cells are its own).
void add_to_pyramid(const SortedSplats& s, DensityPyramid& pyramid,
                    const std::atomic<bool>* interrupt, const char* phase);

struct SplatResult {
    uint64_t visits = 0;        // footprint texels visited
    uint64_t dropped = 0;       // photons whose footprint and own texel hold no area
    std::vector<uint8_t> lit;   // band -> whether any photon deposited in its rows
};

// Splats every photon (radii set) into the chart's texels `tex`: each
// footprint's kernel normalised over the texels it covers (or the whole
// power into the photon's own texel when it covers none). With
// coarse_levels, a footprint whose radius spans 4 texel
// spacings of a coarser lattice of the chart (each halving the last) is
// splatted there instead, and each coarse lattice is added to the next
// finer one once, power for power (mapping/illumination_map.h, "Coarse
// lattices"). Within a lattice, bands of photons whose footprints stay
// within their neighbouring bands are splatted in parallel, every third
// band at a time, in three rounds; the few wider footprints after them,
// band by band of the rows they reach. Every texel sums its terms in an
// order fixed by the sorted order alone.
SplatResult splat_sorted(const BuildChart& c, Color* tex, const SortedSplats& s, KernelType kernel,
                         bool coarse_levels, const std::atomic<bool>* interrupt, const char* phase);

}  // namespace caustica::illum_detail
