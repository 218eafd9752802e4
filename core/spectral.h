// Spectral transport: what a path carries when a render is spectral
// ([render] spectral, scenes/README.md), and how a scene's colours become
// spectra.
//
// A spectral path draws three hero wavelengths (core/spectrum.h,
// sample_wavelengths) and every Color on it then holds spectral values, the
// channel i at lambda[i], not RGB: throughput, emitted radiance, BSDF
// values. The per-ray code (BSDFs, lights, tracers) is the same as in RGB
// rendering; a material or luminaire is resolved at the path's wavelengths
// first (at_wavelengths, EmitterSpectrum::at). A value the path hands to the
// film or to a cache becomes CIE XYZ through PathWavelengths::to_xyz, the
// hero-wavelength estimate (1/3) sum_i f(lambda_i) xyz-bar(lambda_i) /
// p(lambda_i), and the film receives linear sRGB, a linear function of XYZ.
//
// At a dispersive interface (a dielectric whose index varies with
// wavelength) only the hero's refracted direction is right for its own
// wavelength: the other two are dropped and the hero alone carries the
// estimate (Wilkie et al. 2014).
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <vector>

#include "core/bsdf.h"
#include "core/color.h"
#include "core/dispersion.h"
#include "core/spectrum.h"

namespace caustica {

// What PathWavelengths::sample draws from: an inverse CDF over 360-830 nm
// at kSegments + 1 evenly spaced u, linear between them. The density of
// what it draws is constant on each segment, 1 / (kSegments (lambda_{k+1} -
// lambda_k)), and that is the pdf the estimate divides by, so the estimate
// is exact whatever density the table approximates.
struct WavelengthSampler {
    static constexpr int kSegments = 2048;
    std::vector<float> lambda;  // kSegments + 1 wavelengths, nm, non-decreasing
    bool empty() const { return lambda.empty(); }
    // The table of a density given at 1 nm over 360-830 nm (linear between,
    // any scale, >= 0); empty when it is 0 everywhere.
    static WavelengthSampler of_density(const std::vector<double>& per_nm);
};

struct PathWavelengths {
    std::array<float, 3> lambda{}, pdf{};  // nm, 1/nm
    // xyz-bar(lambda_i) / (3 p(lambda_i)): channel i's share of the XYZ estimate.
    std::array<std::array<float, 3>, 3> xyz_weight{};
    bool secondary_dropped = false;

