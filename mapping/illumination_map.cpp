#include "mapping/illumination_map.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <span>
#include <sstream>
#include <tuple>

#include "core/error.h"

namespace caustica {

// ================================================================= config

namespace {

// Shortest text that reads back as the same float.
std::string float_text(float v) {
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, v).ptr;
    std::string s(buf, end);
    if (s.find_first_of(".en") == std::string::npos) s += ".0";  // keep it a TOML float
    return s;
}

std::vector<std::string> kernel_names() {
    return {kernel_name(KernelType::Uniform), kernel_name(KernelType::Cone),
            kernel_name(KernelType::Epanechnikov), kernel_name(KernelType::Biweight)};
}

constexpr double kMaxTexelsPerUnit = 1e6;
constexpr int64_t kMaxTexelsLimit = 1'000'000'000;
constexpr int64_t kMaxAdaptiveK = 65536;
constexpr double kMaxSplatRadius = 1e30;

}  // namespace

void IllumMapConfig::parse(const TomlTable& t) {
    const double tpu = t.number("texels_per_unit", texels_per_unit);
    const int64_t cap = t.integer("max_texels", max_texels);
    const double radius = t.number("splat_radius", splat_radius);
    const int64_t k = t.integer("adaptive_k", adaptive_k);
    const std::string kernel_read = t.choice("kernel", kernel_name(kernel), kernel_names());
    t.finish();
    if (!(tpu > 0.0) || tpu > kMaxTexelsPerUnit) {
        t.fail("texels_per_unit", "must be in (0, 1000000]");
    }
    if (cap < 1 || cap > kMaxTexelsLimit) t.fail("max_texels", "must be in [1, 1000000000]");
    if (!(radius >= 0.0) || radius > kMaxSplatRadius) {
        t.fail("splat_radius", "must be >= 0 (0: adaptive) and finite");
    }
    if (k < 1 || k > kMaxAdaptiveK) t.fail("adaptive_k", "must be in [1, 65536]");
    texels_per_unit = static_cast<float>(tpu);
    max_texels = static_cast<uint32_t>(cap);
    splat_radius = static_cast<float>(radius);
    adaptive_k = static_cast<int>(k);
    parse_kernel(kernel_read, &kernel);
}

void IllumMapConfig::validate() const {
    const bool ok = texels_per_unit > 0.0f && texels_per_unit <= kMaxTexelsPerUnit &&
                    max_texels >= 1 && max_texels <= kMaxTexelsLimit && splat_radius >= 0.0f &&
                    splat_radius <= kMaxSplatRadius && adaptive_k >= 1 &&
                    adaptive_k <= kMaxAdaptiveK;
    if (!ok) {
        throw InputError("", 0, "illummap", "invalid illumination map configuration: " + to_toml());
    }
}

std::string IllumMapConfig::to_toml() const {
    std::ostringstream out;
    out << "[illummap]\n"
        << "texels_per_unit = " << float_text(texels_per_unit) << "\n"
        << "max_texels = " << max_texels << "\n"
        << "splat_radius = " << float_text(splat_radius) << "\n"
        << "adaptive_k = " << adaptive_k << "\n"
        << "kernel = \"" << kernel_name(kernel) << "\"\n";
    return out.str();
}

// ================================================================= charts

namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
constexpr float kMinRadiusSpacings = 1.5f;  // a footprint spans at least this many texel spacings
constexpr float kCreaseCos = 0.5f;          // footprints stop at creases beyond 60 degrees
constexpr size_t kDensityFaces = 256;       // faces an adaptive density estimate may consult
constexpr double kMaxAxis = double(1u << 24);  // texels along one direction

enum class ChartKind : uint8_t { Sphere, Quad, Disk, Cylinder, Face };

// p(s, t) = o + s a + t b.
struct Affine {
    Vec3 o{0.0f}, a{0.0f}, b{0.0f};
    float aa = 0.0f, ab = 0.0f, jac = 0.0f;  // a.a, a.b, |a x b| (det of the metric = jac^2)

    static Affine make(const Vec3& o, const Vec3& a, const Vec3& b) {
        Affine p{o, a, b};
        p.aa = glm::dot(a, a);
        p.ab = glm::dot(a, b);
        p.jac = glm::length(glm::cross(a, b));
        return p;
    }
    Vec3 point(float s, float t) const { return o + s * a + t * b; }
    // Parameters of the point of the plane nearest x.
    Vec2 project(const Vec3& x) const {
        const Vec3 d = x - o;
        const float da = glm::dot(d, a), db = glm::dot(d, b), bb = glm::dot(b, b);
        const float det = jac * jac;
        return {(bb * da - ab * db) / det, (aa * db - ab * da) / det};
    }
};

// Area of the cell [s0, s1] x [t0, t1] of the (s, t) plane below s + t = 1.
double area_below_diagonal(double s0, double s1, double t0, double t1) {
    const double h = t1 - t0;
    const double a = 1.0 - t1, b = 1.0 - t0;  // the cut height is h up to s = a, b - s up to s = b
    double sum = 0.0;
    const double u0 = std::min(s1, a);
    if (u0 > s0) sum += h * (u0 - s0);
    const double l1 = std::max(s0, a), u1 = std::min(s1, b);
    if (u1 > l1) sum += b * (u1 - l1) - 0.5 * (u1 * u1 - l1 * l1);
    return sum;
}

// Texels of row j of a face's grid: those of the strip that meet s + t <= 1.
uint32_t face_row_length(uint64_t nu, uint64_t nv, uint64_t j) {
    return static_cast<uint32_t>((nu * (nv - j) + nv - 1) / nv);
}

