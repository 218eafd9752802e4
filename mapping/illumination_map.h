// Illumination maps (docs/design.md, "The transport split"): the caustic photons
// of a PhotonList splatted into texel grids attached to the surfaces they
// landed on, so that the gathering pass can read caustic irradiance at any
// diffuse vertex with an O(1) bilinear fetch instead of a photon search.
//
// Charts. Each surface side that holds photons gets texels in the surface's
// own parameter space (core/shapes.h, SurfacePoint::uv):
//
// | shape    | grid over                        | texels along the two directions      |
// |----------|----------------------------------|--------------------------------------|
// | sphere   | (phi / 2pi, theta / pi)          | 2 pi R tpu (periodic) x pi R tpu     |
// | quad     | its (u, v)                       | longer of each pair of opposite edges|
// | disk     | (phi / 2pi, r / radius)          | 2 pi R tpu (periodic) x R tpu        |
// | cylinder | (phi / 2pi, height fraction)     | 2 pi R tpu (periodic) x height tpu   |
// | mesh     | one grid per face (Ptex-style), over the barycentrics of the face's   |
// |          | two edges from its most right-angled corner; rows end at the          |
// |          | hypotenuse, so a face holds about half its bounding parallelogram     |
//
// tpu is `texels_per_unit`, lowered for the whole surface side when it would
// exceed `max_texels` (every face keeps at least one texel). A sliver face
// holds at most four times the texels its area asks for. Meshes are
// addressed by their barycentrics even when they have UVs (a lookup inverts
// the face's UV triangle), so overlapping or mirrored UVs do no harm. A
// quad's texels lie on two affine halves, below and beyond its diagonal
// u + v = 1 (core/shapes.h); when the two are one map (a parallelogram, as
// rectangles are), the chart is one affine piece, all its texels of one
// area, and its footprints are the cheapest to visit.
//
// Splatting. A texel holds irradiance E (W/m^2) at its centre:
//
//   E(c) = sum_i Phi_i K(|c - x_i|, r_i) / N_i,
//
// with K a normalised 2D kernel (mapping/kernels.h) of the WORLD-space
// distance, so that stretched parameterisations (sphere poles, disk centre)
// are not distorted, and N_i the sum, over the texels the footprint covers
// on every chart it reaches, of K(|c - x_i|, r_i) x (true area of the
// texel's part on the surface): the midpoint rule for the kernel's integral
// over the surface, about 1 away from borders. Dividing by it makes each
// photon deposit exactly Phi_i however coarse the lattice, so that
//
//   sum over texels of E x (true texel area) = sum_i Phi_i  (to rounding).
//
// The price is paid at borders (a quad's edges, a disk's rim, a cylinder's
// ends, a mesh's open edges and creases beyond 60 degrees): a kernel cut by
// a border is renormalised onto the surface, so a uniform caustic reads
// 0.69 of its value at a straight border, 1.10 at 0.75 r inside and within
// 2 % beyond 1.25 r (Epanechnikov, integrated in 2D). A plainly truncated
// kernel would read 0.5 at the border, lose energy there, and lose most of
// it on surfaces narrower than the footprint. On meshes a footprint spreads
// over every face within r of the photon that turns by less than 60 degrees
// from the photon's face, breadth first through shared vertices, so faces
// meet without seams; such faces get texels too (faces out of every
// photon's reach get none).
//
// Footprint radius r_i: `splat_radius`, or, when it is 0, adaptive: the
// radius whose disc holds `adaptive_k` photons at the local photon density
// rho, r = sqrt(k / (pi rho)). rho comes from a pyramid of photon counts and
// true areas over each chart's lattice (base cells 2 x 2 texels, each level
// halving the resolution): the smallest 2 x 2-cell window around the photon
// holding at least k photons gives rho = count / area (counts summed up the
// levels only over each row's span of cells with photons; where a texel's
// area depends on its row alone, every analytic chart but a trapezoid, a
// window's area comes from the rows' prefix sums). A mesh face whose
// whole grid holds fewer than k continues over its neighbours (at most 256
// faces, breadth first). r is capped at sqrt(A / pi) for A the area
// consulted, and is never below 1.5 texel spacings, so that every footprint
// covers texels. The estimate's relative standard error at a texel is about
// sqrt((1 + s_K^2) / n), n the photons in its footprint (s_K^2 as in
// mapping/photon_map.h: 1/3 for Epanechnikov).
//
// Coarse lattices. Where photons are sparse against the texels (a faint
// caustic's skirt, a first round's few photons on fine texels), adaptive
// footprints grow to hundreds of texels each, and visiting them all would
// cost k texel visits per texel of lit surface. An analytic side's chart
// therefore has coarser lattices over the same chart coordinates, each
// halving the last along both directions (down to 4 x 4): a footprint whose
// radius spans 4 texel spacings of one is splatted into the coarsest such
// lattice, normalised there as above, so that it visits between about 50 and
// 200 texels whatever its size. Each coarse lattice is then added to the
// next finer one once per build, from the coarsest down: bilinear
// interpolation of its irradiance at the finer centres (linear extrapolation
// beyond the outermost centres, towards the borders; periodic directions
// wrap), which keeps a uniform irradiance uniform, then scaled per channel
// so that the power is kept (sum of E x area the same before and after, to
// rounding, but for an extrapolation below zero near a border, clamped);
// only over each coarse row's span of non-zero texels, four finer texels at
// a time. The
// interpolation widens a coarse footprint by a tent of one coarse spacing, a
// quarter of its radius at most (its variance by 6 %; 8 % through every
// level below it). The cost is the coarse footprints plus about 8 operations
// per finer texel of rows the coarse lattice lit. A Gaussian spot of 20 000
// photons at 1024 texels per unit has the same squared error as through the
// fine lattice alone, with a third of the visits (test IllumMapCoarse). Mesh
// faces, whose footprints span several faces, are splatted at their own
// resolution.
//
// Sides. A diffuse surface is lit on both sides, and a caustic on one side
// of a table top or a wall must not show on the other, so the two sides
// (front: the outward normal's side) have separate maps.
//
// Cost: 12 bytes per texel (one Color) and 4 per texel row, plus per mesh
// face with texels a 48-byte chart record and two 8-byte hash slots; a
// lookup is one hash probe for meshes, then four texel reads. Building
// visits each photon's footprint once on an analytic side (its texels'
// kernel values kept for the deposit while their mass is summed, as runs
// of consecutive texels of a row; on a parallelogram, the commonest
// receiver, a footprint whose texel centres lie within 32 columns is one
// box of 4 to 32 columns over its rows, its kernel values (zero outside the
// footprint) computed for the whole box, and a wider one's row runs are the
// centres inside its ellipse in chart coordinates, four rows' ends at a
// time; kernel values and deposits go four texels at a time), twice on
// a mesh (normalisation, deposit), so that in adaptive mode it costs about
// k texel visits per texel of lit surface (2 k on meshes), and on an
// analytic side at most about 200 per photon through the coarse lattices
// (IllumMapStats::texel_visits; `caustica bench illummap`), and 36 bytes
// per photon of an analytic side while it is built, plus the coarse
// lattices' texels (a third of the fine ones at most) when they are used.
//
// The build is parallel and deterministic: the same maps bit for bit for
// any thread count. Photons are grouped by surface side in parallel blocks
// of the list (a stable counting sort, each photon's group kept between its
// two passes in a byte where the scene has up to 127 shapes). The analytic sides' charts are
// allocated in the scene's order; the sides are then built concurrently,
// each in parallel within as below (a room's walls fill the threads a
// concentrated caustic on its floor leaves idle), and recorded in order;
// the mesh sides follow. An analytic side's photons are then
// copied, with their chart coordinates, into the order of bands of 16
// texel rows and within a band tiles of 64 texel columns (list order within
// a tile; again a stable counting sort in blocks, each pass fetching the
// photon records 16 ahead: a side's photons lie scattered through the list
// where many surfaces share it), so that the density
// pyramid's cells and the texels that consecutive photons touch stay in
// cache: the texel array of a large floor is hundreds of MiB. The pyramid
// counts a band's photons in its own cells, band by band in parallel;
// radii are queried in parallel blocks. The splat takes the bands in three
// rounds (bands 0, 3, 6, ..., then 1, 4, ..., then 2, 5, ...), the bands of
// a round in parallel, each taking its photons in sorted order (a band of
// more than 16 384 photons, as a concentrated caustic makes, in chunks of
// 16 384 in parallel: the first into the texels, each other into a buffer
// of the band's reach over its tiles' columns and one tile either side,
// added in chunk order; a footprint beyond its chunk's buffer is set aside
// as the wide ones are); a footprint
// reaching beyond its band's two neighbours is set aside, and those are
// splatted last, band by band of the rows they reach, each band depositing
// in its own rows only (with coarse lattices a footprint spans fewer than 8
// spacings of its lattice, so only the coarsest lattice's can reach that
// far; bands of 16 rows spread a concentrated caustic over more parallel
// tasks than bands of 32 did). The coarse lattices are splatted the same
// way, one after the other, and added to the finer ones row by row in
// parallel. Every texel thus sums its terms in an order fixed
// by the sorted order, whatever the threads; totals are summed per band,
// then over bands in order. Mesh sides are splatted serially (their
// footprints walk the face graph). The texel array and the sorted photons
// come from zero pages (mapping/zeroed_allocator.h), in huge pages where the
// system allows, first touched by the tasks that fill them.
//
// Parameters ([illummap] in passes.toml):
//
// | key             | default        | meaning                                           |
// |-----------------|----------------|---------------------------------------------------|
// | texels_per_unit | 256            | texels per scene unit of length along each        |
// |                 |                | parameter direction, in (0, 1e6]                  |
// | max_texels      | 4000000        | most texels per surface side, 1..1e9              |
// | receivers       | {}             | texels_per_unit of particular receivers, by shape |
// |                 |                | name or "#N": { table = 1600, "#3" = 200 }        |
// | splat_radius    | 0              | kernel radius in scene units, >= 0; 0: adaptive   |
// | adaptive_k      | 32             | photons per adaptive footprint, 1..65536          |
// | kernel          | "epanechnikov" | "uniform", "cone", "epanechnikov" or "biweight"   |
//
//   [illummap]
//   texels_per_unit = 256
//   adaptive_k = 64
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/color.h"
#include "core/math.h"
#include "core/scene.h"
#include "mapping/kernels.h"
#include "mapping/photons.h"
#include "mapping/zeroed_allocator.h"

