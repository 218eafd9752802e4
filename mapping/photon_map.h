// The caustic photon map (docs/design.md, "The transport split"): the photons of a
// PhotonList in flat structure-of-arrays storage, indexed by an exact FLANN
// kd-tree over their positions, with k-nearest and fixed-radius queries whose
// only allocation, once their per-thread scratch has grown, is the 12 bytes
// FLANN allocates inside each search (measured: 1 per query), and a density
// estimate of reflected radiance (Jensen 2001, "Realistic Image Synthesis
// Using Photon Mapping", eq. 7.6):
//
//   L(x, wo) ~= sum_i f(x, wo, wi_i) Phi_i K(|x - x_i|, r),
//
// where K is a normalised 2D kernel (mapping/kernels.h) over the disc of
// radius r, r the distance to the k-th nearest accepted photon (or
// max_radius when fewer than k accepted photons lie within it). A photon is
// accepted when its normal agrees with the query's (n_i . n >= normal_cos),
// when it lies within plane_tolerance * r of the query's tangent plane, and
// when it arrived from the query's side (wi_i . n > 0), so that caustics do
// not leak through thin walls or round corners, and, when the query gives a
// depth budget, when its path had at most that many specular bounces (the
// gathering pass's caustic.depth_budget = "path": a camera vertex after d
// scattering events sees only photons of at most max_depth - d bounces).
//
// The k-th photon lies on the disc's boundary, where every kernel is zero, so
// k - 1 photons carry the estimate: for k = 1 none (the estimate is exactly
// 0, never NaN), for k = 2 one, with infinite variance (see below; the render
// warns for both, passes/caustic_caches.cpp). For photons of a Poisson process of
// density lambda on a plane that is the unbiased choice: G = lambda pi r^2
// is Gamma(k, 1) distributed, so E[(k - 1) / (pi r^2)] = lambda, and given r
// the other k - 1 points are uniform on the disc, so any normalised kernel
// keeps the expectation. The relative variance is then exactly
// (1 + s_K^2) / (k - 2) (from E[1/G^2] = 1 / ((k - 1)(k - 2))), s_K^2 the
// kernel's relative weight variance over the disc (0 uniform, 1/2 cone, 1/3
// Epanechnikov, 4/5 biweight): a relative standard error of about
// 1/sqrt(k) for the uniform kernel, 1.34/sqrt(k) for the biweight. The
// shooting pass's quasi-random photons are more evenly spread than Poisson
// ones: measured, 5 to 30 times less variance (k = 3 to 32) and an estimate
// about 0.3/k low (docs/stability.md, case 3).
//
// Parameters ([photonmap] in passes.toml):
//
// | key             | default        | meaning                                          |
// |-----------------|----------------|--------------------------------------------------|
// | k               | 64             | photons per estimate, 1..4096                    |
// | max_radius      | 0.05           | largest search radius, scene units, > 0          |
// | kernel          | "epanechnikov" | "uniform", "cone", "epanechnikov" or "biweight"  |
// | normal_cos      | 0.8            | reject photons whose normal . query normal is    |
// |                 |                | below this, in [-1, 1] (-1: no normal test)      |
// | plane_tolerance | 0.1            | reject photons farther than this times r from    |
// |                 |                | the query's tangent plane, >= 0 (large: no test) |
//
//   [photonmap]
//   k = 64
//   max_radius = 0.05
//   kernel = "epanechnikov"
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/bsdf.h"
#include "core/color.h"
#include "core/math.h"
#include "mapping/kernels.h"
#include "mapping/photons.h"

namespace caustica {

struct PhotonMapConfig {
    static constexpr int kMaxK = 4096;  // most photons per estimate

    int k = 64;
    float max_radius = 0.05f;  // scene units
    KernelType kernel = KernelType::Epanechnikov;
    float normal_cos = 0.8f;       // reject photons whose normal . query normal is below
    float plane_tolerance = 0.1f;  // reject photons farther than this * r from the tangent plane

    // Throws InputError for impossible values (the ranges of the table
    // above; passes.toml is read and checked by passes/pass_config.cpp).
    void validate() const;
};

// One query result: a photon of the map and its squared distance to the
// query point.
struct PhotonNeighbor {
    uint32_t index;
    float d2;
};

// Per-thread scratch of the queries: its buffer grows to the largest query
// seen and is then reused, so a thread's queries stop allocating (but for
// the 12 bytes FLANN 1.9.2's findNeighbors allocates itself on every call,
// see photon_map.cpp). The span a query returns points into it and is valid
// until the next query.
class PhotonQuery {
public:
    explicit PhotonQuery(int k_capacity = 256);

private:
    friend class PhotonMap;
    std::vector<PhotonNeighbor> found_;  // size() is the capacity in use
    size_t count_ = 0;                   // photons of the last estimate
};

// Which photons an estimate uses, beyond the configuration: every accepted
// photon within fixed_radius instead of the k nearest (0: the k nearest),
// and only those whose paths made at most max_bounces specular bounces.
struct PhotonSelection {
    float fixed_radius = 0.0f;
    int max_bounces = std::numeric_limits<int>::max();
};

class PhotonMap {
public:
    // Most photons per kd-tree leaf. Measured with bench_mapping
    // (BM_KnnLeafSize, 10^6 photons): k-nearest queries get faster from 8 to
    // about 48 and stay flat to 128 (the photons are Morton-ordered, so a
    // leaf is one contiguous run), while the tree's nodes shrink from 17 to
    // 1 byte per photon.
    static constexpr int kDefaultLeafSize = 64;

