#include "mapping/illumination_charts.h"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <variant>

namespace caustica::illum_detail {

namespace {

constexpr double kMaxAxis = double(1u << 24);  // texels along one direction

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

// Whether a quad's two halves are one affine map to within the rounding of
// its vertices (a parallelogram, whose v1 + v3 - v2 rounds near v0).
bool one_affine_map(const Affine& p, const Affine& q) {
    auto largest = [](const Vec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); };
    const float scale = std::max({largest(p.o), largest(p.a), largest(p.b)});
    const float tol = 1e-6f * scale;
    return largest(p.o - q.o) <= tol && largest(p.a - q.a) <= tol && largest(p.b - q.b) <= tol;
}

}  // namespace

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
                if (one_affine_map(c.lower, c.upper)) c.kind = ChartKind::Parallelogram;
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
    c.inv_nu = 1.0f / float(c.nu);
    c.inv_nv = 1.0f / float(c.nv);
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
        case ChartKind::Parallelogram:
        case ChartKind::Face:
            c.spacing = static_cast<float>(std::max(c.len_s / c.nu, c.len_t / c.nv));
            c.cell_area = c.lower.jac / (double(c.nu) * c.nv);
            // As cut_texel_area computes it for a texel wholly beyond the diagonal.
            c.upper_cell_area = c.upper.jac * (1.0 / (double(c.nu) * c.nv));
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

// The chart coordinates of a photon: from its uv, or for a face from its
// position (robust whether or not the mesh has UVs).
Vec2 photon_st(const BuildChart& c, const PhotonRecords& photons, size_t i) {
    if (c.kind == ChartKind::Face) {
        if (!(c.lower.jac > 0.0f)) return Vec2(1.0f / 3.0f);
        Vec2 st = glm::max(c.lower.project(photons.position(i)), Vec2(0.0f));
        const float sum = st.x + st.y;
        if (sum > 1.0f) st /= sum;
        return st;
    }
    const float* m = c.st_from_uv;
    const Vec2 uv = photons.uv(i);
    float s = m[0] * uv.x + m[1] * uv.y + m[2], t = m[3] * uv.x + m[4] * uv.y + m[5];
    s = c.periodic ? s - std::floor(s) : clamp01(s);
    return {s, clamp01(t)};
}

}  // namespace caustica::illum_detail
