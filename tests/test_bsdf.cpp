// Tests of core/bsdf: statistical tests of the sampled lobes (chi-square
// against the pdf, pdf/eval consistency, energy), exact tests of the delta
// lobes and of the Fresnel equations, and tests of the chi-square helper
// itself. Every random stream has a fixed seed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/bsdf.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "tests/chi2.h"

namespace caustica {
namespace {

std::string str(const Vec3& v) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", v.x, v.y, v.z);
    return buf;
}

Vec3 direction_deg(float theta_deg, float phi_deg) {
    const float theta = radians(theta_deg), phi = radians(phi_deg);
    return spherical_direction(std::sin(theta), std::cos(theta), phi);
}

// f |cos wi| / pdf of a sample, per channel.
Color sample_weight(const BsdfSample& s) { return s.f * (abs_cos_theta(s.wi) / s.pdf); }

// ------------------------------------------------------------ sampled lobes

struct SamplingCase {
    std::string name;
    Material material;
    Vec3 wo;
    uint64_t seed;
};

std::vector<SamplingCase> make_sampling_cases() {
    struct Named {
        std::string name;
        Material material;
    };
    std::vector<Named> materials = {{"diffuse", DiffuseBsdf{Color(0.9f, 0.5f, 0.1f)}}};
    for (const int n : {1, 10, 100}) {
        const std::string prefix = "phong" + std::to_string(n);
        const float exponent = static_cast<float>(n);
        materials.push_back({prefix + "_mixed", PhongBsdf{Color(0.7f), Color(0.3f), exponent}});
        materials.push_back({prefix + "_glossy", PhongBsdf{Color(0.0f), Color(1.0f), exponent}});
        materials.push_back({prefix + "_coloured", PhongBsdf{Color(0.6f, 0.3f, 0.1f),
                                                             Color(0.3f, 0.5f, 0.8f), exponent}});
    }
    // Normal, oblique, grazing, and three from below the surface (two-sided).
    struct Angles {
        int theta, phi;
    };
    constexpr Angles kWo[] = {{0, 0}, {45, 30}, {89, 200}, {92, 10}, {125, 300}, {170, 90}};
    std::vector<SamplingCase> cases;
    for (const Named& m : materials) {
        for (const Angles& a : kWo) {
            const std::string name =
                m.name + "_wo" + std::to_string(a.theta) + "_" + std::to_string(a.phi);
            cases.push_back({name, m.material,
                             direction_deg(static_cast<float>(a.theta), static_cast<float>(a.phi)),
                             hash_values(cases.size(), 0xb5d5)});
        }
    }
    return cases;
}

const std::vector<SamplingCase>& sampling_cases() {
    static const std::vector<SamplingCase> cases = make_sampling_cases();
    return cases;
}

// Chi-square tests in this file that should pass: one per sampling case and
// the two positive controls of the helper; the Šidák correction spreads the
// 1% family-wise level over all of them.
int chi2_test_count() { return static_cast<int>(sampling_cases().size()) + 2; }

// Readable test parameter in gtest's output instead of a byte dump.
void PrintTo(const SamplingCase& c, std::ostream* os) { *os << c.name; }

std::string describe(const SamplingCase& c) {
    return to_string(c.material) + ", wo = " + str(c.wo);
}

class SampledBsdfTest : public ::testing::TestWithParam<SamplingCase> {};

TEST_P(SampledBsdfTest, ChiSquareAgainstPdf) {
    const SamplingCase& c = GetParam();
    stats::Chi2Options options;
    options.num_tests = chi2_test_count();
    options.seed = c.seed;
    const auto sampler = [&](Rng& rng) -> std::optional<Vec3> {
        const float uc = rng.uniform();
        const Vec2 u = rng.uniform2();
        const auto s = bsdf_sample(c.material, c.wo, uc, u, TransportMode::Radiance);
        if (!s) return std::nullopt;
        return s->wi;
    };
    const auto pdf = [&](const Vec3& wi) { return bsdf_pdf(c.material, c.wo, wi); };
    const stats::Chi2Result r = stats::chi2_test(sampler, pdf, options);
    EXPECT_TRUE(r.passed) << describe(c) << ": " << r.message;

    // The pdf integrates to the fraction of accepted samples (binomial noise
    // plus the quadrature error), never to more than 1.
    const double n = options.sample_count;
    const double p = r.accepted_fraction;
    const double sigma = std::sqrt(std::max(p * (1.0 - p), 1.0 / n) / n);
    EXPECT_LE(r.pdf_integral, 1.0 + 1e-4) << describe(c);
    EXPECT_NEAR(r.pdf_integral, r.accepted_fraction, 4.0 * sigma + 1e-4) << describe(c);
    if (std::holds_alternative<DiffuseBsdf>(c.material)) {
        EXPECT_NEAR(r.pdf_integral, 1.0, 1e-4) << describe(c);
    }
}

TEST_P(SampledBsdfTest, SampleAgreesWithEvalAndPdf) {
    const SamplingCase& c = GetParam();
    Rng rng(hash_values(c.seed, 1));
    int accepted = 0;
    for (int i = 0; i < 20000; ++i) {
        const float uc = rng.uniform();
        const Vec2 u = rng.uniform2();
        const auto s = bsdf_sample(c.material, c.wo, uc, u, TransportMode::Radiance);
        if (!s) continue;
        ++accepted;
        const Color f = bsdf_f(c.material, c.wo, s->wi, TransportMode::Radiance);
        const float pdf = bsdf_pdf(c.material, c.wo, s->wi);
        ASSERT_TRUE(same_hemisphere(c.wo, s->wi)) << describe(c) << ", wi = " << str(s->wi);
        ASSERT_NEAR(glm::length(s->wi), 1.0f, 1e-4f) << describe(c);
        ASSERT_GT(s->pdf, 0.0f) << describe(c);
        ASSERT_TRUE(std::isfinite(s->pdf) && s->f.is_finite() && !s->f.has_negative());
        ASSERT_NEAR(s->pdf, pdf, 1e-5f * std::max(1.0f, pdf)) << describe(c);
        for (int ch = 0; ch < 3; ++ch) {
            ASSERT_NEAR(s->f[ch], f[ch], 1e-5f * std::max(1.0f, f[ch])) << describe(c);
        }
        const bool diffuse_lobe = s->flags == (kBsdfReflection | kBsdfDiffuse);
        const bool glossy_lobe = s->flags == (kBsdfReflection | kBsdfGlossy);
        ASSERT_TRUE(diffuse_lobe || glossy_lobe) << describe(c) << ", flags " << int(s->flags);
        if (std::holds_alternative<DiffuseBsdf>(c.material)) {
            ASSERT_TRUE(diffuse_lobe);
        }
        ASSERT_FALSE(s->is_specular());
        ASSERT_EQ(s->eta, 1.0f);
    }
    EXPECT_GT(accepted, 0) << describe(c);
    EXPECT_FALSE(is_specular(c.material));
}

struct Estimate {
    Color mean, sigma;  // per channel: sample mean and its standard error
};

template <typename Weight>
Estimate estimate(int n, Weight&& weight) {
    double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i) {
        const Color w = weight();
        for (int ch = 0; ch < 3; ++ch) {
            sum[ch] += w[ch];
            sum2[ch] += static_cast<double>(w[ch]) * w[ch];
        }
    }
    Estimate e;
    for (int ch = 0; ch < 3; ++ch) {
        const double mean = sum[ch] / n;
        const double var = std::max(0.0, sum2[ch] / n - mean * mean);
        e.mean[ch] = static_cast<float>(mean);
        e.sigma[ch] = static_cast<float>(std::sqrt(var / (n - 1)));
    }
    return e;
}

