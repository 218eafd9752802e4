// Sample warps, distributions and the pixel sampler.
#include <gtest/gtest.h>

#include <set>

#include "core/rng.h"
#include "core/sampler.h"
#include "core/sampling.h"

namespace caustica {
namespace {

TEST(Sampler, SobolPrefixIsStratified) {
    // The first 2^k points of the scrambled (0,2)-sequence put exactly one
    // point in each of the 2^k elementary intervals of every shape.
    for (int k = 2; k <= 8; k += 2) {
        const int n = 1 << k;
        for (int shape = 0; shape <= k; ++shape) {
            const int nx = 1 << shape, ny = n / nx;
            std::set<int> cells;
            for (int i = 0; i < n; ++i) {
                PixelSampler s(3, 5, static_cast<uint32_t>(i), 42);
                const Vec2 u = s.get2d();
                cells.insert(static_cast<int>(u.x * nx) * ny + static_cast<int>(u.y * ny));
            }
            EXPECT_EQ(static_cast<int>(cells.size()), n) << "k=" << k << " shape=" << shape;
        }
    }
}

TEST(Sampler, DeterministicAndDecorrelatedAcrossPixels) {
    PixelSampler a(1, 2, 7, 9), b(1, 2, 7, 9), c(2, 2, 7, 9);
    const float va = a.get1d();
    EXPECT_EQ(va, b.get1d());
    EXPECT_NE(va, c.get1d());
    for (int i = 0; i < 100; ++i) {
        const float v = a.get1d();
        EXPECT_GE(v, 0.0f);
        EXPECT_LT(v, 1.0f);
    }
}

TEST(Sampler, OneDimensionalPrefixIsStratified) {
    for (int n : {4, 16, 64}) {
        std::set<int> cells;
        for (int i = 0; i < n; ++i) {
            PixelSampler s(0, 0, static_cast<uint32_t>(i), 1);
            s.get2d();
            cells.insert(static_cast<int>(s.get1d() * n));
        }
        EXPECT_EQ(static_cast<int>(cells.size()), n);
    }
}

TEST(Warps, ConeAndHemisphereStayInTheirDomain) {
    Rng rng(1);
    for (int i = 0; i < 10000; ++i) {
        const Vec2 u = rng.uniform2();
        const Vec3 h = sample_cosine_hemisphere(u);
        EXPECT_NEAR(glm::length(h), 1.0f, 1e-5f);
        EXPECT_GE(h.z, 0.0f);
        const Vec3 c = sample_cone(u, 1.0f - 0.9f);
        EXPECT_GE(c.z, 0.9f - 1e-6f);
        const Vec2 b = sample_uniform_triangle(u);
        EXPECT_GE(b.x, 0.0f);
        EXPECT_GE(b.y, 0.0f);
        EXPECT_LE(b.x + b.y, 1.0f + 1e-6f);
    }
}

TEST(Distribution1D, DiscreteFrequenciesMatchWeights) {
    const std::vector<float> w = {1.0f, 0.0f, 3.0f, 4.0f};
    const Distribution1D d(w);
    std::vector<int> counts(4, 0);
    const int n = 80000;
    for (int i = 0; i < n; ++i) {
        float pmf = 0.0f;
        ++counts[d.sample_discrete((i + 0.5f) / n, &pmf)];
    }
    EXPECT_EQ(counts[1], 0);
    for (int i = 0; i < 4; ++i) {
        EXPECT_NEAR(counts[i] / static_cast<double>(n), w[i] / 8.0, 1e-3);
        EXPECT_FLOAT_EQ(d.discrete_pmf(i), w[i] / 8.0f);
    }
}

TEST(Distribution2D, PdfMatchesSampling) {
    std::vector<float> w(6 * 4);
    for (size_t i = 0; i < w.size(); ++i) w[i] = static_cast<float>((i * 7) % 5);
    const Distribution2D d(w, 6, 4);
    Rng rng(2);
    for (int i = 0; i < 1000; ++i) {
        float pdf = 0.0f;
        const Vec2 p = d.sample_continuous(rng.uniform2(), &pdf);
        EXPECT_GT(pdf, 0.0f);
        EXPECT_NEAR(pdf, d.pdf(p), 1e-4f * pdf);
    }
    // The pdf integrates to one over the unit square.
    double integral = 0.0;
    for (int y = 0; y < 40; ++y) {
        for (int x = 0; x < 60; ++x) integral += d.pdf(Vec2((x + 0.5f) / 60, (y + 0.5f) / 40));
    }
    EXPECT_NEAR(integral / 2400.0, 1.0, 1e-5);
}

TEST(RayOffset, MovesOffTheSurfaceAtAnyScale) {
    for (float scale : {1e-3f, 1.0f, 1e3f}) {
        const Vec3 p(0.3f * scale, -0.7f * scale, 0.1f * scale);
        const Vec3 n = glm::normalize(Vec3(1, 2, 3));
        const Vec3 q = offset_ray_origin(p, n);
        EXPECT_GT(glm::dot(q - p, n), 0.0f);
        // Relative near the origin's scale, never more than 2^-16 absolute.
        EXPECT_LT(glm::length(q - p), std::max(1e-3f * scale, 3e-5f));
    }
}

}  // namespace
}  // namespace caustica
