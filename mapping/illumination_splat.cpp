#include "mapping/illumination_splat.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "core/interrupt.h"

namespace caustica::illum_detail {

namespace {

constexpr size_t kPollMask = 1023;  // interrupt polled every 1024 photons

// A footprint is splatted into the coarsest lattice whose texel spacing
// its radius spans this many times (mapping/illumination_map.h, "Coarse
// lattices").
constexpr float kCoarseRadiusSpacings = 4.0f;
constexpr uint32_t kMinCoarseAxis = 4;  // a coarse lattice has at least 4 x 4 texels
constexpr size_t kMaxCoarseLevels = 12;

uint32_t texel_row(const BuildChart& c, Vec2 st) {
    return std::min(c.nv - 1, static_cast<uint32_t>(st.y * c.nv));
}

uint32_t texel_column(const BuildChart& c, Vec2 st, uint32_t j) {
    return std::min(c.row_length(j) - 1, static_cast<uint32_t>(st.x * c.nu));
}

// The tile of columns, within its band, of a photon at st in texel row j.
uint32_t tile_of(const BuildChart& c, Vec2 st, uint32_t j) {
    return texel_column(c, st, j) / kTileColumns;
}

// The sort key of a photon at chart coordinates st: its band, then its tile.
struct TileKey {
    uint32_t tiles;  // per band
    size_t operator()(const BuildChart& c, Vec2 st) const {
        const uint32_t j = texel_row(c, st);
        return size_t(j / kBandRows) * tiles + tile_of(c, st, j);
    }
};

// A counting sort by band and tile, stable: per block of the n entries,
// counts by key, then each block writes its splats from its own offsets (a
// single block when there are too many keys for a count per key and block).
// st_of(k) gives entry k's chart coordinates; fill(k, st, out) writes its
// splat in place.
template <class St, class Fill>
SortedSplats sort_by_tile(const BuildChart& c, size_t n, St&& st_of, Fill&& fill,
                          const std::atomic<bool>* interrupt, const char* phase) {
    const size_t n_bands = (size_t(c.nv) + kBandRows - 1) / kBandRows;
    const TileKey key{(c.nu + kTileColumns - 1) / kTileColumns};
    const size_t n_keys = n_bands * key.tiles;
    const size_t n_blocks = std::min(list_blocks(n), std::max<size_t>(1, n / n_keys));
    std::vector<uint32_t> cursor(n_blocks * n_keys, 0);
    for_each_block(n, n_blocks, interrupt, phase, [&](size_t b, size_t lo, size_t hi) {
        uint32_t* count = cursor.data() + b * n_keys;
        for (size_t k = lo; k < hi; ++k) ++count[key(c, st_of(k))];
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
    SideSplat* out = s.splats.data();
    for_each_block(n, n_blocks, interrupt, phase, [&](size_t b, size_t lo, size_t hi) {
        uint32_t* next = cursor.data() + b * n_keys;
        for (size_t k = lo; k < hi; ++k) {
            const Vec2 st = st_of(k);
            fill(k, st, out[next[key(c, st)]++]);
        }
    });
    return s;
}

}  // namespace

SortedSplats sort_splats(const BuildChart& c, const PhotonRecords& photons,
                         std::span<const uint32_t> ids, const PowerMask& mask,
                         const std::atomic<bool>* interrupt, const char* phase) {
    // Pointers by value: the sort's stores cannot change them.
    const PhotonRecord* ph = photons.data();
    const PhotonRecords* list = &photons;
    const uint32_t* id = ids.data();
    // A side's photons lie scattered through the list where many surfaces
    // share it: each pass fetches the records it will read a few photons
    // ahead (32 bytes each, on one cache line or two).
    constexpr size_t kAhead = 16;
    const size_t last = ids.empty() ? 0 : ids.size() - 1;
    auto ahead = [ph, id, last](size_t k) -> const PhotonRecord* {
        return ph + id[std::min(k + kAhead, last)];
    };
    return sort_by_tile(
        c, ids.size(),
        [&c, list, id, &ahead](size_t k) {
            __builtin_prefetch(ahead(k));
            return photon_st(c, *list, id[k]);
        },
        [list, id, &ahead, &mask](size_t k, Vec2 st, SideSplat& out) {
            __builtin_prefetch(ahead(k));
            const size_t i = id[k];
            out.x = list->position(i);
            out.power = mask.power(*list, i);
            out.st = st;
        },
        interrupt, phase);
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

// Where footprints are deposited: the chart's texels, or a buffer of the
// rows [j0, j0 + rows) and columns [c0, c0 + width) of them.
struct Target {
    Color* texels = nullptr;
    bool window = false;
    int64_t j0 = 0;
    uint32_t c0 = 0, width = 0;

    Color* at(const BuildChart& c, uint32_t row, uint32_t offset) const {
        if (!window) return texels + offset;
        return texels + size_t(row - j0) * width + (offset - c.row_start[row] - c0);
    }
    // Whether every run of w lies within the window's columns.
    bool holds(const BuildChart& c, const FootprintWeights& w) const {
        if (!window) return true;
        for (size_t k = 0; k < w.n_runs; ++k) {
            const FootprintWeights::Run& run = w.runs[k];
            const uint32_t column = run.offset - c.row_start[run.row];
            if (column < c0 || column + run.count > c0 + width) return false;
        }
        return true;
    }
};

// The texel holding a photon, which takes its whole power when its
// footprint covers no texel mass; false when its area is 0.
bool deposit_in_own_texel(const BuildChart& c, const Target& to, const SideSplat& p) {
    const uint32_t j = texel_row(c, p.st), i = texel_column(c, p.st, j);
    const double area = true_texel_area(c, i, j);
    if (!(area > 0.0)) return false;
    *to.at(c, j, c.row_start[j] + i) += p.power / static_cast<float>(area);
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

// A band holding more splats than this is splatted in chunks of this many
// in parallel, all but its first chunk into buffers of their own added to
// the texels afterwards in chunk order: a caustic concentrated in a band
// or two would leave the other threads idle otherwise. The chunks follow
// from the splats alone, so that the sums' order does not depend on the
// threads. A chunk's buffer spans the band's reach and the columns of its
// splats' tiles (sorted order: a run of tiles) and one tile more on either
// side; a footprint beyond them is left to the wide ones.
constexpr size_t kChunkSplats = 16384;
constexpr uint32_t kChunkMargin = kTileColumns;

// Splats [first, last) of `band`, whose footprints stay within it and its
// two neighbours (`reach`) and within `to`, each footprint visited once;
// the others are left in tally.wide.
void splat_range(const BuildChart& c, const Target& to, const SortedSplats& s,
                 const uint8_t* level, size_t first, size_t last, RowRange reach,
                 KernelType kernel, const std::atomic<bool>* interrupt, const char* phase,
                 BandTally& tally) {
    FootprintWeights w;
    for (size_t k = first; k < last; ++k) {
        if (((k - first) & kPollMask) == kPollMask) throw_if_interrupted(interrupt, phase);
        if (level != nullptr && level[k] != 0) continue;
        const SideSplat& p = s.splats[k];
        const RowRange rows = footprint_weights(c, p.x, p.r, kernel, reach, w);
        if ((!rows.empty() && (rows.lo < reach.lo || rows.hi > reach.hi)) || !to.holds(c, w)) {
            tally.wide.push_back(static_cast<uint32_t>(k));
            continue;
        }
        tally.visits += w.count;
        if (w.mass > 0.0) {
            deposit_runs(w, p.power / static_cast<float>(w.mass),
                         [&](const FootprintWeights::Run& run) {
                             return to.at(c, run.row, run.offset);
                         });
        } else if (!deposit_in_own_texel(c, to, p)) {
            ++tally.dropped;
        }
    }
}

// The splats of `band` whose footprints stay within it and its two
// neighbours; the others are left in tally.wide, in sorted order.
void splat_band(const BuildChart& c, Color* tex, const SortedSplats& s, const uint8_t* level,
                size_t band, KernelType kernel, const std::atomic<bool>* interrupt,
                const char* phase, BandTally& tally, std::vector<uint8_t>& lit) {
    const auto b = static_cast<int64_t>(band);
    const RowRange reach{band_rows(c, b - 1).lo, band_rows(c, b + 1).hi};
    const size_t first = s.band_first[band], last = s.band_first[band + 1];
    if (first == last) return;
    const size_t n_chunks = (last - first + kChunkSplats - 1) / kChunkSplats;
    if (n_chunks == 1) {
        splat_range(c, Target{tex}, s, level, first, last, reach, kernel, interrupt, phase, tally);
    } else {
        const auto n_rows = static_cast<size_t>(reach.hi - reach.lo + 1);
        auto tile = [&](size_t k) {
            return tile_of(c, s.splats[k].st, texel_row(c, s.splats[k].st));
        };
        std::vector<Target> targets(n_chunks);
        std::vector<std::vector<Color, ZeroedAllocator<Color>>> buffers(n_chunks);
        std::vector<BandTally> tallies(n_chunks);
        tbb::parallel_for(size_t(0), n_chunks, [&](size_t m) {
            const size_t lo = first + m * kChunkSplats, hi = std::min(last, lo + kChunkSplats);
            Target& to = targets[m];
            to.texels = tex;
            if (m > 0) {
                // The chunk's tiles: those of its first and last splats.
                const uint32_t t0 = tile(lo), t1 = tile(hi - 1);
                const uint32_t c0 = t0 * kTileColumns > kChunkMargin ? t0 * kTileColumns - kChunkMargin : 0;
                const uint32_t c1 = std::min<uint32_t>(c.nu, (t1 + 1) * kTileColumns + kChunkMargin);
                buffers[m].resize(n_rows * (c1 - c0));
                to = Target{buffers[m].data(), true, reach.lo, c0, c1 - c0};
            }
            splat_range(c, to, s, level, lo, hi, reach, kernel, interrupt, phase, tallies[m]);
        });
        throw_if_interrupted(interrupt, phase);
        // The chunks' sums added in chunk order, in parallel over the rows.
        tbb::parallel_for(size_t(0), n_rows, [&](size_t r) {
            const auto j = static_cast<uint32_t>(reach.lo + int64_t(r));
            Color* row = tex + c.row_start[j];
            for (size_t m = 1; m < n_chunks; ++m) {
                const Target& to = targets[m];
                const Color* from = buffers[m].data() + r * to.width;
                for (uint32_t x = 0; x < to.width; ++x) row[to.c0 + x] += from[x];
            }
        });
        for (BandTally& t : tallies) {
            tally.visits += t.visits;
            tally.dropped += t.dropped;
            tally.wide.insert(tally.wide.end(), t.wide.begin(), t.wide.end());
        }
    }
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
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256),
                      [&](const tbb::blocked_range<size_t>& r) {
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
            } else if (!deposit_in_own_texel(c, Target{tex}, p)) {
                ++dropped[band];
            }
        }
        if (!bands.members(band).empty()) lit[band] = 1;
    });
    for (uint64_t d : dropped) tally.dropped += d;
}

// The splats of s (those of level 0 when `level` is given) into the
// lattice of c alone.
SplatResult splat_lattice(const BuildChart& c, Color* tex, const SortedSplats& s,
                          const uint8_t* level, KernelType kernel,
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
            splat_band(c, tex, s, level, band, kernel, interrupt, phase, tallies[band], out.lit);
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

// ======================================================== coarse lattices
//
// Level L's lattice halves level L - 1's along both directions (rounding
// up); it covers the same chart coordinates, so a splat's st is the same at
// every level.
std::vector<BuildChart> coarse_lattices(const BuildChart& c) {
    std::vector<BuildChart> levels;
    uint32_t nu = c.nu, nv = c.nv;
    while ((nu + 1) / 2 >= kMinCoarseAxis && (nv + 1) / 2 >= kMinCoarseAxis &&
           levels.size() < kMaxCoarseLevels) {
        nu = (nu + 1) / 2;
        nv = (nv + 1) / 2;
        BuildChart l = c;
        set_resolution(l, Resolution{nu, nv, uint64_t(nu) * nv});
        levels.push_back(std::move(l));
    }
    return levels;
}

// The two coarse centres around each fine centre along one direction and
// the weight of the lower one; the upper one's is 1 - w_lo. Between the
// two, the tent weight 1 - |distance| in coarse spacings; periodic
// directions wrap; elsewhere a fine centre beyond the outermost coarse
// centre is extrapolated linearly from the two outermost (a weight above
// 1 and one below 0), so that the steep profile of a kernel renormalised
// at a border is followed to the border.
struct TentAxis {
    std::vector<uint32_t> lo, hi;
    std::vector<float> w_lo;
};

TentAxis tent_axis(uint32_t n_fine, uint32_t n_coarse, bool wrap) {
    TentAxis a;
    a.lo.resize(n_fine);
    a.hi.resize(n_fine);
    a.w_lo.resize(n_fine);
    const double scale = double(n_coarse) / n_fine;
    for (uint32_t i = 0; i < n_fine; ++i) {
        const double x = (i + 0.5) * scale - 0.5;
        uint32_t pair[2];
        if (nearest_pair(x, n_coarse, wrap, pair) == 1) {
            a.lo[i] = a.hi[i] = pair[0];
            a.w_lo[i] = 1.0f;
            continue;
        }
        // The lower centre's position: x's floor when wrapping, else the
        // clamped pair's, from which x may lie outside (extrapolation).
        const double lo = wrap ? std::floor(x) : double(pair[0]);
        a.lo[i] = pair[0];
        a.hi[i] = pair[1];
        a.w_lo[i] = static_cast<float>(1.0 - (x - lo));
    }
    return a;
}

// Each coarse row's span of non-zero texels: the wide footprints a coarse
// lattice holds are often few, and beyond the spans there is nothing to
// interpolate.
std::vector<Span> nonzero_spans(const BuildChart& coarse, const Color* src,
                                const std::vector<uint8_t>& src_lit) {
    std::vector<Span> span(coarse.nv);
    tbb::parallel_for(uint32_t(0), coarse.nv, [&](uint32_t J) {
        if (src_lit[J / kBandRows] == 0) return;
        const Color* row = src + coarse.row_start[J];
        auto zero = [](const Color& c) { return c.r == 0.0f && c.g == 0.0f && c.b == 0.0f; };
        uint32_t a = 0, b = coarse.nu;
        while (a < b && zero(row[a])) ++a;
        while (b > a && zero(row[b - 1])) --b;
        if (a < b) span[J] = {a, b - 1};
    });
    return span;
}

// The per-channel scale sum_C E_C A_C / sum_C E_C N_C of upsample_add, N_C
// = sum_f w_Cf A_f over the fine texels f that coarse texel C reaches.
Color power_scale(const BuildChart& coarse, const Color* src, const std::vector<Span>& span,
                  const BuildChart& fine, const TentAxis& u, const TentAxis& v,
                  const std::atomic<bool>* interrupt, const char* phase) {
    // The fine rows about coarse row J, with their weights.
    std::vector<std::vector<std::pair<uint32_t, float>>> rows_of(coarse.nv);
    for (uint32_t j = 0; j < fine.nv; ++j) {
        rows_of[v.lo[j]].emplace_back(j, v.w_lo[j]);
        rows_of[v.hi[j]].emplace_back(j, 1.0f - v.w_lo[j]);
    }
    // Per coarse row: sum_C E_C A_C and sum_C E_C N_C.
    std::vector<std::array<double, 6>> row_power(coarse.nv, std::array<double, 6>{});
    const bool uniform_rows = fine.kind != ChartKind::Quad;
    // Where a fine row's texels share one area, N_C is separable: the
    // row weights' area sum times the column weights' sum.
    std::vector<double> column_sum;
    if (uniform_rows) {
        column_sum.assign(coarse.nu, 0.0);
        for (uint32_t i = 0; i < fine.nu; ++i) {
            column_sum[u.lo[i]] += u.w_lo[i];
            column_sum[u.hi[i]] += 1.0 - u.w_lo[i];
        }
    }
    tbb::parallel_for(uint32_t(0), coarse.nv, [&](uint32_t J) {
        if (span[J].empty()) return;
        throw_if_interrupted(interrupt, phase);
        const uint32_t first = span[J].first, last = span[J].last;
        const Color* row = src + coarse.row_start[J];
        std::array<double, 6>& p = row_power[J];
        if (uniform_rows) {
            // One area for the row's texels, N_C = rows x column_sum.
            double rows = 0.0;
            for (const auto& [j, wv] : rows_of[J]) rows += wv * true_texel_area(fine, 0, j);
            double sum[3] = {}, weighted[3] = {};
            for (uint32_t I = first; I <= last; ++I) {
                const double norm = rows * column_sum[I];
                for (int ch = 0; ch < 3; ++ch) {
                    sum[ch] += double(row[I][ch]);
                    weighted[ch] += double(row[I][ch]) * norm;
                }
            }
            const double area = true_texel_area(coarse, 0, J);
            for (int ch = 0; ch < 3; ++ch) {
                p[ch] = sum[ch] * area;
                p[3 + ch] = weighted[ch];
            }
            return;
        }
        // Texel areas that differ along the row (a trapezoid's diagonal).
        std::vector<double> norm(coarse.nu, 0.0);
        for (const auto& [j, wv] : rows_of[J]) {
            if (wv == 0.0f) continue;
            for (uint32_t i = 0; i < fine.nu; ++i) {
                const double a = wv * true_texel_area(fine, i, j);
                norm[u.lo[i]] += u.w_lo[i] * a;
                norm[u.hi[i]] += (1.0 - u.w_lo[i]) * a;
            }
        }
        for (uint32_t I = first; I <= last; ++I) {
            const double area = true_texel_area(coarse, I, J);
            for (int ch = 0; ch < 3; ++ch) {
                p[ch] += double(row[I][ch]) * area;
                p[3 + ch] += double(row[I][ch]) * norm[I];
            }
        }
    });
    std::array<double, 6> power{};
    for (const auto& p : row_power) {
        for (int k = 0; k < 6; ++k) power[k] += p[k];
    }
    Color scale(1.0f);
    for (int ch = 0; ch < 3; ++ch) {
        scale[ch] = power[3 + ch] > 0.0 ? static_cast<float>(power[ch] / power[3 + ch]) : 0.0f;
    }
    return scale;
}

// Adds to fine row `out` the interpolation of q (a coarse row's values,
// zero beyond [first, last]) at its texels: the fine columns whose coarse
// pair meets [first, last] (every one where the columns wrap), four fine
// texels (twelve floats) at a time, each texel's value from two four-float
// loads of its coarse pair (the fourth lane unused, q holding one texel
// more), the four packed into three vectors by shuffles.
void add_interpolated_row(const BuildChart& fine, const TentAxis& u, const float* q,
                          uint32_t first, uint32_t last, Color* out) {
    uint32_t i = 0, i_end = fine.nu;
    if (!fine.periodic) {
        i = static_cast<uint32_t>(std::lower_bound(u.hi.begin(), u.hi.end(), first) -
                                  u.hi.begin());
        i_end = static_cast<uint32_t>(std::upper_bound(u.lo.begin(), u.lo.end(), last) -
                                      u.lo.begin());
    }
    const Float4 zero = splat4(0.0f);
    for (; i + 4 <= i_end; i += 4) {
        Float4 t[4];
        for (int m = 0; m < 4; ++m) {
            const float wa = u.w_lo[i + m];
            t[m] = max4(load4(q + 3 * size_t(u.lo[i + m])) * splat4(wa) +
                            load4(q + 3 * size_t(u.hi[i + m])) * splat4(1.0f - wa),
                        zero);
        }
        float* o = &out[i].r;
        store4(o, load4(o) + __builtin_shufflevector(t[0], t[1], 0, 1, 2, 4));
        store4(o + 4, load4(o + 4) + __builtin_shufflevector(t[1], t[2], 1, 2, 4, 5));
        store4(o + 8, load4(o + 8) + __builtin_shufflevector(t[2], t[3], 2, 4, 5, 6));
    }
    for (; i < i_end; ++i) {
        const float wa = u.w_lo[i];
        const float* a = q + 3 * size_t(u.lo[i]);
        const float* b = q + 3 * size_t(u.hi[i]);
        for (int ch = 0; ch < 3; ++ch) {
            out[i][ch] += std::max(a[ch] * wa + b[ch] * (1.0f - wa), 0.0f);
        }
    }
}

// Adds the coarse lattice's irradiance `src` (bands of rows flagged in
// src_lit) to the fine one's `dst`: the bilinear interpolation of the
// coarse texels' values at the fine texels' centres (weights w_Cf, a
// partition of unity, so that a uniform irradiance stays uniform to the
// borders), scaled by sum_C E_C A_C / sum_C E_C N_C, N_C = sum_f w_Cf A_f,
// per channel, so that the power the coarse lattice holds is kept (but
// for what an extrapolation below zero, clamped, would take).
// Rows of dst are written by one task each, in a fixed order.
void upsample_add(const BuildChart& coarse, const Color* src, const std::vector<uint8_t>& src_lit,
                  const BuildChart& fine, Color* dst, std::vector<uint8_t>& dst_lit,
                  const std::atomic<bool>* interrupt, const char* phase) {
    const TentAxis u = tent_axis(fine.nu, coarse.nu, fine.periodic);
    const TentAxis v = tent_axis(fine.nv, coarse.nv, false);
    const std::vector<Span> span = nonzero_spans(coarse, src, src_lit);
    throw_if_interrupted(interrupt, phase);
    const Color scale = power_scale(coarse, src, span, fine, u, v, interrupt, phase);
    const size_t fine_bands = dst_lit.size();
    std::vector<uint8_t> touched(fine_bands, 0);
    tbb::parallel_for(size_t(0), fine_bands, [&](size_t band) {
        throw_if_interrupted(interrupt, phase);
        const RowRange rows = band_rows(fine, static_cast<int64_t>(band));
        // The two coarse rows interpolated at a fine row's t, zero beyond
        // their spans, and one texel more for the vector loads.
        std::vector<Color> between;
        for (int64_t jj = rows.lo; jj <= rows.hi; ++jj) {
            const auto j = static_cast<uint32_t>(jj);
            const Span& lo_span = span[v.lo[j]];
            const Span& hi_span = span[v.hi[j]];
            if (lo_span.empty() && hi_span.empty()) continue;
            touched[band] = 1;
            const auto [first, last] = lo_span.joined(hi_span);
            const Color s_lo = scale * v.w_lo[j], s_hi = scale * (1.0f - v.w_lo[j]);
            const Color* q_lo = src + coarse.row_start[v.lo[j]];
            const Color* q_hi = src + coarse.row_start[v.hi[j]];
            between.resize(size_t(coarse.nu) + 1, Color(0.0f));
            for (uint32_t I = first; I <= last; ++I) between[I] = s_lo * q_lo[I] + s_hi * q_hi[I];
            add_interpolated_row(fine, u, &between.data()->r, first, last,
                                 dst + fine.row_start[j]);
            std::fill(between.begin() + first, between.begin() + last + 1, Color(0.0f));
        }
    });
    for (size_t band = 0; band < fine_bands; ++band) dst_lit[band] |= touched[band];
}

}  // namespace

SplatResult splat_sorted(const BuildChart& c, Color* tex, const SortedSplats& s, KernelType kernel,
                         bool coarse_levels, const std::atomic<bool>* interrupt,
                         const char* phase) {
    std::vector<BuildChart> coarse = coarse_levels ? coarse_lattices(c) : std::vector<BuildChart>{};
    // No footprint reaches the first coarse level: the lattice alone, without
    // a pass over the splats.
    if (coarse.empty() || s.max_radius < kCoarseRadiusSpacings * coarse[0].spacing) {
        return splat_lattice(c, tex, s, nullptr, kernel, interrupt, phase);
    }
    // Each splat's level: the coarsest whose spacing its radius spans
    // kCoarseRadiusSpacings times.
    const size_t n = s.splats.size();
    std::vector<uint8_t> level(n, 0);
    std::vector<size_t> per_level(coarse.size() + 1, 0);
    std::vector<float> reach(coarse.size());
    for (size_t L = 0; L < coarse.size(); ++L) reach[L] = kCoarseRadiusSpacings * coarse[L].spacing;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<size_t>& r) {
                          throw_if_interrupted(interrupt, phase);
                          for (size_t k = r.begin(); k < r.end(); ++k) {
                              uint8_t L = 0;
                              while (L < reach.size() && s.splats[k].r >= reach[L]) ++L;
                              level[k] = L;
                          }
                      });
    for (uint8_t L : level) ++per_level[L];
    const size_t top = [&] {
        size_t t = 0;
        for (size_t L = 0; L < per_level.size(); ++L)
            if (per_level[L] > 0) t = L;
        return t;
    }();
    if (top == 0) return splat_lattice(c, tex, s, nullptr, kernel, interrupt, phase);

    SplatResult out = splat_lattice(c, tex, s, level.data(), kernel, interrupt, phase);
    // Coarse levels 1..top, each splatted into its own lattice, then added
    // to the next finer one, from the coarsest down. Their splats (in
    // sorted order) from one pass:
    std::vector<std::vector<uint32_t>> members_of(top + 1);
    for (size_t L = 1; L <= top; ++L) members_of[L].reserve(per_level[L]);
    for (size_t k = 0; k < n; ++k) {
        if (level[k] != 0) members_of[level[k]].push_back(static_cast<uint32_t>(k));
    }
    std::vector<std::vector<Color, ZeroedAllocator<Color>>> buffers(top);
    std::vector<std::vector<uint8_t>> lit(top);
    for (size_t L = 1; L <= top; ++L) {
        const BuildChart& cl = coarse[L - 1];
        buffers[L - 1].resize(cl.texels());
        lit[L - 1].assign((size_t(cl.nv) + kBandRows - 1) / kBandRows, 0);
        if (per_level[L] == 0) continue;
        const std::vector<uint32_t>& members = members_of[L];
        const SortedSplats sl = sort_by_tile(
            cl, members.size(), [&](size_t m) { return s.splats[members[m]].st; },
            [&](size_t m, Vec2, SideSplat& to) { to = s.splats[members[m]]; }, interrupt, phase);
        SplatResult r =
            splat_lattice(cl, buffers[L - 1].data(), sl, nullptr, kernel, interrupt, phase);
        out.visits += r.visits;
        out.dropped += r.dropped;
        lit[L - 1] = std::move(r.lit);
    }
    for (size_t L = top; L >= 1; --L) {
        const BuildChart& finer = L == 1 ? c : coarse[L - 2];
        Color* dst = L == 1 ? tex : buffers[L - 2].data();
        std::vector<uint8_t>& dst_lit = L == 1 ? out.lit : lit[L - 2];
        upsample_add(coarse[L - 1], buffers[L - 1].data(), lit[L - 1], finer, dst, dst_lit,
                     interrupt, phase);
    }
    return out;
}

}  // namespace caustica::illum_detail
