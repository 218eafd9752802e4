// Illumination-map charts (mapping/illumination_map.h, "Charts"): the
// texel grid of each surface side in its own parameter space, its
// resolution, the true area of each texel and a photon's chart coordinates.
// Internal to the illumination maps.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "core/math.h"
#include "core/shapes.h"
#include "mapping/photons.h"

namespace caustica::illum_detail {

// Parallelogram: a quad whose two halves are one affine map (the texels of
// both halves alike, one piece per footprint).
enum class ChartKind : uint8_t { Sphere, Quad, Parallelogram, Disk, Cylinder, Face };

// p(s, t) = o + s a + t b.
struct Affine {
    Vec3 o{0.0f}, a{0.0f}, b{0.0f};
    float aa = 0.0f, ab = 0.0f, jac = 0.0f;  // a.a, a.b, |a x b| (det of the metric = jac^2)
    // Derived, for the footprints' per-photon set-up (no division there):
    // b.b, 1 / jac^2, 1 / a.a, sqrt(a.a) / jac and sqrt(b.b) / jac (a
    // footprint ellipse's half-extents in t and s over its radius in the
    // plane); 0 where jac or a.a is 0.
    float bb = 0.0f, inv_det = 0.0f, inv_aa = 0.0f, half_scale = 0.0f, half_scale_s = 0.0f;

    static Affine make(const Vec3& o, const Vec3& a, const Vec3& b) {
        Affine p{o, a, b};
        p.aa = glm::dot(a, a);
        p.ab = glm::dot(a, b);
        p.jac = glm::length(glm::cross(a, b));
        p.bb = glm::dot(b, b);
        if (p.jac > 0.0f) {
            p.inv_det = 1.0f / (p.jac * p.jac);
            p.half_scale = std::sqrt(p.aa) / p.jac;
            p.half_scale_s = std::sqrt(p.bb) / p.jac;
        }
        if (p.aa > 0.0f) p.inv_aa = 1.0f / p.aa;
        return p;
    }
    Vec3 point(float s, float t) const { return o + s * a + t * b; }
    // Parameters of the point of the plane nearest x (jac > 0).
    Vec2 project(const Vec3& x) const {
        const Vec3 d = x - o;
        const float da = glm::dot(d, a), db = glm::dot(d, b);
        return {(bb * da - ab * db) * inv_det, (aa * db - ab * da) * inv_det};
    }
};

// A row's span [first, last] of cells or texels (none where first > last).
struct Span {
    uint32_t first = 1, last = 0;
    bool empty() const { return first > last; }
    // The smallest span holding both.
    Span joined(Span o) const {
        if (empty()) return o;
        if (o.empty()) return *this;
        return {std::min(first, o.first), std::max(last, o.last)};
    }
};

// A chart while it is built: geometry, lattice and per-row/column tables.
// Texel (i, j) spans s in [i, i + 1] / nu and t in [j, j + 1] / nv.
struct BuildChart {
    ChartKind kind = ChartKind::Quad;
    uint32_t face = 0;  // meshes
    uint32_t nu = 1, nv = 1;
    float inv_nu = 1.0f, inv_nv = 1.0f;  // 1 / nu, 1 / nv (set_resolution)
    bool periodic = false;            // s wraps (sphere, disk, cylinder)
    double len_s = 0.0, len_t = 0.0;  // world length of the parameter directions
    double area = 0.0;                // true area of the surface (face)
    float st_from_uv[6] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f};
    Affine lower, upper;  // quad: the halves s + t <= 1 and beyond; parallelogram, face: lower
    Vec3 centre{0.0f};    // sphere and disk centre, cylinder base
    Frame frame;          // disk: normal as z; cylinder: axis as z
    float radius = 0.0f, height = 0.0f;
    float spacing = 0.0f;                 // largest texel side, world units
    double cell_area = 0.0;               // texel area: quad and face below the diagonal, cylinder;
                                          // disk: dphi / 2 (R / nv)^2, times 2 j + 1 for row j
    double upper_cell_area = 0.0;         // quad: texel area beyond the diagonal
    std::vector<uint32_t> row_start;      // nv + 1 entries
    std::vector<float> row_cos, row_sin;  // sphere: cos, sin theta of each row
    std::vector<double> row_area;         // sphere: texel area of each row
    std::vector<float> col_cos, col_sin;  // periodic charts: cos, sin phi of each column

