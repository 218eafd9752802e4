// Checks of generated meshes written apart from apps/meshgen's own
// check_mesh, so that the generators are not judged by their own code.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <utility>

#include "apps/meshgen/tri_mesh.h"

namespace caustica::testing {

// Every undirected edge must be used by exactly two triangles, once in each
// direction (closed, consistently oriented, 2-manifold along edges); the
// failures are reported with the edge. Returns the number of edges.
inline size_t expect_two_opposite_uses_per_edge(const meshgen::TriMesh& mesh) {
    // (lo, hi) -> (uses lo -> hi, uses hi -> lo)
    std::map<std::pair<uint32_t, uint32_t>, std::pair<int, int>> uses;
    for (const glm::uvec3& t : mesh.triangles) {
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = t[k], b = t[(k + 1) % 3];
            auto& u = uses[{std::min(a, b), std::max(a, b)}];
            (a < b ? u.first : u.second) += 1;
        }
    }
    size_t bad = 0;
    for (const auto& [edge, u] : uses) {
        if (u.first == 1 && u.second == 1) continue;
        if (++bad <= 5) {
            ADD_FAILURE() << "edge " << edge.first << "-" << edge.second << " used " << u.first
                          << " times forward and " << u.second << " times backward";
        }
    }
    EXPECT_EQ(bad, 0u) << "edges not shared by exactly two opposite triangles";
    return uses.size();
}

}  // namespace caustica::testing
