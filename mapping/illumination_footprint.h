// Illumination-map footprints (mapping/illumination_map.h, "Splatting"):
// the kernel's normalisation and deposit over the texels of a chart within
// a photon's footprint, and the breadth-first spreading of footprints over
// a mesh's faces. Internal to the illumination maps.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include "core/color.h"
#include "core/math.h"
#include "core/shapes.h"
#include "mapping/illumination_charts.h"
#include "mapping/kernels.h"

namespace caustica::illum_detail {

// A range of texel rows [lo, hi] (empty when lo > hi).
constexpr int64_t kAllRows = std::numeric_limits<int64_t>::max();
struct RowRange {
    int64_t lo = 1, hi = 0;
    bool empty() const { return lo > hi; }
};

// The rows of chart c within the footprint of radius r around x (a few of
// them may hold no texel within r); empty when it reaches no texel centre.
RowRange footprint_rows(const BuildChart& c, const Vec3& x, float r);

// r^2 x the sum over the footprint's texels of K x true texel area (the
// midpoint rule for the kernel's integral over the surface: r^2 away from
// borders). Adds the texels visited to *visits and sets *rows, when given,
// to footprint_rows(c, x, r).
double footprint_mass(const BuildChart& c, const Vec3& x, float r, KernelType k, uint64_t* visits,
                      RowRange* rows = nullptr);

// Adds scale x K r^2 to the footprint's texels in `rows`: a band of rows
// can be splatted on its own, the summation order in each texel staying
// that of the calls.
void deposit(const BuildChart& c, Color* texels, const Vec3& x, float r, KernelType k,
             const Color& scale, RowRange rows = RowRange{0, kAllRows});

// A footprint's texels, each visited once for both its normalisation and
// its deposit, as runs of consecutive texels of a chart's row: each run's
// first texel's offset in the chart's texels and its length, the runs'
// weights (K r^2 at each of their texels) one after another; and the
// footprint's mass as footprint_mass gives it.
struct FootprintWeights {
    struct Run {
        uint32_t offset;  // of its first texel
        uint32_t count;
        uint32_t row;  // the texels' row (a run never leaves its row)
    };
    // Beyond the footprint's last weight, room for a whole vector's
    // stores (the row loops write four weights at a time).
    static constexpr size_t kSlack = 4;
    std::vector<float> weights;  // the first `count` are the runs'
    std::vector<Run> runs;       // the first `n_runs` are the footprint's
    size_t count = 0, n_runs = 0;
    double mass = 0.0;

