#include "mapping/illumination_splat.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include "core/interrupt.h"

namespace caustica::illum_detail {

namespace {

constexpr size_t kPollMask = 1023;  // interrupt polled every 1024 photons

uint32_t texel_row(const BuildChart& c, Vec2 st) {
    return std::min(c.nv - 1, static_cast<uint32_t>(st.y * c.nv));
}

uint32_t texel_column(const BuildChart& c, Vec2 st, uint32_t j) {
    return std::min(c.row_length(j) - 1, static_cast<uint32_t>(st.x * c.nu));
}


// The sort key of a photon at chart coordinates st: its band, then its tile.
struct TileKey {
    uint32_t tiles;  // per band
    size_t operator()(const BuildChart& c, Vec2 st) const {
        const uint32_t j = texel_row(c, st);
        return size_t(j / kBandRows) * tiles + texel_column(c, st, j) / kTileColumns;
    }
};

}  // namespace

// A counting sort by band and tile, stable: per block of the list, counts
// by key, then each block writes its splats from its own offsets (a single
// block when there are too many keys for a count per key and block).
SortedSplats sort_splats(const BuildChart& c, std::span<const Photon> photons,
                         std::span<const uint32_t> ids, const std::atomic<bool>* interrupt,
                         const char* phase) {
    const size_t n = ids.size();
    const size_t n_bands = (size_t(c.nv) + kBandRows - 1) / kBandRows;
    const TileKey key{(c.nu + kTileColumns - 1) / kTileColumns};
    const size_t n_keys = n_bands * key.tiles;
    const size_t n_blocks = std::min(list_blocks(n), std::max<size_t>(1, n / n_keys));
    std::vector<uint32_t> cursor(n_blocks * n_keys, 0);
    for_each_block(n, n_blocks, interrupt, phase, [&](size_t b, size_t lo, size_t hi) {
        uint32_t* count = cursor.data() + b * n_keys;
        for (size_t k = lo; k < hi; ++k) ++count[key(c, photon_st(c, photons[ids[k]]))];
    });
    SortedSplats s;
    s.band_first.assign(n_bands + 1, n);
    uint32_t total = 0;
    for (size_t k = 0; k < n_keys; ++k) {
        if (k % key.tiles == 0) s.band_first[k / key.tiles] = total;
        for (size_t b = 0; b < n_blocks; ++b) {
            const uint32_t m = cursor[b * n_keys + k];
            cursor[b * n_keys + k] = total;
            total += m;
        }
    }
    s.splats.resize(n);  // zero pages, first touched by the blocks below
    for_each_block(n, n_blocks, interrupt, phase, [&](size_t b, size_t lo, size_t hi) {
        uint32_t* next = cursor.data() + b * n_keys;
        for (size_t k = lo; k < hi; ++k) {
            const Photon& p = photons[ids[k]];
            const Vec2 st = photon_st(c, p);
            s.splats[next[key(c, st)]++] = {p.position, 0.0f, p.power, st};
        }
    });
    return s;
}

void add_to_pyramid(const SortedSplats& s, DensityPyramid& pyramid,
                    const std::atomic<bool>* interrupt, const char* phase) {
    tbb::parallel_for(size_t(0), s.bands(), [&](size_t band) {
        throw_if_interrupted(interrupt, phase);
        for (size_t k = s.band_first[band]; k < s.band_first[band + 1]; ++k) {
            pyramid.add(s.splats[k].st);
        }
    });
}

namespace {

// Photons (indices into a list) binned by the bands of kBandRows texel rows
// their footprints reach, each band's in list order.
struct Bands {
    std::vector<uint32_t> first;  // band -> its first entry in `items`; one more at the end
    std::vector<uint32_t> items;
    size_t count() const { return first.size() - 1; }
    std::span<const uint32_t> members(size_t band) const {
        return std::span(items).subspan(first[band], first[band + 1] - first[band]);
    }
};

Bands bin_by_band(uint32_t nv, std::span<const RowRange> rows) {
    const auto n_bands = static_cast<size_t>((int64_t(nv) + kBandRows - 1) / kBandRows);
    Bands b;
    b.first.assign(n_bands + 1, 0);
    for (const RowRange& r : rows) {
        if (r.empty()) continue;
        for (int64_t band = r.lo / kBandRows; band <= r.hi / kBandRows; ++band) ++b.first[band + 1];
    }
    for (size_t band = 0; band < n_bands; ++band) b.first[band + 1] += b.first[band];
    b.items.resize(b.first.back());
    std::vector<uint32_t> cursor(b.first.begin(), b.first.end() - 1);
    for (size_t k = 0; k < rows.size(); ++k) {
        if (rows[k].empty()) continue;
        for (int64_t band = rows[k].lo / kBandRows; band <= rows[k].hi / kBandRows; ++band) {
            b.items[cursor[band]++] = static_cast<uint32_t>(k);
        }
    }
    return b;
}

// The texel holding a photon, which takes its whole power when its
// footprint covers no texel mass; false when its area is 0.
bool deposit_in_own_texel(const BuildChart& c, Color* tex, const SideSplat& p) {
    const uint32_t j = texel_row(c, p.st), i = texel_column(c, p.st, j);
    const double area = true_texel_area(c, i, j);
    if (!(area > 0.0)) return false;
    tex[c.row_start[j] + i] += p.power / static_cast<float>(area);
    return true;
}

// The rows of `band`.
RowRange band_rows(const BuildChart& c, int64_t band) {
    return {std::max<int64_t>(0, band * kBandRows),
            std::min<int64_t>((band + 1) * kBandRows, c.nv) - 1};
}

// Per band: what its photons did, and those whose footprints reach beyond
// the neighbouring bands.
struct BandTally {
    uint64_t visits = 0, dropped = 0;
    std::vector<uint32_t> wide;
};

// The photons of `band` whose footprints stay within it and its two
// neighbours, each footprint visited once.
void splat_band(const BuildChart& c, Color* tex, const SortedSplats& s, size_t band,
                KernelType kernel, const std::atomic<bool>* interrupt, const char* phase,
                BandTally& tally, std::vector<uint8_t>& lit) {
    const auto b = static_cast<int64_t>(band);
    const RowRange reach{band_rows(c, b - 1).lo, band_rows(c, b + 1).hi};
    const size_t first = s.band_first[band], last = s.band_first[band + 1];
    FootprintWeights w;
    for (size_t k = first; k < last; ++k) {
        if (((k - first) & kPollMask) == kPollMask) throw_if_interrupted(interrupt, phase);
        const SideSplat& p = s.splats[k];
        const RowRange rows = footprint_weights(c, p.x, p.r, kernel, reach, w);
        if (!rows.empty() && (rows.lo < reach.lo || rows.hi > reach.hi)) {
            tally.wide.push_back(static_cast<uint32_t>(k));
            continue;
        }
        tally.visits += w.count;
        if (w.mass > 0.0) {
            deposit_weights(tex, w, p.power / static_cast<float>(w.mass));
        } else if (!deposit_in_own_texel(c, tex, p)) {
            ++tally.dropped;
        }
    }
    if (first == last) return;
    for (size_t m = band == 0 ? 0 : band - 1; m <= std::min(band + 1, s.bands() - 1); ++m) {
        lit[m] = 1;
    }
}

// The wide footprints (indices into s.splats, in sorted order): their
// masses in parallel, then band by band of the rows they reach, each band
// taking them in order and depositing in its own rows only.
void splat_wide(const BuildChart& c, Color* tex, const SortedSplats& s,
                std::span<const uint32_t> wide, KernelType kernel,
                const std::atomic<bool>* interrupt, const char* phase, BandTally& tally,
                std::vector<uint8_t>& lit) {
    const size_t n = wide.size();
    std::vector<double> mass(n);
    std::vector<RowRange> rows(n);
    std::vector<uint64_t> visits(n, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), [&](const tbb::blocked_range<size_t>& r) {
        throw_if_interrupted(interrupt, phase);
        for (size_t m = r.begin(); m < r.end(); ++m) {
            const SideSplat& p = s.splats[wide[m]];
            mass[m] = footprint_mass(c, p.x, p.r, kernel, &visits[m], &rows[m]);
            if (!(mass[m] > 0.0)) {
                const uint32_t j = texel_row(c, p.st);
                rows[m] = RowRange{j, j};
            }
        }
    });
    for (uint64_t v : visits) tally.visits += v;
    const Bands bands = bin_by_band(c.nv, rows);
    std::vector<uint64_t> dropped(bands.count(), 0);
    tbb::parallel_for(size_t(0), bands.count(), [&](size_t band) {
        throw_if_interrupted(interrupt, phase);
        const RowRange own = band_rows(c, static_cast<int64_t>(band));
        for (uint32_t m : bands.members(band)) {
            const SideSplat& p = s.splats[wide[m]];
            if (mass[m] > 0.0) {
                deposit(c, tex, p.x, p.r, kernel, p.power / static_cast<float>(mass[m]), own);
            } else if (!deposit_in_own_texel(c, tex, p)) {
                ++dropped[band];
            }
        }
        if (!bands.members(band).empty()) lit[band] = 1;
    });
    for (uint64_t d : dropped) tally.dropped += d;
}

}  // namespace

