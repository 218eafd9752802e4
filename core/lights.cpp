#include "core/lights.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/sampling.h"

namespace caustica {

namespace {

constexpr double kPiDouble = 3.14159265358979323846;

const ShapeGeometry& geometry_of(const AreaLight& l, std::span<const Shape> shapes) {
    return shapes[l.shape].geometry;
}

// The surface coordinates of an area sample.
Vec2 sample_uv(const ShapeGeometry& g, const AreaSample& as) { return surface_point(g, as.primitive, as.b, as.p).uv; }

float spot_falloff(const SpotLight& l, float cos_theta) {
    return smoothstep(l.cos_outer, l.cos_inner, cos_theta);
}

// Whether the cone a sphere of squared radius r2 subtends from a point at
// squared distance d2 from its centre can be sampled: the point is outside,
// and the cone's squared sine is a normal float (a far and tiny sphere's
// flushes to zero, and the sampling would divide by it). Otherwise the
// sphere is sampled by area; sample_li and pdf_li agree on which.
bool sphere_cone_samplable(float d2, float r2) {
    return d2 > r2 * 1.0001f && r2 / d2 >= std::numeric_limits<float>::min();
}

// Uniform sampling of the cone a sphere subtends from an outside point
// (pbrt-v4, "Sampling Spheres"); nullopt when ref is inside.
std::optional<LightLiSample> sample_sphere_cone(const AreaLight& l, const SphereGeometry& s,
                                                const Vec3& ref, Vec2 u) {
    const Vec3 to_center = s.center - ref;
    const float d2 = glm::dot(to_center, to_center);
    const float r2 = s.radius * s.radius;
    if (!sphere_cone_samplable(d2, r2)) return std::nullopt;
    const float sin2_max = r2 / d2;
    const float sin_max = std::sqrt(sin2_max);
    const float one_minus_cos_max = subtended_cone_one_minus_cos(sin2_max);
    const auto [cos_theta, sin2_theta] = sample_cone_angle(u.x, one_minus_cos_max);
    // The point on the sphere seen along the sampled direction, from the
    // angle alpha at the centre between the normal there and the direction
    // to ref (pbrt-v4, "Sampling Spheres"): no ray-sphere intersection.
    const float cos_alpha =
        sin2_theta / sin_max + cos_theta * safe_sqrt(1.0f - sin2_theta / sin2_max);
    const float sin_alpha = safe_sqrt(1.0f - cos_alpha * cos_alpha);
    const Frame frame(to_center / std::sqrt(d2));
    const Vec3 n = frame.to_world(-spherical_direction(sin_alpha, cos_alpha, 2.0f * kPi * u.y));
    LightLiSample ls;
    ls.p_light = s.center + s.radius * n;
    ls.n_light = n;
    const Vec3 to_light = ls.p_light - ref;
    ls.distance = glm::length(to_light);
    ls.wi = to_light / ls.distance;
    const Vec3 wi = ls.wi;
    ls.pdf = cone_pdf(one_minus_cos_max);
    ls.Li = l.textured() ? area_light_L(l, n, -wi, surface_point(s, 0, Vec2(0.0f), ls.p_light).uv)
                         : area_light_L(l, n, -wi);
    return ls;
}

std::optional<LightLiSample> sample_area_light(const AreaLight& l, std::span<const Shape> shapes,
                                               const Vec3& ref, float uc, Vec2 u) {
    const ShapeGeometry& g = geometry_of(l, shapes);
    if (const auto* s = std::get_if<SphereGeometry>(&g)) {
        if (auto ls = sample_sphere_cone(l, *s, ref, u)) return ls;
    }
    const AreaSample as = sample_area(g, uc, u);
    const Vec3 to_light = as.p - ref;
    const float dist2 = glm::dot(to_light, to_light);
    if (dist2 == 0.0f) return std::nullopt;
    LightLiSample ls;
    ls.distance = std::sqrt(dist2);
    ls.wi = to_light / ls.distance;
    const float cos_light = std::abs(glm::dot(as.n, ls.wi));
    if (cos_light == 0.0f) return std::nullopt;
    ls.pdf = as.pdf_area * dist2 / cos_light;
    ls.p_light = as.p;
    ls.n_light = as.n;
    ls.Li = l.textured() ? area_light_L(l, as.n, -ls.wi, sample_uv(g, as)) : area_light_L(l, as.n, -ls.wi);
    return ls;
}

LightLiSample delta_sample(const Vec3& position, const Vec3& ref, const Color& I) {
    LightLiSample ls;
    const Vec3 to_light = position - ref;
    const float dist2 = glm::dot(to_light, to_light);
    ls.distance = std::sqrt(dist2);
    ls.wi = to_light / ls.distance;
    ls.pdf = 1.0f;
    ls.delta = true;
    ls.p_light = position;
    ls.Li = I / dist2;
    return ls;
}

// 1 - cos of the angle between unit vectors a and b, from |a - b|^2 / 2:
// exact for the sun's small disc, where 1 - dot(a, b) would cancel.
float one_minus_cos_between(const Vec3& a, const Vec3& b) {
    const Vec3 d = a - b;
    return 0.5f * glm::dot(d, d);
}

bool in_sun_disc(const DistantLight& l, const Vec3& w) {
    return !l.parallel() && one_minus_cos_between(w, l.frame.n) <= l.one_minus_cos;
}

// The light's photon ray from direction sample ds (untargeted): the point
// uniform on the disk of the world sphere's radius facing the travel
// direction, started behind the world sphere.
LightLeSample infinite_le(const BoundingSphere& world, const InfiniteDirectionSample& ds, Vec2 u_pos) {
    LightLeSample s;
    const Vec3 d = -ds.to_light;
    const Frame f(d);
    const Vec2 p = sample_uniform_disk_concentric(u_pos) * world.radius;
    s.origin = world.center + f.s * p.x + f.t * p.y - d * (world.radius * 1.001f);
    s.direction = d;
    s.normal = d;
    const float disk_area = kPi * world.radius * world.radius;
    s.weight = ds.L * (disk_area / ds.pdf);
    return s;
}

}  // namespace

// ---------------------------------------------------------------- environment map

Vec3 EnvironmentMap::equal_area_direction(Vec2 st) {
    // Clarberg's octahedral equal-area map: the square's diamond |u| + |v|
    // <= 1 is the upper hemisphere, its corners the lower; the distance r
    // from the centre along the diamond's rings gives z = 1 - r^2.
    const float u = 2.0f * st.x - 1.0f, v = 2.0f * st.y - 1.0f;
    const float au = std::abs(u), av = std::abs(v);
    const float signed_distance = 1.0f - (au + av);
    const float r = 1.0f - std::abs(signed_distance);
    const float phi = (r == 0.0f ? 1.0f : (av - au) / r + 1.0f) * (kPi / 4.0f);
    const float z = std::copysign(1.0f - r * r, signed_distance);
    const float k = r * safe_sqrt(2.0f - r * r);
    return glm::normalize(Vec3(std::copysign(std::cos(phi), u) * k, std::copysign(std::sin(phi), v) * k, z));
}

Vec2 EnvironmentMap::equal_area_square(const Vec3& d) {
    const float x = std::abs(d.x), y = std::abs(d.y), z = std::abs(d.z);
    const float r = safe_sqrt(1.0f - z);
    const float phi = std::atan2(y, x);  // [0, pi/2]
    float v = phi * (2.0f / kPi) * r;
    float u = r - v;
    if (d.z < 0.0f) {
        const float t = u;
        u = 1.0f - v;
        v = 1.0f - t;
    }
    u = std::copysign(u, d.x);
    v = std::copysign(v, d.y);
    return {std::clamp(0.5f * (u + 1.0f), 0.0f, 1.0f), std::clamp(0.5f * (v + 1.0f), 0.0f, 1.0f)};
}

EnvironmentMap::EnvironmentMap(int w, int h, std::vector<Color> radiance, Mapping m)
    : mapping(m), width(w), height(h), texels(std::move(radiance)), row_cos(size_t(h) + 1) {
    CHECK(w > 0 && h > 0 && texels.size() == size_t(w) * size_t(h));
    CHECK(mapping == Mapping::Equirectangular || w == h);
    for (int y = 0; y <= h; ++y) row_cos[y] = static_cast<float>(std::cos(kPiDouble * y / h));
    row_cos[0] = 1.0f;
    row_cos[h] = -1.0f;
    std::vector<float> row_weight(h), column_weight(w);
    columns.reserve(h);
    std::array<double, 3> sum{}, upper{};
    for (int y = 0; y < h; ++y) {
        const double omega = texel_solid_angle(y);
        // The integral of cos theta over the texel's part above the horizon
        // (equal-area: the texel's centre's cos times its solid angle).
        const double c0 = std::max(0.0f, row_cos[y]), c1 = std::max(0.0f, row_cos[y + 1]);
        const double row_cos_omega = (2.0 * kPiDouble / w) * 0.5 * (c0 * c0 - c1 * c1);
        double row = 0.0;
        for (int x = 0; x < w; ++x) {
            const Color& c = texels[size_t(y) * w + x];
            column_weight[x] = c.luminance();
            row += column_weight[x];
            const double cos_omega =
                mapping == Mapping::Equirectangular
                    ? row_cos_omega
                    : std::max(0.0f, equal_area_direction(Vec2((x + 0.5f) / w, (y + 0.5f) / h)).z) * omega;
            for (int k = 0; k < 3; ++k) {
                sum[k] += c[k] * omega;
                upper[k] += c[k] * cos_omega;
            }
        }
        columns.emplace_back(column_weight);
        row_weight[y] = static_cast<float>(row * omega);
    }
    rows = Distribution1D(row_weight);
    integral = Color(float(sum[0]), float(sum[1]), float(sum[2]));
    upper_irradiance = Color(float(upper[0]), float(upper[1]), float(upper[2]));
}

float EnvironmentMap::texel_solid_angle(int row) const {
    if (mapping == Mapping::EqualArea) return static_cast<float>(4.0 * kPiDouble / (double(width) * height));
    return static_cast<float>((2.0 * kPiDouble / width) * (double(row_cos[row]) - double(row_cos[row + 1])));
}

size_t EnvironmentMap::texel_of(const Vec3& local) const {
    if (mapping == Mapping::EqualArea) {
        const Vec2 st = equal_area_square(local);
        const int x = std::clamp(static_cast<int>(st.x * width), 0, width - 1);
        const int y = std::clamp(static_cast<int>(st.y * height), 0, height - 1);
        return size_t(y) * width + x;
    }
    const float c = std::clamp(local.y, -1.0f, 1.0f);
    int y = std::clamp(static_cast<int>(std::acos(c) * kInvPi * height), 0, height - 1);
    // The row whose [row_cos[y + 1], row_cos[y]] holds c, as sample() draws it.
    while (y > 0 && c > row_cos[y]) --y;
    while (y + 1 < height && c < row_cos[y + 1]) ++y;
    const float phi = std::atan2(local.x, -local.z);  // (-pi, pi]
    const int x = std::clamp(static_cast<int>((phi * (0.5f * kInvPi) + 0.5f) * width), 0, width - 1);
    return size_t(y) * width + x;
}

std::optional<Vec3> EnvironmentMap::sample(Vec2 u, float* pdf, Color* L) const {
    if (!(rows.integral() > 0.0)) return std::nullopt;
    float pmf_row = 0.0f, pmf_col = 0.0f, fv = 0.0f, fu = 0.0f;
    const size_t y = rows.sample_discrete(u.y, &pmf_row, &fv);
    const size_t x = columns[y].sample_discrete(u.x, &pmf_col, &fu);
    const float omega = texel_solid_angle(static_cast<int>(y));
    if (!(pmf_row > 0.0f && pmf_col > 0.0f && omega > 0.0f)) return std::nullopt;
    *pdf = pmf_row * pmf_col / omega;
    *L = texels[y * width + x];
    if (mapping == Mapping::EqualArea) {
        // Uniform in the square within the texel: uniform in solid angle.
        return equal_area_direction(Vec2((static_cast<float>(x) + fu) / width, (static_cast<float>(y) + fv) / height));
    }
    // Uniform in solid angle within the texel: cos theta uniform, phi uniform.
    const float cos_theta = std::clamp(row_cos[y] + fv * (row_cos[y + 1] - row_cos[y]), -1.0f, 1.0f);
    const float sin_theta = safe_sqrt(1.0f - cos_theta * cos_theta);
    const float phi = 2.0f * kPi * ((static_cast<float>(x) + fu) / width - 0.5f);
    return Vec3(sin_theta * std::sin(phi), cos_theta, -sin_theta * std::cos(phi));
}

float EnvironmentMap::pdf(const Vec3& local) const {
    if (!(rows.integral() > 0.0)) return 0.0f;
    const size_t i = texel_of(local);
    const size_t y = i / width, x = i % width;
    return rows.discrete_pmf(y) * columns[y].discrete_pmf(x) / texel_solid_angle(static_cast<int>(y));
}

// ---------------------------------------------------------------- lights

bool is_delta(const Light& light) {
    if (const auto* d = std::get_if<DistantLight>(&light)) return d->parallel();
    return !std::holds_alternative<AreaLight>(light) && !std::holds_alternative<EnvironmentLight>(light);
}

bool is_infinite(const Light& light) {
    return std::holds_alternative<EnvironmentLight>(light) || std::holds_alternative<DistantLight>(light);
}

Color infinite_radiance(const Light& light, const Vec3& w) {
    if (const auto* e = std::get_if<EnvironmentLight>(&light)) return e->radiance(w);
    if (const auto* d = std::get_if<DistantLight>(&light)) return in_sun_disc(*d, w) ? d->L : Color(0.0f);
    return Color(0.0f);
}

float pdf_li_infinite(const Light& light, const Vec3& w) {
    if (const auto* e = std::get_if<EnvironmentLight>(&light)) {
        return e->map ? e->map->pdf(e->to_local(w)) : 1.0f / (4.0f * kPi);
    }
    if (const auto* d = std::get_if<DistantLight>(&light)) {
        return in_sun_disc(*d, w) ? cone_pdf(d->one_minus_cos) : 0.0f;
    }
    return 0.0f;
}

std::optional<InfiniteDirectionSample> sample_infinite_direction(const Light& light, Vec2 u) {
    InfiniteDirectionSample ds;
    if (const auto* e = std::get_if<EnvironmentLight>(&light)) {
        if (e->map) {
            Color Lm;
            const auto local = e->map->sample(u, &ds.pdf, &Lm);
            if (!local) return std::nullopt;
            ds.to_light = e->to_world(*local);
            ds.L = e->L * Lm;
        } else {
            ds.to_light = sample_uniform_sphere(u);
            ds.pdf = 1.0f / (4.0f * kPi);
            ds.L = e->L;
        }
        return ds;
    }
    if (const auto* d = std::get_if<DistantLight>(&light)) {
        ds.L = d->L;
        if (d->parallel()) {
            ds.to_light = d->frame.n;
            ds.pdf = 1.0f;
            ds.delta = true;
        } else {
            ds.to_light = d->frame.to_world(sample_cone(u, d->one_minus_cos));
            ds.pdf = cone_pdf(d->one_minus_cos);
        }
        return ds;
    }
    return std::nullopt;
}

BoundingSphere infinite_light_world(const Light& light) {
    if (const auto* e = std::get_if<EnvironmentLight>(&light)) return e->world;
    if (const auto* d = std::get_if<DistantLight>(&light)) return d->world;
    return {};
}

void set_infinite_light_world(Light& light, const BoundingSphere& world) {
    if (auto* e = std::get_if<EnvironmentLight>(&light)) e->world = world;
    if (auto* d = std::get_if<DistantLight>(&light)) d->world = world;
}

Color area_light_L(const AreaLight& light, const Vec3& n, const Vec3& w, Vec2 uv) {
    if (!light.two_sided && !(glm::dot(n, w) > 0.0f)) return Color(0.0f);
    if (!light.textured()) return light.L;
    // The finest level: an emitter's texture is seen sharp.
    const Color t = light.textures->lookup(static_cast<uint32_t>(light.texture.texture), light.texture.uv(uv), 0.0f);
    return light.L * light.texture.scale * Color(std::max(t.r, 0.0f), std::max(t.g, 0.0f), std::max(t.b, 0.0f));
}

Color GoniometricLight::unit_intensity(const Vec3& local) const {
    return map ? map->lookup(local) : Color(distribution->intensity(local));
}

Color GoniometricLight::unit_integral() const {
    return map ? map->integral : Color(static_cast<float>(distribution->integral()));
}

bool emits_varying_rgb(const Light& light) {
    if (std::holds_alternative<EnvironmentLight>(light)) return true;
    if (const auto* g = std::get_if<GoniometricLight>(&light)) return g->map_coloured;
    if (const auto* a = std::get_if<AreaLight>(&light)) return a->textured();
    return false;
}



Color delta_intensity(const Light& light, const Vec3& w) {
    return std::visit(
        [&](const auto& l) -> Color {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, PointLight>) {
                return l.I;
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                return l.I * spot_falloff(l, glm::dot(w, l.frame.n));
            } else if constexpr (std::is_same_v<T, GoniometricLight>) {
                return l.I_per_unit * l.unit_intensity(l.frame.to_local(w));
            } else {
                return Color(0.0f);
            }
        },
        light);
}