    uint32_t row_length(uint32_t j) const { return row_start[j + 1] - row_start[j]; }
    uint32_t texels() const { return row_start.back(); }
};

// The chart of a sphere, quad, disk or cylinder, before its lattice is set.
BuildChart analytic_chart(const ShapeGeometry& g);

// A mesh face's chart: s and t are the barycentrics of the two vertices
// after the corner whose edges are closest to perpendicular, and a lookup's
// uv maps to them affinely (the identity on barycentrics, or the inverse of
// the face's UV triangle).
BuildChart face_chart(const MeshGeometry& m, uint32_t f);

struct Resolution {
    uint32_t nu = 1, nv = 1;
    uint64_t texels = 1;
};

// The lattice of a chart at `tpu` texels per unit of length.
Resolution resolution_for(const BuildChart& c, double tpu);

// The texel density at most `tpu` that keeps the charts within max_texels
// (every chart keeps at least one texel).
double capped_tpu(std::span<const BuildChart> charts, double tpu, uint64_t max_texels);

// Sets the chart's lattice and its per-row and per-column tables.
void set_resolution(BuildChart& c, const Resolution& r);

// Area of a quad's or face's texel (i, j) that the diagonal s + t = 1 cuts.
double cut_texel_area(const BuildChart& c, uint32_t i, uint32_t j);

// True area of the part of texel (i, j) on the surface, for a chart of kind Kind.
template <ChartKind Kind>
[[gnu::always_inline]] inline double texel_area_of(const BuildChart& c, uint32_t i, uint32_t j) {
    if constexpr (Kind == ChartKind::Sphere) {
        return c.row_area[j];
    } else if constexpr (Kind == ChartKind::Disk) {
        return c.cell_area * (2.0 * j + 1.0);
    } else if constexpr (Kind == ChartKind::Cylinder || Kind == ChartKind::Parallelogram) {
        return c.cell_area;
    } else {
        // Below the diagonal: (i + 1) / nu + (j + 1) / nv <= 1; wholly
        // beyond it (quads): i / nu + j / nv >= 1.
        const uint64_t nn = uint64_t(c.nu) * c.nv;
        if (uint64_t(i + 1) * c.nv + uint64_t(j + 1) * c.nu <= nn) return c.cell_area;
        if (Kind == ChartKind::Quad && uint64_t(i) * c.nv + uint64_t(j) * c.nu >= nn) {
            return c.upper_cell_area;
        }
        return cut_texel_area(c, i, j);
    }
}

// Whether every texel of a chart of kind Kind has the same area (cell_area).
template <ChartKind Kind>
constexpr bool uniform_texel_area =
    Kind == ChartKind::Cylinder || Kind == ChartKind::Parallelogram;

// True area of the part of texel (i, j) on the surface.
[[gnu::always_inline]] inline double true_texel_area(const BuildChart& c, uint32_t i, uint32_t j) {
    switch (c.kind) {
        case ChartKind::Sphere: return texel_area_of<ChartKind::Sphere>(c, i, j);
        case ChartKind::Disk: return texel_area_of<ChartKind::Disk>(c, i, j);
        case ChartKind::Cylinder: return texel_area_of<ChartKind::Cylinder>(c, i, j);
        case ChartKind::Parallelogram: return texel_area_of<ChartKind::Parallelogram>(c, i, j);
        case ChartKind::Quad: return texel_area_of<ChartKind::Quad>(c, i, j);
        case ChartKind::Face: return texel_area_of<ChartKind::Face>(c, i, j);
    }
    return 0.0;
}

// The texels at the start of row j that all have the row's first texel's
// area: the whole row but for a quad's or face's texels at and beyond its
// diagonal.
inline uint32_t uniform_texels(const BuildChart& c, uint32_t j) {
    const uint32_t len = c.row_length(j);
    if (c.kind != ChartKind::Quad && c.kind != ChartKind::Face) return len;
    const uint64_t nn = uint64_t(c.nu) * c.nv, jj = uint64_t(j + 1) * c.nu;
    return jj > nn ? 0 : static_cast<uint32_t>(std::min<uint64_t>(len, (nn - jj) / c.nv));
}

// The chart coordinates of a photon: from its uv, or for a face from its
// position (robust whether or not the mesh has UVs).
Vec2 photon_st(const BuildChart& c, const PhotonRecords& photons, size_t i);

}  // namespace caustica::illum_detail
