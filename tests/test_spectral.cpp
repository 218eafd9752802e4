// Spectral transport (core/spectral.h): the path's wavelengths and their XYZ
// estimate, colours as spectra, the scene keys of dispersion and emission
// spectra, and the transport itself against analytic values: a dispersive
// slab's transmitted flux per band, a prism's bands on a wall against
// Snell's law, lumens of spectral emitters, a spectral white furnace.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/dispersion.h"
#include "core/error.h"
#include "core/io/spectrum_csv.h"
#include "core/spectral.h"
#include "core/spectrum.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/gathering_pass.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

constexpr double kSigmas = 4.0;
using testing::scene_from_string;
using testing::smoothstep_d;
using testing::estimate_region;

uint64_t lcg(uint64_t& state) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return state >> 11;
}
double uniform(uint64_t& state) { return static_cast<double>(lcg(state)) * 0x1.0p-53; }

// ---------------------------------------------------------------- wavelengths

// Each of the three wavelengths is distributed by the pdf the estimate
// divides by: E[g(lambda_i) / p(lambda_i)] is the integral of g, for g = 1
// (470 nm) and for the observer's y-bar, each wavelength on its own.
TEST(PathWavelengths, EachWavelengthIsDistributedByItsPdf) {
    constexpr int kPaths = 200000;
    double y_integral = 0.0;
    for (double l = kVisibleMin; l <= kVisibleMax; l += 0.01) y_integral += 0.01 * cie_xyz_bar(l)[1];
    for (int i = 0; i < 3; ++i) {
        double sum1 = 0.0, sq1 = 0.0, sumy = 0.0, sqy = 0.0;
        uint64_t state = 12345 + i;
        for (int n = 0; n < kPaths; ++n) {
            const PathWavelengths w = PathWavelengths::sample(static_cast<float>(uniform(state)));
            ASSERT_GE(w.lambda[i], kVisibleMin);
            ASSERT_LE(w.lambda[i], kVisibleMax);
            ASSERT_GT(w.pdf[i], 0.0f);
            const double a = 1.0 / w.pdf[i], b = cie_xyz_bar(w.lambda[i])[1] / w.pdf[i];
            sum1 += a;
            sq1 += a * a;
            sumy += b;
            sqy += b * b;
        }
        const double m1 = sum1 / kPaths, my = sumy / kPaths;
        const double se1 = std::sqrt((sq1 / kPaths - m1 * m1) / kPaths);
        const double sey = std::sqrt((sqy / kPaths - my * my) / kPaths);
        EXPECT_NEAR(m1, kVisibleMax - kVisibleMin, kSigmas * se1) << "wavelength " << i;
        EXPECT_NEAR(my, y_integral, kSigmas * sey + 1e-5 * y_integral) << "wavelength " << i;
    }
}

// A photon's wavelengths are drawn by its emitter's spectrum: for a narrow
// band every wavelength lies in it, and E[v(lambda) y-bar(lambda) /
// p(lambda)] is the integral of v y-bar, 1.
TEST(PathWavelengths, AnEmittersOwnSamplerStaysInItsSpectrum) {
    const EmitterSpectrum e = emitter_spectrum([](double l) { return l >= 540.0 && l <= 550.0 ? 1.0 : 0.0; });
    ASSERT_FALSE(e.sampler.empty());
    constexpr int kPaths = 100000;
    double sum = 0.0, sq = 0.0;
    uint64_t state = 5;
    for (int n = 0; n < kPaths; ++n) {
        const PathWavelengths w = PathWavelengths::sample(static_cast<float>(uniform(state)), e.sampler);
        double f = 0.0;
        for (int i = 0; i < 3; ++i) {
            ASSERT_GE(w.lambda[i], 539.0f);
            ASSERT_LE(w.lambda[i], 551.0f);
            ASSERT_GT(w.pdf[i], 0.0f);
            f += e(w.lambda[i]) * cie_xyz_bar(w.lambda[i])[1] / w.pdf[i] / 3.0;
        }
        sum += f;
        sq += f * f;
    }
    const double m = sum / kPaths, se = std::sqrt((sq / kPaths - m * m) / kPaths);
    EXPECT_NEAR(m, 1.0, kSigmas * se + 1e-4);
    // The XYZ weights follow that pdf: a flat estimate of v's own XYZ.
    const PathWavelengths w = PathWavelengths::sample(0.3f, e.sampler);
    const Color xyz = w.to_xyz(e.at(w));
    EXPECT_GT(xyz.g, 0.5f);
}