// A chart while it is built: geometry, lattice and per-row/column tables.
// Texel (i, j) spans s in [i, i + 1] / nu and t in [j, j + 1] / nv.
struct BuildChart {
    ChartKind kind = ChartKind::Quad;
    uint32_t face = 0;  // meshes
    uint32_t nu = 1, nv = 1;
    bool periodic = false;            // s wraps (sphere, disk, cylinder)
    double len_s = 0.0, len_t = 0.0;  // world length of the parameter directions
    double area = 0.0;                // true area of the surface (face)
    float st_from_uv[6] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f};
    Affine lower, upper;  // quad: the halves s + t <= 1 and beyond; face: lower
    Vec3 centre{0.0f};    // sphere and disk centre, cylinder base
    Frame frame;          // disk: normal as z; cylinder: axis as z
    float radius = 0.0f, height = 0.0f;
    float spacing = 0.0f;                 // largest texel side, world units
    double cell_area = 0.0;               // texel area: quad and face below the diagonal, cylinder;
                                          // disk: dphi / 2 (R / nv)^2, times 2 j + 1 for row j
    std::vector<uint32_t> row_start;      // nv + 1 entries
    std::vector<float> row_cos, row_sin;  // sphere: cos, sin theta of each row
    std::vector<double> row_area;         // sphere: texel area of each row
    std::vector<float> col_cos, col_sin;  // periodic charts: cos, sin phi of each column

    uint32_t row_length(uint32_t j) const { return row_start[j + 1] - row_start[j]; }
    uint32_t texels() const { return row_start.back(); }
};

BuildChart analytic_chart(const ShapeGeometry& g) {
    BuildChart c;
    std::visit(
        [&](const auto& s) {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                c.kind = ChartKind::Sphere;
                c.periodic = true;
                c.centre = s.center;
                c.radius = s.radius;
                c.len_s = 2.0 * kPi * s.radius;
                c.len_t = kPi * s.radius;
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                c.kind = ChartKind::Quad;
                // surface_point(): v0 + u (v1 - v0) + v (v3 - v0) below the
                // diagonal, v2 + (1 - u)(v3 - v2) + (1 - v)(v1 - v2) beyond.
                c.lower = Affine::make(s.v[0], s.v[1] - s.v[0], s.v[3] - s.v[0]);
                c.upper = Affine::make(s.v[1] + s.v[3] - s.v[2], s.v[2] - s.v[3], s.v[2] - s.v[1]);
                c.len_s = std::max(glm::length(s.v[1] - s.v[0]), glm::length(s.v[2] - s.v[3]));
                c.len_t = std::max(glm::length(s.v[3] - s.v[0]), glm::length(s.v[2] - s.v[1]));
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                c.kind = ChartKind::Disk;
                c.periodic = true;
                c.centre = s.center;
                c.frame = s.frame();
                c.radius = s.radius;
                c.len_s = 2.0 * kPi * s.radius;
                c.len_t = s.radius;
                const float swap[6] = {0.0f, 1.0f, 0.0f, 1.0f, 0.0f, 0.0f};  // s = phi, t = r
                std::copy(swap, swap + 6, c.st_from_uv);
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                c.kind = ChartKind::Cylinder;
                c.periodic = true;
                c.centre = s.base;
                c.frame = s.frame();
                c.radius = s.radius;
                c.height = s.height;
                c.len_s = 2.0 * kPi * s.radius;
                c.len_t = s.height;
            }
        },
        g);
    c.area = shape_area(g);
    return c;
}

