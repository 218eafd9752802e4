// Materials and their BSDFs: a closed set (std::variant), evaluated in the
// local shading frame where the surface normal is +z. Directions wo and wi
// both point away from the surface. `f` excludes the cosine factor.
//
// Two-sided scattering: reflective materials (diffuse, phong, mirror,
// conductor) scatter the same way on both sides of the surface. The
// dielectric uses the side: wo.z > 0 is outside (the side the geometric
// normal points to), wo.z < 0 inside.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <variant>

#include "core/color.h"
#include "core/math.h"

namespace caustica {

// Radiance: camera paths (adjoint quantities scale by 1/eta^2 across a
// refractive interface). Importance: photon paths (no 1/eta^2).
enum class TransportMode { Radiance, Importance };

enum BsdfFlags : uint8_t {
    kBsdfReflection = 1 << 0,
    kBsdfTransmission = 1 << 1,
    kBsdfDiffuse = 1 << 2,
    kBsdfGlossy = 1 << 3,
    kBsdfSpecular = 1 << 4,
};

struct BsdfSample {
    Color f;            // BSDF value (for a delta lobe: the weight / |cos wi|)
    Vec3 wi;            // sampled incident direction, local frame
    float pdf = 0.0f;   // solid-angle density; for a delta lobe, the lobe's choice probability
    uint8_t flags = 0;  // BsdfFlags of the sampled lobe
    float eta = 1.0f;   // relative IOR across the interface when transmitted, else 1
    bool is_specular() const { return flags & kBsdfSpecular; }
    bool is_transmission() const { return flags & kBsdfTransmission; }
};

// Lambertian reflector. f = albedo / pi.
//   [materials.white]
//   type = "diffuse"
//   albedo = [0.75, 0.75, 0.75]    # each channel in [0, 1]
struct DiffuseBsdf {
    Color albedo{0.5f};
};

// Energy-normalised modified Phong (Lafortune and Willems 1994):
//   f = kd / pi + ks (n + 2) / (2 pi) cos^n(alpha),
// alpha the angle between wi and the mirror direction of wo. Requires
// kd + ks <= 1 per channel. Sampled by lobe: cosine for kd, cos^n around the
// mirror direction for ks (pdf (n + 1) / (2 pi) cos^n alpha).
//   [materials.satin]
//   type = "phong"
//   diffuse = [0.5, 0.5, 0.5]
//   specular = [0.3, 0.3, 0.3]
//   exponent = 50.0                # >= 0
struct PhongBsdf {
    Color kd{0.5f};
    Color ks{0.2f};
    float exponent = 20.0f;
};

// Ideal mirror with a constant reflectance.
//   [materials.mirror]
//   type = "mirror"
//   reflectance = [1, 1, 1]        # optional, default 1
struct MirrorBsdf {
    Color reflectance{1.0f};
};

// Smooth conductor with the exact Fresnel equations for complex IOR eta + i k
// (per channel). Named metals and a normal-incidence reflectance R
// (eta = 1, k = 2 sqrt(R) / sqrt(1 - R)) are resolved at load time.
//   [materials.gold]
//   type = "conductor"
//   metal = "gold"                 # or eta = [..], k = [..], or reflectance = [..]
struct ConductorBsdf {
    Color eta{1.0f};
    Color k{0.0f};
};

// Smooth dielectric interface with exact unpolarised Fresnel reflectance and
// total internal reflection. eta = IOR inside / IOR outside. Absorption
// (Beer-Lambert, per unit length, per channel) is applied by the tracers to
// path segments inside the object; the BSDF itself is lossless.
//   [materials.glass]
//   type = "dielectric"
//   ior = 1.5
//   absorption = [0.0, 0.4, 0.8]   # optional, per scene unit of length
struct DielectricBsdf {
    float eta = 1.5f;
    Color absorption{0.0f};
};

using Material = std::variant<DiffuseBsdf, PhongBsdf, MirrorBsdf, ConductorBsdf, DielectricBsdf>;

Color bsdf_f(const Material& m, const Vec3& wo, const Vec3& wi, TransportMode mode);
float bsdf_pdf(const Material& m, const Vec3& wo, const Vec3& wi);
std::optional<BsdfSample> bsdf_sample(const Material& m, const Vec3& wo, float uc, Vec2 u,
                                      TransportMode mode);
// True when every lobe is a Dirac delta (mirror, conductor, dielectric).
bool is_specular(const Material& m);
// Directional-hemispherical reflectance at normal incidence, for diagnostics.
Color material_albedo(const Material& m);
// The Lambertian part of a material, rho in f_diffuse = rho / pi (diffuse
// albedo, Phong kd; zero for specular materials): what an illumination map's
// irradiance E reflects as radiance rho / pi E.
Color diffuse_reflectance(const Material& m);
// True when the BSDF is Lambertian and nothing else: f = diffuse_reflectance / pi
// for every pair of directions on one side.
bool is_lambertian(const Material& m);
std::string to_string(const Material& m);

// Fresnel reflectance of a dielectric interface for unpolarised light.
// cos_theta_i > 0: incident from outside; eta = n_inside / n_outside.
float fresnel_dielectric(float cos_theta_i, float eta);
// Fresnel reflectance of a conductor with complex IOR eta + i k.
Color fresnel_conductor(float cos_theta_i, const Color& eta, const Color& k);
// Refracts wi about n (same side as wi) with relative IOR eta; false on TIR.
bool refract(const Vec3& wi, const Vec3& n, float eta, float* eta_p, Vec3* wt);
inline Vec3 reflect(const Vec3& wo, const Vec3& n) { return -wo + 2.0f * glm::dot(wo, n) * n; }

// Complex IOR of a named metal at the linear Rec.709 primaries; false if unknown.
bool named_metal(const std::string& name, Color* eta, Color* k);
// eta = 1, k = 2 sqrt(R) / sqrt(1 - R): Fresnel gives exactly R at normal incidence.
void conductor_from_reflectance(const Color& R, Color* eta, Color* k);

}  // namespace caustica