Color light_power(const Light& light, std::span<const Shape> shapes) {
    return std::visit(
        [&](const auto& l) -> Color {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                // Phi = L pi A per emitting side (Lambertian); a texture by
                // its average (exact where the uv map is uniform in area).
                return l.L * (l.textured() ? l.texture.scale * l.texture_average : Color(1.0f)) *
                       (kPi * shape_area(geometry_of(l, shapes)) * (l.two_sided ? 2.f : 1.f));
            } else if constexpr (std::is_same_v<T, PointLight>) {
                return l.I * (4.0f * kPi);
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                // 2 pi I [ (1 - cos_inner) + (cos_inner - cos_outer) / 2 ]: the
                // smoothstep averages 1/2 over its interval in cos theta.
                return l.I * (2.0f * kPi * ((1.0f - l.cos_inner) +
                                            0.5f * (l.cos_inner - l.cos_outer)));
            } else if constexpr (std::is_same_v<T, GoniometricLight>) {
                return l.I_per_unit * l.unit_integral();
            } else if constexpr (std::is_same_v<T, EnvironmentLight>) {
                // The flux through the disk of the world sphere facing each
                // direction: pi R^2 times the integral of L over the sphere.
                const float disk = kPi * l.world.radius * l.world.radius;
                return (l.map ? l.L * l.map->integral : l.L * (4.0f * kPi)) * disk;
            } else {
                const float disk = kPi * l.world.radius * l.world.radius;
                return (l.parallel() ? l.L : l.L * cone_solid_angle(l.one_minus_cos)) * disk;
            }
        },
        light);
}