// The XYZ estimate of spectral values at the path's wavelengths is unbiased
// (D65 and a red sigmoid reflectance under it), and a flat emission takes
// the emitter's exact XYZ.
TEST(PathWavelengths, XyzEstimateIsUnbiased) {
    const TabulatedSpectrum d65 = *cie_illuminant("D65");
    const EmitterSpectrum e = emitter_spectrum([&](double l) { return d65(l); });
    const SigmoidSpectrum red = rgb_to_spectrum({0.8, 0.1, 0.05});
    const auto exact = spectrum_to_xyz([&](double l) { return e(static_cast<float>(l)) * red(l); });
    constexpr int kPaths = 100000;
    double sum[3] = {}, sq[3] = {};
    uint64_t state = 99;
    for (int n = 0; n < kPaths; ++n) {
        const PathWavelengths w = PathWavelengths::sample(static_cast<float>(uniform(state)));
        const Color v(static_cast<float>(red(w.lambda[0])), static_cast<float>(red(w.lambda[1])),
                      static_cast<float>(red(w.lambda[2])));
        const Color xyz = w.to_xyz(v * e.at(w));
        for (int k = 0; k < 3; ++k) {
            sum[k] += xyz[k];
            sq[k] += static_cast<double>(xyz[k]) * xyz[k];
        }
        // A flat value: exactly the emitter's XYZ, whatever the wavelengths.
        const Color flat = emitted_xyz(Color(2.0f), e, w);
        ASSERT_FLOAT_EQ(flat.g, 2.0f * e.xyz.g);
    }
    for (int k = 0; k < 3; ++k) {
        const double m = sum[k] / kPaths, se = std::sqrt((sq[k] / kPaths - m * m) / kPaths);
        EXPECT_NEAR(m, exact[k], kSigmas * se + 1e-4 * exact[k]) << k;
    }
    // D65 of luminance 1 is sRGB white.
    EXPECT_NEAR(e.xyz.g, 1.0, 1e-4);
    EXPECT_NEAR(e.rgb.r, 1.0, 2e-3);
    EXPECT_NEAR(e.rgb.g, 1.0, 2e-3);
    EXPECT_NEAR(e.rgb.b, 1.0, 2e-3);
}

// Dropping the secondary wavelengths keeps the estimate unbiased: the hero
// alone, times 3.
TEST(PathWavelengths, HeroAloneIsUnbiased) {
    const SigmoidSpectrum s = rgb_to_spectrum({0.2, 0.6, 0.9});
    const auto exact = spectrum_to_xyz([&](double l) { return s(l); });
    constexpr int kPaths = 200000;
    double sum[3] = {}, sq[3] = {};
    uint64_t state = 7;
    for (int n = 0; n < kPaths; ++n) {
        PathWavelengths w = PathWavelengths::sample(static_cast<float>(uniform(state)));
        Color beta(static_cast<float>(s(w.lambda[0])), static_cast<float>(s(w.lambda[1])),
                   static_cast<float>(s(w.lambda[2])));
        w.drop_secondary(beta);
        ASSERT_EQ(beta.g, 0.0f);
        ASSERT_FALSE(w.flat(Color(1.0f)));
        const Color xyz = w.to_xyz(beta);
        for (int k = 0; k < 3; ++k) {
            sum[k] += xyz[k];
            sq[k] += static_cast<double>(xyz[k]) * xyz[k];
        }
    }
    for (int k = 0; k < 3; ++k) {
        const double m = sum[k] / kPaths, se = std::sqrt((sq[k] / kPaths - m * m) / kPaths);
        EXPECT_NEAR(m, exact[k], kSigmas * se + 1e-4 * exact[k]) << k;
    }
}

// ---------------------------------------------------------------- colours

// An RGB emitter's spectrum keeps its colour (and white is D65) and has
// luminance 1; a reflectance's spectrum stays in [0, 1]; the metamer has the
// XYZ it was made for.
TEST(SpectralColours, EmittersReflectancesAndMetamers) {
    for (const Color c : {Color(1.0f), Color(1.0f, 0.5f, 0.2f), Color(0.1f, 0.3f, 1.0f), Color(0.0f, 1.0f, 0.0f)}) {
        const EmitterSpectrum e = rgb_emitter_spectrum(c);
        ASSERT_FALSE(e.empty());
        EXPECT_NEAR(e.xyz.g, 1.0, 1e-4) << c.to_string();
        const Color want = c / c.luminance();
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(e.rgb[k], want[k], 2e-3 * want.max_component()) << c.to_string() << " " << k;
    }
    const Material m = DiffuseBsdf{Color(0.9f, 0.2f, 0.05f)};
    const MaterialSpectrum s = make_material_spectrum(m, std::nullopt);
    uint64_t state = 3;
    for (int n = 0; n < 1000; ++n) {
        const PathWavelengths w = PathWavelengths::sample(static_cast<float>(uniform(state)));
        bool dispersive = true;
        const auto d = std::get<DiffuseBsdf>(at_wavelengths(m, s, w, &dispersive));
        EXPECT_FALSE(dispersive);
        for (int i = 0; i < 3; ++i) {
            ASSERT_GE(d.albedo[i], 0.0f);
            ASSERT_LE(d.albedo[i], 1.0f);
        }
    }
    // Grey stays exactly flat.
    const MaterialSpectrum grey = make_material_spectrum(DiffuseBsdf{Color(0.75f)}, std::nullopt);
    bool dispersive = false;
    const PathWavelengths w = PathWavelengths::sample(0.37f);
    const auto g = std::get<DiffuseBsdf>(at_wavelengths(DiffuseBsdf{Color(0.75f)}, grey, w, &dispersive));
    EXPECT_TRUE(w.flat(g.albedo));
    EXPECT_NEAR(g.albedo.r, 0.75f, 1e-5f);
    // Black stays exactly black (a luminaire's own surface reflects nothing).
    const MaterialSpectrum black = make_material_spectrum(DiffuseBsdf{Color(0.0f)}, std::nullopt);
    EXPECT_TRUE(std::get<DiffuseBsdf>(at_wavelengths(DiffuseBsdf{Color(0.0f)}, black, w, &dispersive)).albedo.is_black());
    // The metamer of an XYZ has that XYZ (integrated at 1 nm), D65's is D65.
    for (const Color xyz : {Color(0.95047f, 1.0f, 1.08883f), Color(0.3f, 0.2f, 0.9f), Color(0.6f, 0.3f, 0.01f)}) {
        double got[3] = {};
        for (double l = kVisibleMin; l <= kVisibleMax; l += 1.0) {
            PathWavelengths at;
            at.lambda = {static_cast<float>(l), static_cast<float>(l), static_cast<float>(l)};
            const float v = xyz_metamer(xyz, at).r;
            const auto bar = cie_xyz_bar(l);
            for (int k = 0; k < 3; ++k) got[k] += v * bar[k];
        }
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], xyz[k], 2e-3) << xyz.to_string() << " " << k;
    }
}