SplatResult splat_sorted(const BuildChart& c, Color* tex, const SortedSplats& s, KernelType kernel,
                         const std::atomic<bool>* interrupt, const char* phase) {
    const size_t n_bands = s.bands();
    SplatResult out;
    out.lit.assign(n_bands, 0);
    std::vector<BandTally> tallies(n_bands);
    // Bands three apart write disjoint rows: band b's footprints stay within
    // bands b - 1 to b + 1.
    for (size_t round = 0; round < 3; ++round) {
        const size_t count = n_bands > round ? (n_bands - round + 2) / 3 : 0;
        tbb::parallel_for(size_t(0), count, [&](size_t m) {
            throw_if_interrupted(interrupt, phase);
            const size_t band = round + 3 * m;
            splat_band(c, tex, s, band, kernel, interrupt, phase, tallies[band], out.lit);
        });
    }
    std::vector<uint32_t> wide;
    for (const BandTally& t : tallies) {
        out.visits += t.visits;
        out.dropped += t.dropped;
        wide.insert(wide.end(), t.wide.begin(), t.wide.end());
    }
    if (wide.empty()) return out;
    BandTally tally;
    splat_wide(c, tex, s, wide, kernel, interrupt, phase, tally, out.lit);
    out.visits += tally.visits;
    out.dropped += tally.dropped;
    return out;
}

}  // namespace caustica::illum_detail