std::optional<LightLiSample> sample_li(const Light& light, std::span<const Shape> shapes,
                                       const Vec3& ref, float uc, Vec2 u) {
    return std::visit(
        [&](const auto& l) -> std::optional<LightLiSample> {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                return sample_area_light(l, shapes, ref, uc, u);
            } else if constexpr (std::is_same_v<T, EnvironmentLight> || std::is_same_v<T, DistantLight>) {
                const auto ds = sample_infinite_direction(light, u);
                if (!ds || !(ds->pdf > 0.0f)) return std::nullopt;
                LightLiSample ls;
                ls.Li = ds->L;
                ls.wi = ds->to_light;
                ls.pdf = ds->pdf;
                ls.delta = ds->delta;
                ls.infinite = true;
                ls.distance = std::numeric_limits<float>::infinity();
                ls.p_light = ref + ds->to_light;
                ls.n_light = -ds->to_light;
                return ls;
            } else {
                LightLiSample ls = delta_sample(l.position, ref, Color(1.0f));
                ls.Li *= delta_intensity(light, -ls.wi);
                return ls;
            }
        },
        light);
}

float pdf_li(const Light& light, std::span<const Shape> shapes, const Vec3& ref,
             const Vec3& p_light, const Vec3& n_light) {
    const auto* l = std::get_if<AreaLight>(&light);
    if (!l) return 0.0f;
    const ShapeGeometry& g = geometry_of(*l, shapes);
    if (const auto* s = std::get_if<SphereGeometry>(&g)) {
        const float d2 = glm::dot(s->center - ref, s->center - ref);
        const float r2 = s->radius * s->radius;
        if (sphere_cone_samplable(d2, r2)) {
            // cone_pdf(subtended_cone_one_minus_cos(sin2_max)), as sample_li
            // gives it, up to the rounding of this order of operations, which
            // the renders keep.
            const float sin2_max = r2 / d2;
            return 1.0f / (2.0f * kPi * sin2_max / (1.0f + safe_sqrt(1.0f - sin2_max)));
        }
    }
    const Vec3 to_light = p_light - ref;
    const float dist2 = glm::dot(to_light, to_light);
    const float cos_light = std::abs(glm::dot(n_light, to_light)) / std::sqrt(dist2);
    if (cos_light == 0.0f) return 0.0f;
    return dist2 / (cos_light * shape_area(g));
}

