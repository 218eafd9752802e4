#include "mapping/illumination_map.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <sstream>
#include <type_traits>
#include <variant>

#include "core/error.h"
#include "core/interrupt.h"
#include "mapping/illumination_charts.h"
#include "mapping/illumination_density.h"
#include "mapping/illumination_footprint.h"
#include "mapping/illumination_splat.h"

namespace caustica {

namespace {
constexpr const char* kPhase = "the illumination-map build";  // in interrupt messages
}  // namespace

using namespace illum_detail;  // the builder's charts, footprints and density pyramid

// ================================================================= config

void IllumMapConfig::validate() const {
    const bool ok = texels_per_unit > 0.0f && texels_per_unit <= kMaxTexelsPerUnit &&
                    max_texels >= 1 && max_texels <= kMaxTexels && splat_radius >= 0.0f &&
                    splat_radius <= static_cast<float>(kMaxSplatRadius) && adaptive_k >= 1 &&
                    adaptive_k <= kMaxAdaptiveK && radius_scale > 0.0f && radius_scale <= 1.0f;
    if (!ok) {
        throw InputError("", 0, "illummap",
                         "invalid illumination map configuration: texels_per_unit must be in "
                         "(0, 1000000], max_texels in [1, 1000000000], splat_radius in [0, 1e30], "
                         "adaptive_k in [1, 65536], radius_scale in (0, 1]");
    }
    for (const Receiver& r : receivers) {
        if (!(r.texels_per_unit > 0.0f && r.texels_per_unit <= kMaxTexelsPerUnit)) {
            throw InputError(r.file, r.line, "illummap.receivers." + r.name,
                             "texels per unit must be in (0, 1000000]");
        }
    }
}

void IllumMapConfig::refine_texels(float s) {
    const auto refined = [s](float t) {
        return std::min(static_cast<float>(kMaxTexelsPerUnit), t / s);
    };
    texels_per_unit = refined(texels_per_unit);
    for (Receiver& r : receivers) r.texels_per_unit = refined(r.texels_per_unit);
}

std::vector<float> texels_by_shape(const Scene& scene, const IllumMapConfig& config) {
    std::vector<float> out(scene.shapes.size(), config.texels_per_unit);
    if (!config.receivers.empty()) {
        ShapeNames(scene).each(config.receivers, "illummap.receivers",
                               [&](uint32_t shape, const IllumMapConfig::Receiver& r) {
                                   out[shape] = r.texels_per_unit;
                               });
    }
    return out;
}

// ========================================================== builder helpers

namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
// A surface side's photons (indices into the list): from zero pages, no memset.
using IdList = std::vector<uint32_t, ZeroedAllocator<uint32_t>>;
constexpr uint32_t kInvalid = kNone - 1;    // an invalid photon's group
constexpr float kMinRadiusSpacings = 1.5f;  // a footprint spans at least this many texel spacings
constexpr float kCreaseCos = 0.5f;          // footprints stop at creases beyond 60 degrees
constexpr size_t kDensityFaces = 256;       // faces an adaptive density estimate may consult

constexpr size_t kPhotonBlock = 1024;  // photons per parallel block (and interrupt poll)

uint32_t face_hash(uint32_t f) {
    uint32_t h = f * 0x9e3779b1u;
    return h ^ (h >> 15);
}

}  // namespace

// ================================================================= builder

struct IlluminationMaps::Builder {
    IlluminationMaps& maps;
    const Scene& scene;
    const PhotonList& list;
    const IllumMapConfig& cfg;
    const PowerMask& mask;
    const std::atomic<bool>* interrupt;
    std::vector<float> texels_per_unit;  // by shape (texels_by_shape)
    std::vector<uint32_t> walk_buffer;
    uint32_t polls = 0;
    std::chrono::steady_clock::time_point lap_start = std::chrono::steady_clock::now();

    // Adds the time since `start` to `phase` (IllumMapStats::Phases) and
    // starts the next lap.
    static void lap_from(std::chrono::steady_clock::time_point& start, double& phase) {
        const auto now = std::chrono::steady_clock::now();
        phase += std::chrono::duration<double>(now - start).count();
        start = now;
    }
    void lap(double& phase) { lap_from(lap_start, phase); }
    IllumMapStats::Phases& phases() { return maps.stats_.phases; }

    // Called once per photon in each loop over photons: checks the flag
    // every 4096 calls, so an interrupt is seen within milliseconds.
    void poll() {
        if ((++polls & 4095u) == 0) throw_if_interrupted(interrupt, kPhase);
    }

    // A photon in the build: where it is, its power and footprint radius.
    struct Splat {
        Vec3 x;
        Color power;
        float r;
        uint32_t chart;  // its own chart in the current surface's build list
    };

    // A mesh side while it is built.
    struct MeshBuild {
        const MeshGeometry& mesh;
        FaceWalker& walker;
        std::vector<BuildChart> charts;
        std::vector<uint32_t> chart_of;  // face -> index into charts, or kNone
        std::vector<Splat> splats;       // the side's photons, in list order
    };