// A dispersive dielectric refracts the hero by n(lambda_0) and says so.
TEST(SpectralColours, DispersiveDielectricTakesTheHerosIndex) {
    const Dispersion bk7 = *named_glass("BK7");
    const Material m = DielectricBsdf{1.5168f, Color(0.0f)};
    const MaterialSpectrum s = make_material_spectrum(m, bk7);
    const PathWavelengths w = PathWavelengths::sample(0.8f);
    bool dispersive = false;
    const auto d = std::get<DielectricBsdf>(at_wavelengths(m, s, w, &dispersive));
    EXPECT_TRUE(dispersive);
    EXPECT_FLOAT_EQ(d.eta, static_cast<float>(bk7.ior(w.lambda[0])));
    const MaterialSpectrum plain = make_material_spectrum(m, std::nullopt);
    at_wavelengths(m, plain, w, &dispersive);
    EXPECT_FALSE(dispersive);
}

// ---------------------------------------------------------------- CSV

TEST(SpectrumCsv, ParsesAndRefuses) {
    const MeasuredSpectrum s = parse_spectrum_csv("# a lamp\nnm, W\n400, 1\n500;2\n600\t4\n", "lamp.csv");
    ASSERT_EQ(s.lambda.size(), 3u);
    EXPECT_DOUBLE_EQ(s(450.0), 1.5);
    EXPECT_DOUBLE_EQ(s(700.0), 0.0);
    const auto fails = [](const char* text, int line, const char* what) {
        try {
            parse_spectrum_csv(text, "bad.csv");
            ADD_FAILURE() << "accepted: " << text;
        } catch (const InputError& e) {
            EXPECT_EQ(e.file(), "bad.csv");
            EXPECT_EQ(e.line(), line) << e.what();
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what() << " (wanted: " << what << ")";
        }
    };
    fails("400, 1\n390, 2\n", 2, "increase");
    fails("400, 1\n500, -2\n", 2, ">= 0");
    fails("400, 1\n500, nan\n", 2, "finite");
    fails("400, 1\n500, x\n", 2, "two numbers");
    fails("400, 1\n500, 1, 3\n", 2, "two numbers");
    fails("400, 1\n", 0, "two samples");
    fails("100, 1\n150, 1\n", 1, "[200, 2000]");
    fails("900, 1\n950, 1\n", 0, "visible");
    fails("", 0, "two samples");
}

// ---------------------------------------------------------------- scene keys

const char* kCamera = R"(
    [camera]
    position = [0, 1, 6]
    look_at = [0, 1, 0]
    fov_y = 40
    resolution = [4, 4]
    [materials.white]
    type = "diffuse"
    albedo = 0.5
)";

std::string expect_scene_error(const std::string& toml, const std::string& base = ".") {
    try {
        scene_from_string(std::string(kCamera) + toml, base);
    } catch (const InputError& e) {
        return e.what();
    }
    ADD_FAILURE() << "accepted:\n" << toml;
    return "";
}

