#include "mapping/illumination_footprint.h"

#include <cassert>
#include <cmath>
#include <cstring>
#include <numeric>
#include <tuple>
#include <utility>

namespace caustica::illum_detail {

namespace {

// ============================================================= footprints
//
// Each is inlined into its caller, so that an accumulator the visitor
// captures stays in a register instead of being stored per texel (it might
// alias the chart's tables otherwise).
//
// Each calls f(i, j, d2) for the texels (i, j) of a chart whose centre lies
// within r of x (world space, d2 the squared distance). Rows come from the
// parameterisation's own geometry, columns from the law of cosines (periodic
// charts) or the footprint ellipse in parameter space (affine charts), and
// every candidate is checked against its exact distance.

// Calls f(i) for the columns of a periodic lattice whose centre angle lies
// within delta of phi (delta >= pi: all).
template <class F>
[[gnu::always_inline]] inline void for_each_column(uint32_t nu, float phi, float delta, F&& f) {
    if (delta < kPi) {
        const float scale = nu * kInv2Pi;
        const auto lo = static_cast<int64_t>(std::ceil((phi - delta) * scale - 0.5f));
        const auto hi = static_cast<int64_t>(std::floor((phi + delta) * scale - 0.5f));
        const int64_t n = nu;
        // phi in [0, 2 pi] and delta < pi: lo > -nu and hi < 2 nu, so one
        // wrap at most, without a division per column.
        if (hi - lo + 1 < n && lo > -n && hi < 2 * n) {
            int64_t i = lo;
            for (; i < 0 && i <= hi; ++i) f(static_cast<uint32_t>(i + n));
            for (; i < n && i <= hi; ++i) f(static_cast<uint32_t>(i));
            for (; i <= hi; ++i) f(static_cast<uint32_t>(i - n));
            return;
        }
    }
    for (uint32_t i = 0; i < nu; ++i) f(i);
}

// Half-width of the arc of angles dphi with numer <= denom cos(dphi)
// (denom >= 0): pi for the whole circle, negative for none.
float arc_half_width(float numer, float denom) {
    if (denom <= 0.0f) return numer <= 0.0f ? kPi : -1.0f;
    const float q = numer / denom;
    if (q <= -1.0f) return kPi;
    if (q > 1.0f) return -1.0f;
    return std::acos(q);
}

float wrapped_atan2(float y, float x) {
    const float phi = std::atan2(y, x);
    return phi < 0.0f ? phi + 2.0f * kPi : phi;
}

// Integer range [lo, hi] of lattice centres (k + 0.5) / n within [a, b], clamped to [0, n - 1].
// Called for every row of every footprint: rounds by truncation of
// non-negative values instead of calling ceil and floor; NaN bounds give
// the whole range.
[[gnu::always_inline]] inline std::pair<int64_t, int64_t> centre_range(float a, float b,
                                                                       uint32_t n) {
    const double x = double(a) * n - 0.5, y = double(b) * n - 0.5, last = double(n) - 1.0;
    int64_t lo = 0, hi = int64_t(n) - 1;
    if (x > 0.0) {
        if (x >= last) {
            lo = x > last ? int64_t(n) : hi;
        } else {
            lo = static_cast<int64_t>(x);
            lo += double(lo) < x;
        }
    }
    if (y < last) hi = y < 0.0 ? -1 : static_cast<int64_t>(y);
    return {lo, hi};
}

template <class F>
[[gnu::always_inline]] inline RowRange sphere_footprint(const BuildChart& c, const Vec3& x, float r,
                                                        RowRange clip, F&& f) {
    const Vec3 dx = x - c.centre;
    const float rho = glm::length(dx), R = c.radius, r2 = r * r;
    if (!(rho > 0.0f)) return {};
    const Vec3 n = dx / rho;
    // d^2 = (rho - R)^2 + 2 R rho (1 - cos gamma), gamma the angle at the centre.
    const float cmin = (rho * rho + R * R - r2) / (2.0f * R * rho);
    if (cmin > 1.0f) return {};
    const float gamma = cmin <= -1.0f ? kPi : std::acos(cmin);
    const float ct_p = std::clamp(n.y, -1.0f, 1.0f), st_p = safe_sqrt(1.0f - ct_p * ct_p);
    const float theta_p = std::acos(ct_p), phi_p = wrapped_atan2(n.z, n.x);
    const auto [j_lo, j_hi] =
        centre_range((theta_p - gamma) * kInvPi, (theta_p + gamma) * kInvPi, c.nv);
    const float radial2 = sqr(rho - R), cross = R * rho;
    for (int64_t j = std::max(j_lo, clip.lo); j <= std::min(j_hi, clip.hi); ++j) {
        const float st = c.row_sin[j], ct = c.row_cos[j];
        const float delta = arc_half_width(cmin - ct * ct_p, st * st_p);
        if (delta < 0.0f) continue;
        for_each_column(c.nu, phi_p, delta, [&](uint32_t i) {
            const Vec3 nt(st * c.col_cos[i], ct, st * c.col_sin[i]);
            const Vec3 dn = nt - n;  // |nt - n|^2 = 2 (1 - cos gamma), without cancellation
            const float d2 = radial2 + cross * glm::dot(dn, dn);
            if (d2 < r2) f(i, static_cast<uint32_t>(j), d2);
        });
    }
    return {j_lo, j_hi};
}

template <class F>
[[gnu::always_inline]] inline RowRange disk_footprint(const BuildChart& c, const Vec3& x, float r,
                                                      RowRange clip, F&& f) {
    const Vec3 l = c.frame.to_local(x - c.centre);
    const float r2 = r * r, rp2 = r2 - l.z * l.z;
    if (!(rp2 > 0.0f)) return {};
    const float rp = std::sqrt(rp2), rho_p = std::sqrt(l.x * l.x + l.y * l.y), R = c.radius;
    const float phi_p = wrapped_atan2(l.y, l.x);
    const auto [j_lo, j_hi] = centre_range((rho_p - rp) / R, (rho_p + rp) / R, c.nv);
    for (int64_t j = std::max(j_lo, clip.lo); j <= std::min(j_hi, clip.hi); ++j) {
        const float rho = (j + 0.5f) * R / c.nv;
        const float delta = arc_half_width(rho * rho + rho_p * rho_p - rp2, 2.0f * rho * rho_p);
        if (delta < 0.0f) continue;
        for_each_column(c.nu, phi_p, delta, [&](uint32_t i) {
            const float d2 =
                sqr(rho * c.col_cos[i] - l.x) + sqr(rho * c.col_sin[i] - l.y) + l.z * l.z;
            if (d2 < r2) f(i, static_cast<uint32_t>(j), d2);
        });
    }
    return {j_lo, j_hi};
}

template <class F>
[[gnu::always_inline]] inline RowRange cylinder_footprint(const BuildChart& c, const Vec3& x,
                                                          float r, RowRange clip, F&& f) {
    const Vec3 l = c.frame.to_local(x - c.centre);
    const float r2 = r * r, R = c.radius, H = c.height;
    const float rho_p = std::sqrt(l.x * l.x + l.y * l.y), phi_p = wrapped_atan2(l.y, l.x);
    const auto [j_lo, j_hi] = centre_range((l.z - r) / H, (l.z + r) / H, c.nv);
    for (int64_t j = std::max(j_lo, clip.lo); j <= std::min(j_hi, clip.hi); ++j) {
        const float dh2 = sqr((j + 0.5f) * H / c.nv - l.z);
        if (dh2 >= r2) continue;
        const float delta = arc_half_width(R * R + rho_p * rho_p + dh2 - r2, 2.0f * R * rho_p);
        if (delta < 0.0f) continue;
        for_each_column(c.nu, phi_p, delta, [&](uint32_t i) {
            const float d2 = sqr(R * c.col_cos[i] - l.x) + sqr(R * c.col_sin[i] - l.y) + dh2;
            if (d2 < r2) f(i, static_cast<uint32_t>(j), d2);
        });
    }
    return {j_lo, j_hi};
}

// One affine piece of a footprint: its map, the parameters of the
// photon's projection and the squared footprint radius in its plane.
struct AffinePiece {
    const Affine* map;
    Vec2 st;
    float rp2;
};

// The first texel of row t (of `len`) beyond a quad's diagonal,
// (i + 0.5) / nu + t > 1: those lie on the upper piece.
[[gnu::always_inline]] inline int64_t diagonal_split(const BuildChart& c, float t, int64_t len) {
    if (c.kind != ChartKind::Quad) return len;
    const float inv_nu = 1.0f / c.nu;
    auto beyond = [&](int64_t i) { return (i + 0.5f) * inv_nu + t > 1.0f; };
    int64_t split = std::clamp<int64_t>(
        static_cast<int64_t>(std::ceil((1.0 - double(t)) * c.nu - 0.5)), 0, len);
    while (split > 0 && beyond(split - 1)) --split;
    while (split < len && !beyond(split)) ++split;
    return split;
}

// The texels of one row t of one piece inside the footprint:
// a.a sigma^2 + 2 a.b tau sigma + b.b tau^2 <= rp2, sigma = s - s_x, tau = t - t_x.
template <class F>
[[gnu::always_inline]] inline void affine_row(const BuildChart& c, const Vec3& x, float r2,
                                              const AffinePiece& piece, float t, uint32_t row,
                                              int64_t split, int64_t len, F&& f) {
    const Affine& a = *piece.map;
    const float inv_nu = 1.0f / c.nu;
    const float tau = t - piece.st.y;
    const float disc = a.aa * piece.rp2 - a.jac * a.jac * tau * tau;
    if (disc < 0.0f) return;
    const float root = std::sqrt(disc), mid = piece.st.x - a.ab * tau / a.aa;
    auto [i_lo, i_hi] = centre_range(mid - root / a.aa, mid + root / a.aa, c.nu);
    if (&a == &c.upper) {
        i_lo = std::max(i_lo, split);
        i_hi = std::min(i_hi, len - 1);
    } else {
        i_hi = std::min(i_hi, split - 1);
    }
    // d(i) = e + sigma_i a with e the offset at the projection's own s:
    // |d|^2 = |e|^2 + sigma (2 e.a + sigma a.a), without the cancellation of
    // far-away chart coordinates.
    const Vec3 e = a.point(piece.st.x, t) - x;
    const float E = glm::dot(e, e), B2 = 2.0f * glm::dot(e, a.a);
    for (int64_t i = i_lo; i <= i_hi; ++i) {
        const float sigma = (i + 0.5f) * inv_nu - piece.st.x;
        const float d2 = E + sigma * (B2 + sigma * a.aa);
        if (d2 < r2) f(static_cast<uint32_t>(i), row, d2);
    }
}

// Quads (two affine halves) and faces (one, with triangular rows): the
// footprint of each affine piece is an ellipse in (s, t).
template <class F>
[[gnu::always_inline]] inline RowRange affine_footprint(const BuildChart& c, const Vec3& x, float r,
                                                        RowRange clip, F&& f) {
    const float r2 = r * r;
    AffinePiece pieces[2];
    int count = 0;
    float t_lo = std::numeric_limits<float>::max(), t_hi = -t_lo;
    auto add = [&](const Affine& a) {
        if (!(a.jac > 0.0f)) return;
        const Vec2 st = a.project(x);
        const Vec3 off = x - a.point(st.x, st.y);
        const float rp2 = r2 - glm::dot(off, off);
        if (!(rp2 > 0.0f)) return;
        const float half = std::sqrt(rp2) * a.half_scale;  // sqrt(a.a rp2 / det)
        t_lo = std::min(t_lo, st.y - half);
        t_hi = std::max(t_hi, st.y + half);
        pieces[count++] = {&a, st, rp2};
    };
    add(c.lower);
    if (c.kind == ChartKind::Quad) add(c.upper);
    if (count == 0) return {};
    const auto [j_lo, j_hi] = centre_range(t_lo, t_hi, c.nv);
    for (int64_t j = std::max(j_lo, clip.lo); j <= std::min(j_hi, clip.hi); ++j) {
        const float t = (j + 0.5f) / c.nv;
        const auto row = static_cast<uint32_t>(j);
        const int64_t len = c.row_length(row);
        const int64_t split = diagonal_split(c, t, len);
        for (int k = 0; k < count; ++k) affine_row(c, x, r2, pieces[k], t, row, split, len, f);
    }
    return {j_lo, j_hi};
}

// The lattice indices [lo, hi] of centres (k + 0.5) / n that may lie within
// [a, b], clamped to [0, last]: one beyond each end, so that rounding in
// float loses none (every candidate is checked against its distance).
[[gnu::always_inline]] inline std::pair<int64_t, int64_t> candidate_range(float a, float b,
                                                                          uint32_t n,
                                                                          int64_t last) {
    const float x = a * n - 0.5f, y = b * n - 0.5f;
    const int64_t lo = x > 0.0f ? static_cast<int64_t>(x) : 0;  // at most ceil(x)
    const int64_t hi = !(y < float(last)) ? last : (y < 0.0f ? -1 : static_cast<int64_t>(y) + 1);
    return {lo, hi};
}

// The photon's projection on a parallelogram's plane and its footprint
// ellipse's coefficients; false when the footprint misses the plane.
struct ParallelogramEllipse {
    Vec2 st;                 // the projection's chart coordinates
    float r2, h2, rp2;       // r^2, the squared height over the plane, r^2 - h^2
    float half;              // the ellipse's half-extent in t
};

[[gnu::always_inline]] inline bool parallelogram_ellipse(const Affine& a, const Vec3& x, float r,
                                                         ParallelogramEllipse& e) {
    if (!(a.jac > 0.0f)) return false;
    e.r2 = r * r;
    e.st = a.project(x);
    const Vec3 off = x - a.point(e.st.x, e.st.y);
    e.h2 = glm::dot(off, off);
    e.rp2 = e.r2 - e.h2;
    if (!(e.rp2 > 0.0f)) return false;
    e.half = std::sqrt(e.rp2) * a.half_scale;
    return true;
}

// A parallelogram: one affine piece whose footprint is an ellipse in (s, t),
// |d|^2 = h^2 + a.a sigma^2 + 2 a.b sigma tau + b.b tau^2 (h the photon's
// height over the plane, sigma = s - s_x, tau = t - t_x), in float with
// precomputed reciprocals and conservative candidate ranges.
template <class F>
[[gnu::always_inline]] inline RowRange parallelogram_footprint(const BuildChart& c, const Vec3& x,
                                                               float r, RowRange clip, F&& f) {
    const Affine& a = c.lower;
    ParallelogramEllipse e;
    if (!parallelogram_ellipse(a, x, r, e)) return {};
    const Vec2 st = e.st;
    const float r2 = e.r2, h2 = e.h2, rp2 = e.rp2, bb = a.bb, inv_aa = a.inv_aa,
                jac2 = a.jac * a.jac, half = e.half;
    const auto [j_lo, j_hi] = candidate_range(st.y - half, st.y + half, c.nv, int64_t(c.nv) - 1);
    const float inv_nu = c.inv_nu, inv_nv = c.inv_nv, aa_rp2 = a.aa * rp2;
    const auto last_i = int64_t(c.nu) - 1;
    for (int64_t j = std::max(j_lo, clip.lo); j <= std::min(j_hi, clip.hi); ++j) {
        const float tau = (j + 0.5f) * inv_nv - st.y;
        const float disc = aa_rp2 - jac2 * tau * tau;
        if (!(disc >= 0.0f)) continue;
        const float root = std::sqrt(disc) * inv_aa, mid = st.x - a.ab * tau * inv_aa;
        const auto [i_lo, i_hi] = candidate_range(mid - root, mid + root, c.nu, last_i);
        const float E = h2 + bb * tau * tau, B2 = 2.0f * a.ab * tau;
        const auto row = static_cast<uint32_t>(j);
        for (int64_t i = i_lo; i <= i_hi; ++i) {
            const float sigma = (i + 0.5f) * inv_nu - st.x;
            const float d2 = E + sigma * (B2 + sigma * a.aa);
            if (d2 < r2) f(static_cast<uint32_t>(i), row, d2);
        }
    }
    return {j_lo, j_hi};  // a superset of the rows holding footprint texels
}

// Visits the footprint's texels in rows `clip` and returns the rows the
// whole footprint spans.
template <class F>
[[gnu::always_inline]] inline RowRange for_each_texel_near(const BuildChart& c, const Vec3& x,
                                                           float r, RowRange clip, F&& f) {
    switch (c.kind) {
        case ChartKind::Sphere:
            return sphere_footprint(c, x, r, clip, f);
        case ChartKind::Disk:
            return disk_footprint(c, x, r, clip, f);
        case ChartKind::Cylinder:
            return cylinder_footprint(c, x, r, clip, f);
        case ChartKind::Parallelogram:
            return parallelogram_footprint(c, x, r, clip, f);
        case ChartKind::Quad:
        case ChartKind::Face:
            return affine_footprint(c, x, r, clip, f);
    }
    return {};
}

// K(d, r) r^2 = K(d / r, 1) as a function of q = d^2 / r^2: the kernel on
// the unit disc (mapping/kernels.h), with no division and, but for the
// cone, no square root.
template <KernelType K>
inline float unit_kernel(float q) {
    constexpr float kInvPiF = kInvPi;
    const float inside = q < 1.0f ? 1.0f : 0.0f;
    const float u = std::max(0.0f, 1.0f - q);
    if constexpr (K == KernelType::Uniform) return inside * kInvPiF;
    if constexpr (K == KernelType::Cone) return inside * 3.0f * kInvPiF * (1.0f - std::sqrt(q));
    if constexpr (K == KernelType::Epanechnikov) return 2.0f * kInvPiF * u;
    if constexpr (K == KernelType::Biweight) return 3.0f * kInvPiF * u * u;
    return 0.0f;
}

template <KernelType K>
double mass_with(const BuildChart& c, const Vec3& x, float r, uint64_t* visits, RowRange* rows) {
    double mass = 0.0;
    uint64_t n = 0;
    const float inv_r2 = 1.0f / (r * r);
    const RowRange span =
        for_each_texel_near(c, x, r, RowRange{0, kAllRows}, [&](uint32_t i, uint32_t j, float d2) {
            mass += double(unit_kernel<K>(d2 * inv_r2)) * true_texel_area(c, i, j);
            ++n;
        });
    *visits += n;
    if (rows) *rows = span;
    return mass;
}

template <KernelType K>
void deposit_with(const BuildChart& c, Color* texels, const Vec3& x, float r, const Color& scale,
                  RowRange rows) {
    const float inv_r2 = 1.0f / (r * r);
    const uint32_t* starts = c.row_start.data();
    const Color w = scale;  // a copy: the stores to texels cannot change it
    for_each_texel_near(c, x, r, rows, [&](uint32_t i, uint32_t j, float d2) {
        texels[starts[j] + i] += w * unit_kernel<K>(d2 * inv_r2);
    });
}

// The footprint of a chart of kind Kind (for_each_texel_near without the
// switch on the kind).
template <ChartKind Kind, class F>
[[gnu::always_inline]] inline RowRange footprint_of(const BuildChart& c, const Vec3& x, float r,
                                                    RowRange clip, F&& f) {
    if constexpr (Kind == ChartKind::Sphere)
        return sphere_footprint(c, x, r, clip, f);
    else if constexpr (Kind == ChartKind::Disk)
        return disk_footprint(c, x, r, clip, f);
    else if constexpr (Kind == ChartKind::Cylinder)
        return cylinder_footprint(c, x, r, clip, f);
    else if constexpr (Kind == ChartKind::Parallelogram) {
        return parallelogram_footprint(c, x, r, clip, f);
    } else
        return affine_footprint(c, x, r, clip, f);
}

// The footprint's weights on a chart of kind Kind: each texel's kernel
// value written to w's buffer (grown out of line) and consecutive texels
// of a row joined into runs, the mass summed in registers, with the texel
// area factored out where it is uniform.
template <KernelType K, ChartKind Kind>
RowRange weights_of(const BuildChart& c, const Vec3& x, float r, RowRange clip,
                    FootprintWeights& w) {
    double mass = 0.0;
    const float inv_r2 = 1.0f / (r * r);
    const uint32_t* starts = c.row_start.data();
    w.count = 0;
    w.n_runs = 0;
    w.reserve(0);
    float* out = w.weights.data();
    size_t n = 0, capacity = w.weights.size() - FootprintWeights::kSlack;
    uint32_t run_offset = 0, run_count = 0, run_row = 0;
    const RowRange span = footprint_of<Kind>(c, x, r, clip, [&](uint32_t i, uint32_t j, float d2) {
        const float k = unit_kernel<K>(d2 * inv_r2);
        if constexpr (uniform_texel_area<Kind>) {
            mass += double(k);
        } else {
            mass += double(k) * texel_area_of<Kind>(c, i, j);
        }
        if (n == capacity) [[unlikely]] {
            w.grow_weights(2 * w.weights.size());
            out = w.weights.data();
            capacity = w.weights.size() - FootprintWeights::kSlack;
        }
        out[n++] = k;
        const uint32_t offset = starts[j] + i;
        if (run_count > 0 && offset == run_offset + run_count && j == run_row) {
            ++run_count;
            return;
        }
        if (run_count > 0) w.add_run(run_offset, run_count, run_row);
        run_offset = offset;
        run_count = 1;
        run_row = j;
    });
    if (run_count > 0) w.add_run(run_offset, run_count, run_row);
    w.count = n;
    w.mass = uniform_texel_area<Kind> ? mass * c.cell_area : mass;
    return span;
}

// unit_kernel on four lanes.
template <KernelType K>
[[gnu::always_inline]] inline Float4 unit_kernel4(Float4 q) {
    constexpr float kInvPiF = kInvPi;
    const Float4 one = splat4(1.0f), zero = splat4(0.0f);
    const Float4 u = one - q;
    const Float4 u0 = select4(u > zero, u);  // max(0, 1 - q)
    if constexpr (K == KernelType::Uniform) return select4(q < one, splat4(kInvPiF));
    if constexpr (K == KernelType::Cone) {
        Float4 root = zero;
        for (int l = 0; l < 4; ++l) root[l] = std::sqrt(std::max(q[l], 0.0f));
        return select4(q < one, splat4(3.0f * kInvPiF) * (one - root));
    }
    if constexpr (K == KernelType::Epanechnikov) return splat4(2.0f * kInvPiF) * u0;
    if constexpr (K == KernelType::Biweight) return splat4(3.0f * kInvPiF) * u0 * u0;
    return zero;
}

// A narrow footprint's weights on a parallelogram: rows [j_first, j_last]
// of one box of 4 V columns from i0 that holds every texel centre of the
// footprint, each row a run of the box's width, its kernel values zero
// outside the footprint (no row's ends are computed).
template <KernelType K, int V>
[[gnu::always_inline]] inline void box_weights(const BuildChart& c, const ParallelogramEllipse& e,
                                               float inv_r2, int64_t i0, int64_t j_first,
                                               int64_t j_last, FootprintWeights& w) {
    const Affine& a = c.lower;
    const auto n_rows = static_cast<size_t>(j_last - j_first + 1);
    constexpr uint32_t kWidth = 4 * V;
    w.reserve(n_rows * kWidth);
    w.reserve_runs(n_rows);
    const Float4 lane = {0.5f, 1.5f, 2.5f, 3.5f}, v_inv_r2 = splat4(inv_r2);
    // |d|^2 = E(tau) + sigma B2(tau) + a.a sigma^2 at the box's columns.
    Float4 sigma[V], quad[V];
    for (int v = 0; v < V; ++v) {
        sigma[v] = (lane + splat4(float(i0 + 4 * v))) * splat4(c.inv_nu) - splat4(e.st.x);
        quad[v] = splat4(a.aa) * sigma[v] * sigma[v];
    }
    float* out = w.weights.data();
    Float4 sum = splat4(0.0f);
    const auto first = static_cast<uint32_t>(i0);
    for (int64_t j = j_first; j <= j_last; ++j) {
        const float tau = (float(j) + 0.5f) * c.inv_nv - e.st.y;
        const Float4 E = splat4(e.h2 + a.bb * tau * tau), B2 = splat4(2.0f * a.ab * tau);
        for (int v = 0; v < V; ++v) {
            const Float4 k = unit_kernel4<K>((E + sigma[v] * B2 + quad[v]) * v_inv_r2);
            store4(out + 4 * v, k);
            sum += k;
        }
        w.runs[w.n_runs++] = {c.row_start[j] + first, kWidth, static_cast<uint32_t>(j)};
        out += kWidth;
    }
    w.count = n_rows * kWidth;
    w.mass = double((sum[0] + sum[1]) + (sum[2] + sum[3])) * c.cell_area;
}

// A wide footprint's weights on a parallelogram, rows [j_first, j_last]:
// per row, the run of texels whose centres lie within the footprint's
// ellipse in (s, t) (parallelogram_footprint's ellipse, its exact ends
// rounded inwards instead of candidates checked one by one: a centre on
// the border, where it could round either way, has a kernel weight of
// about 0), four rows' ends at a time, then its kernel values four at a
// time.
template <KernelType K>
[[gnu::always_inline]] inline void row_run_weights(const BuildChart& c,
                                                   const ParallelogramEllipse& e, float inv_r2,
                                                   int64_t j_first, int64_t j_last,
                                                   FootprintWeights& w) {
    const Affine& a = c.lower;
    const Vec2 st = e.st;
    const float h2 = e.h2, rp2 = e.rp2, bb = a.bb, inv_aa = a.inv_aa, jac2 = a.jac * a.jac;
    const Float4 lane = {0.5f, 1.5f, 2.5f, 3.5f}, v_inv_nu = splat4(c.inv_nu), v_s = splat4(st.x),
                 v_aa = splat4(a.aa), v_inv_r2 = splat4(inv_r2);
    const Mask4 lane_index = {0, 1, 2, 3};
    const auto nu = float(c.nu);
    double mass = 0.0;
    // Room for the whole footprint at once: a row's run spans at most
    // 2 sqrt(rp2 / a.a) in s, so at most that many centres times nu and
    // one more (three more for the roundings, which are far below one).
    const auto n_rows = static_cast<size_t>(j_last - j_first + 1);
    const float row_bound = std::min(nu, 2.0f * std::sqrt(rp2 * inv_aa) * nu + 4.0f);
    w.reserve(n_rows * static_cast<size_t>(row_bound));
    w.reserve_runs(n_rows + 3);
    float* out = w.weights.data();
    // Four rows at a time: each row's run [lo, hi] of centres inside the
    // ellipse (empty where the row misses it), and its squared distance's
    // coefficients E + sigma (B2 + sigma a.a).
    for (int64_t j0 = j_first; j0 <= j_last; j0 += 4) {
        const Float4 tau = (lane + splat4(float(j0))) * splat4(c.inv_nv) - splat4(st.y);
        const Float4 disc = splat4(a.aa * rp2) - splat4(jac2) * tau * tau;
        const Mask4 in_rows = lane_index < Mask4{} + int32_t(std::min<int64_t>(4, j_last - j0 + 1));
        const Mask4 hit = in_rows & (disc >= splat4(0.0f));
        const Float4 root = sqrt4(select4(hit, disc)) * splat4(inv_aa);
        const Float4 mid = v_s - splat4(a.ab * inv_aa) * tau;
        const Float4 lo_f = clamp4((mid - root) * splat4(nu) - splat4(0.5f), -1.0f, nu);
        const Float4 hi_f = clamp4((mid + root) * splat4(nu) - splat4(0.5f), -1.0f, nu - 1.0f);
        const Mask4 tlo = __builtin_convertvector(lo_f, Mask4);  // truncations
        const Mask4 thi = __builtin_convertvector(hi_f, Mask4);
        Mask4 lo = tlo - (__builtin_convertvector(tlo, Float4) < lo_f);  // ceil
        lo &= lo > Mask4{};                                              // at least 0
        const Mask4 hi = (thi + (__builtin_convertvector(thi, Float4) > hi_f)) | ~hit;  // floor
        Mask4 count = hi - lo + 1;  // each row's (0 where it misses)
        count &= count > Mask4{};
        const Float4 E = splat4(h2) + splat4(bb) * tau * tau, B2 = splat4(2.0f * a.ab) * tau;
        int32_t lo_l[4], n_l[4];
        float E_l[4], B2_l[4];
        std::memcpy(lo_l, &lo, sizeof lo_l);
        std::memcpy(n_l, &count, sizeof n_l);
        std::memcpy(E_l, &E, sizeof E_l);
        std::memcpy(B2_l, &B2, sizeof B2_l);
        Float4 sum = splat4(0.0f);
        for (int l = 0; l < 4; ++l) {
            if (n_l[l] <= 0) continue;
            const auto n = static_cast<uint32_t>(n_l[l]);
            const Float4 v_E = splat4(E_l[l]), v_B2 = splat4(B2_l[l]);
            const Float4 first = lane + splat4(float(lo_l[l]));
            for (uint32_t m = 0; m < n; m += 4) {
                const Float4 sigma = (first + splat4(float(m))) * v_inv_nu - v_s;
                const Float4 d2 = v_E + sigma * (v_B2 + sigma * v_aa);
                Float4 k = unit_kernel4<K>(d2 * v_inv_r2);
                if (n - m < 4) k = select4(lane_index < Mask4{} + int32_t(n - m), k);
                store4(out + m, k);
                sum += k;
            }
            w.runs[w.n_runs++] = {c.row_start[j0 + l] + static_cast<uint32_t>(lo_l[l]), n,
                                  static_cast<uint32_t>(j0 + l)};
            out += n;
            assert(size_t(out - w.weights.data()) + FootprintWeights::kSlack <= w.weights.size());
        }
        mass += double((sum[0] + sum[1]) + (sum[2] + sum[3]));
    }
    w.count = static_cast<size_t>(out - w.weights.data());
    w.mass = mass * c.cell_area;
}

// A parallelogram's weights: one box of columns where the footprint's
// texel centres lie within 32 columns (box_weights), else its rows' runs
// (row_run_weights).
template <KernelType K>
RowRange parallelogram_weights(const BuildChart& c, const Vec3& x, float r, RowRange clip,
                               FootprintWeights& w) {
    w.count = 0;
    w.n_runs = 0;
    w.mass = 0.0;
    const Affine& a = c.lower;
    ParallelogramEllipse e;
    if (!parallelogram_ellipse(a, x, r, e)) return {};
    const float inv_r2 = 1.0f / e.r2;
    const auto [j_lo, j_hi] = centre_range(e.st.y - e.half, e.st.y + e.half, c.nv);
    const int64_t j_first = std::max(j_lo, clip.lo), j_last = std::min(j_hi, clip.hi);
    if (j_first > j_last) return {j_lo, j_hi};
    // The columns whose centres may lie in the footprint: within 32 of them,
    // one box of the fewest vectors that holds them (spelt out: a recursive
    // template of the same cases measured 7 % slower at 6 and 8 vectors).
    const float half_s = std::sqrt(e.rp2) * a.half_scale_s;
    const auto [i_lo, i_hi] = centre_range(e.st.x - half_s, e.st.x + half_s, c.nu);
    if (i_lo > i_hi) return {j_lo, j_hi};  // no centre within the ellipse's columns
    if (i_hi - i_lo < 4 && c.nu >= 4) {
        box_weights<K, 1>(c, e, inv_r2, std::min<int64_t>(i_lo, c.nu - 4), j_first, j_last, w);
    } else if (i_hi - i_lo < 8 && c.nu >= 8) {
        box_weights<K, 2>(c, e, inv_r2, std::min<int64_t>(i_lo, c.nu - 8), j_first, j_last, w);
    } else if (i_hi - i_lo < 12 && c.nu >= 12) {
        box_weights<K, 3>(c, e, inv_r2, std::min<int64_t>(i_lo, c.nu - 12), j_first, j_last, w);
    } else if (i_hi - i_lo < 16 && c.nu >= 16) {
        box_weights<K, 4>(c, e, inv_r2, std::min<int64_t>(i_lo, c.nu - 16), j_first, j_last, w);
    } else if (i_hi - i_lo < 24 && c.nu >= 24) {
        box_weights<K, 6>(c, e, inv_r2, std::min<int64_t>(i_lo, c.nu - 24), j_first, j_last, w);
    } else if (i_hi - i_lo < 32 && c.nu >= 32) {
        box_weights<K, 8>(c, e, inv_r2, std::min<int64_t>(i_lo, c.nu - 32), j_first, j_last, w);
    } else {
        row_run_weights<K>(c, e, inv_r2, j_first, j_last, w);
    }
    return {j_lo, j_hi};  // a superset of the rows holding footprint texels
}

template <KernelType K>
RowRange weights_with(const BuildChart& c, const Vec3& x, float r, RowRange clip,
                      FootprintWeights& w) {
    switch (c.kind) {
        case ChartKind::Sphere:
            return weights_of<K, ChartKind::Sphere>(c, x, r, clip, w);
        case ChartKind::Disk:
            return weights_of<K, ChartKind::Disk>(c, x, r, clip, w);
        case ChartKind::Cylinder:
            return weights_of<K, ChartKind::Cylinder>(c, x, r, clip, w);
        case ChartKind::Parallelogram:
            return parallelogram_weights<K>(c, x, r, clip, w);
        case ChartKind::Quad:
            return weights_of<K, ChartKind::Quad>(c, x, r, clip, w);
        case ChartKind::Face:
            return weights_of<K, ChartKind::Face>(c, x, r, clip, w);
    }
    return {};
}

}  // namespace

void FootprintWeights::grow_weights(size_t at_least) {
    weights.resize(std::max<size_t>({64, 2 * weights.size(), at_least}));
}

RowRange footprint_weights(const BuildChart& c, const Vec3& x, float r, KernelType k, RowRange clip,
                           FootprintWeights& w) {
    switch (k) {
        case KernelType::Uniform:
            return weights_with<KernelType::Uniform>(c, x, r, clip, w);
        case KernelType::Cone:
            return weights_with<KernelType::Cone>(c, x, r, clip, w);
        case KernelType::Epanechnikov:
            return weights_with<KernelType::Epanechnikov>(c, x, r, clip, w);
        case KernelType::Biweight:
            return weights_with<KernelType::Biweight>(c, x, r, clip, w);
    }
    return {};
}

RowRange footprint_rows(const BuildChart& c, const Vec3& x, float r) {
    return for_each_texel_near(c, x, r, RowRange{}, [](uint32_t, uint32_t, float) {});
}

// r^2 x the sum over the footprint's texels of K x true texel area (the
// midpoint rule for the kernel's integral over the surface: r^2 away from
// borders).
double footprint_mass(const BuildChart& c, const Vec3& x, float r, KernelType k, uint64_t* visits,
                      RowRange* rows) {
    switch (k) {
        case KernelType::Uniform:
            return mass_with<KernelType::Uniform>(c, x, r, visits, rows);
        case KernelType::Cone:
            return mass_with<KernelType::Cone>(c, x, r, visits, rows);
        case KernelType::Epanechnikov:
            return mass_with<KernelType::Epanechnikov>(c, x, r, visits, rows);
        case KernelType::Biweight:
            return mass_with<KernelType::Biweight>(c, x, r, visits, rows);
    }
    return 0.0;
}

// Adds scale x K r^2 to the footprint's texels in `rows`.
void deposit(const BuildChart& c, Color* texels, const Vec3& x, float r, KernelType k,
             const Color& scale, RowRange rows) {
    switch (k) {
        case KernelType::Uniform:
            return deposit_with<KernelType::Uniform>(c, texels, x, r, scale, rows);
        case KernelType::Cone:
            return deposit_with<KernelType::Cone>(c, texels, x, r, scale, rows);
        case KernelType::Epanechnikov:
            return deposit_with<KernelType::Epanechnikov>(c, texels, x, r, scale, rows);
        case KernelType::Biweight:
            return deposit_with<KernelType::Biweight>(c, texels, x, r, scale, rows);
    }
}

// ================================================================== meshes

// Squared distance from p to triangle abc, from the Voronoi regions of its
// vertices, edges and face (Ericson, "Real-Time Collision Detection", 5.1.5).
float point_triangle_distance2(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    auto d2 = [&](const Vec3& q) { return glm::dot(p - q, p - q); };
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const float d1 = glm::dot(ab, ap), e1 = glm::dot(ac, ap);
    if (d1 <= 0.0f && e1 <= 0.0f) return d2(a);
    const Vec3 bp = p - b;
    const float d3 = glm::dot(ab, bp), e3 = glm::dot(ac, bp);
    if (d3 >= 0.0f && e3 <= d3) return d2(b);
    const float vc = d1 * e3 - d3 * e1;
    if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) return d2(a + ab * (d1 / (d1 - d3)));
    const Vec3 cp = p - c;
    const float d5 = glm::dot(ab, cp), e5 = glm::dot(ac, cp);
    if (e5 >= 0.0f && d5 <= e5) return d2(c);
    const float vb = d5 * e1 - d1 * e5;
    if (vb <= 0.0f && e1 >= 0.0f && e5 <= 0.0f) return d2(a + ac * (e1 / (e1 - e5)));
    const float va = d3 * e5 - d5 * e3;
    if (va <= 0.0f && e3 - d3 >= 0.0f && d5 - e5 >= 0.0f) {
        return d2(b + (c - b) * ((e3 - d3) / ((e3 - d3) + (d5 - e5))));
    }
    const float denom = 1.0f / (va + vb + vc);
    return d2(a + ab * (vb * denom) + ac * (vc * denom));
}