std::optional<LightLeSample> sample_le(const Light& light, std::span<const Shape> shapes, float uc,
                                       Vec2 u_pos, Vec2 u_dir) {
    return std::visit(
        [&](const auto& l) -> std::optional<LightLeSample> {
            using T = std::decay_t<decltype(l)>;
            LightLeSample s;
            if constexpr (std::is_same_v<T, AreaLight>) {
                const AreaSample as = sample_area(geometry_of(l, shapes), uc, u_pos);
                Vec3 n = as.n;
                float sides = 1.0f;
                if (l.two_sided) {
                    // Reuse the direction sample's first dimension to pick a side.
                    sides = 2.0f;
                    if (u_dir.x < 0.5f) {
                        n = -n;
                        u_dir.x = u_dir.x * 2.0f;
                    } else {
                        u_dir.x = (u_dir.x - 0.5f) * 2.0f;
                    }
                }
                const Frame frame(n);
                s.origin = as.p;
                s.normal = n;
                s.direction = frame.to_world(sample_cosine_hemisphere(u_dir));
                // L cos / (pdf_A * cos / (sides * pi)) = sides * pi * L / pdf_A.
                const Color L = l.textured() ? area_light_L(l, n, n, sample_uv(geometry_of(l, shapes), as)) : l.L;
                s.weight = L * (sides * kPi / as.pdf_area);
            } else if constexpr (std::is_same_v<T, PointLight>) {
                s.origin = l.position;
                s.direction = sample_uniform_sphere(u_dir);
                s.normal = s.direction;
                s.weight = l.I * (4.0f * kPi);
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                s.origin = l.position;
                const Vec3 local = sample_cone(u_dir, 1.0f - l.cos_outer);
                s.direction = l.frame.to_world(local);
                s.normal = s.direction;
                s.weight = l.I * (spot_falloff(l, local.z) / cone_pdf(1.0f - l.cos_outer));
            } else if constexpr (std::is_same_v<T, EnvironmentLight> || std::is_same_v<T, DistantLight>) {
                const auto ds = sample_infinite_direction(light, u_dir);
                if (!ds || !(ds->pdf > 0.0f) || l.world.radius <= 0.0f) return std::nullopt;
                return infinite_le(l.world, *ds, u_pos);
            } else {
                float pdf = 0.0f;
                Vec3 local;
                Color unit;
                if (l.map) {
                    const auto d = l.map->sample(u_dir, &pdf, &unit);
                    if (!d) return std::nullopt;
                    local = *d;
                } else {
                    local = l.distribution->sample(u_dir, &pdf);
                    unit = Color(l.distribution->intensity(local));
                }
                if (!(pdf > 0.0f)) return std::nullopt;
                s.origin = l.position;
                s.direction = l.frame.to_world(local);
                s.normal = s.direction;
                s.weight = l.I_per_unit * (unit / pdf);
            }
            return s;
        },
        light);
}