// Directional-hemispherical reflectance rho(wo) = integral of f |cos wi| dwi,
// estimated twice: with the material's own sampler (zero for rejected
// samples) and with uniform sphere sampling, which does not trust the pdf.
TEST_P(SampledBsdfTest, EnergyConservation) {
    const SamplingCase& c = GetParam();
    constexpr int kSamples = 100000;
    Rng rng(hash_values(c.seed, 2));
    const Estimate importance = estimate(kSamples, [&] {
        const float uc = rng.uniform();
        const Vec2 u = rng.uniform2();
        const auto s = bsdf_sample(c.material, c.wo, uc, u, TransportMode::Radiance);
        return s ? sample_weight(*s) : Color(0.0f);
    });
    const Estimate uniform = estimate(kSamples, [&] {
        const Vec3 wi = sample_uniform_sphere(rng.uniform2());
        return bsdf_f(c.material, c.wo, wi, TransportMode::Radiance) *
               (4.0f * kPi * abs_cos_theta(wi));
    });
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_LE(importance.mean[ch], 1.0f + 3.0f * importance.sigma[ch] + 1e-5f) << describe(c);
        EXPECT_LE(uniform.mean[ch], 1.0f + 3.0f * uniform.sigma[ch] + 1e-5f) << describe(c);
    }
    // Exact values: the Lambertian albedo at every wo; kd + ks for Phong at
    // normal incidence, where no part of the lobe is below the horizon.
    std::optional<Color> exact;
    if (const auto* d = std::get_if<DiffuseBsdf>(&c.material)) exact = d->albedo;
    if (const auto* p = std::get_if<PhongBsdf>(&c.material); p && std::abs(c.wo.z) == 1.0f) {
        exact = p->kd + p->ks;
    }
    if (exact) {
        for (int ch = 0; ch < 3; ++ch) {
            EXPECT_NEAR(importance.mean[ch], (*exact)[ch], 4.0f * importance.sigma[ch] + 1e-5f)
                << describe(c) << ", channel " << ch;
            EXPECT_NEAR(uniform.mean[ch], (*exact)[ch], 4.0f * uniform.sigma[ch] + 1e-5f)
                << describe(c) << ", channel " << ch;
        }
    }
}