    void build();
    // The build's steps (build): photons by surface side, the analytic
    // sides' texels reserved, then each side built.
    uint32_t group_of(const Photon& p) const;
    std::vector<IdList> group_photons();
    template <class Code>
    std::vector<IdList> group_photons_as();
    void build_sides(const std::vector<IdList>& groups);
    struct SurfaceTotals {
        double power[3] = {0.0, 0.0, 0.0};
        double area = 0.0;
    };
    // An analytic side: its chart allocated in order (serial), then built
    // concurrently with the other analytic sides, then recorded in order.
    struct AnalyticSide {
        uint32_t shape = 0;
        SurfaceSide side = SurfaceSide::Front;
        const IdList* ids = nullptr;
        BuildChart chart;
        uint32_t index = 0;  // in maps.charts_
        SplatResult result;
        std::vector<SurfaceTotals> totals;
        IllumMapStats::Phases phases;  // this side's own (group, radius, deposit, finish)
    };
    void build_analytic(AnalyticSide& a) const;
    void analytic_radii(const BuildChart& c, SortedSplats& s, float r_cap) const;
    void build_mesh(uint32_t shape, const MeshGeometry& m, SurfaceSide side, const IdList& ids,
                    FaceWalker& walker);
    void mesh_radii(const MeshGeometry& m, FaceWalker& walker, std::span<const uint32_t> ids,
                    std::span<const uint32_t> face_photons, std::span<const BuildChart> charts,
                    std::vector<Splat>& splats);
    void reach(MeshBuild& b, const Splat& s, bool charted_only);
    void add_reached_faces(MeshBuild& b, double tpu, float r_cap);
    void splat_mesh(MeshBuild& b, std::span<const uint32_t> ids, uint32_t first);
    uint32_t add_chart(const BuildChart& c);
    static SurfaceTotals row_totals(const BuildChart& c, const Color* tex, RowRange rows,
                                    bool lit = true);
    std::vector<SurfaceTotals> band_totals(const BuildChart& c, const Color* tex,
                                           const std::vector<uint8_t>& lit) const;
    void add_surface(uint32_t shape, SurfaceSide side, SurfaceMap map,
                     std::span<const SurfaceTotals> totals, uint32_t faces);
    void finish_surface(uint32_t shape, SurfaceSide side, SurfaceMap map,
                        std::span<const BuildChart> charts, uint32_t first_chart);

    // f(k) for k in [0, n), in parallel blocks of at most kPhotonBlock,
    // polling the interrupt flag once per block. The calls must be
    // independent of each other.
    template <class F>
    void for_blocks(size_t n, F&& f) const {
        tbb::parallel_for(
            tbb::blocked_range<size_t>(0, n, kPhotonBlock),
            [&](const tbb::blocked_range<size_t>& r) {
                throw_if_interrupted(interrupt, kPhase);
                for (size_t k = r.begin(); k < r.end(); ++k) f(k);
            },
            tbb::simple_partitioner());
    }

    bool adaptive() const { return cfg.splat_radius <= 0.0f; }
    float clamp_radius(float r, const BuildChart& own, float r_cap) const {
        const float r_min = kMinRadiusSpacings * own.spacing;
        return std::clamp(r, r_min, std::max(r_min, r_cap));
    }
    // The texel holding the photon, which takes its whole power when the
    // footprint missed every texel centre (it cannot when r >= 1.5 texel
    // spacings, but a degenerate surface might); none when its area is 0.
    struct OwnTexel {
        uint32_t i = 0, j = 0;
        double area = 0.0;
    };
    static OwnTexel own_texel(const BuildChart& c, const PhotonRecords& photons, size_t id) {
        const Vec2 st = photon_st(c, photons, id);
        const uint32_t j = std::min(c.nv - 1, static_cast<uint32_t>(st.y * c.nv));
        const uint32_t i = std::min(c.row_length(j) - 1, static_cast<uint32_t>(st.x * c.nu));
        return {i, j, true_texel_area(c, i, j)};
    }
    void deposit_in_own_texel(const BuildChart& c, Color* texels, size_t id, const Color& power) {
        const OwnTexel t = own_texel(c, list.photons, id);
        if (t.area > 0.0) {
            texels[c.row_start[t.j] + t.i] += power / static_cast<float>(t.area);
        } else {
            ++maps.stats_.photons_dropped;
            --maps.stats_.photons_splatted;
        }
    }
};