    // Builds the map from the list (the list may be discarded afterwards).
    // The map keeps the photons in its own order (along a Morton curve, for
    // locality), so its indices are not those of the list. Polls `interrupt`
    // between the steps of the build and throws Interrupted when it is set;
    // FLANN's tree build itself cannot be interrupted, so the flag is
    // checked right before and after it (the whole build takes about 0.3 s
    // of CPU per 10^6 photons, bench_mapping BM_Build).
    // `keep_groups` keeps each photon's light group (Photon::group,
    // passes/light_groups.h), so that estimates can be split by group.
    explicit PhotonMap(const PhotonList& list, int leaf_size = kDefaultLeafSize,
                       const std::atomic<bool>* interrupt = nullptr, bool keep_groups = false);
    ~PhotonMap();
    PhotonMap(PhotonMap&&) noexcept;
    PhotonMap& operator=(PhotonMap&&) noexcept;
    PhotonMap(const PhotonMap&) = delete;
    PhotonMap& operator=(const PhotonMap&) = delete;

    // max_bounces for a lookup without a depth budget.
    static constexpr int kAnyBounces = PhotonSelection{}.max_bounces;

    size_t size() const { return positions_.size() / 3; }
    // Every byte the map holds: its arrays and the kd-tree (see photon_map.cpp).
    size_t memory_bytes() const;
    double build_seconds() const { return build_seconds_; }

    // The stored photon i, decoded (directions to 1e-4 rad, each power
    // channel to 1/511 of the photon's largest channel).
    Vec3 position(size_t i) const {
        return {positions_[3 * i], positions_[3 * i + 1], positions_[3 * i + 2]};
    }
    Vec3 wi(size_t i) const;
    Vec3 normal(size_t i) const;
    Color power(size_t i) const;
    int bounces(size_t i) const { return bounces_[i]; }  // specular bounces of its path
    bool has_groups() const { return grouped_; }

    // Builds a coarse occupancy table (cells of `cell_size`, hashed into a
    // bit set) so that queries far from every photon return at once, without
    // a tree search. Call before querying, with a cell size of at least the
    // search radius (2 * max_radius is a good choice). Queries with a radius
    // above the cell size do not use it.
    void build_occupancy(float cell_size);
    // False only when no photon can lie within r of p (no false negatives).
    bool may_have_photons_near(const Vec3& p, float r) const;

    // The min(k, all) photons nearest to p with squared distance below
    // max_radius^2, nearest first. Exact.
    std::span<const PhotonNeighbor> knn(const Vec3& p, int k, float max_radius,
                                        PhotonQuery& scratch) const;
    // Every photon with squared distance to p below r^2, nearest first.
    std::span<const PhotonNeighbor> within_radius(const Vec3& p, float r,
                                                  PhotonQuery& scratch) const;

    // Reflected radiance L(p, wo) by density estimation (Jensen 2001,
    // eq. 7.6), with f = bsdf_f in radiance mode in the local shading frame.
    // The query's side is that of wo: n_geometric is flipped toward it.
    // `radius_used` receives r. `select` narrows the photons: a fixed
    // radius instead of the k nearest (progressive photon mapping,
    // passes/render_job.h), and a most number of specular bounces
    // (caustic.depth_budget = "path"; the k nearest among those).
    // `by_group`, when the map keeps groups (has_groups) and it is not
    // empty, is set to each light group's share of the estimate (one entry
    // per group): the same photons, kernel and radius, so the shares sum to
    // the estimate.
    Color estimate_radiance(const Vec3& p, const Vec3& n_geometric, const Frame& shading,
                            const Vec3& wo_local, const Material& m, const PhotonMapConfig& c,
                            PhotonQuery& scratch, float* radius_used = nullptr,
                            const PhotonSelection& select = {},
                            std::span<Color> by_group = {}) const;
    // Irradiance E(p) = sum_i Phi_i K(d_i, r) on the side n points to, with
    // the same photon selection as estimate_radiance (diagnostics, tests).
    Color estimate_irradiance(const Vec3& p, const Vec3& n, const PhotonMapConfig& c,
                              PhotonQuery& scratch, float* radius_used = nullptr,
                              const PhotonSelection& select = {}) const;
    // Accepted photons in the last estimate made with this scratch.
    static size_t last_count(const PhotonQuery& scratch) { return scratch.count_; }

private:
    struct Index;  // the FLANN kd-tree, only in photon_map.cpp
    // Collects the accepted photons for an estimate at p on the side of the
    // unit normal n into scratch; returns r.
    float gather(const Vec3& p, const Vec3& n, const PhotonMapConfig& c,
                 const PhotonSelection& select,
                 PhotonQuery& scratch) const;
    float gather_within(const Vec3& p, const Vec3& n, const PhotonMapConfig& c,
                        const PhotonSelection& select, PhotonQuery& scratch) const;

    std::vector<float> positions_;  // x, y, z per photon, scene units
    std::vector<uint32_t> wi_;      // the list's octahedral code (2 x 12 bits), toward the photon's origin
    std::vector<uint32_t> normal_;  // the list's octahedral code (2 x 10 bits), on the arrival side
    std::vector<uint32_t> power_;   // Phi in W: 3 x 9-bit mantissas, 5-bit shared exponent
    std::vector<uint16_t> bounces_; // specular bounces of the photon's path (<= 1024)
    std::vector<uint16_t> group_;   // light group of the photon's light; empty: not kept
    bool grouped_ = false;          // built with groups
    float power_unit_[32] = {};     // W per mantissa step for each exponent
    std::unique_ptr<Index> index_;
    double build_seconds_ = 0.0;
    std::vector<uint64_t> occupancy_;  // one bit per hashed cell; empty: not built
    float occupancy_cell_ = 0.0f;
};

}  // namespace caustica