INSTANTIATE_TEST_SUITE_P(Materials, SampledBsdfTest, ::testing::ValuesIn(sampling_cases()),
                         [](const ::testing::TestParamInfo<SamplingCase>& param_info) {
                             return param_info.param.name;
                         });

TEST(ReflectiveBsdf, TwoSidedReciprocalAndHemisphereBound) {
    const Material materials[] = {DiffuseBsdf{Color(0.8f)},
                                  PhongBsdf{Color(0.4f), Color(0.5f), 7.0f}};
    Rng rng(11);
    for (const Material& m : materials) {
        for (int i = 0; i < 2000; ++i) {
            const Vec3 wo = sample_uniform_sphere(rng.uniform2());
            const Vec3 wi = sample_uniform_sphere(rng.uniform2());
            const Vec3 wo_flip(wo.x, wo.y, -wo.z), wi_flip(wi.x, wi.y, -wi.z);
            const Color f = bsdf_f(m, wo, wi, TransportMode::Radiance);
            const Color f_flip = bsdf_f(m, wo_flip, wi_flip, TransportMode::Radiance);
            const Color f_swap = bsdf_f(m, wi, wo, TransportMode::Radiance);
            for (int ch = 0; ch < 3; ++ch) {
                ASSERT_NEAR(f[ch], f_flip[ch], 1e-5f * std::max(1.0f, f[ch])) << to_string(m);
                ASSERT_NEAR(f[ch], f_swap[ch], 1e-4f * std::max(1.0f, f[ch])) << to_string(m);
            }
            ASSERT_NEAR(bsdf_pdf(m, wo, wi), bsdf_pdf(m, wo_flip, wi_flip), 1e-5f);
            if (!same_hemisphere(wo, wi)) {
                ASSERT_TRUE(f.is_black()) << to_string(m);
                ASSERT_EQ(bsdf_pdf(m, wo, wi), 0.0f) << to_string(m);
            }
        }
    }
}

TEST(PhongBsdf, LobeChosenByUcAgainstAverageWeights) {
    // p(specular) = ks.average() / (kd + ks).average() = 0.3.
    const Material m = PhongBsdf{Color(0.7f), Color(0.3f), 5.0f};
    const Vec3 wo(0, 0, 1);
    const Vec2 u(0.3f, 0.6f);  // well inside both lobes at normal incidence
    const auto glossy = bsdf_sample(m, wo, 0.29f, u, TransportMode::Radiance);
    const auto diffuse = bsdf_sample(m, wo, 0.31f, u, TransportMode::Radiance);
    ASSERT_TRUE(glossy && diffuse);
    EXPECT_EQ(glossy->flags, kBsdfReflection | kBsdfGlossy);
    EXPECT_EQ(diffuse->flags, kBsdfReflection | kBsdfDiffuse);
    const Material no_specular = PhongBsdf{Color(0.7f), Color(0.0f), 5.0f};
    const auto s = bsdf_sample(no_specular, wo, 0.0f, u, TransportMode::Radiance);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->flags, kBsdfReflection | kBsdfDiffuse);
    const Material black = PhongBsdf{Color(0.0f), Color(0.0f), 5.0f};
    EXPECT_FALSE(bsdf_sample(black, wo, 0.5f, u, TransportMode::Radiance));
}

// ------------------------------------------------------------ delta lobes

const Vec3 kDeltaWo[] = {direction_deg(0, 0),     direction_deg(30, 40),   direction_deg(75, 200),
                         direction_deg(89.5f, 5), direction_deg(110, 300), direction_deg(160, 80)};