namespace caustica {

struct IllumMapConfig {
    // The ranges of the table above.
    static constexpr double kMaxTexelsPerUnit = 1e6;
    static constexpr int64_t kMaxTexels = 1'000'000'000;
    static constexpr double kMaxSplatRadius = 1e30;
    static constexpr int64_t kMaxAdaptiveK = 65536;

    float texels_per_unit = 256.0f;   // texels per scene unit of length
    bool texels_per_unit_auto = false;  // "auto": the planner chooses (passes/render_plan.h)
    // The density of particular receivers, by shape name (every shape of
    // that name; "shape N" for an unnamed shape N) or "#N" (shape N
    // alone): `receivers` in passes.toml.
    // `file` and `line` name the entry in errors (texels_by_shape).
    struct Receiver {
        std::string name;
        float texels_per_unit = 0.0f;
        std::string file;
        int line = 0;
        bool operator==(const Receiver&) const = default;
    };
    std::vector<Receiver> receivers;
    uint32_t max_texels = 4'000'000;  // per surface side
    float splat_radius = 0.0f;        // world-space kernel radius, scene units; 0 = adaptive
    int adaptive_k = 32;              // photons per adaptive footprint
    KernelType kernel = KernelType::Epanechnikov;
    // Factor on every adaptive footprint radius, in (0, 1]: set by
    // progressive rendering (passes/render_job.h), not read from passes.toml.
    float radius_scale = 1.0f;
    // Wide footprints splatted into coarser lattices ("Coarse lattices"
    // above); false splats every footprint into the texels themselves
    // (`caustica bench illummap --fine-only`), not read from passes.toml.
    bool coarse_levels = true;

