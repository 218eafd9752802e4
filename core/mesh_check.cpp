#include "core/mesh_check.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <sstream>
#include <tuple>
#include <unordered_map>

namespace caustica {

namespace {

// Exact position as a hash key; -0 and +0 are the same point.
struct PositionKey {
    uint32_t bits[3];
    bool operator==(const PositionKey& o) const {
        return bits[0] == o.bits[0] && bits[1] == o.bits[1] && bits[2] == o.bits[2];
    }
};

PositionKey key_of(const Vec3& p) {
    PositionKey k{};
    for (int a = 0; a < 3; ++a) {
        const float v = p[a] == 0.0f ? 0.0f : p[a];
        std::memcpy(&k.bits[a], &v, sizeof v);
    }
    return k;
}

struct PositionHash {
    size_t operator()(const PositionKey& k) const {
        uint64_t h = 1469598103934665603ULL;
        for (uint32_t b : k.bits) h = (h ^ b) * 1099511628211ULL;
        return static_cast<size_t>(h);
    }
};

// Each vertex's welded id: the first vertex at the same position.
std::vector<uint32_t> weld(const std::vector<Vec3>& positions) {
    std::unordered_map<PositionKey, uint32_t, PositionHash> first;
    first.reserve(positions.size());
    std::vector<uint32_t> id(positions.size());
    for (size_t i = 0; i < positions.size(); ++i) {
        id[i] = first.emplace(key_of(positions[i]), static_cast<uint32_t>(i)).first->second;
    }
    return id;
}

// One directed edge of a triangle, keyed by its undirected vertex pair.
struct EdgeUse {
    uint32_t lo, hi;
    bool forward;  // traversed lo -> hi
    bool operator<(const EdgeUse& o) const {
        return std::tie(lo, hi, forward) < std::tie(o.lo, o.hi, o.forward);
    }
};

}  // namespace

MeshTopology analyse_mesh_topology(const std::vector<Vec3>& positions,
                                   const std::vector<uint32_t>& indices) {
    MeshTopology t;
    const std::vector<uint32_t> id = weld(positions);
    // Volumes about the bounding box's centre: no cancellation far from the origin.
    DVec3 lo(0.0), hi(0.0);
    for (size_t i = 0; i < positions.size(); ++i) {
        lo = i == 0 ? DVec3(positions[i]) : glm::min(lo, DVec3(positions[i]));
        hi = i == 0 ? DVec3(positions[i]) : glm::max(hi, DVec3(positions[i]));
    }
    const DVec3 centre = 0.5 * (lo + hi);

    // Triangles on welded vertices, duplicates (same three vertices in any
    // order or winding) dropped.
    std::vector<std::array<uint32_t, 3>> triangles;
    std::vector<std::array<uint32_t, 4>> sorted;  // sorted corners, then the triangle's index
    for (size_t i = 0; i + 2 < indices.size(); i += 3) {
        const std::array<uint32_t, 3> tri = {id[indices[i]], id[indices[i + 1]], id[indices[i + 2]]};
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;  // no area
        std::array<uint32_t, 3> s = tri;
        std::sort(s.begin(), s.end());
        sorted.push_back({s[0], s[1], s[2], static_cast<uint32_t>(triangles.size())});
        triangles.push_back(tri);
    }
    std::sort(sorted.begin(), sorted.end());
    std::vector<bool> keep(triangles.size(), true);
    for (size_t i = 1; i < sorted.size(); ++i) {
        if (std::equal(sorted[i].begin(), sorted[i].begin() + 3, sorted[i - 1].begin())) {
            keep[sorted[i][3]] = false;
            ++t.duplicate_triangles;
        }
    }

    std::vector<EdgeUse> edges;
    edges.reserve(3 * triangles.size());
    for (size_t i = 0; i < triangles.size(); ++i) {
        if (!keep[i]) continue;
        const auto& tri = triangles[i];
        ++t.triangles;
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = tri[k], b = tri[(k + 1) % 3];
            edges.push_back({std::min(a, b), std::max(a, b), a < b});
        }
        const DVec3 pa = DVec3(positions[tri[0]]) - centre, pb = DVec3(positions[tri[1]]) - centre,
                    pc = DVec3(positions[tri[2]]) - centre;
        t.signed_volume += glm::dot(pa, glm::cross(pb, pc)) / 6.0;
    }
    std::sort(edges.begin(), edges.end());
    for (size_t i = 0; i < edges.size();) {
        size_t j = i, forward = 0;
        while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) {
            forward += edges[j].forward;
            ++j;
        }
        const size_t uses = j - i;
        if (uses == 1) {
            ++t.boundary_edges;
        } else if (uses > 2) {
            ++t.nonmanifold_edges;
        } else if (forward != 1) {
            ++t.misoriented_edges;
        }
        i = j;
    }
    return t;
}

std::vector<std::string> dielectric_mesh_problems(const MeshTopology& t) {
    std::vector<std::string> out;
    const auto say = [&](auto... parts) {
        std::ostringstream s;
        (s << ... << parts);
        out.push_back(s.str());
    };
    if (t.duplicate_triangles > 0) {
        say("has ", t.duplicate_triangles,
            " duplicated triangles (a doubled surface): a ray meets the glass surface twice at "
            "one point, so whether it is inside the glass is undefined there");
    }
    if (t.boundary_edges > 0) {
        say("is not closed (", t.boundary_edges,
            " boundary edges): rays pass into or out of the glass through the holes without "
            "refracting, so refraction through it is not well defined");
    }
    if (t.nonmanifold_edges > 0) {
        say("has ", t.nonmanifold_edges,
            " edges shared by more than two triangles: inside and outside of the glass are not "
            "well defined there");
    }
    if (t.misoriented_edges > 0) {
        say("has inconsistent orientation (", t.misoriented_edges,
            " edges whose two triangles are wound the same way): some faces take the glass for "
            "the outside and refract the wrong way");
    }
    if (t.inward()) {
        say("is inside out (its normals point inward, signed volume ", t.signed_volume,
            "): glass and air are swapped, so it refracts like an air bubble in glass and "
            "absorbs outside instead of inside");
    }
    return out;
}

}  // namespace caustica