TEST(MirrorBsdf, ReflectsExactly) {
    const Color reflectance(0.9f, 0.6f, 0.3f);
    const Material m = MirrorBsdf{reflectance};
    EXPECT_TRUE(is_specular(m));
    for (const Vec3& wo : kDeltaWo) {
        for (const TransportMode mode : {TransportMode::Radiance, TransportMode::Importance}) {
            const auto s = bsdf_sample(m, wo, 0.7f, Vec2(0.2f, 0.9f), mode);
            ASSERT_TRUE(s) << str(wo);
            EXPECT_EQ(s->wi, Vec3(-wo.x, -wo.y, wo.z));
            EXPECT_EQ(s->pdf, 1.0f);
            EXPECT_EQ(s->flags, kBsdfReflection | kBsdfSpecular);
            EXPECT_EQ(s->eta, 1.0f);
            const Color w = sample_weight(*s);
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(w[ch], reflectance[ch], 1e-6f);
            EXPECT_TRUE(bsdf_f(m, wo, s->wi, mode).is_black());
            EXPECT_EQ(bsdf_pdf(m, wo, s->wi), 0.0f);
        }
    }
}

// Conductor Fresnel in the real closed form (Born and Wolf, "Principles of
// Optics", ch. 14, with a^2 + b^2 = |eta^2 - sin^2|), independent of the
// complex-amplitude form in bsdf.cpp.
double conductor_reference(double cos_i, double n, double k) {
    const double c2 = cos_i * cos_i, s2 = 1.0 - c2;
    const double t = n * n - k * k - s2;
    const double a2b2 = std::sqrt(t * t + 4.0 * n * n * k * k);
    const double a = std::sqrt(std::max(0.0, 0.5 * (a2b2 + t)));
    const double Rs = (a2b2 - 2.0 * a * cos_i + c2) / (a2b2 + 2.0 * a * cos_i + c2);
    const double Rp = Rs * (c2 * a2b2 - 2.0 * a * cos_i * s2 + s2 * s2) /
                      (c2 * a2b2 + 2.0 * a * cos_i * s2 + s2 * s2);
    return 0.5 * (Rs + Rp);
}

TEST(Fresnel, ConductorMatchesClosedForm) {
    std::vector<std::pair<Color, Color>> iors;
    for (const char* name : {"gold", "silver", "copper", "aluminium"}) {
        Color eta, k;
        ASSERT_TRUE(named_metal(name, &eta, &k)) << name;
        iors.emplace_back(eta, k);
    }
    iors.emplace_back(Color(2.5f, 1.2f, 0.4f), Color(0.3f, 1.0f, 6.0f));
    for (const auto& [eta, k] : iors) {
        for (const float cos_i : {1.0f, 0.9f, 0.7f, 0.5f, 0.3f, 0.1f, 0.02f}) {
            const Color F = fresnel_conductor(cos_i, eta, k);
            for (int ch = 0; ch < 3; ++ch) {
                EXPECT_NEAR(F[ch], conductor_reference(cos_i, eta[ch], k[ch]), 2e-5)
                    << "eta " << eta[ch] << ", k " << k[ch] << ", cos " << cos_i;
            }
        }
        const Color grazing = fresnel_conductor(0.0f, eta, k);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(grazing[ch], 1.0f, 1e-6f);
    }
}

TEST(Fresnel, ConductorWithoutAbsorptionIsDielectric) {
    for (const float cos_i : {1.0f, 0.8f, 0.4f, 0.1f, 0.0f}) {
        const Color F = fresnel_conductor(cos_i, Color(1.5f), Color(0.0f));
        EXPECT_NEAR(F.g, fresnel_dielectric(cos_i, 1.5f), 1e-6f);
    }
}

TEST(ConductorBsdf, ReflectanceParameterisation) {
    for (const float R : {0.02f, 0.04f, 0.3f, 0.5f, 0.8f, 0.95f, 0.99f, 1.0f}) {
        Color eta, k;
        conductor_from_reflectance(Color(R, 0.5f * R, 0.25f * R), &eta, &k);
        EXPECT_EQ(eta, Color(1.0f));
        const Color F = fresnel_conductor(1.0f, eta, k);
        const float expected = std::min(R, 0.9999f);
        EXPECT_NEAR(F.r, expected, 2e-5f) << "R = " << R;
        EXPECT_NEAR(F.g, 0.5f * R, 2e-5f) << "R = " << R;
        EXPECT_NEAR(F.b, 0.25f * R, 2e-5f) << "R = " << R;
        const Color grazing = fresnel_conductor(0.0f, eta, k);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(grazing[ch], 1.0f, 1e-6f) << "R = " << R;
        EXPECT_GT(fresnel_conductor(1e-3f, eta, k).r, 0.98f) << "R = " << R;

        const Material m = ConductorBsdf{eta, k};
        EXPECT_NEAR(material_albedo(m).r, expected, 2e-5f);
        for (const Vec3& wo : kDeltaWo) {
            const auto s = bsdf_sample(m, wo, 0.5f, Vec2(0.5f), TransportMode::Radiance);
            ASSERT_TRUE(s);
            EXPECT_EQ(s->wi, Vec3(-wo.x, -wo.y, wo.z));
            EXPECT_EQ(s->flags, kBsdfReflection | kBsdfSpecular);
            const Color w = sample_weight(*s);
            const Color F_wo = fresnel_conductor(std::abs(wo.z), eta, k);
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(w[ch], F_wo[ch], 1e-5f);
        }
    }
}