IlluminationMaps::IlluminationMaps(const Scene& scene, const PhotonList& photons,
                                   const IllumMapConfig& config,
                                   const std::atomic<bool>* interrupt, const PowerMask& mask) {
    config.validate();
    throw_if_interrupted(interrupt, kPhase);
    const auto t0 = std::chrono::steady_clock::now();
    Builder{*this, scene, photons, config, mask, interrupt, texels_by_shape(scene, config), {}}.build();
    throw_if_interrupted(interrupt, kPhase);
    stats_.build_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The group (2 shape + side) of a photon; kNone for a black one, kInvalid
// for an invalid one.
uint32_t IlluminationMaps::Builder::group_of(const Photon& p) const {
    const size_t n_shapes = scene.shapes.size();
    Vec3 ng;
    const bool valid =
        p.surface < n_shapes && is_finite(p.position) && p.power.is_finite() &&
        !p.power.has_negative() &&
        outward_normal(scene.shapes[p.surface].geometry, p.primitive, p.position, &ng);
    if (!valid) return kInvalid;
    if (p.power.is_black()) return kNone;
    const float cos_n = glm::dot(ng, p.normal);
    const SurfaceSide side = cos_n != 0.0f ? side_of(ng, p.normal) : side_of(ng, p.wi);
    return 2 * p.surface + static_cast<uint32_t>(side);
}

// Photons by surface side, in list order; invalid ones counted as dropped.
// A counting sort in parallel blocks of the list (one block when the
// scene has too many shapes for per-block counts). Each photon's group is
// kept between the two passes in the narrowest integer that holds the
// groups (a byte for up to 127 shapes): its pages are first touched here,
// and a fault per 4096 photons instead of per 1024 is most of the pass's
// cost after the photons' own reads.
std::vector<IdList> IlluminationMaps::Builder::group_photons() {
    const size_t n_groups = 2 * scene.shapes.size() + 1;
    if (n_groups < 0xff) return group_photons_as<uint8_t>();
    if (n_groups < 0xffff) return group_photons_as<uint16_t>();
    return group_photons_as<uint32_t>();
}

template <class Code>
std::vector<IdList> IlluminationMaps::Builder::group_photons_as() {
    const size_t n = list.photons.size(), n_groups = 2 * scene.shapes.size() + 1;
    // A photon's code: its group 2 shape + side, n_groups - 1 when it is
    // invalid, n_groups when it is black (in no group).
    const auto invalid = static_cast<Code>(n_groups - 1), none = static_cast<Code>(n_groups);
    size_t n_blocks = list_blocks(n);
    if (n_blocks * n_groups > n) n_blocks = 1;
    std::vector<Code, ZeroedAllocator<Code>> code(n);
    std::vector<size_t> cursor(n_blocks * n_groups, 0);  // last of each block's: the invalid
    for_each_block(n, n_blocks, interrupt, kPhase, [&](size_t b, size_t lo, size_t hi) {
        size_t* count = cursor.data() + b * n_groups;
        for (size_t i = lo; i < hi; ++i) {
            const uint32_t g = group_of(list.photons[i]);
            const Code c = g == kNone ? none : g == kInvalid ? invalid : static_cast<Code>(g);
            code[i] = c;
            if (c != none) ++count[c];
        }
    });
    std::vector<IdList> groups(n_groups - 1);
    for (size_t g = 0; g < n_groups; ++g) {
        size_t total = 0;
        for (size_t b = 0; b < n_blocks; ++b) {
            const size_t m = cursor[b * n_groups + g];
            cursor[b * n_groups + g] = total;
            total += m;
        }
        if (g + 1 == n_groups)
            maps.stats_.photons_dropped += total;
        else
            groups[g].resize(total);
    }
    for_each_block(n, n_blocks, interrupt, kPhase, [&](size_t b, size_t lo, size_t hi) {
        size_t* next = cursor.data() + b * n_groups;
        for (size_t i = lo; i < hi; ++i) {
            const Code c = code[i];
            if (c < invalid) groups[c][next[c]++] = static_cast<uint32_t>(i);
        }
    });
    return groups;
}

// The analytic sides first: their charts allocated in order (their texels
// in one allocation: growing the array would copy every texel splatted
// before), then built concurrently (each side in parallel within too),
// then recorded in order; then the mesh sides, one after another.
void IlluminationMaps::Builder::build_sides(const std::vector<IdList>& groups) {
    std::vector<AnalyticSide> analytic;
    for (uint32_t shape = 0; shape < scene.shapes.size(); ++shape) {
        const ShapeGeometry& g = scene.shapes[shape].geometry;
        if (is_triangle_shape(g)) continue;
        for (SurfaceSide side : {SurfaceSide::Front, SurfaceSide::Back}) {
            const IdList& ids = groups[2 * shape + static_cast<size_t>(side)];
            if (ids.empty()) continue;
            AnalyticSide a;
            a.shape = shape;
            a.side = side;
            a.ids = &ids;
            a.chart = analytic_chart(g);
            const double tpu =
                capped_tpu(std::span(&a.chart, 1), texels_per_unit[shape], cfg.max_texels);
            set_resolution(a.chart, resolution_for(a.chart, tpu));
            analytic.push_back(std::move(a));
        }
    }
    uint64_t analytic_texels = 0;
    for (const AnalyticSide& a : analytic) analytic_texels += a.chart.texels();
    maps.texels_.reserve(analytic_texels);
    for (AnalyticSide& a : analytic) a.index = add_chart(a.chart);  // no reallocation
    lap(phases().charts);
    tbb::parallel_for(
        size_t(0), analytic.size(), [&](size_t k) { build_analytic(analytic[k]); },
        tbb::simple_partitioner());
    lap_start = std::chrono::steady_clock::now();
    for (AnalyticSide& a : analytic) {
        IllumMapStats::Phases& p = phases();
        p.group += a.phases.group;
        p.radius += a.phases.radius;
        p.deposit += a.phases.deposit;
        p.finish += a.phases.finish;
        maps.stats_.photons_splatted += a.ids->size() - a.result.dropped;
        maps.stats_.texel_visits += a.result.visits;
        maps.stats_.photons_dropped += a.result.dropped;
        SurfaceMap map;
        map.chart = a.index;
        map.texels = a.chart.texels();
        add_surface(a.shape, a.side, map, a.totals, 1);
    }
    lap(phases().finish);

    for (uint32_t shape = 0; shape < scene.shapes.size(); ++shape) {
        const ShapeGeometry& g = scene.shapes[shape].geometry;
        if (!is_triangle_shape(g)) continue;
        // An instance's triangles in world space, while its sides build.
        std::optional<MeshGeometry> world;
        const MeshGeometry* mesh = std::get_if<MeshGeometry>(&g);
        std::optional<FaceWalker> walker;
        for (SurfaceSide side : {SurfaceSide::Front, SurfaceSide::Back}) {
            const auto& ids = groups[2 * shape + static_cast<size_t>(side)];
            if (ids.empty()) continue;
            throw_if_interrupted(interrupt, kPhase);
            maps.stats_.photons_splatted += ids.size();
            if (!walker) {
                if (!mesh) mesh = &world.emplace(world_mesh(std::get<InstanceGeometry>(g)));
                walker.emplace(*mesh);
                lap(phases().charts);
            }
            build_mesh(shape, *mesh, side, ids, *walker);
        }
    }
}

void IlluminationMaps::Builder::build() {
    const std::vector<IdList> groups = group_photons();
    maps.surface_of_.assign(2 * scene.shapes.size(), -1);
    lap(phases().group);
    build_sides(groups);
    maps.texels_.shrink_to_fit();
    maps.rows_.shrink_to_fit();
    maps.charts_.shrink_to_fit();
    lap(phases().finish);
    maps.stats_.surfaces = static_cast<uint32_t>(maps.surfaces_.size());
    maps.stats_.charts = static_cast<uint32_t>(maps.charts_.size());
    maps.stats_.texels = maps.texels_.size();
    maps.stats_.memory_bytes = maps.memory_bytes();
}

uint32_t IlluminationMaps::Builder::add_chart(const BuildChart& c) {
    Chart rec;
    std::copy(c.st_from_uv, c.st_from_uv + 6, rec.st_from_uv);
    rec.texel_base = maps.texels_.size();
    rec.row_base = static_cast<uint32_t>(maps.rows_.size());
    rec.nu = c.nu;
    rec.nv = c.nv;
    rec.periodic = c.periodic ? 1u : 0u;
    maps.rows_.insert(maps.rows_.end(), c.row_start.begin(), c.row_start.end());
    // Zero pages, touched first by the splat's tasks (mapping/zeroed_allocator.h).
    maps.texels_.resize(maps.texels_.size() + c.texels());
    maps.charts_.push_back(rec);
    return static_cast<uint32_t>(maps.charts_.size() - 1);
}

// The power (sum of E x true texel area) and area of a chart's texels in
// `rows`; with `lit` false the texels are known to be zero and are not read.
IlluminationMaps::Builder::SurfaceTotals IlluminationMaps::Builder::row_totals(const BuildChart& c,
                                                                               const Color* tex,
                                                                               RowRange rows,
                                                                               bool lit) {
    SurfaceTotals t;
    for (auto j = static_cast<uint32_t>(rows.lo); j <= rows.hi; ++j) {
        const uint32_t len = c.row_length(j);
        const Color* row = tex + c.row_start[j];
        const uint32_t uniform = uniform_texels(c, j);
        const double a = uniform > 0 ? true_texel_area(c, 0, j) : 0.0;
        t.area += a * uniform;
        if (lit) {
            double sum[3] = {0.0, 0.0, 0.0};
            // Four texels (twelve floats) at a time into six running sums of
            // two lanes each, whose lanes hold fixed channels.
            using Double2 = double __attribute__((vector_size(16)));
            Double2 acc[6] = {};
            const float* f = &row->r;
            uint32_t i = 0;
            for (; i + 4 <= uniform; i += 4, f += 12) {
                for (int m = 0; m < 6; ++m) acc[m] += Double2{double(f[2 * m]), double(f[2 * m + 1])};
            }
            // Lane l of sum m holds channel (2 m + l) mod 3.
            for (int m = 0; m < 6; ++m) {
                for (int l = 0; l < 2; ++l) sum[(2 * m + l) % 3] += acc[m][l];
            }
            for (; i < uniform; ++i) {
                for (int ch = 0; ch < 3; ++ch) sum[ch] += row[i][ch];
            }
            for (int ch = 0; ch < 3; ++ch) t.power[ch] += a * sum[ch];
        }
        for (uint32_t i = uniform; i < len; ++i) {
            const double ai = true_texel_area(c, i, j);
            if (lit) {
                for (int ch = 0; ch < 3; ++ch) t.power[ch] += ai * row[i][ch];
            }
            t.area += ai;
        }
    }
    return t;
}

// The surface side's map record, from the totals of its bands or charts
// summed in order.
void IlluminationMaps::Builder::add_surface(uint32_t shape, SurfaceSide side, SurfaceMap map,
                                            std::span<const SurfaceTotals> totals, uint32_t faces) {
    double power[3] = {0.0, 0.0, 0.0};
    for (const SurfaceTotals& t : totals) {
        for (int ch = 0; ch < 3; ++ch) power[ch] += t.power[ch];
        map.area += t.area;
    }
    map.power = Color(float(power[0]), float(power[1]), float(power[2]));
    map.faces = faces;
    maps.surface_of_[2 * size_t(shape) + static_cast<size_t>(side)] =
        static_cast<int32_t>(maps.surfaces_.size());
    maps.surfaces_.push_back(map);
}

// Totals of the surface side's charts (charts[k] is maps.charts_[first_chart + k]).
void IlluminationMaps::Builder::finish_surface(uint32_t shape, SurfaceSide side, SurfaceMap map,
                                               std::span<const BuildChart> charts,
                                               uint32_t first_chart) {
    std::vector<SurfaceTotals> totals(charts.size());
    tbb::parallel_for(size_t(0), charts.size(), [&](size_t k) {
        throw_if_interrupted(interrupt, kPhase);
        const BuildChart& c = charts[k];
        const Color* tex = maps.texels_.data() + maps.charts_[first_chart + k].texel_base;
        totals[k] = row_totals(c, tex, RowRange{0, int64_t(c.nv) - 1});
    });
    for (const BuildChart& c : charts) map.texels += c.texels();
    add_surface(shape, side, map, totals, static_cast<uint32_t>(charts.size()));
}

// Adaptive or fixed radii of an analytic side's photons, capped.
void IlluminationMaps::Builder::analytic_radii(const BuildChart& c, SortedSplats& s,
                                               float r_cap) const {
    if (!adaptive()) {
        const float r = clamp_radius(cfg.splat_radius, c, r_cap);
        for_blocks(s.splats.size(), [&](size_t k) { s.splats[k].r = r; });
        s.max_radius = r;
        return;
    }
    DensityPyramid pyramid(c, interrupt, kPhase);
    add_to_pyramid(s, pyramid, interrupt, kPhase);
    pyramid.finish();
    throw_if_interrupted(interrupt, kPhase);
    const auto k_min = static_cast<uint32_t>(cfg.adaptive_k);
    std::atomic<float> max_radius{0.0f};
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, s.splats.size(), kPhotonBlock),
        [&](const tbb::blocked_range<size_t>& range) {
            throw_if_interrupted(interrupt, kPhase);
            float block_max = 0.0f;
            for (size_t k = range.begin(); k < range.end(); ++k) {
                SideSplat& p = s.splats[k];
                const auto win = pyramid.query(p.st, k_min);
                p.r = clamp_radius(
                    cfg.radius_scale * density_radius(win.count, win.area, cfg.adaptive_k), c,
                    r_cap);
                block_max = std::max(block_max, p.r);
            }
            float seen = max_radius.load();
            while (block_max > seen && !max_radius.compare_exchange_weak(seen, block_max)) {
            }
        },
        tbb::simple_partitioner());
    s.max_radius = max_radius.load();
}