TEST(SpectralScene, DielectricDispersionKeys) {
    const Scene s = scene_from_string(std::string(kCamera) + R"(
        [materials.bk7]
        type = "dielectric"
        glass = "n-bk7"
        [materials.abbe]
        type = "dielectric"
        ior = 1.6
        abbe = 40
        [materials.cauchy]
        type = "dielectric"
        cauchy = { A = 1.5, B = 0.0042 }
        [materials.sell]
        type = "dielectric"
        sellmeier = { B = [1.03961212, 0.231792344, 1.01046945], C = [0.00600069867, 0.0200179144, 103.560653] }
        [materials.plain]
        type = "dielectric"
        ior = 1.5
        [[shapes]]
        type = "sphere"
        center = [0, 0, 0]
        radius = 1
        material = "bk7"
    )");
    ASSERT_EQ(s.material_dispersion.size(), s.materials.size());
    const auto id = [&](const char* name) {
        for (size_t i = 0; i < s.material_names.size(); ++i) {
            if (s.material_names[i] == name) return i;
        }
        return size_t{0};
    };
    // RGB rendering uses n_d.
    EXPECT_NEAR(std::get<DielectricBsdf>(s.materials[id("bk7")]).eta, 1.5168, 1e-4);
    EXPECT_NEAR(std::get<DielectricBsdf>(s.materials[id("abbe")]).eta, 1.6, 1e-6);
    EXPECT_NEAR(s.material_dispersion[id("abbe")]->abbe_number(), 40.0, 1e-6);
    EXPECT_NEAR(s.material_dispersion[id("sell")]->ior(kLineD), 1.5168, 1e-4);
    EXPECT_NEAR(s.material_dispersion[id("cauchy")]->ior(500.0), 1.5 + 0.0042 / 0.25, 1e-9);
    EXPECT_FALSE(s.material_dispersion[id("plain")].has_value());
    EXPECT_TRUE(s.has_dispersion());
    EXPECT_TRUE(s.material_spectra[id("bk7")].dispersion.has_value());

    const std::string glass = "[materials.g]\ntype = \"dielectric\"\n";
    EXPECT_NE(expect_scene_error(glass + "glass = \"unobtainium\"\n").find("unknown glass"), std::string::npos);
    EXPECT_NE(expect_scene_error(glass + "glass = \"BK7\"\nior = 1.5\n").find("give one of"), std::string::npos);
    EXPECT_NE(expect_scene_error(glass + "sellmeier = { B = [1.0], C = [0.01, 0.02] }\n").find("same number"),
              std::string::npos);
    EXPECT_NE(expect_scene_error(glass + "sellmeier = { B = [1.0], C = [0.25] }\n").find("sellmeier"),
              std::string::npos)
        << "a pole at 500 nm";
    EXPECT_NE(expect_scene_error(glass + "ior = 1.5\nabbe = 0.5\n").find("abbe"), std::string::npos);
    EXPECT_NE(expect_scene_error(glass + "cauchy = { A = 1.5, B = 0.0042, C = 1 }\n").find("C"),
              std::string::npos);
    EXPECT_NE(expect_scene_error(glass + "cauchy = { A = 0.05 }\n").find("1 or more"), std::string::npos);
    EXPECT_NE(expect_scene_error(glass + "cauchy = { A = 11 }\n").find("must not exceed 10"), std::string::npos);
}

TEST(SpectralScene, EmissionSpectrumKeysAndLumens) {
    testing::TempDir dir;
    dir.write("band.csv", "wavelength, power\n440, 0\n445, 1\n455, 1\n460, 0\n");
    const Scene s = scene_from_string(std::string(kCamera) + R"(
        [[lights]]
        type = "point"
        position = [0, 1, 0]
        lumens = 1000
        temperature = 2700
        [[lights]]
        type = "point"
        position = [0, 1, 0]
        power = 2.0
        spectrum = "band.csv"
        [[lights]]
        type = "spot"
        position = [0, 1, 0]
        cone_angle = 30
        candela = 50
        spectrum = "f11"
        [[lights]]
        type = "quad"
        vertices = [[0, 2, 0], [1, 2, 0], [1, 2, 1], [0, 2, 1]]
        lumens = 500
        color = [1, 0.5, 0.25]
    )",
                                      dir.path().string());
    ASSERT_EQ(s.light_spectra.size(), 4u);
    for (const EmitterSpectrum& e : s.light_spectra) {
        ASSERT_FALSE(e.empty());
        EXPECT_NEAR(e.xyz.g, 1.0, 1e-4) << "luminance 1";
    }
    // 1000 lm of a 2700 K blackbody, in RGB (the luminance) and spectrally
    // (683 times the integral of Y v y-bar): the same lumens.
    const Color P0 = light_power(s.lights[0], s.shapes);
    EXPECT_NEAR(P0.luminance() * 683.0, 1000.0, 0.05);
    EXPECT_GT(P0.r, P0.b) << "warm";
    const double lm_spectral = 683.0 * P0.luminance() *
                               photometric_of_spectrum([&](double l) { return s.light_spectra[0](static_cast<float>(l)); }) /
                               683.0;
    EXPECT_NEAR(lm_spectral, 1000.0, 0.1);
    // 2 W in the band: the spectral power integrates to 2 W over 360-830 nm.
    const Color P1 = light_power(s.lights[1], s.shapes);
    double watts = 0.0;
    for (double l = kVisibleMin; l <= kVisibleMax; l += 1.0) watts += P1.luminance() * s.light_spectra[1](static_cast<float>(l));
    EXPECT_NEAR(watts, 2.0, 2e-3);
    // 500 lm of an RGB colour: lumens kept.
    EXPECT_NEAR(light_power(s.lights[3], s.shapes).luminance() * 683.0, 500.0, 0.05);
    // An IES luminaire with a colour temperature: rescaled to its lumens,
    // warm, its spectrum the blackbody's.
    dir.write("lamp.ies",
              "IESNA:LM-63-2002\n[TEST]spectral\nTILT=NONE\n1 -1 1 3 1 1 2 0.1 0.2 0.05\n1 1 12.5\n"
              "0 45 90\n0\n100 80 20\n");
    const Scene ies = scene_from_string(std::string(kCamera) + R"(
        [[lights]]
        type = "ies"
        file = "lamp.ies"
        position = [0, 2, 0]
        lumens = 800
        temperature = 3000
    )",
                                        dir.path().string());
    const Color Pi = light_power(ies.lights[0], ies.shapes);
    EXPECT_NEAR(Pi.luminance() * 683.0, 800.0, 0.8);
    EXPECT_GT(Pi.r, 1.5 * Pi.b) << "3000 K is warm";
    const EmitterSpectrum bb = emitter_spectrum([](double l) { return blackbody(3000.0, l); });
    EXPECT_NEAR(ies.light_spectra[0](600.0f), bb(600.0f), 1e-6f);

    EXPECT_NE(expect_scene_error("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nlumens = 10\n"
                                 "temperature = 3000\ncolor = [1, 1, 1]\n")
                  .find("not both"),
              std::string::npos);
    EXPECT_NE(expect_scene_error("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nlumens = 10\n"
                                 "temperature = 30\n")
                  .find("temperature"),
              std::string::npos);
    EXPECT_NE(expect_scene_error("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nlumens = 10\n"
                                 "spectrum = \"D66\"\n")
                  .find("neither a CIE illuminant"),
              std::string::npos);
    EXPECT_NE(expect_scene_error("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = [1, 2, 3]\n"
                                 "spectrum = \"D65\"\n")
                  .find("one number"),
              std::string::npos);
    EXPECT_NE(expect_scene_error("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\npower = -2\n"
                                 "temperature = 3000\n")
                  .find("must not be negative"),
              std::string::npos);
    dir.write("broken.csv", "400, 1\n380, 1\n");
    const std::string broken = expect_scene_error(
        "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nlumens = 10\nspectrum = \"broken.csv\"\n",
        dir.path().string());
    EXPECT_NE(broken.find("broken.csv"), std::string::npos) << broken;
    EXPECT_NE(broken.find(":2"), std::string::npos) << "the CSV's line: " << broken;
    EXPECT_NE(expect_scene_error("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nlumens = 10\n"
                                 "spectrum = \"missing.csv\"\n",
                                 dir.path().string())
                  .find("not found"),
              std::string::npos);
}