TEST(ConductorBsdf, NamedMetalsArePlausible) {
    const auto reflectance = [](const char* name) {
        Color eta, k;
        EXPECT_TRUE(named_metal(name, &eta, &k)) << name;
        return material_albedo(ConductorBsdf{eta, k});
    };
    const Color gold = reflectance("gold"), silver = reflectance("silver");
    const Color copper = reflectance("copper"), aluminium = reflectance("aluminium");
    EXPECT_GT(gold.r, gold.g);
    EXPECT_GT(gold.g, gold.b);
    EXPECT_GT(gold.r, 0.9f);
    EXPECT_GT(copper.r, copper.g);
    EXPECT_GT(copper.g, copper.b);
    EXPECT_GT(copper.r, 0.9f);
    EXPECT_LT(copper.g, gold.g);  // copper is redder than gold
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_GT(silver[ch], 0.9f);
        EXPECT_GT(aluminium[ch], 0.85f);
        for (const Color& c : {gold, silver, copper, aluminium}) {
            EXPECT_GT(c[ch], 0.0f);
            EXPECT_LT(c[ch], 1.0f);
        }
    }
    EXPECT_EQ(reflectance("aluminum"), aluminium);
    Color eta(7.0f), k(7.0f);
    EXPECT_FALSE(named_metal("unobtainium", &eta, &k));
    EXPECT_EQ(eta, Color(7.0f));  // untouched when unknown
}

TEST(Fresnel, DielectricNormalIncidence) {
    for (const float eta : {1.33f, 1.5f, 2.42f, 0.75f}) {
        const float expected = sqr((eta - 1.0f) / (eta + 1.0f));
        EXPECT_NEAR(fresnel_dielectric(1.0f, eta), expected, 1e-6f) << eta;
        EXPECT_NEAR(fresnel_dielectric(-1.0f, eta), expected, 1e-6f) << eta;
    }
    EXPECT_EQ(fresnel_dielectric(0.0f, 1.5f), 1.0f);
    EXPECT_EQ(fresnel_dielectric(0.5f, 1.0f), 0.0f);
}

TEST(Fresnel, DielectricSameFromBothSides) {
    // Light refracted from outside at cos_i into cos_t sees the same
    // reflectance as light arriving from inside at cos_t (Stokes relations).
    for (const float eta : {1.33f, 1.5f, 2.4f}) {
        for (int i = 1; i <= 100; ++i) {
            const float cos_i = i / 100.0f;
            const float cos_t = std::sqrt(1.0f - (1.0f - cos_i * cos_i) / (eta * eta));
            // 1e-4: near grazing F is steep and cos recomputed from sin loses digits.
            EXPECT_NEAR(fresnel_dielectric(cos_i, eta), fresnel_dielectric(-cos_t, eta), 1e-4f)
                << "eta " << eta << ", cos_i " << cos_i;
        }
    }
}

TEST(Fresnel, DielectricTotalInternalReflection) {
    const float eta = 1.5f;
    const float sin_critical = 1.0f / eta;
    for (const float sin_i : {sin_critical + 1e-3f, 0.8f, 0.95f, 1.0f}) {
        EXPECT_EQ(fresnel_dielectric(-std::sqrt(1.0f - sin_i * sin_i), eta), 1.0f) << sin_i;
    }
    EXPECT_LT(fresnel_dielectric(-std::sqrt(1.0f - sqr(sin_critical - 1e-3f)), eta), 1.0f);
}