// Totals band by band of rows (bands no photon reached are not read).
std::vector<IlluminationMaps::Builder::SurfaceTotals> IlluminationMaps::Builder::band_totals(
    const BuildChart& c, const Color* tex, const std::vector<uint8_t>& lit) const {
    std::vector<SurfaceTotals> totals(lit.size());
    tbb::parallel_for(size_t(0), lit.size(), [&](size_t band) {
        throw_if_interrupted(interrupt, kPhase);
        const RowRange rows{int64_t(band) * kBandRows,
                            std::min<int64_t>(int64_t(band + 1) * kBandRows, c.nv) - 1};
        totals[band] = row_totals(c, tex, rows, lit[band] != 0);
    });
    return totals;
}

void IlluminationMaps::Builder::build_analytic(AnalyticSide& a) const {
    throw_if_interrupted(interrupt, kPhase);
    auto start = std::chrono::steady_clock::now();
    auto lap_into = [&](double& phase) { lap_from(start, phase); };
    const BuildChart& c = a.chart;
    SortedSplats splats = sort_splats(c, list.photons, *a.ids, mask, interrupt, kPhase);
    lap_into(a.phases.group);
    const Bounds3 bounds = shape_bounds(scene.shapes[a.shape].geometry);
    analytic_radii(c, splats, glm::length(bounds.hi - bounds.lo));
    lap_into(a.phases.radius);

    Color* tex = maps.texels_.data() + maps.charts_[a.index].texel_base;
    a.result = splat_sorted(c, tex, splats, cfg.kernel, cfg.coarse_levels, interrupt, kPhase);
    lap_into(a.phases.deposit);
    a.totals = band_totals(c, tex, a.result.lit);
    lap_into(a.phases.finish);
}