LightPositionSample sample_le_position(const Light& light, std::span<const Shape> shapes, float uc,
                                       Vec2 u_pos) {
    return std::visit(
        [&](const auto& l) -> LightPositionSample {
            using T = std::decay_t<decltype(l)>;
            LightPositionSample ps;
            if constexpr (std::is_same_v<T, AreaLight>) {
                const AreaSample as = sample_area(geometry_of(l, shapes), uc, u_pos);
                ps.p = as.p;
                ps.n = as.n;
                ps.pdf_area = as.pdf_area;
                if (l.textured()) ps.uv = sample_uv(geometry_of(l, shapes), as);
            } else if constexpr (std::is_same_v<T, EnvironmentLight> || std::is_same_v<T, DistantLight>) {
                // No position: the shooting pass samples an infinite
                // light's direction first (sample_infinite_direction).
                ps.p = l.world.center;
                ps.delta = true;
            } else {
                ps.p = l.position;
                ps.delta = true;
            }
            return ps;
        },
        light);
}

Color emitted_radiance_or_intensity(const Light& light, const LightPositionSample& ps,
                                    const Vec3& w) {
    if (const auto* l = std::get_if<AreaLight>(&light)) return area_light_L(*l, ps.n, w, ps.uv);
    return delta_intensity(light, w);
}