TEST(Refract, SnellsLaw) {
    Rng rng(5);
    const Vec3 normals[] = {Vec3(0, 0, 1), glm::normalize(Vec3(0.3f, -0.5f, 0.8f))};
    for (const Vec3& n : normals) {
        for (const float eta : {1.33f, 1.5f, 0.7f}) {
            for (int i = 0; i < 2000; ++i) {
                const Vec3 wi = sample_uniform_sphere(rng.uniform2());
                const float cos_i = glm::dot(wi, n);
                if (cos_i == 0.0f) continue;
                const float eta_rel = cos_i > 0.0f ? eta : 1.0f / eta;  // n_t / n_i
                const float sin_i = safe_sqrt(1.0f - cos_i * cos_i);
                float eta_p = 0.0f;
                Vec3 wt;
                const bool ok = refract(wi, n, eta, &eta_p, &wt);
                if (sin_i > eta_rel + 1e-5f) {
                    EXPECT_FALSE(ok);
                    continue;
                }
                if (sin_i > eta_rel - 1e-5f) continue;  // too close to the critical angle
                ASSERT_TRUE(ok) << str(wi);
                EXPECT_NEAR(eta_p, eta_rel, 1e-6f);
                EXPECT_NEAR(glm::length(wt), 1.0f, 1e-5f);
                const float cos_t = glm::dot(wt, n);
                EXPECT_LT(cos_t * cos_i, 0.0f);  // crosses the interface
                EXPECT_NEAR(eta_p * safe_sqrt(1.0f - cos_t * cos_t), sin_i, 2e-5f);
                // Tangential parts are antiparallel (wi points away): in the plane of incidence.
                const Vec3 tangent_i = wi - cos_i * n, tangent_t = wt - cos_t * n;
                const Vec3 expected = -tangent_i / eta_p;
                EXPECT_NEAR(glm::length(tangent_t - expected), 0.0f, 2e-5f);
                // Refracting back returns the original direction (ill-conditioned
                // near grazing, so only away from it).
                if (std::abs(cos_i) < 0.05f || std::abs(cos_t) < 0.05f) continue;
                float eta_back = 0.0f;
                Vec3 wi_back;
                ASSERT_TRUE(refract(wt, n, eta, &eta_back, &wi_back));
                EXPECT_NEAR(glm::length(wi_back - wi), 0.0f, 1e-4f);
                EXPECT_NEAR(eta_back * eta_p, 1.0f, 1e-6f);
            }
        }
    }
}

// wo from outside (z > 0) and from inside below the critical angle.
const Vec3 kDielectricWo[] = {
    direction_deg(0, 0),   direction_deg(30, 40),   direction_deg(60, 100), direction_deg(85, 200),
    direction_deg(180, 0), direction_deg(160, 300), direction_deg(140, 20)};

TEST(DielectricBsdf, ReflectionFractionEqualsFresnel) {
    const float eta = 1.5f;
    const Material m = DielectricBsdf{eta, Color(0.0f)};
    constexpr int kSteps = 20000;
    for (const Vec3& wo : kDielectricWo) {
        int reflected = 0;
        for (int i = 0; i < kSteps; ++i) {
            const float uc = (i + 0.5f) / kSteps;  // stratified over [0, 1)
            const auto s = bsdf_sample(m, wo, uc, Vec2(0.5f), TransportMode::Importance);
            ASSERT_TRUE(s) << str(wo);
            if (!s->is_transmission()) ++reflected;
        }
        EXPECT_NEAR(static_cast<double>(reflected) / kSteps, fresnel_dielectric(wo.z, eta),
                    1.0 / kSteps + 1e-6)
            << str(wo);
    }
}

TEST(DielectricBsdf, SampleWeights) {
    const float eta = 1.5f;
    const Material m = DielectricBsdf{eta, Color(0.2f, 0.1f, 0.0f)};
    EXPECT_TRUE(is_specular(m));
    for (const Vec3& wo : kDielectricWo) {
        const bool entering = wo.z > 0.0f;
        const float R = fresnel_dielectric(wo.z, eta), T = 1.0f - R;
        const float eta_p = entering ? eta : 1.0f / eta;
        for (const TransportMode mode : {TransportMode::Radiance, TransportMode::Importance}) {
            // Radiance: 1 / eta^2 entering the glass, eta^2 leaving it.
            const float transmitted_weight =
                mode == TransportMode::Radiance ? 1.0f / sqr(eta_p) : 1.0f;
            const auto r = bsdf_sample(m, wo, 0.5f * R, Vec2(0.5f), mode);
            const auto t = bsdf_sample(m, wo, R + 0.5f * T, Vec2(0.5f), mode);
            ASSERT_TRUE(r && t) << str(wo);

            EXPECT_EQ(r->flags, kBsdfReflection | kBsdfSpecular);
            EXPECT_EQ(r->wi, Vec3(-wo.x, -wo.y, wo.z));
            EXPECT_NEAR(r->pdf, R, 1e-6f);
            EXPECT_EQ(r->eta, 1.0f);
            EXPECT_NEAR(sample_weight(*r).g, 1.0f, 1e-5f) << str(wo);

            EXPECT_EQ(t->flags, kBsdfTransmission | kBsdfSpecular);
            EXPECT_LT(t->wi.z * wo.z, 0.0f);
            EXPECT_NEAR(t->pdf, T, 1e-6f);
            EXPECT_NEAR(t->eta, eta_p, 1e-6f);
            EXPECT_NEAR(sample_weight(*t).g, transmitted_weight, 1e-5f * transmitted_weight)
                << str(wo);
            // Snell's law on the sampled direction.
            EXPECT_NEAR(eta_p * safe_sqrt(1.0f - sqr(t->wi.z)), safe_sqrt(1.0f - sqr(wo.z)), 1e-5f);

            // Over the lobes: R * 1 + T * transmitted weight, i.e. exactly 1
            // (energy conservation) for importance transport.
            const float total = R * sample_weight(*r).g + T * sample_weight(*t).g;
            EXPECT_NEAR(total, R + T * transmitted_weight, 1e-5f);
            if (mode == TransportMode::Importance) {
                EXPECT_NEAR(total, 1.0f, 1e-5f);
            }

            EXPECT_TRUE(bsdf_f(m, wo, t->wi, mode).is_black());
            EXPECT_EQ(bsdf_pdf(m, wo, t->wi), 0.0f);
        }
    }
}

