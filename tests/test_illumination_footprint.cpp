// Tests of the illumination maps' footprint weights on parallelograms
// (mapping/illumination_footprint.h): the vector paths (a narrow
// footprint's box of 4 or 8 columns, a wider one's rows' runs) against the
// scalar visitor that footprint_mass and deposit use, texel by texel, on a
// skewed parallelogram, for every kernel and radii from under a texel
// spacing to a dozen, footprints at the chart's borders and above the
// plane included. The two differ only in rounding: a centre on the
// footprint's border (weight about 0) may fall either way.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/rng.h"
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

}  // namespace
}  // namespace caustica
