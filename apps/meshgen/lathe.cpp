#include "apps/meshgen/lathe.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace caustica::meshgen {

namespace {

// Index of the vertex of profile point i at angle step k (axis points have
// one vertex, whatever k).
struct RingIndex {
    size_t point_count;
    uint32_t segments;

    uint32_t operator()(size_t i, uint32_t k) const {
        if (i == 0) return 0;
        if (i == point_count - 1) return 1 + uint32_t(point_count - 2) * segments;
        return 1 + uint32_t(i - 1) * segments + k % segments;
    }
};

}  // namespace

double ngon_area_factor(int segments) {
    const double n = segments;
    return n / (2.0 * std::numbers::pi) * std::sin(2.0 * std::numbers::pi / n);
}

TriMesh lathe(const Profile& profile, int segments) {
    if (segments < 3) {
        throw std::invalid_argument("lathe: needs at least 3 segments, got " +
                                    std::to_string(segments));
    }
    const std::string problem = profile.problem();
    if (!problem.empty()) throw std::invalid_argument("lathe: profile " + problem);
    const size_t n = profile.points.size();
    if (double(n) * segments > double(std::numeric_limits<uint32_t>::max()) / 2) {
        throw std::invalid_argument("lathe: too many vertices for 32-bit indices");
    }
    const uint32_t ns = uint32_t(segments);

    TriMesh mesh;
    mesh.positions.reserve((n - 2) * ns + 2);
    mesh.positions.emplace_back(0.0f, float(profile.points.front().y), 0.0f);
    for (size_t i = 1; i + 1 < n; ++i) {
        const DVec2 p = profile.points[i];
        for (uint32_t k = 0; k < ns; ++k) {
            const double theta = 2.0 * std::numbers::pi * k / ns;
            mesh.positions.emplace_back(float(p.x * std::cos(theta)), float(p.y),
                                        float(-p.x * std::sin(theta)));
        }
    }
    mesh.positions.emplace_back(0.0f, float(profile.points.back().y), 0.0f);

    // Band of profile edge i -> i+1 between angles k and k+1: corners a (i, k),
    // b (i, k+1), c (i+1, k+1), d (i+1, k); (b - a) x (c - a) points outward.
    const RingIndex at{n, ns};
    mesh.triangles.reserve(2 * (n - 2) * ns);
    for (size_t i = 0; i + 1 < n; ++i) {
        for (uint32_t k = 0; k < ns; ++k) {
            const uint32_t a = at(i, k), b = at(i, k + 1), c = at(i + 1, k + 1), d = at(i + 1, k);
            if (i == 0) {
                mesh.triangles.emplace_back(a, c, d);
            } else if (i + 2 == n) {
                mesh.triangles.emplace_back(a, b, c);
            } else {
                mesh.triangles.emplace_back(a, b, c);
                mesh.triangles.emplace_back(a, c, d);
            }
        }
    }
    return mesh;
}

}  // namespace caustica::meshgen