// Adaptive or fixed radii of a mesh side's photons (splats[k].chart set).
void IlluminationMaps::Builder::mesh_radii(const MeshGeometry& m, FaceWalker& walker,
                                           std::span<const uint32_t> ids,
                                           std::span<const uint32_t> face_photons,
                                           std::span<const BuildChart> charts,
                                           std::vector<Splat>& splats) {
    if (!adaptive()) {
        for (Splat& s : splats) s.r = cfg.splat_radius;
        return;
    }
    const auto k = static_cast<uint32_t>(cfg.adaptive_k);
    // Faces with fewer than k photons of their own take their density from
    // the faces around them, breadth first within the crease angle.
    std::vector<DensityPyramid::Window> around(charts.size());
    std::vector<bool> around_done(charts.size(), false);
    auto neighbourhood = [&](uint32_t chart) {
        if (around_done[chart]) return around[chart];
        const uint32_t f = charts[chart].face;
        const Vec3 nf = face_normal(m, f);
        walker.walk(
            f, [&](uint32_t g) { return glm::dot(face_normal(m, g), nf) >= kCreaseCos; },
            walk_buffer, kDensityFaces);
        DensityPyramid::Window w;
        for (uint32_t g : walk_buffer) {
            w.count += face_photons[g];
            w.area += m.triangle_areas[g];
            if (w.count >= k) break;
        }
        around_done[chart] = true;
        return around[chart] = w;
    };
    std::vector<std::optional<DensityPyramid>> pyramids(charts.size());
    for (size_t n = 0; n < ids.size(); ++n) {
        const BuildChart& c = charts[splats[n].chart];
        if (face_photons[c.face] < k) continue;
        auto& pyr = pyramids[splats[n].chart];
        if (!pyr) pyr.emplace(c, interrupt, kPhase);
        pyr->add(photon_st(c, list.photons, ids[n]));
    }
    for (auto& pyr : pyramids) {
        if (pyr) pyr->finish();
    }
    for (size_t n = 0; n < ids.size(); ++n) {
        poll();
        const uint32_t chart = splats[n].chart;
        DensityPyramid::Window w;
        if (pyramids[chart]) {
            w = pyramids[chart]->query(photon_st(charts[chart], list.photons, ids[n]), k);
        }
        if (w.count < k) w = neighbourhood(chart);
        splats[n].r = cfg.radius_scale * density_radius(w.count, w.area, cfg.adaptive_k);
    }
}