// ---------------------------------------------------------------- transport

PhotonList shoot_spectral(const Scene& scene, uint64_t photons, uint64_t seed) {
    ShootingConfig config;
    config.photons = photons;
    config.spectral = true;
    return ShootingPass(scene, config, seed).run(nullptr);
}

// A narrow band of `width` nm around `centre` as CSV: a trapezoid.
std::string band_csv(double centre, double width) {
    char s[256];
    std::snprintf(s, sizeof s, "%.3f, 0\n%.3f, 1\n%.3f, 1\n%.3f, 0\n", centre - width, centre - width / 2,
                  centre + width / 2, centre + width);
    return s;
}

// The slab test of test_shooting_pass.cpp, spectral: a spot light of one
// narrow band straight down through a dispersive slab (SF11) onto a grey
// floor. Each band's stored XYZ is the receiver's albedo times the
// transmitted spectral power against the observer, the transmittance at
// n(lambda) (Fresnel at both faces, all internal reflections), integrated
// over the spot's directions and the band's wavelengths.
TEST(SpectralTransport, DispersiveSlabFluxPerBand) {
    const Dispersion sf11 = *named_glass("SF11");
    const double intensity = 4.0, outer = 20.0, falloff = 10.0, albedo = 0.5;
    const double cos_outer = std::cos(outer * kPi / 180.0), cos_inner = std::cos((outer - falloff) * kPi / 180.0);
    for (const double centre : {450.0, 650.0}) {
        testing::TempDir dir;
        dir.write("band.csv", band_csv(centre, 8.0));
        char lights[512];
        std::snprintf(lights, sizeof lights, R"(
            [materials.glass]
            type = "dielectric"
            glass = "SF11"
            [[lights]]
            type = "spot"
            position = [0, 2, 0]
            direction = [0, -1, 0]
            intensity = %g
            spectrum = "band.csv"
            cone_angle = %g
            falloff = %g
        )",
                      intensity, 2.0 * outer, falloff);
        const std::string slab = testing::box("glass", Vec3(-1, 1, -1), Vec3(1, 1.3f, 1)) +
                                 testing::quad("white", Vec3(-10, 0, -10), Vec3(-10, 0, 10), Vec3(10, 0, 10),
                                               Vec3(10, 0, -10));
        const Scene scene = scene_from_string(std::string(kCamera) + lights + slab, dir.path().string());
        const PhotonList list = shoot_spectral(scene, 200000, 5);
        double phi[3] = {}, sq[3] = {};
        const double n = static_cast<double>(list.paths_emitted);
        for (const Photon& ph : list.photons) {
            ASSERT_EQ(ph.surface, 6u);
            for (int k = 0; k < 3; ++k) {
                phi[k] += ph.power[k];
                sq[k] += static_cast<double>(ph.power[k]) * ph.power[k];
            }
        }
        // The spot's spectral intensity: its luminance times v(lambda).
        const double I_lum = std::get<SpotLight>(scene.lights[0]).I.luminance();
        double expected[3] = {};
        for (double l = centre - 8.0; l <= centre + 8.0; l += 0.25) {
            const double eta = sf11.ior(l);
            const auto integrand = [&](double mu) {
                return smoothstep_d(cos_outer, cos_inner, mu) * testing::slab_transmittance(mu, eta, 0.0, 0.3);
            };
            const double T = 2.0 * kPi *
                             (testing::simpson(integrand, cos_outer, cos_inner, 400) + testing::simpson(integrand, cos_inner, 1.0, 400));
            const auto bar = cie_xyz_bar(l);
            const double v = scene.light_spectra[0](static_cast<float>(l));
            for (int k = 0; k < 3; ++k) expected[k] += 0.25 * albedo * I_lum * v * T * bar[k];
        }
        for (int k = 0; k < 3; ++k) {
            if (expected[k] < 1e-3 * expected[1]) continue;  // X at 450 nm is small but there; Z at 650 nm is 0
            const double se = std::sqrt(std::max(0.0, (n * sq[k] - phi[k] * phi[k]) / (n - 1)));
            EXPECT_NEAR(phi[k], expected[k], kSigmas * se) << centre << " nm, XYZ component " << k
                                                           << ": ratio " << phi[k] / expected[k];
            std::printf("[ dispersive slab %.0f nm XYZ %d ] stored / expected = %.5f +- %.5f\n", centre, k,
                        phi[k] / expected[k], se / expected[k]);
        }
    }
}

