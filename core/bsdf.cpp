// BSDF evaluation, densities and sampling for the closed set of materials in
// bsdf.h. Each material has three overloads (eval_f, eval_pdf, sample_wi) and
// the public entry points dispatch with std::visit, so there is no virtual
// call and no allocation per ray (pbrt-v4's BxDF layout).
#include "core/bsdf.h"

#include <array>
#include <cmath>
#include <complex>
#include <cstdio>

#include "core/sampling.h"

namespace caustica {

namespace {

constexpr uint8_t lobe(BsdfFlags a, BsdfFlags b) { return static_cast<uint8_t>(a | b); }

// Mirror direction about the local normal +z; stays in w's hemisphere.
inline Vec3 mirror_local(const Vec3& w) { return {-w.x, -w.y, w.z}; }

// ---------------------------------------------------------------- diffuse

Color eval_f(const DiffuseBsdf& b, const Vec3& wo, const Vec3& wi) {
    return same_hemisphere(wo, wi) ? b.albedo * kInvPi : Color(0.0f);
}

float eval_pdf(const DiffuseBsdf&, const Vec3& wo, const Vec3& wi) {
    return same_hemisphere(wo, wi) ? cosine_hemisphere_pdf(abs_cos_theta(wi)) : 0.0f;
}

std::optional<BsdfSample> sample_wi(const DiffuseBsdf& b, const Vec3& wo, float, Vec2 u,
                                    TransportMode) {
    Vec3 wi = sample_cosine_hemisphere(u);
    if (wo.z < 0.0f) wi.z = -wi.z;
    const float pdf = eval_pdf(b, wo, wi);
    if (pdf <= 0.0f) return std::nullopt;
    return BsdfSample{eval_f(b, wo, wi), wi, pdf, lobe(kBsdfReflection, kBsdfDiffuse), 1.0f};
}

// ---------------------------------------------------------------- phong
//
// Modified Phong, energy-normalised (Lafortune and Willems 1994, "Using the
// Modified Phong Reflectance Model for Physically Based Rendering"):
//   f = kd / pi + ks (n + 2) / (2 pi) cos^n(alpha).
// The factor (n + 2) / (2 pi) makes the specular lobe's directional-
// hemispherical reflectance exactly ks at normal incidence, since
//   integral over the hemisphere of cos^n(theta) cos(theta) dw = 2 pi / (n + 2);
// elsewhere the horizon clips the lobe and it reflects less.
// The specular lobe is sampled with density (n + 1) / (2 pi) cos^n(alpha),
// normalised over the hemisphere around the mirror direction, because
//   integral of cos^n(alpha) dw = 2 pi / (n + 1).

// Probability of sampling the specular lobe: ks.average() / (kd + ks).average().
float phong_specular_probability(const PhongBsdf& b) {
    const float pd = std::max(0.0f, b.kd.average());
    const float ps = std::max(0.0f, b.ks.average());
    return pd + ps > 0.0f ? ps / (pd + ps) : 0.0f;
}

// cos^n(alpha), alpha between wi and the mirror direction of wo; zero for
// alpha >= 90 degrees (also for n = 0, where pow(0, 0) would give 1).
float phong_cos_power(const PhongBsdf& b, const Vec3& wo, const Vec3& wi) {
    const float cos_alpha = glm::dot(wi, mirror_local(wo));
    return cos_alpha > 0.0f ? std::pow(std::min(cos_alpha, 1.0f), b.exponent) : 0.0f;
}

// f and the mixture pdf from a precomputed cos^n(alpha), for wo and wi in the
// same hemisphere; eval and sample share them so a sample's f and pdf equal
// bsdf_f and bsdf_pdf bit for bit.
Color phong_f(const PhongBsdf& b, float cos_power) {
    return b.kd * kInvPi + b.ks * ((b.exponent + 2.0f) * kInv2Pi * cos_power);
}

float phong_pdf(const PhongBsdf& b, float abs_cos_wi, float cos_power) {
    const float p_specular = phong_specular_probability(b);
    const float pdf_diffuse = cosine_hemisphere_pdf(abs_cos_wi);
    const float pdf_specular = (b.exponent + 1.0f) * kInv2Pi * cos_power;
    return (1.0f - p_specular) * pdf_diffuse + p_specular * pdf_specular;
}

Color eval_f(const PhongBsdf& b, const Vec3& wo, const Vec3& wi) {
    if (!same_hemisphere(wo, wi)) return Color(0.0f);
    return phong_f(b, phong_cos_power(b, wo, wi));
}

float eval_pdf(const PhongBsdf& b, const Vec3& wo, const Vec3& wi) {
    if (!same_hemisphere(wo, wi)) return 0.0f;
    return phong_pdf(b, abs_cos_theta(wi), phong_cos_power(b, wo, wi));
}

std::optional<BsdfSample> sample_wi(const PhongBsdf& b, const Vec3& wo, float uc, Vec2 u,
                                    TransportMode) {
    if (wo.z == 0.0f) return std::nullopt;
    if (b.kd.average() + b.ks.average() <= 0.0f) return std::nullopt;
    const bool specular = uc < phong_specular_probability(b);
    Vec3 wi;
    if (specular) {
        // The density of c = cos(alpha) is (n + 1) c^n, its cdf c^(n + 1).
        const float cos_alpha = std::pow(u.x, 1.0f / (b.exponent + 1.0f));
        const float sin_alpha = safe_sqrt(1.0f - cos_alpha * cos_alpha);
        const Frame lobe_frame(mirror_local(wo));
        wi = lobe_frame.to_world(spherical_direction(sin_alpha, cos_alpha, 2.0f * kPi * u.y));
    } else {
        wi = sample_cosine_hemisphere(u);
        if (wo.z < 0.0f) wi.z = -wi.z;
    }
    // Lobe directions below the horizon are rejected; MIS needs the mixture pdf.
    if (!same_hemisphere(wo, wi)) return std::nullopt;
    const float cos_power = phong_cos_power(b, wo, wi);
    const float pdf = phong_pdf(b, abs_cos_theta(wi), cos_power);
    if (pdf <= 0.0f) return std::nullopt;
    const uint8_t flags =
        specular ? lobe(kBsdfReflection, kBsdfGlossy) : lobe(kBsdfReflection, kBsdfDiffuse);
    return BsdfSample{phong_f(b, cos_power), wi, pdf, flags, 1.0f};
}

// ---------------------------------------------------------------- mirror

Color eval_f(const MirrorBsdf&, const Vec3&, const Vec3&) { return Color(0.0f); }
float eval_pdf(const MirrorBsdf&, const Vec3&, const Vec3&) { return 0.0f; }

std::optional<BsdfSample> sample_wi(const MirrorBsdf& b, const Vec3& wo, float, Vec2,
                                    TransportMode) {
    if (wo.z == 0.0f) return std::nullopt;
    const Vec3 wi = mirror_local(wo);
    return BsdfSample{b.reflectance / abs_cos_theta(wi), wi, 1.0f,
                      lobe(kBsdfReflection, kBsdfSpecular), 1.0f};
}

// ---------------------------------------------------------------- conductor

Color eval_f(const ConductorBsdf&, const Vec3&, const Vec3&) { return Color(0.0f); }
float eval_pdf(const ConductorBsdf&, const Vec3&, const Vec3&) { return 0.0f; }

std::optional<BsdfSample> sample_wi(const ConductorBsdf& b, const Vec3& wo, float, Vec2,
                                    TransportMode) {
    if (wo.z == 0.0f) return std::nullopt;
    const Vec3 wi = mirror_local(wo);
    const float cos_i = abs_cos_theta(wi);
    return BsdfSample{fresnel_conductor(cos_i, b.eta, b.k) / cos_i, wi, 1.0f,
                      lobe(kBsdfReflection, kBsdfSpecular), 1.0f};
}

// ---------------------------------------------------------------- dielectric

Color eval_f(const DielectricBsdf&, const Vec3&, const Vec3&) { return Color(0.0f); }
float eval_pdf(const DielectricBsdf&, const Vec3&, const Vec3&) { return 0.0f; }

// Reflection with probability R = F, refraction with T = 1 - F, so the
// sample weight f |cos wi| / pdf is 1 (reflection), 1 (transmission,
// importance) or 1 / eta_p^2 (transmission, radiance: radiance is compressed
// by (n_t / n_i)^2 into the denser medium; Veach 1997, sec. 5.2).
std::optional<BsdfSample> sample_wi(const DielectricBsdf& b, const Vec3& wo, float uc, Vec2,
                                    TransportMode mode) {
    if (wo.z == 0.0f) return std::nullopt;
    const float R = fresnel_dielectric(cos_theta(wo), b.eta);
    const float T = 1.0f - R;
    if (uc < R) {
        const Vec3 wi = mirror_local(wo);
        return BsdfSample{Color(R / abs_cos_theta(wi)), wi, R, lobe(kBsdfReflection, kBsdfSpecular),
                          1.0f};
    }
    float eta_p = 1.0f;
    Vec3 wi;
    if (!refract(wo, Vec3(0.0f, 0.0f, 1.0f), b.eta, &eta_p, &wi) || wi.z == 0.0f) {
        return std::nullopt;
    }
    float ft = T / abs_cos_theta(wi);
    if (mode == TransportMode::Radiance) ft /= sqr(eta_p);
    return BsdfSample{Color(ft), wi, T, lobe(kBsdfTransmission, kBsdfSpecular), eta_p};
}

// ---------------------------------------------------------------- properties

constexpr bool all_delta(const DiffuseBsdf&) { return false; }
constexpr bool all_delta(const PhongBsdf&) { return false; }
constexpr bool all_delta(const MirrorBsdf&) { return true; }
constexpr bool all_delta(const ConductorBsdf&) { return true; }
constexpr bool all_delta(const DielectricBsdf&) { return true; }

Color albedo(const DiffuseBsdf& b) { return b.albedo; }
Color albedo(const PhongBsdf& b) { return b.kd + b.ks; }
Color albedo(const MirrorBsdf& b) { return b.reflectance; }
Color albedo(const ConductorBsdf& b) { return fresnel_conductor(1.0f, b.eta, b.k); }
Color albedo(const DielectricBsdf&) { return Color(1.0f); }

std::string describe(const DiffuseBsdf& b) {
    return "diffuse(albedo=" + b.albedo.to_string() + ")";
}
std::string describe(const PhongBsdf& b) {
    char exponent[32];
    std::snprintf(exponent, sizeof exponent, "%g", b.exponent);
    return "phong(diffuse=" + b.kd.to_string() + ", specular=" + b.ks.to_string() +
           ", exponent=" + exponent + ")";
}
std::string describe(const MirrorBsdf& b) {
    return "mirror(reflectance=" + b.reflectance.to_string() + ")";
}
std::string describe(const ConductorBsdf& b) {
    return "conductor(eta=" + b.eta.to_string() + ", k=" + b.k.to_string() + ")";
}
std::string describe(const DielectricBsdf& b) {
    char ior[32];
    std::snprintf(ior, sizeof ior, "%g", b.eta);
    return std::string("dielectric(ior=") + ior + ", absorption=" + b.absorption.to_string() + ")";
}

// Fresnel reflectance of one channel of a conductor, eta + i k, seen from a
// medium of index 1. The Fresnel amplitude coefficients (Born and Wolf,
// "Principles of Optics", sec. 1.5.2, eqs. 21a/21b),
//   r_s = (cos_i - eta cos_t) / (cos_i + eta cos_t),
//   r_p = (eta cos_i - cos_t) / (eta cos_i + cos_t),
// hold unchanged for a complex eta (Born and Wolf ch. 14) with the complex
// cos_t = sqrt(1 - sin^2_i / eta^2) from Snell's law; unpolarised
// R = (|r_s|^2 + |r_p|^2) / 2.
float fresnel_conductor_channel(float cos_i, float n, float k) {
    if (k == 0.0f) return fresnel_dielectric(cos_i, n);
    using Complex = std::complex<float>;
    const Complex eta(n, k);
    const float sin2_i = 1.0f - cos_i * cos_i;
    const Complex cos_t = std::sqrt(Complex(1.0f) - sin2_i / (eta * eta));
    const Complex r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    const Complex r_p = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    return 0.5f * (std::norm(r_s) + std::norm(r_p));
}

// Complex IOR at the linear Rec.709 primaries: the widely used RGB fits of
// Tungsten (B. Bitterli, src/core/bsdfs/ComplexIorData.hpp, "Au", "Ag", "Cu",
// "Al"), measured spectral n, k reduced to linear sRGB, rounded to 5 digits.
// Normal-incidence reflectance ((n-1)^2 + k^2) / ((n+1)^2 + k^2):
// gold 0.97/0.80/0.33, silver 0.97/0.96/0.91, copper 0.95/0.62/0.51,
// aluminium 0.93/0.92/0.92.
struct MetalIor {
    const char* name;
    Color eta;
    Color k;
};
constexpr std::array<MetalIor, 4> kMetals = {{
    {"gold", {0.14312f, 0.37496f, 1.44248f}, {3.98316f, 2.38572f, 1.60322f}},
    {"silver", {0.15526f, 0.11672f, 0.13838f}, {4.82834f, 3.12225f, 2.14695f}},
    {"copper", {0.20044f, 0.92403f, 1.10221f}, {3.91295f, 2.45285f, 2.14219f}},
    {"aluminium", {1.65746f, 0.88037f, 0.52123f}, {9.22387f, 6.26952f, 4.83700f}},
}};

}  // namespace

Color bsdf_f(const Material& m, const Vec3& wo, const Vec3& wi, TransportMode) {
    // The non-delta lobes are symmetric, so f does not depend on the mode.
    return std::visit([&](const auto& b) { return eval_f(b, wo, wi); }, m);
}

float bsdf_pdf(const Material& m, const Vec3& wo, const Vec3& wi) {
    return std::visit([&](const auto& b) { return eval_pdf(b, wo, wi); }, m);
}

std::optional<BsdfSample> bsdf_sample(const Material& m, const Vec3& wo, float uc, Vec2 u,
                                      TransportMode mode) {
    return std::visit([&](const auto& b) { return sample_wi(b, wo, uc, u, mode); }, m);
}

bool is_specular(const Material& m) {
    return std::visit([](const auto& b) { return all_delta(b); }, m);
}

Color material_albedo(const Material& m) {
    return std::visit([](const auto& b) { return albedo(b); }, m);
}

Color diffuse_reflectance(const Material& m) {
    if (const auto* d = std::get_if<DiffuseBsdf>(&m)) return d->albedo;
    if (const auto* p = std::get_if<PhongBsdf>(&m)) return p->kd;
    return Color(0.0f);
}

bool is_lambertian(const Material& m) { return std::holds_alternative<DiffuseBsdf>(m); }

std::string to_string(const Material& m) {
    return std::visit([](const auto& b) { return describe(b); }, m);
}

// Unpolarised Fresnel reflectance of a smooth dielectric interface (Born and
// Wolf, "Principles of Optics", sec. 1.5.2; Hecht, "Optics", sec. 4.6):
//   r_par  = (eta cos_i - cos_t) / (eta cos_i + cos_t),
//   r_perp = (cos_i - eta cos_t) / (cos_i + eta cos_t),
//   F = (r_par^2 + r_perp^2) / 2,
// eta = n_t / n_i, sin_t = sin_i / eta (Snell); F = 1 beyond the critical angle.
float fresnel_dielectric(float cos_theta_i, float eta) {
    float cos_i = std::clamp(cos_theta_i, -1.0f, 1.0f);
    if (cos_i < 0.0f) {
        eta = 1.0f / eta;
        cos_i = -cos_i;
    }
    if (eta == 1.0f) return 0.0f;
    const float sin2_t = (1.0f - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0f) return 1.0f;
    const float cos_t = safe_sqrt(1.0f - sin2_t);
    const float r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    const float r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5f * (r_par * r_par + r_perp * r_perp);
}

Color fresnel_conductor(float cos_theta_i, const Color& eta, const Color& k) {
    const float cos_i = std::min(std::abs(cos_theta_i), 1.0f);
    return {fresnel_conductor_channel(cos_i, eta.r, k.r),
            fresnel_conductor_channel(cos_i, eta.g, k.g),
            fresnel_conductor_channel(cos_i, eta.b, k.b)};
}

// Snell's law in vector form (pbrt-v4 sec. 9.3):
//   wt = -wi / eta + (cos_i / eta - cos_t) n,  cos_t = sqrt(1 - sin^2_i / eta^2).
// eta is n_inside / n_outside with n pointing outside; when wi is on the other
// side of n the interface is seen from inside, so n and eta are flipped.
// *eta_p receives the relative IOR n_t / n_i actually used.
bool refract(const Vec3& wi, const Vec3& n, float eta, float* eta_p, Vec3* wt) {
    float cos_i = glm::dot(n, wi);
    Vec3 normal = n;
    if (cos_i < 0.0f) {
        eta = 1.0f / eta;
        cos_i = -cos_i;
        normal = -n;
    }
    const float sin2_t = std::max(0.0f, 1.0f - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0f) return false;
    const float cos_t = safe_sqrt(1.0f - sin2_t);
    *wt = -wi / eta + (cos_i / eta - cos_t) * normal;
    if (eta_p) *eta_p = eta;
    return true;
}

bool named_metal(const std::string& name, Color* eta, Color* k) {
    const std::string canonical = name == "aluminum" ? "aluminium" : name;
    for (const MetalIor& metal : kMetals) {
        if (canonical == metal.name) {
            *eta = metal.eta;
            *k = metal.k;
            return true;
        }
    }
    return false;
}

void conductor_from_reflectance(const Color& R, Color* eta, Color* k) {
    // With eta = 1, R(0) = k^2 / (4 + k^2), solved for k.
    constexpr float kMaxReflectance = 0.9999f;
    *eta = Color(1.0f);
    for (int c = 0; c < 3; ++c) {
        const float r = std::clamp(R[c], 0.0f, kMaxReflectance);
        (*k)[c] = 2.0f * std::sqrt(r) / std::sqrt(1.0f - r);
    }
}

}  // namespace caustica