// The faces that photon s's footprint reaches from its own face: within r
// of it and turning by less than the crease angle from it; with
// `charted_only`, only faces that have charts.
void IlluminationMaps::Builder::reach(MeshBuild& b, const Splat& s, bool charted_only) {
    const MeshGeometry& m = b.mesh;
    const uint32_t f0 = b.charts[s.chart].face;
    const Vec3 n0 = face_normal(m, f0);
    b.walker.walk(
        f0,
        [&](uint32_t g) {
            if (charted_only && b.chart_of[g] == kNone) return false;
            if (glm::dot(face_normal(m, g), n0) < kCreaseCos) return false;
            const uint32_t* v = &m.indices[3 * size_t(g)];
            return point_triangle_distance2(s.x, m.positions[v[0]], m.positions[v[1]],
                                            m.positions[v[2]]) < s.r * s.r;
        },
        walk_buffer);
}

// Charts for the faces the footprints reach, then the resolution lowered
// again if they exceed max_texels.
void IlluminationMaps::Builder::add_reached_faces(MeshBuild& b, double tpu, float r_cap) {
    const size_t photon_faces = b.charts.size();
    for (const Splat& s : b.splats) {
        poll();
        reach(b, s, false);
        for (uint32_t g : walk_buffer) {
            if (b.chart_of[g] != kNone) continue;
            b.chart_of[g] = static_cast<uint32_t>(b.charts.size());
            b.charts.push_back(face_chart(b.mesh, g));
            set_resolution(b.charts.back(), resolution_for(b.charts.back(), tpu));
        }
    }
    if (b.charts.size() == photon_faces) return;
    const double fitted = capped_tpu(b.charts, tpu, cfg.max_texels);
    if (fitted >= tpu) return;
    for (BuildChart& c : b.charts) set_resolution(c, resolution_for(c, fitted));
    for (Splat& s : b.splats) s.r = clamp_radius(s.r, b.charts[s.chart], r_cap);
}

// Each photon over every charted face its footprint reaches, normalised
// over all of them.
void IlluminationMaps::Builder::splat_mesh(MeshBuild& b, std::span<const uint32_t> ids,
                                           uint32_t first) {
    auto texels_of = [&](uint32_t chart) {
        return maps.texels_.data() + maps.charts_[first + chart].texel_base;
    };
    for (size_t n = 0; n < b.splats.size(); ++n) {
        poll();
        const Splat& s = b.splats[n];
        // A masked photon (PowerMask) deposits nothing: its reach and mass
        // serve its own deposit only.
        if (s.power.is_black()) continue;
        reach(b, s, true);
        double mass = 0.0;
        for (uint32_t g : walk_buffer) {
            mass += footprint_mass(b.charts[b.chart_of[g]], s.x, s.r, cfg.kernel,
                                   &maps.stats_.texel_visits);
        }
        lap(phases().normalise);
        if (!(mass > 0.0)) {
            deposit_in_own_texel(b.charts[s.chart], texels_of(s.chart), ids[n], s.power);
            lap(phases().deposit);
            continue;
        }
        const Color scale = s.power / static_cast<float>(mass);
        for (uint32_t g : walk_buffer) {
            const uint32_t chart = b.chart_of[g];
            deposit(b.charts[chart], texels_of(chart), s.x, s.r, cfg.kernel, scale);
        }
        lap(phases().deposit);
    }
}