// A mesh face's chart: s and t are the barycentrics of the two vertices
// after the corner whose edges are closest to perpendicular, and a lookup's
// uv maps to them affinely (the identity on barycentrics, or the inverse of
// the face's UV triangle).
BuildChart face_chart(const MeshGeometry& m, uint32_t f) {
    BuildChart c;
    c.kind = ChartKind::Face;
    c.face = f;
    const uint32_t* idx = &m.indices[3 * size_t(f)];
    const Vec3 p[3] = {m.positions[idx[0]], m.positions[idx[1]], m.positions[idx[2]]};
    int corner = 0;
    float best = -1.0f;
    for (int k = 0; k < 3; ++k) {
        const Vec3 e1 = p[(k + 1) % 3] - p[k], e2 = p[(k + 2) % 3] - p[k];
        const float l = glm::length(e1) * glm::length(e2);
        const float sine = l > 0.0f ? glm::length(glm::cross(e1, e2)) / l : 0.0f;
        if (sine > best) best = sine, corner = k;
    }
    const Vec3 e1 = p[(corner + 1) % 3] - p[corner], e2 = p[(corner + 2) % 3] - p[corner];
    c.lower = Affine::make(p[corner], e1, e2);
    c.len_s = glm::length(e1);
    c.len_t = glm::length(e2);
    c.area = 0.5 * c.lower.jac;
    // Barycentric weight of vertex k as B[k][0] u + B[k][1] v + B[k][2].
    double B[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    if (!m.uvs.empty()) {
        const glm::dvec2 uv0(m.uvs[idx[0]]), d1 = glm::dvec2(m.uvs[idx[1]]) - uv0,
                                             d2 = glm::dvec2(m.uvs[idx[2]]) - uv0;
        const double det = d1.x * d2.y - d2.x * d1.y;
        const double scale = std::max(glm::dot(d1, d1), glm::dot(d2, d2));
        if (std::abs(det) <= 1e-9 * scale || scale == 0.0) {
            // Degenerate UV triangle: every lookup reads the face's centroid.
            B[1][0] = B[1][1] = B[2][0] = B[2][1] = 0.0;
            B[1][2] = B[2][2] = 1.0 / 3.0;
        } else {
            B[1][0] = d2.y / det, B[1][1] = -d2.x / det;
            B[2][0] = -d1.y / det, B[2][1] = d1.x / det;
            B[1][2] = -(B[1][0] * uv0.x + B[1][1] * uv0.y);
            B[2][2] = -(B[2][0] * uv0.x + B[2][1] * uv0.y);
        }
    }
    B[0][0] = -B[1][0] - B[2][0];
    B[0][1] = -B[1][1] - B[2][1];
    B[0][2] = 1.0 - B[1][2] - B[2][2];
    for (int k = 0; k < 3; ++k) {
        c.st_from_uv[k] = static_cast<float>(B[(corner + 1) % 3][k]);
        c.st_from_uv[3 + k] = static_cast<float>(B[(corner + 2) % 3][k]);
    }
    return c;
}

struct Resolution {
    uint32_t nu = 1, nv = 1;
    uint64_t texels = 1;
};

Resolution resolution_for(const BuildChart& c, double tpu) {
    auto axis = [tpu](double len) { return std::clamp(std::ceil(len * tpu), 1.0, kMaxAxis); };
    double nu = axis(c.len_s), nv = axis(c.len_t);
    if (c.kind == ChartKind::Face) {
        // A sliver face gets at most four times the texels its area asks for.
        const double budget = 4.0 * c.area * tpu * tpu + 4.0, have = 0.5 * nu * nv;
        if (have > budget) {
            const double f = std::sqrt(budget / have);
            nu = std::max(1.0, std::ceil(nu * f));
            nv = std::max(1.0, std::ceil(nv * f));
        }
    }
    Resolution r{static_cast<uint32_t>(nu), static_cast<uint32_t>(nv), 0};
    if (c.kind == ChartKind::Face) {
        for (uint32_t j = 0; j < r.nv; ++j) r.texels += face_row_length(r.nu, r.nv, j);
    } else {
        r.texels = uint64_t(r.nu) * r.nv;
    }
    return r;
}

// The texel density at most `tpu` that keeps the charts within max_texels
// (every chart keeps at least one texel).
double capped_tpu(std::span<const BuildChart> charts, double tpu, uint64_t max_texels) {
    auto total = [&](double d) {
        uint64_t n = 0;
        for (const BuildChart& c : charts) n += resolution_for(c, d).texels;
        return n;
    };
    uint64_t n = total(tpu);
    double f = 1.0;
    for (int iter = 0; iter < 64 && n > max_texels && n > charts.size(); ++iter) {
        f *= std::min(0.98, std::sqrt(double(max_texels) / double(n)));
        n = total(tpu * f);
    }
    return tpu * f;
}

void set_resolution(BuildChart& c, const Resolution& r) {
    c.nu = r.nu;
    c.nv = r.nv;
    c.row_start.assign(size_t(c.nv) + 1, 0);
    for (uint32_t j = 0; j < c.nv; ++j) {
        c.row_start[j + 1] =
            c.row_start[j] + (c.kind == ChartKind::Face ? face_row_length(c.nu, c.nv, j) : c.nu);
    }
    const double dphi = 2.0 * kPi / c.nu;
    if (c.periodic) {
        c.col_cos.resize(c.nu);
        c.col_sin.resize(c.nu);
        for (uint32_t i = 0; i < c.nu; ++i) {
            c.col_cos[i] = static_cast<float>(std::cos((i + 0.5) * dphi));
            c.col_sin[i] = static_cast<float>(std::sin((i + 0.5) * dphi));
        }
    }
    const double R = c.radius;
    switch (c.kind) {
        case ChartKind::Sphere:
            c.row_cos.resize(c.nv);
            c.row_sin.resize(c.nv);
            c.row_area.resize(c.nv);
            for (uint32_t j = 0; j < c.nv; ++j) {
                const double theta = (j + 0.5) * kPi / c.nv;
                c.row_cos[j] = static_cast<float>(std::cos(theta));
                c.row_sin[j] = static_cast<float>(std::sin(theta));
                // R^2 dphi (cos theta0 - cos theta1)
                c.row_area[j] =
                    R * R * dphi * (std::cos(j * kPi / c.nv) - std::cos((j + 1) * kPi / c.nv));
            }
            c.spacing = static_cast<float>(std::max(2.0 * kPi * R / c.nu, kPi * R / c.nv));
            break;
        case ChartKind::Disk:
            c.spacing = static_cast<float>(std::max(2.0 * kPi * R / c.nu, R / c.nv));
            c.cell_area = 0.5 * dphi * (R / c.nv) * (R / c.nv);
            break;
        case ChartKind::Cylinder:
            c.spacing = static_cast<float>(std::max(2.0 * kPi * R / c.nu, double(c.height) / c.nv));
            c.cell_area = R * dphi * c.height / c.nv;
            break;
        case ChartKind::Quad:
        case ChartKind::Face:
            c.spacing = static_cast<float>(std::max(c.len_s / c.nu, c.len_t / c.nv));
            c.cell_area = c.lower.jac / (double(c.nu) * c.nv);
            break;
    }
}

// Area of a quad's or face's texel (i, j) that the diagonal s + t = 1 cuts.
double cut_texel_area(const BuildChart& c, uint32_t i, uint32_t j) {
    const double s0 = double(i) / c.nu, s1 = double(i + 1) / c.nu;
    const double t0 = double(j) / c.nv, t1 = double(j + 1) / c.nv;
    const double below = area_below_diagonal(s0, s1, t0, t1), cell = 1.0 / (double(c.nu) * c.nv);
    if (c.kind == ChartKind::Face) return c.lower.jac * below;
    return c.lower.jac * below + c.upper.jac * std::max(0.0, cell - below);
}

// True area of the part of texel (i, j) on the surface.
double true_texel_area(const BuildChart& c, uint32_t i, uint32_t j) {
    switch (c.kind) {
        case ChartKind::Sphere:
            return c.row_area[j];
        case ChartKind::Disk:
            return c.cell_area * (2.0 * j + 1.0);
        case ChartKind::Cylinder:
            return c.cell_area;
        case ChartKind::Quad:
        case ChartKind::Face:
            // Below the diagonal: (i + 1) / nu + (j + 1) / nv <= 1.
            if (uint64_t(i + 1) * c.nv + uint64_t(j + 1) * c.nu <= uint64_t(c.nu) * c.nv) {
                return c.cell_area;
            }
            return cut_texel_area(c, i, j);
    }
    return 0.0;
}

// The chart coordinates of a photon: from its uv, or for a face from its
// position (robust whether or not the mesh has UVs).
Vec2 photon_st(const BuildChart& c, const Photon& p) {
    if (c.kind == ChartKind::Face) {
        if (!(c.lower.jac > 0.0f)) return Vec2(1.0f / 3.0f);
        Vec2 st = glm::max(c.lower.project(p.position), Vec2(0.0f));
        const float sum = st.x + st.y;
        if (sum > 1.0f) st /= sum;
        return st;
    }
    const float* m = c.st_from_uv;
    float s = m[0] * p.uv.x + m[1] * p.uv.y + m[2], t = m[3] * p.uv.x + m[4] * p.uv.y + m[5];
    s = c.periodic ? s - std::floor(s) : clamp01(s);
    return {s, clamp01(t)};
}

// ============================================================= footprints
//
// Each calls f(i, j, d2) for the texels (i, j) of a chart whose centre lies
// within r of x (world space, d2 the squared distance). Rows come from the
// parameterisation's own geometry, columns from the law of cosines (periodic
// charts) or the footprint ellipse in parameter space (affine charts), and
// every candidate is checked against its exact distance.

// Calls f(i) for the columns of a periodic lattice whose centre angle lies
// within delta of phi (delta >= pi: all).
template <class F>
void for_each_column(uint32_t nu, float phi, float delta, F&& f) {
    if (delta < kPi) {
        const float scale = nu * kInv2Pi;
        const auto lo = static_cast<int64_t>(std::ceil((phi - delta) * scale - 0.5f));
        const auto hi = static_cast<int64_t>(std::floor((phi + delta) * scale - 0.5f));
        if (hi - lo + 1 < int64_t(nu)) {
            for (int64_t i = lo; i <= hi; ++i) {
                const int64_t w = i % int64_t(nu);
                f(static_cast<uint32_t>(w < 0 ? w + nu : w));
            }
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
std::pair<int64_t, int64_t> centre_range(float a, float b, uint32_t n) {
    const double lo = std::max(0.0, std::ceil(double(a) * n - 0.5));
    const double hi = std::min(double(n) - 1.0, std::floor(double(b) * n - 0.5));
    return {static_cast<int64_t>(lo), static_cast<int64_t>(hi)};
}

template <class F>
void sphere_footprint(const BuildChart& c, const Vec3& x, float r, F&& f) {
    const Vec3 dx = x - c.centre;
    const float rho = glm::length(dx), R = c.radius, r2 = r * r;
    if (!(rho > 0.0f)) return;
    const Vec3 n = dx / rho;
    // d^2 = (rho - R)^2 + 2 R rho (1 - cos gamma), gamma the angle at the centre.
    const float cmin = (rho * rho + R * R - r2) / (2.0f * R * rho);
    if (cmin > 1.0f) return;
    const float gamma = cmin <= -1.0f ? kPi : std::acos(cmin);
    const float ct_p = std::clamp(n.y, -1.0f, 1.0f), st_p = safe_sqrt(1.0f - ct_p * ct_p);
    const float theta_p = std::acos(ct_p), phi_p = wrapped_atan2(n.z, n.x);
    const auto [j_lo, j_hi] =
        centre_range((theta_p - gamma) * kInvPi, (theta_p + gamma) * kInvPi, c.nv);
    const float radial2 = sqr(rho - R), cross = R * rho;
    for (int64_t j = j_lo; j <= j_hi; ++j) {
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
}

template <class F>
void disk_footprint(const BuildChart& c, const Vec3& x, float r, F&& f) {
    const Vec3 l = c.frame.to_local(x - c.centre);
    const float r2 = r * r, rp2 = r2 - l.z * l.z;
    if (!(rp2 > 0.0f)) return;
    const float rp = std::sqrt(rp2), rho_p = std::sqrt(l.x * l.x + l.y * l.y), R = c.radius;
    const float phi_p = wrapped_atan2(l.y, l.x);
    const auto [j_lo, j_hi] = centre_range((rho_p - rp) / R, (rho_p + rp) / R, c.nv);
    for (int64_t j = j_lo; j <= j_hi; ++j) {
        const float rho = (j + 0.5f) * R / c.nv;
        const float delta = arc_half_width(rho * rho + rho_p * rho_p - rp2, 2.0f * rho * rho_p);
        if (delta < 0.0f) continue;
        for_each_column(c.nu, phi_p, delta, [&](uint32_t i) {
            const float d2 =
                sqr(rho * c.col_cos[i] - l.x) + sqr(rho * c.col_sin[i] - l.y) + l.z * l.z;
            if (d2 < r2) f(i, static_cast<uint32_t>(j), d2);
        });
    }
}

template <class F>
void cylinder_footprint(const BuildChart& c, const Vec3& x, float r, F&& f) {
    const Vec3 l = c.frame.to_local(x - c.centre);
    const float r2 = r * r, R = c.radius, H = c.height;
    const float rho_p = std::sqrt(l.x * l.x + l.y * l.y), phi_p = wrapped_atan2(l.y, l.x);
    const auto [j_lo, j_hi] = centre_range((l.z - r) / H, (l.z + r) / H, c.nv);
    for (int64_t j = j_lo; j <= j_hi; ++j) {
        const float dh2 = sqr((j + 0.5f) * H / c.nv - l.z);
        if (dh2 >= r2) continue;
        const float delta = arc_half_width(R * R + rho_p * rho_p + dh2 - r2, 2.0f * R * rho_p);
        if (delta < 0.0f) continue;
        for_each_column(c.nu, phi_p, delta, [&](uint32_t i) {
            const float d2 = sqr(R * c.col_cos[i] - l.x) + sqr(R * c.col_sin[i] - l.y) + dh2;
            if (d2 < r2) f(i, static_cast<uint32_t>(j), d2);
        });
    }
}

// Quads (two affine halves) and faces (one, with triangular rows): the
// footprint of each affine piece is an ellipse in (s, t).
template <class F>
void affine_footprint(const BuildChart& c, const Vec3& x, float r, F&& f) {
    const float r2 = r * r;
    struct Piece {
        const Affine* map;
        Vec2 st;    // parameters of x's projection
        float rp2;  // squared footprint radius in the piece's plane
    };
    Piece pieces[2];
    int count = 0;
    float t_lo = std::numeric_limits<float>::max(), t_hi = -t_lo;
    auto add = [&](const Affine& a) {
        if (!(a.jac > 0.0f)) return;
        const Vec2 st = a.project(x);
        const Vec3 off = x - a.point(st.x, st.y);
        const float rp2 = r2 - glm::dot(off, off);
        if (!(rp2 > 0.0f)) return;
        const float half = std::sqrt(a.aa * rp2) / a.jac;  // sqrt(a.a rp2 / det)
        t_lo = std::min(t_lo, st.y - half);
        t_hi = std::max(t_hi, st.y + half);
        pieces[count++] = {&a, st, rp2};
    };
    add(c.lower);
    if (c.kind == ChartKind::Quad) add(c.upper);
    if (count == 0) return;
    const auto [j_lo, j_hi] = centre_range(t_lo, t_hi, c.nv);
    for (int64_t j = j_lo; j <= j_hi; ++j) {
        const float t = (j + 0.5f) / c.nv;
        float s_lo = std::numeric_limits<float>::max(), s_hi = -s_lo;
        for (int k = 0; k < count; ++k) {
            // a.a sigma^2 + 2 a.b tau sigma + b.b tau^2 <= rp2, sigma = s - s_x, tau = t - t_x
            const Affine& a = *pieces[k].map;
            const float tau = t - pieces[k].st.y;
            const float disc = a.aa * pieces[k].rp2 - a.jac * a.jac * tau * tau;
            if (disc < 0.0f) continue;
            const float root = std::sqrt(disc), mid = pieces[k].st.x - a.ab * tau / a.aa;
            s_lo = std::min(s_lo, mid - root / a.aa);
            s_hi = std::max(s_hi, mid + root / a.aa);
        }
        if (s_lo > s_hi) continue;
        const uint32_t row = static_cast<uint32_t>(j);
        auto [i_lo, i_hi] = centre_range(s_lo, s_hi, c.nu);
        i_hi = std::min<int64_t>(i_hi, int64_t(c.row_length(row)) - 1);
        const float inv_nu = 1.0f / c.nu;
        for (int64_t i = i_lo; i <= i_hi; ++i) {
            const float s = (i + 0.5f) * inv_nu;
            const Affine& a = (c.kind == ChartKind::Quad && s + t > 1.0f) ? c.upper : c.lower;
            const Vec3 d = a.point(s, t) - x;
            const float d2 = glm::dot(d, d);
            if (d2 < r2) f(static_cast<uint32_t>(i), row, d2);
        }
    }
}

template <class F>
void for_each_texel_near(const BuildChart& c, const Vec3& x, float r, F&& f) {
    switch (c.kind) {
        case ChartKind::Sphere:
            sphere_footprint(c, x, r, f);
            break;
        case ChartKind::Disk:
            disk_footprint(c, x, r, f);
            break;
        case ChartKind::Cylinder:
            cylinder_footprint(c, x, r, f);
            break;
        case ChartKind::Quad:
        case ChartKind::Face:
            affine_footprint(c, x, r, f);
            break;
    }
}

// K(d, r) r^2 = K(d / r, 1): the kernel on the unit disc, so that the
// footprint loops need no division.
float unit_kernel(KernelType k, float d2_over_r2) {
    return kernel_weight(k, std::sqrt(d2_over_r2), 1.0f);
}

// r^2 x the sum over the footprint's texels of K x true texel area (the
// midpoint rule for the kernel's integral over the surface: r^2 away from
// borders).
double footprint_mass(const BuildChart& c, const Vec3& x, float r, KernelType k) {
    double mass = 0.0;
    const float inv_r2 = 1.0f / (r * r);
    for_each_texel_near(c, x, r, [&](uint32_t i, uint32_t j, float d2) {
        mass += double(unit_kernel(k, d2 * inv_r2)) * true_texel_area(c, i, j);
    });
    return mass;
}

// Adds scale x K r^2 to the footprint's texels.
void deposit(const BuildChart& c, Color* texels, const Vec3& x, float r, KernelType k,
             const Color& scale) {
    const float inv_r2 = 1.0f / (r * r);
    const uint32_t* rows = c.row_start.data();
    for_each_texel_near(c, x, r, [&](uint32_t i, uint32_t j, float d2) {
        texels[rows[j] + i] += scale * unit_kernel(k, d2 * inv_r2);
    });
}

// =========================================================== density pyramid

// Photon counts and true areas over a chart's lattice, in cells of 2 x 2
// texels at the base and halving the resolution per level: the adaptive
// footprint's density estimate.
class DensityPyramid {
public:
    struct Window {
        uint32_t count = 0;
        double area = 0.0;
    };

    explicit DensityPyramid(const BuildChart& c) : nu_(c.nu), nv_(c.nv), periodic_(c.periodic) {
        Level base;
        base.w = (c.nu + 1) / 2;
        base.h = (c.nv + 1) / 2;
        base.count.assign(size_t(base.w) * base.h, 0);
        base.area.assign(size_t(base.w) * base.h, 0.0);
        for (uint32_t j = 0; j < c.nv; ++j) {
            for (uint32_t i = 0; i < c.row_length(j); ++i) {
                base.area[size_t(j / 2) * base.w + i / 2] += true_texel_area(c, i, j);
            }
        }
        levels_.push_back(std::move(base));
    }

    void add(Vec2 st) {
        Level& b = levels_[0];
        const uint32_t i = std::min(nu_ - 1, static_cast<uint32_t>(st.x * nu_)) / 2;
        const uint32_t j = std::min(nv_ - 1, static_cast<uint32_t>(st.y * nv_)) / 2;
        ++b.count[size_t(j) * b.w + i];
    }

    void finish() {
        while (levels_.back().w > 1 || levels_.back().h > 1) {
            const Level& l = levels_.back();
            Level up;
            up.w = (l.w + 1) / 2;
            up.h = (l.h + 1) / 2;
            up.count.assign(size_t(up.w) * up.h, 0);
            up.area.assign(size_t(up.w) * up.h, 0.0);
            for (uint32_t j = 0; j < l.h; ++j) {
                for (uint32_t i = 0; i < l.w; ++i) {
                    up.count[size_t(j / 2) * up.w + i / 2] += l.count[size_t(j) * l.w + i];
                    up.area[size_t(j / 2) * up.w + i / 2] += l.area[size_t(j) * l.w + i];
                }
            }
            levels_.push_back(std::move(up));
        }
    }

    // The smallest 2 x 2-cell window around st holding k photons, or the whole chart.
    Window query(Vec2 st, uint32_t k) const {
        Window win;
        for (size_t level = 0; level < levels_.size(); ++level) {
            const Level& l = levels_[level];
            const double texels_per_cell = double(uint64_t(2) << level);
            uint32_t is[2], js[2];
            const int ni = pair(st.x * nu_ / texels_per_cell - 0.5, l.w, periodic_, is);
            const int nj = pair(st.y * nv_ / texels_per_cell - 0.5, l.h, false, js);
            win = {};
            for (int b = 0; b < nj; ++b) {
                for (int a = 0; a < ni; ++a) {
                    win.count += l.count[size_t(js[b]) * l.w + is[a]];
                    win.area += l.area[size_t(js[b]) * l.w + is[a]];
                }
            }
            if (win.count >= k) break;
        }
        return win;
    }

private:
    struct Level {
        uint32_t w = 1, h = 1;
        std::vector<uint32_t> count;
        std::vector<double> area;
    };
    // The two cells nearest to x (in cell units, centres at integers).
    static int pair(double x, uint32_t n, bool wrap, uint32_t out[2]) {
        if (n == 1) {
            out[0] = 0;
            return 1;
        }
        auto i0 = static_cast<int64_t>(std::floor(x));
        if (wrap) {
            const int64_t m = int64_t(n);
            out[0] = static_cast<uint32_t>(((i0 % m) + m) % m);
            out[1] = static_cast<uint32_t>((((i0 + 1) % m) + m) % m);
        } else {
            i0 = std::clamp<int64_t>(i0, 0, int64_t(n) - 2);
            out[0] = static_cast<uint32_t>(i0);
            out[1] = static_cast<uint32_t>(i0 + 1);
        }
        return 2;
    }

    uint32_t nu_, nv_;
    bool periodic_;
    std::vector<Level> levels_;
};

// r = sqrt(k / (pi rho)) with rho = count / area, at most the radius of a
// disc of the area consulted.
float density_radius(uint32_t count, double area, int k) {
    const double cap = std::sqrt(area / kPi);
    if (count == 0) return static_cast<float>(cap);
    return static_cast<float>(std::min(cap, std::sqrt(k * area / (kPi * count))));
}

// ================================================================== meshes

Vec3 face_normal(const MeshGeometry& m, uint32_t f) {
    const Vec3& a = m.positions[m.indices[3 * size_t(f)]];
    const Vec3& b = m.positions[m.indices[3 * size_t(f) + 1]];
    const Vec3& c = m.positions[m.indices[3 * size_t(f) + 2]];
    const Vec3 n = glm::cross(b - a, c - a);
    const float l = glm::length(n);
    return l > 0.0f ? n / l : Vec3(0.0f);
}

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

// Breadth-first walks over a mesh's faces through shared vertices (welded
// by position, so that split vertices still connect).
class FaceWalker {
public:
    explicit FaceWalker(const MeshGeometry& m) {
        const size_t nv = m.positions.size();
        std::vector<uint32_t> order(nv);
        std::iota(order.begin(), order.end(), 0u);
        auto key = [&](uint32_t v) {
            return std::tuple(m.positions[v].x, m.positions[v].y, m.positions[v].z, v);
        };
        std::sort(order.begin(), order.end(),
                  [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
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

    // Fills `out` with the faces reached from `start` through accepted faces,
    // in breadth-first order, at most max_faces of them.
    template <class Accept>
    void walk(uint32_t start, Accept&& accept, std::vector<uint32_t>& out,
              size_t max_faces = std::numeric_limits<size_t>::max()) {
        out.clear();
        if (++epoch_ == 0) {
            std::fill(stamp_.begin(), stamp_.end(), 0u);
            epoch_ = 1;
        }
        stamp_[start] = epoch_;
        if (!accept(start)) return;
        out.push_back(start);
        for (size_t head = 0; head < out.size(); ++head) {
            const size_t f = out[head];
            for (size_t k = 3 * f; k < 3 * f + 3; ++k) {
                const uint32_t w = corner_vertex_[k];
                for (uint32_t e = first_[w]; e < first_[w + 1]; ++e) {
                    const uint32_t g = faces_[e];
                    if (stamp_[g] == epoch_) continue;
                    stamp_[g] = epoch_;
                    if (!accept(g)) continue;
                    out.push_back(g);
                    if (out.size() >= max_faces) return;
                }
            }
        }
    }

private:
    std::vector<uint32_t> corner_vertex_;  // welded vertex of each index
    std::vector<uint32_t> first_, faces_;  // welded vertex -> faces (CSR)
    std::vector<uint32_t> stamp_;
    uint32_t epoch_ = 0;
};

// The outward geometric normal of a shape at p (false for an invalid primitive).
bool outward_normal(const ShapeGeometry& g, uint32_t prim, const Vec3& p, Vec3* n) {
    return std::visit(
        [&](const auto& s) -> bool {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                *n = p - s.center;
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                *n = s.normal();
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                *n = s.normal;
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                const Vec3 d = p - s.base;
                *n = d - s.axis * glm::dot(d, s.axis);
            } else {
                if (prim >= s.triangle_count()) return false;
                *n = face_normal(s, prim);
            }
            return true;
        },
        g);
}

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
    std::vector<uint32_t> walk_buffer;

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
    void build_analytic(uint32_t shape, SurfaceSide side, const std::vector<uint32_t>& ids);
    void build_mesh(uint32_t shape, SurfaceSide side, const std::vector<uint32_t>& ids,
                    FaceWalker& walker);
    void mesh_radii(const MeshGeometry& m, FaceWalker& walker, std::span<const uint32_t> ids,
                    std::span<const uint32_t> face_photons, std::span<const BuildChart> charts,
                    std::vector<Splat>& splats);
    void reach(MeshBuild& b, const Splat& s, bool charted_only);
    void add_reached_faces(MeshBuild& b, double tpu, float r_cap);
    void splat_mesh(MeshBuild& b, std::span<const uint32_t> ids, uint32_t first);
    uint32_t add_chart(const BuildChart& c);
    void finish_surface(uint32_t shape, SurfaceSide side, SurfaceMap map,
                        std::span<const BuildChart> charts, uint32_t first_chart);

    bool adaptive() const { return cfg.splat_radius <= 0.0f; }
    float clamp_radius(float r, const BuildChart& own, float r_cap) const {
        const float r_min = kMinRadiusSpacings * own.spacing;
        return std::clamp(r, r_min, std::max(r_min, r_cap));
    }
    // Puts the whole power in the texel holding the photon: the footprint
    // missed every texel centre (it cannot when r >= 1.5 texel spacings,
    // but a degenerate surface might).
    void deposit_in_own_texel(const BuildChart& c, Color* texels, const Photon& p) {
        const Vec2 st = photon_st(c, p);
        const uint32_t j = std::min(c.nv - 1, static_cast<uint32_t>(st.y * c.nv));
        const uint32_t i = std::min(c.row_length(j) - 1, static_cast<uint32_t>(st.x * c.nu));
        const double a = true_texel_area(c, i, j);
        if (a > 0.0) {
            texels[c.row_start[j] + i] += p.power / static_cast<float>(a);
        } else {
            ++maps.stats_.photons_dropped;
            --maps.stats_.photons_splatted;
        }
    }
};

IlluminationMaps::IlluminationMaps(const Scene& scene, const PhotonList& photons,
                                   const IllumMapConfig& config) {
    config.validate();
    const auto t0 = std::chrono::steady_clock::now();
    Builder{*this, scene, photons, config, {}}.build();
    stats_.build_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void IlluminationMaps::Builder::build() {
    const size_t n_shapes = scene.shapes.size();
    // Photons by surface side, in list order.
    std::vector<std::vector<uint32_t>> groups(2 * n_shapes);
    for (size_t i = 0; i < list.photons.size(); ++i) {
        const Photon& p = list.photons[i];
        Vec3 ng;
        const bool valid =
            p.surface < n_shapes && is_finite(p.position) && p.power.is_finite() &&
            !p.power.has_negative() &&
            outward_normal(scene.shapes[p.surface].geometry, p.primitive, p.position, &ng);
        if (!valid) {
            ++maps.stats_.photons_dropped;
            continue;
        }
        if (p.power.is_black()) continue;
        const float cos_n = glm::dot(ng, p.normal);
        const SurfaceSide side = cos_n != 0.0f ? side_of(ng, p.normal) : side_of(ng, p.wi);
        groups[2 * p.surface + static_cast<size_t>(side)].push_back(static_cast<uint32_t>(i));
    }
    maps.surface_of_.assign(2 * n_shapes, -1);
    for (uint32_t shape = 0; shape < n_shapes; ++shape) {
        const ShapeGeometry& g = scene.shapes[shape].geometry;
        const bool mesh = std::holds_alternative<MeshGeometry>(g);
        std::optional<FaceWalker> walker;
        for (SurfaceSide side : {SurfaceSide::Front, SurfaceSide::Back}) {
            const auto& ids = groups[2 * shape + static_cast<size_t>(side)];
            if (ids.empty()) continue;
            maps.stats_.photons_splatted += ids.size();
            if (!mesh) {
                build_analytic(shape, side, ids);
                continue;
            }
            if (!walker) walker.emplace(std::get<MeshGeometry>(g));
            build_mesh(shape, side, ids, *walker);
        }
    }
    maps.texels_.shrink_to_fit();
    maps.rows_.shrink_to_fit();
    maps.charts_.shrink_to_fit();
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
    maps.texels_.resize(maps.texels_.size() + c.texels());
    maps.charts_.push_back(rec);
    return static_cast<uint32_t>(maps.charts_.size() - 1);
}

// Totals of the surface side's charts (charts[k] is maps.charts_[first_chart + k]).
void IlluminationMaps::Builder::finish_surface(uint32_t shape, SurfaceSide side, SurfaceMap map,
                                               std::span<const BuildChart> charts,
                                               uint32_t first_chart) {
    double power[3] = {0.0, 0.0, 0.0};
    for (size_t k = 0; k < charts.size(); ++k) {
        const BuildChart& c = charts[k];
        const Color* tex = maps.texels_.data() + maps.charts_[first_chart + k].texel_base;
        for (uint32_t j = 0; j < c.nv; ++j) {
            for (uint32_t i = 0; i < c.row_length(j); ++i) {
                const double a = true_texel_area(c, i, j);
                const Color& E = tex[c.row_start[j] + i];
                for (int ch = 0; ch < 3; ++ch) power[ch] += a * E[ch];
                map.area += a;
            }
        }
        map.texels += c.texels();
    }
    map.power = Color(float(power[0]), float(power[1]), float(power[2]));
    map.faces = static_cast<uint32_t>(charts.size());
    maps.surface_of_[2 * size_t(shape) + static_cast<size_t>(side)] =
        static_cast<int32_t>(maps.surfaces_.size());
    maps.surfaces_.push_back(map);
}

void IlluminationMaps::Builder::build_analytic(uint32_t shape, SurfaceSide side,
                                               const std::vector<uint32_t>& ids) {
    const ShapeGeometry& g = scene.shapes[shape].geometry;
    BuildChart c = analytic_chart(g);
    const double tpu = capped_tpu(std::span(&c, 1), cfg.texels_per_unit, cfg.max_texels);
    set_resolution(c, resolution_for(c, tpu));

    const Bounds3 bounds = shape_bounds(g);
    const float r_cap = glm::length(bounds.hi - bounds.lo);
    std::vector<float> radius(ids.size(), cfg.splat_radius);
    if (adaptive()) {
        DensityPyramid pyramid(c);
        for (uint32_t id : ids) pyramid.add(photon_st(c, list.photons[id]));
        pyramid.finish();
        for (size_t k = 0; k < ids.size(); ++k) {
            const auto win = pyramid.query(photon_st(c, list.photons[ids[k]]), cfg.adaptive_k);
            radius[k] = density_radius(win.count, win.area, cfg.adaptive_k);
        }
    }

    const uint32_t index = add_chart(c);
    Color* tex = maps.texels_.data() + maps.charts_[index].texel_base;
    for (size_t k = 0; k < ids.size(); ++k) {
        const Photon& p = list.photons[ids[k]];
        const float r = clamp_radius(radius[k], c, r_cap);
        const double mass = footprint_mass(c, p.position, r, cfg.kernel);
        if (mass > 0.0) {
            deposit(c, tex, p.position, r, cfg.kernel, p.power / static_cast<float>(mass));
        } else {
            deposit_in_own_texel(c, tex, p);
        }
    }
    SurfaceMap map;
    map.chart = index;
    finish_surface(shape, side, map, std::span(&c, 1), index);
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
        if (!pyr) pyr.emplace(c);
        pyr->add(photon_st(c, list.photons[ids[n]]));
    }
    for (auto& pyr : pyramids) {
        if (pyr) pyr->finish();
    }
    for (size_t n = 0; n < ids.size(); ++n) {
        const uint32_t chart = splats[n].chart;
        DensityPyramid::Window w;
        if (pyramids[chart]) {
            w = pyramids[chart]->query(photon_st(charts[chart], list.photons[ids[n]]), k);
        }
        if (w.count < k) w = neighbourhood(chart);
        splats[n].r = density_radius(w.count, w.area, cfg.adaptive_k);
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
        const Splat& s = b.splats[n];
        reach(b, s, true);
        double mass = 0.0;
        for (uint32_t g : walk_buffer) {
            mass += footprint_mass(b.charts[b.chart_of[g]], s.x, s.r, cfg.kernel);
        }
        if (!(mass > 0.0)) {
            deposit_in_own_texel(b.charts[s.chart], texels_of(s.chart), list.photons[ids[n]]);
            continue;
        }
        const Color scale = s.power / static_cast<float>(mass);
        for (uint32_t g : walk_buffer) {
            const uint32_t chart = b.chart_of[g];
            deposit(b.charts[chart], texels_of(chart), s.x, s.r, cfg.kernel, scale);
        }
    }
}

void IlluminationMaps::Builder::build_mesh(uint32_t shape, SurfaceSide side,
                                           const std::vector<uint32_t>& ids, FaceWalker& walker) {
    const MeshGeometry& m = std::get<MeshGeometry>(scene.shapes[shape].geometry);
    const size_t n_faces = m.triangle_count();
    std::vector<uint32_t> face_photons(n_faces, 0);
    for (uint32_t id : ids) ++face_photons[list.photons[id].primitive];

    // Charts of the faces with photons, at the density that fits max_texels.
    MeshBuild b{m, walker, {}, std::vector<uint32_t>(n_faces, kNone), {}};
    for (uint32_t f = 0; f < n_faces; ++f) {
        if (face_photons[f] == 0) continue;
        b.chart_of[f] = static_cast<uint32_t>(b.charts.size());
        b.charts.push_back(face_chart(m, f));
    }
    const double tpu = capped_tpu(b.charts, cfg.texels_per_unit, cfg.max_texels);
    for (BuildChart& c : b.charts) set_resolution(c, resolution_for(c, tpu));

    b.splats.resize(ids.size());
    for (size_t n = 0; n < ids.size(); ++n) {
        const Photon& p = list.photons[ids[n]];
        b.splats[n] = {p.position, p.power, 0.0f, b.chart_of[p.primitive]};
    }
    mesh_radii(m, walker, ids, face_photons, b.charts, b.splats);
    const Bounds3 bounds = shape_bounds(m);
    const float r_cap = glm::length(bounds.hi - bounds.lo);
    for (Splat& s : b.splats) s.r = clamp_radius(s.r, b.charts[s.chart], r_cap);
    add_reached_faces(b, tpu, r_cap);

    const uint32_t first = static_cast<uint32_t>(maps.charts_.size());
    for (const BuildChart& c : b.charts) add_chart(c);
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

Color IlluminationMaps::sample(const Chart& c, Vec2 uv) const {
    const float* m = c.st_from_uv;
    float s = m[0] * uv.x + m[1] * uv.y + m[2];
    float t = m[3] * uv.x + m[4] * uv.y + m[5];
    if (!(std::isfinite(s) && std::isfinite(t))) return {};
    s = c.periodic ? s - std::floor(s) : clamp01(s);
    t = clamp01(t);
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