    // Throws InputError for impossible values (passes.toml is read and
    // checked by passes/pass_config.cpp).
    void validate() const;
    // Every density by 1 / s (progressive rounds' refinement), each at most
    // kMaxTexelsPerUnit.
    void refine_texels(float s);
};

// The texel density of every shape of `scene`: the last `receivers` entry
// naming the shape, else
// texels_per_unit. Throws InputError naming the entry's file and line for a
// name no shape of the scene has.
std::vector<float> texels_by_shape(const Scene& scene, const IllumMapConfig& config);
// (receiver_name and the "#N" names: core/scene.h, ShapeNames.)

// The side of a surface: Front is the side its outward geometric normal
// (core/shapes.h) points to.
enum class SurfaceSide : uint8_t { Front = 0, Back = 1 };

// The side that direction w (e.g. wo, or a photon's wi) lies on.
inline SurfaceSide side_of(const Vec3& ng, const Vec3& w) {
    return glm::dot(ng, w) >= 0.0f ? SurfaceSide::Front : SurfaceSide::Back;
}

struct IllumMapStats {
    uint32_t surfaces = 0;  // surface sides with a map
    uint32_t charts = 0;    // texel grids: one per analytic side, one per mesh face side
    uint64_t texels = 0;
    uint64_t photons_splatted = 0;
    uint64_t photons_dropped = 0;  // invalid records (shape, face, power or position)
    size_t memory_bytes = 0;
    double build_seconds = 0.0;
    // Footprint texels visited, once per photon (a mesh's deposit visits as
    // many again; a narrow footprint on a parallelogram visits its whole box,
    // the texels beyond the footprint with a weight of 0).
    uint64_t texel_visits = 0;
    // Time of the build's phases, in seconds: wall time, but for the
    // analytic sides, built concurrently, whose phases are each side's own
    // wall time summed over the sides (so that with several sides the
    // phases can sum to more than build_seconds).
    struct Phases {
        double group = 0.0;      // photons checked, grouped by surface side, sorted by tile
        double radius = 0.0;     // adaptive radii: density pyramids and their queries
        double charts = 0.0;     // charts, their lattices, footprint reach, texel allocation
        double normalise = 0.0;  // each footprint's kernel mass (mesh sides)
        double deposit = 0.0;    // each footprint's deposit (analytic sides: with its mass)
        double finish = 0.0;     // per-surface totals, lookup tables
    } phases;
};

class IlluminationMaps {
public:
    IlluminationMaps() = default;  // no maps: every lookup is zero
    // Builds the maps; polls `interrupt` every few thousand photons and
    // throws Interrupted when it is set. `mask` gives the power each photon
    // deposits (PowerMask: one light group's maps); every photon counts in
    // the charts and the adaptive footprints either way, so that maps built
    // from one list under different masks have the same texels.
    IlluminationMaps(const Scene& scene, const PhotonList& photons, const IllumMapConfig& config,
                     const std::atomic<bool>* interrupt = nullptr, const PowerMask& mask = {});

