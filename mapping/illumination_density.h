// The adaptive-radius density pyramid of the illumination maps
// (mapping/illumination_map.h, "Footprint radius"): photon counts and true
// areas over a chart's lattice, and the radius they give. Internal to the
// illumination maps.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "core/math.h"
#include "mapping/illumination_charts.h"
#include "mapping/zeroed_allocator.h"

namespace caustica::illum_detail {

// Photon counts and true areas over a chart's lattice, in cells of 2 x 2
// texels at the base and halving the resolution per level: the adaptive
// footprint's density estimate.
class DensityPyramid {
public:
    struct Window {
        uint32_t count = 0;
        double area = 0.0;
    };

    // The constructor and finish() poll `interrupt` every few rows and throw
    // Interrupted (core/interrupt.h) naming `phase` when it is set.
    explicit DensityPyramid(const BuildChart& c, const std::atomic<bool>* interrupt = nullptr,
                            const char* phase = "");

    // Calls for photons in different bands of texel rows (kBandRows, whole
    // rows of cells) may run at once.
    void add(Vec2 st);
    void finish();
    // The smallest 2 x 2-cell window around st holding k photons, or the whole chart.
    Window query(Vec2 st, uint32_t k) const;

private:
    struct Level {
        uint32_t w = 1, h = 1;
        std::vector<uint32_t, ZeroedAllocator<uint32_t>> count;  // zero pages, no memset
        std::vector<double, ZeroedAllocator<double>> area;       // charts that are not separable
        std::vector<Span> rows;  // each row's span of cells that may hold photons
    };

    // A cell's true area at `level`: from the rows' prefix sums where a
    // texel's area depends on its row alone (every chart kind but quads and
    // faces, whose diagonal cuts texels), else the level's table.
    double cell_area(const Level& l, size_t level, uint32_t i, uint32_t j) const;

    uint32_t nu_, nv_;
    bool periodic_;
    bool separable_;
    std::vector<double> row_prefix_;  // separable: the sum of the rows' texel areas before row j
    const std::atomic<bool>* interrupt_;
    const char* phase_;
    std::vector<Level> levels_;
};

// The two lattice cells of n nearest to x (in cell units, centres at
// integers), in out; their count (1 when n is 1). Periodic (wrap) lattices
// wrap; otherwise the pair is clamped to the lattice, [0, n - 2] and the
// one after, so that beyond the outermost centres it is the outermost two.
int nearest_pair(double x, uint32_t n, bool wrap, uint32_t out[2]);

// r = sqrt(k / (pi rho)) with rho = count / area, at most the radius of a
// disc of the area consulted.
float density_radius(uint32_t count, double area, int k);

}  // namespace caustica::illum_detail