    // Room for n more weights and the slack.
    [[gnu::always_inline]] void reserve(size_t n) {
        if (count + n + kSlack > weights.size()) grow_weights(count + n + kSlack);
    }
    // Room for n more runs.
    [[gnu::always_inline]] void reserve_runs(size_t n) {
        if (n_runs + n > runs.size()) runs.resize(std::max<size_t>(16, 2 * (n_runs + n)));
    }
    [[gnu::always_inline]] void add_run(uint32_t offset, uint32_t n, uint32_t row) {
        reserve_runs(1);
        runs[n_runs++] = {offset, n, row};
    }
    void grow_weights(size_t at_least);  // keeps the weights
};

// Fills w with the footprint's texels in rows `clip` and their mass, and
// returns the rows the whole footprint spans (within clip, w holds the
// whole footprint and its mass is footprint_mass's).
RowRange footprint_weights(const BuildChart& c, const Vec3& x, float r, KernelType k, RowRange clip,
                           FootprintWeights& w);

// Four lanes of floats, and their comparison masks (GCC's and Clang's
// vector extensions: SSE on x86-64, NEON on ARM).
using Float4 = float __attribute__((vector_size(16)));
using Mask4 = int32_t __attribute__((vector_size(16)));

inline Float4 splat4(float v) { return Float4{v, v, v, v}; }
inline Float4 select4(Mask4 m, Float4 v) {
    return reinterpret_cast<Float4>(m & reinterpret_cast<Mask4>(v));
}
inline Float4 min4(Float4 a, Float4 b) {
    const Mask4 m = a < b;
    return reinterpret_cast<Float4>((m & reinterpret_cast<Mask4>(a)) |
                                    (~m & reinterpret_cast<Mask4>(b)));
}
inline Float4 max4(Float4 a, Float4 b) {
    const Mask4 m = a > b;
    return reinterpret_cast<Float4>((m & reinterpret_cast<Mask4>(a)) |
                                    (~m & reinterpret_cast<Mask4>(b)));
}
// Each lane clamped to [lo, hi]; a NaN lane gives lo.
inline Float4 clamp4(Float4 v, float lo, float hi) { return min4(max4(v, splat4(lo)), splat4(hi)); }
inline Float4 sqrt4(Float4 v) {
#if defined(__SSE__)
    return reinterpret_cast<Float4>(_mm_sqrt_ps(reinterpret_cast<__m128>(v)));
#else
    for (int l = 0; l < 4; ++l) v[l] = std::sqrt(v[l]);
    return v;
#endif
}
inline Float4 load4(const float* p) {
    Float4 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void store4(float* p, Float4 v) { std::memcpy(p, &v, sizeof v); }

// Adds scale x weight to each of w's texels: four texels (twelve floats)
// at a time, the weights spread over the channels by shuffles. at(run)
// gives the first texel of a run.
static_assert(sizeof(Color) == 3 * sizeof(float) && std::is_standard_layout_v<Color>);
template <class At>
[[gnu::always_inline]] inline void deposit_runs(const FootprintWeights& w, const Color& scale,
                                                At&& at) {
    const float s0 = scale.r, s1 = scale.g, s2 = scale.b;  // copies: the stores cannot change them
    const Float4 sa{s0, s1, s2, s0}, sb{s1, s2, s0, s1}, sc{s2, s0, s1, s2};
    const float* wt = w.weights.data();
    for (size_t k = 0; k < w.n_runs; wt += w.runs[k].count, ++k) {
        float* __restrict t = &at(w.runs[k])->r;
        const uint32_t n = w.runs[k].count;
        uint32_t m = 0;
        for (; m + 4 <= n; m += 4, t += 12) {
            const Float4 q = load4(wt + m);
            store4(t, load4(t) + sa * __builtin_shufflevector(q, q, 0, 0, 0, 1));
            store4(t + 4, load4(t + 4) + sb * __builtin_shufflevector(q, q, 1, 1, 2, 2));
            store4(t + 8, load4(t + 8) + sc * __builtin_shufflevector(q, q, 2, 3, 3, 3));
        }
        for (; m < n; ++m, t += 3) {
            t[0] += s0 * wt[m];
            t[1] += s1 * wt[m];
            t[2] += s2 * wt[m];
        }
    }
}

// deposit_runs into a chart's texels.
inline void deposit_weights(Color* texels, const FootprintWeights& w, const Color& scale) {
    deposit_runs(w, scale, [texels](const FootprintWeights::Run& run) {
        return texels + run.offset;
    });
}

// Squared distance from p to triangle abc, from the Voronoi regions of its
// vertices, edges and face (Ericson, "Real-Time Collision Detection", 5.1.5).
float point_triangle_distance2(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// Breadth-first walks over a mesh's faces through shared vertices (welded
// by position, so that split vertices still connect).
class FaceWalker {
  public:
    explicit FaceWalker(const MeshGeometry& m);

    // Fills `out` with the faces reached from `start` through accepted faces,
    // in breadth-first order, at most max_faces of them.
    template <class Accept>
    void walk(uint32_t start, Accept&& accept, std::vector<uint32_t>& out,
              size_t max_faces = std::numeric_limits<size_t>::max()) {
        out.clear();
        if (++epoch_ == 0) {
            std::fill(stamp_.begin(), stamp_.end(), 0u);
            epoch_ = 1;
        }
        stamp_[start] = epoch_;
        if (!accept(start)) return;
        out.push_back(start);
        for (size_t head = 0; head < out.size(); ++head) {
            const size_t f = out[head];
            for (size_t k = 3 * f; k < 3 * f + 3; ++k) {
                const uint32_t w = corner_vertex_[k];
                for (uint32_t e = first_[w]; e < first_[w + 1]; ++e) {
                    const uint32_t g = faces_[e];
                    if (stamp_[g] == epoch_) continue;
                    stamp_[g] = epoch_;
                    if (!accept(g)) continue;
                    out.push_back(g);
                    if (out.size() >= max_faces) return;
                }
            }
        }
    }

  private:
    std::vector<uint32_t> corner_vertex_;  // welded vertex of each index
    std::vector<uint32_t> first_, faces_;  // welded vertex -> faces (CSR)
    std::vector<uint32_t> stamp_;
    uint32_t epoch_ = 0;
};

}  // namespace caustica::illum_detail