    // Adds the texels of `other`, built from the same photons and
    // configuration under another mask (the same charts and texels, which
    // it checks): the maps of the union of the masks' photons. Their
    // statistics' photon counts are this map's; their build seconds add.
    void add(const IlluminationMaps& other);

    // Caustic irradiance E (W/m^2) on `side` of a shape at surface
    // coordinates uv (core/shapes.h, SurfacePoint::uv; `primitive` is the
    // triangle of a mesh), bilinearly filtered; zero where no map exists.
    // For reflection toward wo, side = side_of(ng, wo); the reflected
    // caustic radiance of a diffuse surface is albedo / pi times this.
    Color irradiance(uint32_t shape, uint32_t primitive, Vec2 uv, SurfaceSide side) const;

    // The texel itself, unfiltered, for showing the texel grid: its
    // irradiance, the parity of its (column + row) and whether a map holds it.
    struct TexelView {
        Color E;
        bool odd = false;
        bool mapped = false;
    };
    TexelView texel_view(uint32_t shape, uint32_t primitive, Vec2 uv, SurfaceSide side) const;

    bool has_map(uint32_t shape, SurfaceSide side) const;
    // Whether a mesh face has texels (for other shapes: has_map).
    bool has_map(uint32_t shape, uint32_t primitive, SurfaceSide side) const;
    uint32_t mapped_faces(uint32_t shape, SurfaceSide side) const;  // 1 for analytic shapes
    uint64_t texel_count(uint32_t shape, SurfaceSide side) const;
    // Sum over the side's texels of E x true texel area (W): the power
    // splatted there, for checks of energy conservation.
    Color integrated_power(uint32_t shape, SurfaceSide side) const;
    // Sum of the true areas of those texels' parts on the surface.
    double texel_area(uint32_t shape, SurfaceSide side) const;

    const IllumMapStats& stats() const { return stats_; }
    size_t memory_bytes() const;
    std::string summary() const;

private:
    struct Chart {
        float st_from_uv[6];  // s = [0] u + [1] v + [2], t = [3] u + [4] v + [5]
        uint64_t texel_base;  // first texel in texels_
        uint32_t row_base;    // first of nv + 1 row starts in rows_ (relative to texel_base)
        uint32_t nu, nv;      // texels along s (longest row), rows along t
        uint32_t periodic;    // s wraps around
    };
    struct FaceSlot {
        uint32_t key = 0;  // face + 1; 0: empty
        uint32_t chart = 0;
    };
    struct SurfaceMap {
        bool mesh = false;
        uint32_t chart = 0;      // analytic shapes
        uint32_t slot_base = 0;  // meshes: open-addressing table in slots_
        uint32_t slot_mask = 0;
        uint32_t faces = 0;
        uint64_t texels = 0;
        Color power;        // W
        double area = 0.0;  // m^2
    };
    struct Builder;

    const SurfaceMap* find(uint32_t shape, SurfaceSide side) const;
    const Chart* find_chart(const SurfaceMap& m, uint32_t primitive) const;
    // The chart coordinates (s, t) in [0, 1]^2 of surface coordinates uv
    // (wrapped when periodic); false for non-finite ones.
    static bool chart_st(const Chart& c, Vec2 uv, float* s, float* t);
    Color sample(const Chart& c, Vec2 uv) const;
    TexelView nearest_texel(const Chart& c, Vec2 uv) const;

    std::vector<int32_t> surface_of_;  // 2 * shape + side -> index into surfaces_, or -1
    std::vector<SurfaceMap> surfaces_;
    std::vector<Chart> charts_;
    std::vector<FaceSlot> slots_;
    std::vector<uint32_t> rows_;
    std::vector<Color, ZeroedAllocator<Color>> texels_;  // only grows (zeroed_allocator.h)
    IllumMapStats stats_;
};

}  // namespace caustica