// `m`: the shape's triangles in world space (an instance's, world_mesh).
void IlluminationMaps::Builder::build_mesh(uint32_t shape, const MeshGeometry& m, SurfaceSide side,
                                           const IdList& ids, FaceWalker& walker) {
    const size_t n_faces = m.triangle_count();
    std::vector<uint32_t> face_photons(n_faces, 0);
    for (uint32_t id : ids) ++face_photons[list.photons.primitive(id)];

    // Charts of the faces with photons, at the density that fits max_texels.
    MeshBuild b{m, walker, {}, std::vector<uint32_t>(n_faces, kNone), {}};
    for (uint32_t f = 0; f < n_faces; ++f) {
        if (face_photons[f] == 0) continue;
        b.chart_of[f] = static_cast<uint32_t>(b.charts.size());
        b.charts.push_back(face_chart(m, f));
    }
    const double tpu = capped_tpu(b.charts, texels_per_unit[shape], cfg.max_texels);
    for (BuildChart& c : b.charts) set_resolution(c, resolution_for(c, tpu));
    lap(phases().charts);

    b.splats.resize(ids.size());
    for (size_t n = 0; n < ids.size(); ++n) {
        const uint32_t id = ids[n];
        b.splats[n] = {list.photons.position(id), mask.power(list.photons, id), 0.0f,
                       b.chart_of[list.photons.primitive(id)]};
    }
    mesh_radii(m, walker, ids, face_photons, b.charts, b.splats);
    lap(phases().radius);
    const Bounds3 bounds = shape_bounds(m);
    const float r_cap = glm::length(bounds.hi - bounds.lo);
    for (Splat& s : b.splats) s.r = clamp_radius(s.r, b.charts[s.chart], r_cap);
    add_reached_faces(b, tpu, r_cap);

    const uint32_t first = static_cast<uint32_t>(maps.charts_.size());
    for (const BuildChart& c : b.charts) add_chart(c);
    lap(phases().charts);
    splat_mesh(b, ids, first);

    // Open-addressing table face -> chart, at most half full.
    SurfaceMap map;
    map.mesh = true;
    uint32_t capacity = 2;
    while (capacity < 2 * b.charts.size()) capacity *= 2;
    map.slot_base = static_cast<uint32_t>(maps.slots_.size());
    map.slot_mask = capacity - 1;
    maps.slots_.resize(maps.slots_.size() + capacity);
    for (size_t k = 0; k < b.charts.size(); ++k) {
        uint32_t h = face_hash(b.charts[k].face) & map.slot_mask;
        while (maps.slots_[map.slot_base + h].key != 0) h = (h + 1) & map.slot_mask;
        maps.slots_[map.slot_base + h] = {b.charts[k].face + 1, first + static_cast<uint32_t>(k)};
    }
    finish_surface(shape, side, map, b.charts, first);
    lap(phases().finish);
}

// ================================================================== lookups

const IlluminationMaps::SurfaceMap* IlluminationMaps::find(uint32_t shape, SurfaceSide side) const {
    const size_t key = 2 * size_t(shape) + static_cast<size_t>(side);
    if (key >= surface_of_.size() || surface_of_[key] < 0) return nullptr;
    return &surfaces_[static_cast<size_t>(surface_of_[key])];
}

const IlluminationMaps::Chart* IlluminationMaps::find_chart(const SurfaceMap& m,
                                                            uint32_t primitive) const {
    if (!m.mesh) return &charts_[m.chart];
    if (primitive == kNone) return nullptr;
    for (uint32_t h = face_hash(primitive) & m.slot_mask;; h = (h + 1) & m.slot_mask) {
        const FaceSlot& slot = slots_[m.slot_base + h];
        if (slot.key == primitive + 1) return &charts_[slot.chart];
        if (slot.key == 0) return nullptr;
    }
}

bool IlluminationMaps::chart_st(const Chart& c, Vec2 uv, float* s_out, float* t_out) {
    const float* m = c.st_from_uv;
    const float s = m[0] * uv.x + m[1] * uv.y + m[2];
    const float t = m[3] * uv.x + m[4] * uv.y + m[5];
    if (!(std::isfinite(s) && std::isfinite(t))) return false;
    *s_out = c.periodic ? s - std::floor(s) : clamp01(s);
    *t_out = clamp01(t);
    return true;
}

