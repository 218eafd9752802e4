// Tests of the illumination maps' footprint weights on parallelograms
// (mapping/illumination_footprint.h): the vector paths (a narrow
// footprint's box of 4 or 8 columns, a wider one's rows' runs) against the
// scalar visitor that footprint_mass and deposit use, texel by texel, on a
// skewed parallelogram, for every kernel and radii from under a texel
// spacing to a dozen, footprints at the chart's borders and above the
// plane included. The two differ only in rounding: a centre on the
// footprint's border (weight about 0) may fall either way. And the density
// pyramid's window areas against the true areas of the texels they cover.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/rng.h"
#include "mapping/illumination_density.h"
#include "mapping/illumination_footprint.h"

namespace caustica {
namespace {

using namespace illum_detail;

TEST(FootprintWeights, ParallelogramRunsMatchTheScalarVisitorTexelByTexel) {
    // A skewed parallelogram (a.b != 0), 181 x 97 texels.
    BuildChart c = analytic_chart(
        QuadGeometry::make({0, 0, 0}, {1.0f, 0, 0}, {1.4f, 0, 0.6f}, {0.4f, 0, 0.6f}));
    ASSERT_EQ(c.kind, ChartKind::Parallelogram);
    set_resolution(c, Resolution{181, 97, 181u * 97u});
    const float spacing = c.spacing;
    Rng rng(41);
    FootprintWeights w;
    int boxes = 0, wide = 0;
    for (KernelType k : {KernelType::Uniform, KernelType::Cone, KernelType::Epanechnikov,
                         KernelType::Biweight}) {
        for (int trial = 0; trial < 3000; ++trial) {
            const float r = spacing * (0.3f + 12.0f * sqr(rng.uniform()));
            // Points over the whole parallelogram and a little beyond its
            // borders, at heights up to the radius.
            const Vec2 u = 1.1f * rng.uniform2() - Vec2(0.05f);
            const Vec3 x = c.lower.point(u.x, u.y) + Vec3(0, r * rng.uniform(), 0);
            const RowRange rows = footprint_weights(c, x, r, k, RowRange{0, kAllRows}, w);
            uint64_t visits = 0;
            const double mass = footprint_mass(c, x, r, k, &visits);
            EXPECT_NEAR(w.mass, mass, 1e-4 * r * r + 1e-5 * mass) << "trial " << trial;
            std::vector<Color> a(c.texels(), Color(0.0f)), b(c.texels(), Color(0.0f));
            deposit_weights(a.data(), w, Color(1.0f, 2.0f, 3.0f));
            deposit(c, b.data(), x, r, k, Color(1.0f, 2.0f, 3.0f));
            const float peak = 3.0f;  // K r^2 <= 3 / pi, times the scale
            for (size_t t = 0; t < a.size(); ++t) {
                for (int ch = 0; ch < 3; ++ch) {
                    ASSERT_NEAR(a[t][ch], b[t][ch], 2e-5f * peak)
                        << "trial " << trial << " texel " << t << " r " << r / spacing;
                }
                // The rows returned span every row the footprint reaches.
                if (b[t].r > 0.0f) {
                    const auto row = static_cast<int64_t>(t / c.nu);
                    ASSERT_TRUE(row >= rows.lo && row <= rows.hi) << "trial " << trial;
                }
            }
            const float width = 2.0f * r / spacing;
            boxes += width < 3.0f;
            wide += width > 10.0f;
        }
    }
    EXPECT_GT(boxes, 1000);  // both paths were exercised
    EXPECT_GT(wide, 1000);
}

// A window's area is the true area of the texels of its cells: at the base
// (k = 0 stops there: 2 x 2 cells of 2 x 2 texels around st) summed texel
// by texel here, and at the top (k beyond the photons: the whole chart).
// Sphere, disk and cylinder rows differ in area, a trapezoid's diagonal
// cuts texels; odd lattice sizes leave the last cells short.
TEST(DensityPyramid, WindowAreasAreTheTrueAreasOfTheirTexels) {
    DiskGeometry disk;
    disk.center = Vec3(0.1f, 0.2f, 0.3f);
    disk.normal = glm::normalize(Vec3(0.3f, 1.0f, 0.2f));
    disk.radius = 0.7f;
    CylinderGeometry cylinder;
    cylinder.radius = 0.4f;
    cylinder.height = 1.3f;
    const ShapeGeometry shapes[] = {
        SphereGeometry{Vec3(0.0f), 0.8f},
        disk,
        cylinder,
        QuadGeometry::make({0, 0, 0}, {1.0f, 0, 0}, {1.4f, 0, 0.6f}, {0.4f, 0, 0.6f}),
        QuadGeometry::make({0, 0, 0}, {1.0f, 0, 0}, {0.7f, 0, 0.6f}, {0.2f, 0, 0.6f}),
    };
    Rng rng(43);
    for (const ShapeGeometry& g : shapes) {
        BuildChart c = analytic_chart(g);
        set_resolution(c, Resolution{37, 23, 37u * 23u});
        DensityPyramid pyramid(c);
        for (int n = 0; n < 200; ++n) pyramid.add(rng.uniform2());
        pyramid.finish();
        double total = 0.0;
        for (uint32_t j = 0; j < c.nv; ++j) {
            for (uint32_t i = 0; i < c.row_length(j); ++i) total += true_texel_area(c, i, j);
        }
        const std::string kind = std::to_string(static_cast<int>(c.kind));
        for (int q = 0; q < 300; ++q) {
            const Vec2 st = rng.uniform2();
            uint32_t is[2], js[2];
            const int ni = nearest_pair(st.x * c.nu / 2.0 - 0.5, (c.nu + 1) / 2, c.periodic, is);
            const int nj = nearest_pair(st.y * c.nv / 2.0 - 0.5, (c.nv + 1) / 2, false, js);
            double area = 0.0;
            for (int b = 0; b < nj; ++b) {
                for (int a = 0; a < ni; ++a) {
                    for (uint32_t j = 2 * js[b]; j < std::min(c.nv, 2 * js[b] + 2); ++j) {
                        for (uint32_t i = 2 * is[a]; i < std::min(c.row_length(j), 2 * is[a] + 2);
                             ++i) {
                            area += true_texel_area(c, i, j);
                        }
                    }
                }
            }
            EXPECT_NEAR(pyramid.query(st, 0).area, area, 1e-9 * total) << "kind " << kind;
            const DensityPyramid::Window all = pyramid.query(st, 1000);
            EXPECT_EQ(all.count, 200u) << "kind " << kind;
            EXPECT_NEAR(all.area, total, 1e-9 * total) << "kind " << kind;
        }
    }
}

}  // namespace
}  // namespace caustica