// A 60-degree SF11 prism under a narrow spot beam (0.4 degrees) near
// minimum deviation: each narrow band lands on the wall where Snell's law
// puts it. The expected position is the power-weighted mean over the beam's
// directions and the band's wavelengths of rays traced through the two
// faces here (3D Snell, Fresnel transmittance at each face), which the
// photons' weighted mean (those of two refractions) estimates; and blue
// is deviated most.
TEST(SpectralTransport, PrismBandsWhereSnellPutsThem) {
    const Dispersion sf11 = *named_glass("SF11");
    const double s3 = std::sqrt(3.0);
    // Triangle A (-0.5, 0), B (0.5, 0), C (0, s3/2), extruded over z in [-1, 1].
    const DVec3 A(-0.5, 0, 0), B(0.5, 0, 0);
    const DVec3 n_left(-s3 / 2, 0.5, 0), n_right(s3 / 2, 0.5, 0);  // outward
    const double wall_x = 2.5;
    const double theta = 32.9 * kPi / 180.0;
    const DVec3 d_in(std::cos(theta), std::sin(theta), 0.0);
    const DVec3 mid_left(-0.25, s3 / 4, 0.0);
    const DVec3 light = mid_left - 2.0 * d_in;
    std::string obj = "v -0.5 0 -1\nv 0.5 0 -1\nv 0 0.8660254037844386 -1\nv -0.5 0 1\nv 0.5 0 1\nv 0 0.8660254037844386 1\n";
    obj += "f 1 3 2\nf 4 5 6\nf 1 2 5\nf 1 5 4\nf 2 3 6\nf 2 6 5\nf 3 1 4\nf 3 4 6\n";
    const double half_cone = 0.2 * kPi / 180.0;
    // Refraction of unit d through a face with outward normal n, from
    // index n1 to n2; the Fresnel transmittance into *t.
    const auto refract = [](const DVec3& d, DVec3 n, double n1, double n2, double* T) -> std::optional<DVec3> {
        double cos_i = -glm::dot(n, d);
        if (cos_i < 0.0) {
            n = -n;
            cos_i = -cos_i;
        }
        const double eta = n1 / n2;
        const double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
        if (sin2_t >= 1.0) return std::nullopt;
        *T = 1.0 - testing::fresnel(cos_i, n2 / n1);
        return glm::normalize(eta * d + (eta * cos_i - std::sqrt(1.0 - sin2_t)) * n);
    };
    const auto plane_hit = [](const DVec3& o, const DVec3& d, const DVec3& p, const DVec3& n) {
        return o + d * (glm::dot(p - o, n) / glm::dot(d, n));
    };
    double centroid[3] = {};
    int b = 0;
    for (const double centre : {450.0, 550.0, 650.0}) {
        testing::TempDir dir;
        dir.write("band.csv", band_csv(centre, 4.0));
        dir.write("prism.obj", obj);
        char toml[1024];
        std::snprintf(toml, sizeof toml, R"(
            [materials.glass]
            type = "dielectric"
            glass = "SF11"
            [[shapes]]
            type = "mesh"
            file = "prism.obj"
            material = "glass"
            [[shapes]]
            type = "quad"
            material = "white"
            vertices = [[%g, -4, -2], [%g, 4, -2], [%g, 4, 2], [%g, -4, 2]]
            [[lights]]
            type = "spot"
            position = [%.9g, %.9g, 0]
            direction = [%.9g, %.9g, 0]
            power = 1
            spectrum = "band.csv"
            cone_angle = 0.4
        )",
                      wall_x, wall_x, wall_x, wall_x, light.x, light.y, d_in.x, d_in.y);
        const Scene scene = scene_from_string(std::string(kCamera) + toml, dir.path().string());
        // The expected centroid: quadrature over the cone and the band.
        double wsum = 0.0, ysum = 0.0;
        const DVec3 u = glm::normalize(glm::cross(d_in, DVec3(0, 0, 1))), w = DVec3(0, 0, 1);
        for (double l = centre - 4.0; l <= centre + 4.0; l += 0.5) {
            const double spectral = scene.light_spectra[0](static_cast<float>(l)) * cie_xyz_bar(l)[1];
            if (spectral <= 0.0) continue;
            const double n = sf11.ior(l);
            constexpr int kR = 24, kPhi = 48;
            for (int i = 0; i < kR; ++i) {
                const double t = half_cone * (i + 0.5) / kR;  // polar angle; weight sin t
                for (int j = 0; j < kPhi; ++j) {
                    const double ph = 2.0 * kPi * (j + 0.5) / kPhi;
                    const DVec3 d = glm::normalize(std::cos(t) * d_in + std::sin(t) * (std::cos(ph) * u + std::sin(ph) * w));
                    double T1 = 0.0, T2 = 0.0;
                    const DVec3 p1 = plane_hit(light, d, A, n_left);
                    const auto d1 = refract(d, n_left, 1.0, n, &T1);
                    if (!d1) continue;
                    const DVec3 p2 = plane_hit(p1, *d1, B, n_right);
                    const auto d2 = refract(*d1, n_right, n, 1.0, &T2);
                    if (!d2) continue;
                    const DVec3 hit = plane_hit(p2, *d2, DVec3(wall_x, 0, 0), DVec3(1, 0, 0));
                    const double weight = spectral * std::sin(t) * T1 * T2;
                    wsum += weight;
                    ysum += weight * hit.y;
                }
            }
        }
        const double expected = ysum / wsum;
        // The photons: power-weighted (Y) mean of those of two refractions.
        const PhotonList list = shoot_spectral(scene, 200000, 11);
        double W = 0.0, WY = 0.0;
        std::vector<std::pair<double, double>> wy;
        for (const Photon& p : list.photons) {
            if (p.bounces != 2 || p.surface != 1) continue;
            W += p.power.g;
            WY += p.power.g * p.position.y;
            wy.emplace_back(p.power.g, p.position.y);
        }
        ASSERT_GT(wy.size(), 1000u);
        const double mean = WY / W;
        double var = 0.0;
        for (const auto& [wi, yi] : wy) var += wi * wi * (yi - mean) * (yi - mean);
        const double se = std::sqrt(var) / W;
        EXPECT_NEAR(mean, expected, kSigmas * se + 1e-6) << centre << " nm";
        std::printf("[ prism %.0f nm ] wall y = %.6f, Snell %.6f (+- %.6f), n = %.5f\n", centre, mean, expected,
                    se, sf11.ior(centre));
        centroid[b++] = mean;
    }
    // Blue is deviated most (lowest on the wall), red least, well apart.
    EXPECT_LT(centroid[0], centroid[1] - 0.01);
    EXPECT_LT(centroid[1], centroid[2] - 0.01);
}