TEST(DielectricBsdf, TotalInternalReflectionInside) {
    const float eta = 1.5f;
    const Material m = DielectricBsdf{eta, Color(0.0f)};
    const float critical_deg = std::asin(1.0f / eta) * 180.0f / kPi;  // 41.8 degrees
    for (const float theta_deg : {critical_deg + 0.1f, 50.0f, 70.0f, 89.0f}) {
        const Vec3 wo = direction_deg(180.0f - theta_deg, 33.0f);  // inside
        float eta_p = 0.0f;
        Vec3 wt;
        EXPECT_FALSE(refract(wo, Vec3(0, 0, 1), eta, &eta_p, &wt)) << theta_deg;
        for (const float uc : {0.0f, 0.3f, 0.9f, kOneMinusEpsilon}) {
            const auto s = bsdf_sample(m, wo, uc, Vec2(0.5f), TransportMode::Radiance);
            ASSERT_TRUE(s);
            EXPECT_EQ(s->flags, kBsdfReflection | kBsdfSpecular) << theta_deg;
            EXPECT_EQ(s->pdf, 1.0f);
            EXPECT_NEAR(sample_weight(*s).g, 1.0f, 1e-5f);
        }
    }
}

TEST(DielectricBsdf, IndexMatchedPassesStraightThrough) {
    const Material m = DielectricBsdf{1.0f, Color(0.0f)};
    for (const Vec3& wo : kDielectricWo) {
        for (const TransportMode mode : {TransportMode::Radiance, TransportMode::Importance}) {
            const auto s = bsdf_sample(m, wo, 0.0f, Vec2(0.5f), mode);
            ASSERT_TRUE(s);
            EXPECT_TRUE(s->is_transmission());
            EXPECT_NEAR(glm::length(s->wi + wo), 0.0f, 1e-6f);
            EXPECT_NEAR(sample_weight(*s).g, 1.0f, 1e-5f);
        }
    }
}

TEST(Material, PropertiesAndPrintableForm) {
    EXPECT_FALSE(is_specular(DiffuseBsdf{}));
    EXPECT_FALSE(is_specular(PhongBsdf{}));
    EXPECT_TRUE(is_specular(MirrorBsdf{}));
    EXPECT_TRUE(is_specular(ConductorBsdf{}));
    EXPECT_TRUE(is_specular(DielectricBsdf{}));

    EXPECT_EQ(material_albedo(DiffuseBsdf{Color(0.25f)}), Color(0.25f));
    EXPECT_EQ(material_albedo(PhongBsdf{Color(0.5f), Color(0.25f), 3.0f}), Color(0.75f));
    EXPECT_EQ(material_albedo(MirrorBsdf{Color(0.5f)}), Color(0.5f));
    EXPECT_EQ(material_albedo(DielectricBsdf{}), Color(1.0f));
    const Color conductor = material_albedo(ConductorBsdf{Color(0.2f), Color(3.0f)});
    EXPECT_NEAR(conductor.r, (sqr(0.2f - 1.0f) + 9.0f) / (sqr(1.2f) + 9.0f), 1e-5f);

    EXPECT_EQ(to_string(DielectricBsdf{}), "dielectric(ior=1.5, absorption=[0, 0, 0])");
    EXPECT_EQ(to_string(DiffuseBsdf{Color(0.5f)}), "diffuse(albedo=[0.5, 0.5, 0.5])");
    EXPECT_EQ(to_string(PhongBsdf{Color(0.5f), Color(0.25f), 20.0f}),
              "phong(diffuse=[0.5, 0.5, 0.5], specular=[0.25, 0.25, 0.25], exponent=20)");
    EXPECT_EQ(to_string(MirrorBsdf{}), "mirror(reflectance=[1, 1, 1])");
    EXPECT_EQ(to_string(ConductorBsdf{Color(1.0f), Color(2.0f)}),
              "conductor(eta=[1, 1, 1], k=[2, 2, 2])");
}

