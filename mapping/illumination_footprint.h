// Illumination-map footprints (mapping/illumination_map.h, "Splatting"):
// the kernel's normalisation and deposit over the texels of a chart within
// a photon's footprint, and the breadth-first spreading of footprints over
// a mesh's faces. Internal to the illumination maps.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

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
double footprint_mass(const BuildChart& c, const Vec3& x, float r, KernelType k,
                      uint64_t* visits, RowRange* rows = nullptr);

// Adds scale x K r^2 to the footprint's texels in `rows`: a band of rows
// can be splatted on its own, the summation order in each texel staying
// that of the calls.
void deposit(const BuildChart& c, Color* texels, const Vec3& x, float r, KernelType k,
             const Color& scale, RowRange rows = RowRange{0, kAllRows});

// A footprint's texels, each visited once for both its normalisation and
// its deposit: the texel's offset in the chart's texels and K r^2 there,
// and the footprint's mass as footprint_mass gives it.
struct FootprintWeights {
    struct Texel {
        uint32_t offset;
        float weight;
    };
    std::vector<Texel> texels;  // the first `count` are the footprint's
    size_t count = 0;
    double mass = 0.0;

    Texel* grow();  // doubles the buffer, keeping its texels
};

// Fills w with the footprint's texels in rows `clip` and their mass, and
// returns the rows the whole footprint spans (within clip, w holds the
// whole footprint and its mass is footprint_mass's).
RowRange footprint_weights(const BuildChart& c, const Vec3& x, float r, KernelType k,
                           RowRange clip, FootprintWeights& w);

// Adds scale x weight to each of w's texels.
inline void deposit_weights(Color* texels, const FootprintWeights& w, const Color& scale) {
    const Color s = scale;  // a copy: the stores to texels cannot change it
    for (size_t k = 0; k < w.count; ++k) texels[w.texels[k].offset] += s * w.texels[k].weight;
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