// ---------------------------------------------------------------- gathering

// A spectral white furnace: the camera inside a two-sided emitting sphere of
// equal-energy radiance (CIE E, 1 W/(sr m^2) over 360-830 nm) and a
// coloured albedo rho(lambda) (the sigmoid spectrum of RGB (0.7, 0.4, 0.2)):
// every direction sees L(lambda) = Le(lambda) / (1 - rho(lambda)), whose
// linear sRGB the image's channels must match. Paths of every wavelength
// differ here (the throughput varies with it), so this checks the estimate
// along non-flat paths, Russian roulette included.
TEST(SpectralTransport, ColouredFurnace) {
    const Scene scene = scene_from_string(R"(
        [camera]
        position = [0.0, 0.0, 0.2]
        look_at = [0.0, 0.0, -1.0]
        fov_y = 60.0
        resolution = [8, 8]
        [materials.wall]
        type = "diffuse"
        albedo = [0.7, 0.4, 0.2]
        [[shapes]]
        type = "sphere"
        material = "wall"
        center = [0, 0, 0]
        radius = 1.0
        emitter = { radiance = 1.0, spectrum = "E", two_sided = true }
    )");
    const SigmoidSpectrum rho = rgb_to_spectrum({0.7, 0.4, 0.2});
    // colord's E covers 380-830 nm; radiance 1 is its integral over 360-830.
    const TabulatedSpectrum E = *cie_illuminant("E");
    double total = 0.0;
    for (double l = kVisibleMin; l <= kVisibleMax; l += 1.0) total += E(l);
    const auto xyz = spectrum_to_xyz([&](double l) { return E(l) / total / (1.0 - rho(l)); });
    const auto rgb = xyz_to_linear_srgb(xyz);
    GatherConfig config;
    config.max_depth = 200;  // truncation 0.75^200
    config.spectral = true;
    for (int c = 0; c < 3; ++c) {
        const auto est = estimate_region(scene, config, 0, 0, 8, 8, 512, 3, c);
        EXPECT_NEAR(est.total.mean, rgb[c], kSigmas * est.total.standard_error() + 2e-3 * rgb[c])
            << "channel " << c << ": standard error " << est.total.standard_error();
        EXPECT_LT(est.total.standard_error(), 0.01 * std::abs(rgb[c])) << "resolving power";
        std::printf("[ coloured furnace ch %d ] %.5f against %.5f (+- %.5f)\n", c, est.total.mean, rgb[c],
                    est.total.standard_error());
    }
}