Color IlluminationMaps::sample(const Chart& c, Vec2 uv) const {
    float s, t;
    if (!chart_st(c, uv, &s, &t)) return {};
    const float x = s * c.nu - 0.5f, y = t * c.nv - 0.5f;
    const float xf = std::floor(x), yf = std::floor(y);
    const float fx = x - xf, fy = y - yf;
    const int i = static_cast<int>(xf), j = static_cast<int>(yf);  // >= -1
    const int nu = static_cast<int>(c.nu), last_row = static_cast<int>(c.nv) - 1;
    const uint32_t* rows = rows_.data() + c.row_base;
    const Color* tex = texels_.data() + c.texel_base;
    auto row = [&](int jj) {
        const uint32_t start = rows[jj];
        const int len = static_cast<int>(rows[jj + 1] - start);
        int i0 = i, i1 = i + 1;
        if (c.periodic) {
            if (i0 < 0) i0 = nu - 1;
            if (i1 >= nu) i1 = 0;
        } else {
            i0 = std::clamp(i0, 0, len - 1);
            i1 = std::clamp(i1, 0, len - 1);
        }
        return tex[start + i0] * (1.0f - fx) + tex[start + i1] * fx;
    };
    return row(std::max(j, 0)) * (1.0f - fy) + row(std::min(j + 1, last_row)) * fy;
}

IlluminationMaps::TexelView IlluminationMaps::nearest_texel(const Chart& c, Vec2 uv) const {
    float s, t;
    if (!chart_st(c, uv, &s, &t)) return {};
    const int j = std::min(static_cast<int>(t * c.nv), static_cast<int>(c.nv) - 1);
    const uint32_t* rows = rows_.data() + c.row_base;
    const int len = static_cast<int>(rows[j + 1] - rows[j]);
    const int i = std::clamp(static_cast<int>(s * c.nu), 0, len - 1);
    return {texels_[c.texel_base + rows[j] + i], ((i + j) & 1) != 0, true};
}

IlluminationMaps::TexelView IlluminationMaps::texel_view(uint32_t shape, uint32_t primitive,
                                                         Vec2 uv, SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    if (!m) return {};
    const Chart* c = find_chart(*m, primitive);
    return c ? nearest_texel(*c, uv) : TexelView{};
}

Color IlluminationMaps::irradiance(uint32_t shape, uint32_t primitive, Vec2 uv,
                                   SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    if (!m) return {};
    const Chart* c = find_chart(*m, primitive);
    return c ? sample(*c, uv) : Color();
}

bool IlluminationMaps::has_map(uint32_t shape, SurfaceSide side) const {
    return find(shape, side) != nullptr;
}

bool IlluminationMaps::has_map(uint32_t shape, uint32_t primitive, SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    return m && find_chart(*m, primitive) != nullptr;
}

uint32_t IlluminationMaps::mapped_faces(uint32_t shape, SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    return m ? m->faces : 0;
}

uint64_t IlluminationMaps::texel_count(uint32_t shape, SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    return m ? m->texels : 0;
}

void IlluminationMaps::add(const IlluminationMaps& other) {
    CHECK(other.surface_of_ == surface_of_ && other.surfaces_.size() == surfaces_.size() &&
          other.charts_.size() == charts_.size() && other.rows_ == rows_ &&
          other.slots_.size() == slots_.size() && other.texels_.size() == texels_.size());
    for (size_t i = 0; i < charts_.size(); ++i) {
        CHECK(charts_[i].texel_base == other.charts_[i].texel_base && charts_[i].nu == other.charts_[i].nu &&
              charts_[i].nv == other.charts_[i].nv);
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, texels_.size(), 1 << 16), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) texels_[i] += other.texels_[i];
    });
    for (size_t i = 0; i < surfaces_.size(); ++i) surfaces_[i].power += other.surfaces_[i].power;
    stats_.build_seconds += other.stats_.build_seconds;
}

Color IlluminationMaps::integrated_power(uint32_t shape, SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    return m ? m->power : Color();
}

double IlluminationMaps::texel_area(uint32_t shape, SurfaceSide side) const {
    const SurfaceMap* m = find(shape, side);
    return m ? m->area : 0.0;
}

size_t IlluminationMaps::memory_bytes() const {
    return sizeof(*this) + surface_of_.capacity() * sizeof(int32_t) +
           surfaces_.capacity() * sizeof(SurfaceMap) + charts_.capacity() * sizeof(Chart) +
           slots_.capacity() * sizeof(FaceSlot) + rows_.capacity() * sizeof(uint32_t) +
           texels_.capacity() * sizeof(Color);
}

std::string IlluminationMaps::summary() const {
    std::ostringstream out;
    out << "illumination maps: " << stats_.surfaces << " surface sides, " << stats_.charts
        << " charts, " << stats_.texels << " texels, " << memory_bytes() / 1024.0 / 1024.0
        << " MiB, " << stats_.photons_splatted << " photons splatted";
    if (stats_.photons_dropped > 0) out << " (" << stats_.photons_dropped << " invalid dropped)";
    out << ", built in " << stats_.build_seconds << " s";
    return out.str();
}

}  // namespace caustica