DirectionCone emission_cone(const Light& light, const LightPositionSample& ps) {
    return std::visit(
        [&](const auto& l) -> DirectionCone {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                if (l.two_sided) return DirectionCone{};
                return DirectionCone{ps.n, 0.0f};
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                return DirectionCone{l.frame.n, l.cos_outer};
            } else {
                return DirectionCone{};
            }
        },
        light);
}

std::string to_string(const Light& light) {
    std::ostringstream out;
    std::visit(
        [&](const auto& l) {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) {
                out << "area_light(shape=" << l.shape << ", radiance=" << l.L.to_string()
                    << (l.two_sided ? ", two_sided" : "") << ")";
            } else if constexpr (std::is_same_v<T, PointLight>) {
                out << "point_light(intensity=" << l.I.to_string() << ")";
            } else if constexpr (std::is_same_v<T, SpotLight>) {
                out << "spot_light(intensity=" << l.I.to_string() << ", cos_inner=" << l.cos_inner
                    << ", cos_outer=" << l.cos_outer << ")";
            } else if constexpr (std::is_same_v<T, GoniometricLight>) {
                out << (l.map ? "goniometric_light(file=" : "ies_light(file=") << l.file
                    << ", scale=" << l.I_per_unit.to_string() << ")";
            } else if constexpr (std::is_same_v<T, EnvironmentLight>) {
                out << "environment_light(" << (l.map ? "file=" + l.file + ", scale=" : "radiance=")
                    << l.L.to_string() << ")";
            } else {
                out << "distant_light(" << (l.parallel() ? "irradiance=" : "radiance=") << l.L.to_string()
                    << ", one_minus_cos=" << l.one_minus_cos << ")";
            }
        },
        light);
    return out.str();
}

}  // namespace caustica