    // The three wavelengths of primary sample u (the hero at u), by
    // core/spectrum.h's sample_wavelengths (|r-bar| + |g-bar| + |b-bar|),
    // or by `from`.
    static PathWavelengths sample(float u);
    static PathWavelengths sample(float u, const WavelengthSampler& from);
    // XYZ of spectral values `s` at these wavelengths.
    Color to_xyz(const Color& s) const;
    // After a dispersive event: the secondary wavelengths leave the path
    // (their values in beta set to 0) and the hero's value is multiplied by
    // 3, so that beta's estimate stays unbiased: each wavelength is
    // distributed by p, the hero alone included.
    void drop_secondary(Color& beta);
    // T is the same at the three wavelengths, which are all on the path.
    bool flat(const Color& T) const { return !secondary_dropped && T.r == T.g && T.g == T.b; }
};

// Linear sRGB (IEC 61966-2-1's matrix) of XYZ.
inline Color xyz_to_rgb(const Color& c) {
    return {3.2406f * c.r - 1.5372f * c.g - 0.4986f * c.b, -0.9689f * c.r + 1.8758f * c.g + 0.0415f * c.b,
            0.0557f * c.r - 0.2040f * c.g + 1.0570f * c.b};
}

// XYZ of linear sRGB (the inverse of xyz_to_rgb, D65 white).
inline Color rgb_to_xyz(const Color& c) {
    return {0.4124f * c.r + 0.3576f * c.g + 0.1805f * c.b, 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b,
            0.0193f * c.r + 0.1192f * c.g + 0.9505f * c.b};
}

// A material's colours as spectra: the reflectances as sigmoid spectra
// (rgb_to_spectrum: within [0, 1] at every wavelength), a dielectric's
// index as a Dispersion.
struct MaterialSpectrum {
    SigmoidSpectrum a, b;  // diffuse: albedo; phong: kd, ks; mirror: reflectance
    std::optional<Dispersion> dispersion;  // a dielectric whose index varies with wavelength
    // What the caches' lookups apply in spectral rendering (the receiver's
    // reflectance, store_reflectance, is in what they store): a Lambertian
    // albedo of 1; for Phong, kd = 1 and ks = Y(ks) / Y(kd) (kd = 0: ks = 1).
    Material lookup_material;
};
MaterialSpectrum make_material_spectrum(const Material& m, const std::optional<Dispersion>& dispersion);

// `m` at w's wavelengths: each colour channel the spectrum's value at
// lambda_i; conductors' eta and k and dielectrics' absorption, given per
// RGB channel, interpolated between 610 nm (R), 550 nm (G) and 465 nm (B)
// and constant beyond them; a dispersive dielectric's eta n(lambda_0), the
// hero's (*dispersive set: the caller drops the secondary wavelengths).
Material at_wavelengths(const Material& m, const MaterialSpectrum& s, const PathWavelengths& w,
                        bool* dispersive);
// The reflectance a cache stores with a photon that lands on `m`, at w's
// wavelengths: Lambertian albedo; Phong kd (ks where kd is 0); 1 otherwise.
Color store_reflectance(const Material& m, const MaterialSpectrum& s, const PathWavelengths& w);

// A reflectance given as RGB that varies from hit to hit (a texel), as a
// spectrum at w's wavelengths: Smits's construction (1999) from white and
// the six primary and secondary colours, each a sigmoid spectrum of our own
// fit: rgb = min * white + (mid - min) * secondary + (max - mid) * primary,
// so that the spectrum stays within [0, max(rgb)] and its RGB is rgb's up
// to the basis fits' error (largest for saturated colours).
Color rgb_reflectance_at(const Color& rgb, const PathWavelengths& w);
// `resolved` (at_wavelengths of the material without its textures) with
// the textured colours of `textured` (Scene::textured_material, RGB) at
// w's wavelengths; store_reflectance of a textured receiver.
Material textured_at_wavelengths(const Material& textured, Material resolved, const PathWavelengths& w);
Color textured_store_reflectance(const Material& textured, const PathWavelengths& w);

// An emitter's spectrum relative to its luminance: v(lambda) with
// integral v y-bar = 1 (nm), tabulated at 1 nm over 360-830 nm. A
// luminaire's radiometric value in RGB (lights.h: L, I, a sample's Li)
// with luminance Y is the spectral value Y v(lambda): lumens are the same
// in spectral and RGB rendering.
struct EmitterSpectrum {
    std::vector<float> per_nm;  // v at 360, 361, ..., 830 nm
    // v's own XYZ and linear sRGB (1 nm sums): what a path whose throughput
    // is the same at its three wavelengths receives from the emitter, with
    // no colour noise (the estimate's expectation over the wavelengths,
    // which such a path's value does not otherwise depend on).
    Color xyz, rgb;
    // A photon path's wavelengths: by v(lambda) times |r-bar| + |g-bar| +
    // |b-bar|, so that a spiky or narrow-band emitter's photons carry its
    // own wavelengths (a photon whose secondary wavelengths a dispersive
    // interface drops then never carries a wavelength it does not emit).
    WavelengthSampler sampler;
    float operator()(float lambda_nm) const;
    Color at(const PathWavelengths& w) const;
    bool empty() const { return per_nm.empty(); }
};
// The XYZ of path values T (the throughput times the luminaire's
// luminance, without its spectrum) times emitter spectrum e at w's
// wavelengths: e.xyz T.r exactly when T is flat (the estimate's
// expectation: such a path depends on the wavelengths only through e),
// else the hero-wavelength estimate.
inline Color emitted_xyz(const Color& T, const EmitterSpectrum& e, const PathWavelengths& w) {
    return w.flat(T) ? e.xyz * T.r : w.to_xyz(T * e.at(w));
}
// The same as the film's linear sRGB.
inline Color emitted_rgb(const Color& T, const EmitterSpectrum& e, const PathWavelengths& w) {
    return w.flat(T) ? e.rgb * T.r : xyz_to_rgb(w.to_xyz(T * e.at(w)));
}

// Path values T times an RGB radiance `rgb` that varies from path to path
// (an environment image's texel), the radiance upsampled as the smooth
// metamer of its XYZ (xyz_metamer), as XYZ: exactly xyz(rgb) T.r when T is
// flat. rgb_radiance_rgb gives the film's linear sRGB.
//
// xyz_metamer: spectral values at w of a smooth spectrum whose XYZ is
// `xyz` (linear in xyz; D65's XYZ gives D65): also how a cache's XYZ
// continues along a camera path whose throughput varies with wavelength.
Color xyz_metamer(const Color& xyz, const PathWavelengths& w);
inline Color rgb_radiance_xyz(const Color& T, const Color& rgb, const PathWavelengths& w) {
    const Color xyz = rgb_to_xyz(rgb);
    return w.flat(T) ? xyz * T.r : w.to_xyz(T * xyz_metamer(xyz, w));
}
inline Color rgb_radiance_rgb(const Color& T, const Color& rgb, const PathWavelengths& w) {
    return w.flat(T) ? rgb * T.r : xyz_to_rgb(w.to_xyz(T * xyz_metamer(rgb_to_xyz(rgb), w)));
}

// v of spectrum s (any scale); empty when s has no luminance.
EmitterSpectrum emitter_spectrum(const std::function<double(double)>& s);
// An RGB emitter's spectrum: D65 times the sigmoid reflectance of
// rgb / max(rgb), so that its linear sRGB is rgb's chromaticity (within
// the fit's 3e-4) and white is D65.
EmitterSpectrum rgb_emitter_spectrum(const Color& rgb);
// Linear sRGB of spectrum s scaled so that its integral over 360-830 nm
// is `integral` (a radiometric quantity given as one number for a
// spectral emitter).
Color rgb_of_spectrum(const std::function<double(double)>& s, double integral);
}  // namespace caustica
