#include "mapping/illumination_density.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include "core/interrupt.h"

namespace caustica::illum_detail {

DensityPyramid::DensityPyramid(const BuildChart& c, const std::atomic<bool>* interrupt,
                               const char* phase)
    : nu_(c.nu),
      nv_(c.nv),
      periodic_(c.periodic),
      separable_(c.kind != ChartKind::Quad && c.kind != ChartKind::Face),
      interrupt_(interrupt),
      phase_(phase) {
    Level base;
    base.w = (c.nu + 1) / 2;
    base.h = (c.nv + 1) / 2;
    base.count.resize(size_t(base.w) * base.h);
    base.rows.resize(base.h);
    if (separable_) {
        // Every texel of row j has the area of its first: the cells' areas
        // follow from the rows' sums (nu texels each) alone.
        row_prefix_.assign(size_t(c.nv) + 1, 0.0);
        for (uint32_t j = 0; j < c.nv; ++j) {
            row_prefix_[j + 1] = row_prefix_[j] + true_texel_area(c, 0, j);
        }
        levels_.push_back(std::move(base));
        return;
    }
    base.area.resize(size_t(base.w) * base.h);
    // Row by row of cells: each cell sums its texels in the same order
    // whatever the threads.
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, base.h, 16),
                      [&](const tbb::blocked_range<uint32_t>& rows) {
                          throw_if_interrupted(interrupt_, phase_);
                          for (uint32_t cj = rows.begin(); cj < rows.end(); ++cj) {
                              double* area = base.area.data() + size_t(cj) * base.w;
                              for (uint32_t j = 2 * cj; j < std::min(c.nv, 2 * cj + 2); ++j) {
                                  const uint32_t len = c.row_length(j);
                                  const uint32_t uniform = uniform_texels(c, j);
                                  const double a = uniform > 0 ? true_texel_area(c, 0, j) : 0.0;
                                  for (uint32_t i = 0; i < uniform; ++i) area[i / 2] += a;
                                  for (uint32_t i = uniform; i < len; ++i) {
                                      area[i / 2] += true_texel_area(c, i, j);
                                  }
                              }
                          }
                      },
                      tbb::simple_partitioner());
    levels_.push_back(std::move(base));
}

void DensityPyramid::add(Vec2 st) {
    Level& b = levels_[0];
    const uint32_t i = std::min(nu_ - 1, static_cast<uint32_t>(st.x * nu_)) / 2;
    const uint32_t j = std::min(nv_ - 1, static_cast<uint32_t>(st.y * nv_)) / 2;
    ++b.count[size_t(j) * b.w + i];
    b.rows[j] = b.rows[j].joined({i, i});
}

void DensityPyramid::finish() {
    while (levels_.back().w > 1 || levels_.back().h > 1) {
        const Level& l = levels_.back();
        Level up;
        up.w = (l.w + 1) / 2;
        up.h = (l.h + 1) / 2;
        up.count.resize(size_t(up.w) * up.h);
        up.rows.resize(up.h);
        if (!separable_) up.area.resize(size_t(up.w) * up.h);
        // Counts over the rows' spans only (the rest are zero pages left
        // untouched); areas of the whole level where there is a table.
        tbb::parallel_for(tbb::blocked_range<uint32_t>(0, up.h, 16),
                          [&](const tbb::blocked_range<uint32_t>& rows) {
                              throw_if_interrupted(interrupt_, phase_);
                              for (uint32_t uj = rows.begin(); uj < rows.end(); ++uj) {
                                  Span& out = up.rows[uj];
                                  for (uint32_t j = 2 * uj; j < std::min(l.h, 2 * uj + 2); ++j) {
                                      const Span& in = l.rows[j];
                                      if (!in.empty()) {
                                          const uint32_t* from = l.count.data() + size_t(j) * l.w;
                                          uint32_t* to = up.count.data() + size_t(uj) * up.w;
                                          for (uint32_t i = in.first; i <= in.last; ++i) {
                                              to[i / 2] += from[i];
                                          }
                                          out = out.joined({in.first / 2, in.last / 2});
                                      }
                                      if (separable_) continue;
                                      for (uint32_t i = 0; i < l.w; ++i) {
                                          up.area[size_t(uj) * up.w + i / 2] +=
                                              l.area[size_t(j) * l.w + i];
                                      }
                                  }
                              }
                          },
                          tbb::simple_partitioner());
        levels_.push_back(std::move(up));
    }
}

double DensityPyramid::cell_area(const Level& l, size_t level, uint32_t i, uint32_t j) const {
    if (!separable_) return l.area[size_t(j) * l.w + i];
    // Level `level`'s cells span 2^(level + 1) texels along each direction.
    const uint64_t side = uint64_t(2) << level;
    const uint64_t i0 = i * side, i1 = std::min<uint64_t>(i0 + side, nu_);
    const uint64_t j0 = j * side, j1 = std::min<uint64_t>(j0 + side, nv_);
    return double(i1 - i0) * (row_prefix_[j1] - row_prefix_[j0]);
}

DensityPyramid::Window DensityPyramid::query(Vec2 st, uint32_t k) const {
    Window win;
    for (size_t level = 0; level < levels_.size(); ++level) {
        const Level& l = levels_[level];
        const double texels_per_cell = double(uint64_t(2) << level);
        uint32_t is[2], js[2];
        const int ni = nearest_pair(st.x * nu_ / texels_per_cell - 0.5, l.w, periodic_, is);
        const int nj = nearest_pair(st.y * nv_ / texels_per_cell - 0.5, l.h, false, js);
        win = {};
        for (int b = 0; b < nj; ++b) {
            for (int a = 0; a < ni; ++a) win.count += l.count[size_t(js[b]) * l.w + is[a]];
        }
        if (win.count < k && level + 1 < levels_.size()) continue;
        for (int b = 0; b < nj; ++b) {
            for (int a = 0; a < ni; ++a) win.area += cell_area(l, level, is[a], js[b]);
        }
        break;
    }
    return win;
}

int nearest_pair(double x, uint32_t n, bool wrap, uint32_t out[2]) {
    if (n == 1) {
        out[0] = 0;
        return 1;
    }
    auto i0 = static_cast<int64_t>(std::floor(x));
    if (wrap) {
        const int64_t m = int64_t(n);
        out[0] = static_cast<uint32_t>(((i0 % m) + m) % m);
        out[1] = static_cast<uint32_t>((((i0 + 1) % m) + m) % m);
    } else {
        i0 = std::clamp<int64_t>(i0, 0, int64_t(n) - 2);
        out[0] = static_cast<uint32_t>(i0);
        out[1] = static_cast<uint32_t>(i0 + 1);
    }
    return 2;
}

// r = sqrt(k / (pi rho)) with rho = count / area, at most the radius of a
// disc of the area consulted.
float density_radius(uint32_t count, double area, int k) {
    // sqrt(min(area, k area / count) / pi): one root and one division.
    const double fraction = count > uint32_t(k) ? double(k) / count : 1.0;
    return static_cast<float>(std::sqrt(area * fraction * kInvPi));
}

}  // namespace caustica::illum_detail