FaceWalker::FaceWalker(const MeshGeometry& m) {
    const size_t nv = m.positions.size();
    std::vector<uint32_t> order(nv);
    std::iota(order.begin(), order.end(), 0u);
    auto key = [&](uint32_t v) {
        return std::tuple(m.positions[v].x, m.positions[v].y, m.positions[v].z, v);
    };
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
    std::vector<uint32_t> welded(nv);
    uint32_t id = 0;
    for (size_t k = 0; k < nv; ++k) {
        if (k > 0 && m.positions[order[k]] != m.positions[order[k - 1]]) ++id;
        welded[order[k]] = id;
    }
    corner_vertex_.resize(m.indices.size());
    for (size_t k = 0; k < m.indices.size(); ++k) corner_vertex_[k] = welded[m.indices[k]];
    first_.assign(size_t(nv > 0 ? id + 2 : 1), 0);
    for (uint32_t w : corner_vertex_) ++first_[w + 1];
    std::partial_sum(first_.begin(), first_.end(), first_.begin());
    faces_.resize(m.indices.size());
    std::vector<uint32_t> cursor(first_.begin(), first_.end() - 1);
    for (size_t k = 0; k < corner_vertex_.size(); ++k) {
        faces_[cursor[corner_vertex_[k]]++] = static_cast<uint32_t>(k / 3);
    }
    stamp_.assign(m.triangle_count(), 0);
}

}  // namespace caustica::illum_detail