// ------------------------------------------------------------ the chi2 helper

TEST(Chi2, IncompleteGammaKnownValues) {
    for (const double x : {0.1, 1.0, 3.0, 10.0, 30.0}) {
        EXPECT_NEAR(stats::regularized_gamma_q(1.0, x), std::exp(-x), 1e-12 + 1e-10 * std::exp(-x));
        EXPECT_NEAR(stats::chi2_survival(x, 1), std::erfc(std::sqrt(0.5 * x)), 1e-10);
    }
    EXPECT_EQ(stats::regularized_gamma_q(2.5, 0.0), 1.0);
    // 99% quantiles of the chi-square distribution (Abramowitz and Stegun, table 26.8).
    EXPECT_NEAR(stats::chi2_survival(23.2093, 10), 0.01, 1e-5);
    EXPECT_NEAR(stats::chi2_survival(135.807, 100), 0.01, 1e-5);
    EXPECT_NEAR(stats::sidak_alpha(0.01, 1), 0.01, 1e-15);
    EXPECT_NEAR(stats::sidak_alpha(0.01, 100), 1.0 - std::pow(0.99, 0.01), 1e-15);
}

stats::Chi2Options small_options(uint64_t seed) {
    stats::Chi2Options options;
    options.sample_count = 200000;
    options.cos_theta_bins = 20;
    options.phi_bins = 40;
    options.num_tests = chi2_test_count();
    options.seed = seed;
    return options;
}

TEST(Chi2, PassesCorrectPdfIncludingRejection) {
    const auto uniform = [](Rng& rng) -> std::optional<Vec3> {
        return sample_uniform_sphere(rng.uniform2());
    };
    const stats::Chi2Result r = stats::chi2_test(
        uniform, [](const Vec3&) { return kInv4Pi; }, small_options(21));
    EXPECT_TRUE(r.passed) << r.message;
    EXPECT_NEAR(r.pdf_integral, 1.0, 1e-6);

    // Rejects the lower hemisphere: the pdf keeps its value above and
    // integrates to 1/2, the accepted fraction.
    const auto upper = [](Rng& rng) -> std::optional<Vec3> {
        const Vec3 w = sample_uniform_sphere(rng.uniform2());
        if (w.z < 0.0f) return std::nullopt;
        return w;
    };
    const auto upper_pdf = [](const Vec3& w) { return w.z > 0.0f ? kInv4Pi : 0.0f; };
    const stats::Chi2Result h = stats::chi2_test(upper, upper_pdf, small_options(22));
    EXPECT_TRUE(h.passed) << h.message;
    EXPECT_NEAR(h.pdf_integral, 0.5, 1e-6);
}

TEST(Chi2, FailsWrongPdf) {
    const auto cosine = [](Rng& rng) -> std::optional<Vec3> {
        return sample_cosine_hemisphere(rng.uniform2());
    };
    // Uniform hemisphere density instead of the cosine one.
    const auto wrong = [](const Vec3& w) { return w.z > 0.0f ? kInv2Pi : 0.0f; };
    const stats::Chi2Result a = stats::chi2_test(cosine, wrong, small_options(23));
    EXPECT_FALSE(a.passed) << a.message;
    // A pdf normalised over the accepted samples although half are rejected.
    const auto half = [](Rng& rng) -> std::optional<Vec3> {
        if (rng.uniform() < 0.5f) return std::nullopt;
        return sample_cosine_hemisphere(rng.uniform2());
    };
    const auto cosine_pdf = [](const Vec3& w) { return std::max(0.0f, w.z) * kInvPi; };
    const stats::Chi2Result b = stats::chi2_test(half, cosine_pdf, small_options(24));
    EXPECT_FALSE(b.passed) << b.message;
    // Slightly too narrow: cos^1.1 instead of cos.
    const auto narrow = [](const Vec3& w) {
        return w.z > 0.0f ? std::pow(w.z, 1.1f) * 2.1f * kInv2Pi : 0.0f;
    };
    const stats::Chi2Result c = stats::chi2_test(cosine, narrow, small_options(25));
    EXPECT_FALSE(c.passed) << c.message;
    // Samples where the pdf is zero: the whole sphere sampled, density only
    // on the upper hemisphere (normalised there).
    const auto sphere = [](Rng& rng) -> std::optional<Vec3> {
        return sample_uniform_sphere(rng.uniform2());
    };
    const auto upper_only = [](const Vec3& w) { return w.z > 0.0f ? kInv2Pi : 0.0f; };
    const stats::Chi2Result d = stats::chi2_test(sphere, upper_only, small_options(26));
    EXPECT_FALSE(d.passed) << d.message;
}

}  // namespace
}  // namespace caustica