// A glass sphere on a coloured floor under a large quad light: the path
// tracer converges here, so on the same camera paths its caustic and the
// caches' agree, channel by channel, in spectral rendering with a
// dispersive sphere (SF11): the photons' XYZ with the floor's reflectance
// at their wavelengths against the camera's own paths (as
// test_caustics.cpp's partition tests do in RGB).
const char* kDispersiveSphere = R"(
    [camera]
    position = [0, 1.3, 1.3]
    look_at = [0, 0, 0]
    fov_y = 40
    resolution = [16, 16]
    [materials.floor]
    type = "diffuse"
    albedo = [0.7, 0.45, 0.2]
    [materials.glass]
    type = "dielectric"
    glass = "SF11"
    [[shapes]]
    type = "quad"
    material = "floor"
    vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
    [[shapes]]
    type = "sphere"
    material = "glass"
    center = [0, 0.3, 0]
    radius = 0.3
    [[lights]]
    type = "quad"
    vertices = [[-0.6, 1.5, -0.6], [0.6, 1.5, -0.6], [0.6, 1.5, 0.6], [-0.6, 1.5, 0.6]]
    radiance = 4.0
    temperature = 3200
)";

TEST(SpectralTransport, CachesAndPathTracingPartitionTheSamePaths) {
    const Scene scene = scene_from_string(kDispersiveSphere);
    ShootingConfig shoot;
    shoot.photons = 2'000'000;
    shoot.spectral = true;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(nullptr);
    const PhotonMap map(photons);
    IllumMapConfig im;
    im.splat_radius = 0.03f;
    im.texels_per_unit = 128.0f;
    const IlluminationMaps maps(scene, photons, im);
    GatherConfig config;
    config.spectral = true;
    for (const CausticEstimator e : {CausticEstimator::PhotonMap, CausticEstimator::IllumMap}) {
        CausticSetup setup;
        setup.estimator = e;
        setup.compare[CausticEstimator::PathTraced] = true;
        setup.photon_map = &map;
        setup.photon_map_config.k = 64;
        setup.photon_map_config.max_radius = 0.03f;
        setup.illum_maps = &maps;
        setup.lookup_all = false;
        for (const int c : {0, 1}) {  // blue: a 3200 K light on an orange floor leaves too little
            const auto est = estimate_region(scene, config, 0, 0, 16, 16, 512, 9, c, setup);
            const double cache = est.of(PathClass::Caustic).mean;
            const double pt = est.of(caustic_layer(CausticEstimator::PathTraced)).mean;
            ASSERT_GT(cache, 0.0);
            // Paired standard error and the 1 % kernel-bias bound of the RGB
            // partition tests (r <= 0.03 on a caustic ~0.3 wide).
            const double se = est.caustic_minus_path_traced.standard_error();
            EXPECT_NEAR(cache, pt, kSigmas * se + 0.01 * pt)
                << estimator_info(e).name << " channel " << c << ": cache " << cache << ", path traced " << pt
                << ", standard error " << se;
            EXPECT_LT(se, 0.1 * pt) << "resolving power";
            std::printf("[ spectral partition %s ch %d ] cache %.5f, path traced %.5f (+- %.5f)\n",
                        estimator_info(e).name, c, cache, pt, se);
        }
    }
}

// A scene without dispersion renders the same in spectral and RGB
// transport, within the two renders' noise and the colour fit's 3e-4, when
// RGB's products of colours are exact: a coloured light (its spectrum
// keeps its sRGB) over grey surfaces. (Under a coloured light a coloured
// surface's spectral product differs from the RGB product; that is RGB
// rendering's approximation, not a difference of noise.)
TEST(SpectralTransport, NonDispersiveSceneAgreesWithRgb) {
    std::string text = kDispersiveSphere;
    text.replace(text.find("albedo = [0.7, 0.45, 0.2]"), 25, "albedo = 0.7");
    text.replace(text.find("glass = \"SF11\""), 14, "ior = 1.5");
    text.replace(text.find("temperature = 3200"), 18, "");
    text.replace(text.find("radiance = 4.0"), 14, "radiance = [4.0, 3.0, 1.5]");
    const Scene scene = scene_from_string(text);
    for (int c = 0; c < 3; ++c) {
        GatherConfig config;
        const auto rgb = estimate_region(scene, config, 0, 0, 16, 16, 256, 9, c);
        config.spectral = true;
        const auto spectral = estimate_region(scene, config, 0, 0, 16, 16, 256, 9, c);
        const double se = std::hypot(rgb.total.standard_error(), spectral.total.standard_error());
        EXPECT_NEAR(spectral.total.mean, rgb.total.mean, kSigmas * se + 1e-3 * rgb.total.mean)
            << "channel " << c << ": standard error " << se;
        EXPECT_LT(se, 0.02 * rgb.total.mean) << "resolving power";
        std::printf("[ spectral vs RGB ch %d ] %.5f vs %.5f (+- %.5f)\n", c, spectral.total.mean, rgb.total.mean, se);
    }
}

}  // namespace
}  // namespace caustica
