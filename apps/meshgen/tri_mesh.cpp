#include "apps/meshgen/tri_mesh.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <utility>

#include "core/error.h"
#include "core/io/mesh_io.h"

namespace caustica::meshgen {

namespace {

uint64_t edge_key(uint32_t from, uint32_t to) { return (uint64_t(from) << 32) | to; }

// Directed edges of all triangles, sorted.
std::vector<uint64_t> sorted_directed_edges(const TriMesh& mesh) {
    std::vector<uint64_t> edges;
    edges.reserve(mesh.triangles.size() * 3);
    for (const glm::uvec3& t : mesh.triangles) {
        for (int k = 0; k < 3; ++k) edges.push_back(edge_key(t[k], t[(k + 1) % 3]));
    }
    std::sort(edges.begin(), edges.end());
    return edges;
}

// Counts boundary and overused directed edges; returns the number of distinct
// undirected edges.
size_t check_edges(const TriMesh& mesh, MeshCheck& check) {
    const std::vector<uint64_t> edges = sorted_directed_edges(mesh);
    size_t undirected_twice = 0;  // each undirected edge counted once per direction present
    for (size_t i = 0; i < edges.size();) {
        size_t j = i;
        while (j < edges.size() && edges[j] == edges[i]) ++j;
        check.overused_edges += j - i - 1;
        const uint32_t from = uint32_t(edges[i] >> 32), to = uint32_t(edges[i]);
        const bool has_reverse = std::binary_search(edges.begin(), edges.end(), edge_key(to, from));
        if (!has_reverse) ++check.boundary_edges;
        undirected_twice += has_reverse ? 1 : 2;
        i = j;
    }
    return undirected_twice / 2;
}

// For one vertex: the triangles around it, each as the (next, previous)
// corner pair seen from the vertex, sorted by `next`. They form one fan when
// following previous -> next visits every pair once before it returns.
bool is_single_fan(std::vector<std::pair<uint32_t, uint32_t>>& corners) {
    std::sort(corners.begin(), corners.end());
    for (size_t k = 1; k < corners.size(); ++k) {
        if (corners[k].first == corners[k - 1].first) return false;
    }
    uint32_t at = corners.front().first;
    for (size_t steps = 0; steps < corners.size(); ++steps) {
        const auto it =
            std::lower_bound(corners.begin(), corners.end(), std::pair{at, uint32_t(0)});
        if (it == corners.end() || it->first != at) return false;
        at = it->second;
        if (at == corners.front().first) return steps + 1 == corners.size();
    }
    return false;
}

void check_vertices(const TriMesh& mesh, MeshCheck& check) {
    // Corner pairs grouped by vertex (counting sort).
    std::vector<uint32_t> first(mesh.positions.size() + 1, 0);
    for (const glm::uvec3& t : mesh.triangles) {
        for (int k = 0; k < 3; ++k) ++first[t[k] + 1];
    }
    for (size_t v = 0; v < mesh.positions.size(); ++v) first[v + 1] += first[v];
    std::vector<std::pair<uint32_t, uint32_t>> corners(mesh.triangles.size() * 3);
    std::vector<uint32_t> fill(first.begin(), first.end() - 1);
    for (const glm::uvec3& t : mesh.triangles) {
        for (int k = 0; k < 3; ++k) corners[fill[t[k]]++] = {t[(k + 1) % 3], t[(k + 2) % 3]};
    }
    std::vector<std::pair<uint32_t, uint32_t>> around;
    for (size_t v = 0; v < mesh.positions.size(); ++v) {
        if (first[v] == first[v + 1]) {
            ++check.unused_vertices;
            continue;
        }
        around.assign(corners.begin() + first[v], corners.begin() + first[v + 1]);
        if (!is_single_fan(around)) ++check.pinched_vertices;
    }
}

size_t count_duplicates(const TriMesh& mesh) {
    std::vector<std::array<uint32_t, 3>> sorted;
    sorted.reserve(mesh.triangles.size());
    for (const glm::uvec3& t : mesh.triangles) {
        std::array<uint32_t, 3> v{t.x, t.y, t.z};
        std::sort(v.begin(), v.end());
        sorted.push_back(v);
    }
    std::sort(sorted.begin(), sorted.end());
    return size_t(std::distance(std::unique(sorted.begin(), sorted.end()), sorted.end()));
}

bool indices_in_range(const TriMesh& mesh) {
    for (const glm::uvec3& t : mesh.triangles) {
        for (int k = 0; k < 3; ++k) {
            if (t[k] >= mesh.positions.size()) return false;
        }
    }
    return true;
}

}  // namespace

void TriMesh::append(const TriMesh& other) {
    const uint32_t base = uint32_t(positions.size());
    positions.insert(positions.end(), other.positions.begin(), other.positions.end());
    for (const glm::uvec3& t : other.triangles) triangles.push_back(t + glm::uvec3(base));
}

bool is_degenerate(const TriMesh& mesh, const glm::uvec3& t) {
    return caustica::is_degenerate(mesh.positions, t.x, t.y, t.z);
}

MeshCheck check_mesh(const TriMesh& mesh) {
    CHECK(indices_in_range(mesh));
    MeshCheck check;
    const size_t edges = check_edges(mesh, check);
    check_vertices(mesh, check);
    for (const glm::uvec3& t : mesh.triangles) {
        if (is_degenerate(mesh, t)) ++check.degenerate_triangles;
    }
    check.duplicate_triangles = count_duplicates(mesh);
    check.euler_characteristic =
        long(mesh.positions.size()) - long(edges) + long(mesh.triangles.size());
    return check;
}

Bounds bounds(const TriMesh& mesh) {
    Bounds b{DVec3(std::numeric_limits<double>::infinity()),
             DVec3(-std::numeric_limits<double>::infinity())};
    for (const Vec3& p : mesh.positions) {
        b.lo = glm::min(b.lo, DVec3(p));
        b.hi = glm::max(b.hi, DVec3(p));
    }
    return b;
}

double signed_volume(const TriMesh& mesh) {
    if (mesh.positions.empty()) return 0.0;
    const Bounds box = bounds(mesh);
    const DVec3 centre = 0.5 * (box.lo + box.hi);
    double six_volume = 0.0;
    for (const glm::uvec3& t : mesh.triangles) {
        const DVec3 a = DVec3(mesh.positions[t.x]) - centre;
        const DVec3 b = DVec3(mesh.positions[t.y]) - centre;
        const DVec3 c = DVec3(mesh.positions[t.z]) - centre;
        six_volume += glm::dot(a, glm::cross(b, c));
    }
    return six_volume / 6.0;
}

std::string summary(const TriMesh& mesh) {
    const Bounds box = bounds(mesh);
    const MeshCheck check = check_mesh(mesh);
    const double volume = signed_volume(mesh);
    char line[512];
    std::snprintf(line, sizeof line,
                  "%zu triangles, %zu vertices, bbox [%.6g, %.6g, %.6g]..[%.6g, %.6g, %.6g] m, "
                  "volume %.6g m^3 (%.6g cm^3), watertight %s",
                  mesh.triangles.size(), mesh.positions.size(), box.lo.x, box.lo.y, box.lo.z,
                  box.hi.x, box.hi.y, box.hi.z, volume, volume * 1e6,
                  check.closed_manifold() ? "yes" : "NO");
    return line;
}

}  // namespace caustica::meshgen
