// Where the shooting pass aims its photons: the bounding spheres of the
// specular shapes and, from one emission point, the cones of directions
// toward them (passes/shooting_pass.h, target_specular).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/lights.h"
#include "core/scene.h"
#include "core/shapes.h"

namespace caustica {

// Bounding spheres of every shape whose material is specular, in shape order.
std::vector<BoundingSphere> specular_bounding_spheres(const Scene& scene);

// A binary hierarchy of bounding spheres over the targets (leaves in the
// order given), so that the cones from an emission point and the disks
// along an infinite light's direction cost about the same for thousands of
// specular shapes as for a few: the cones are those of a cut of the tree
// (TargetCones), and the disks covering a point are found by descending it
// (TargetDisks). Built top down, each node split at the median of its
// spheres' centres along their widest axis; a node's sphere holds its
// children's (with a relative slack of 1e-4, as the leaves have).
class TargetTree {
  public:
    TargetTree() = default;
    explicit TargetTree(std::vector<BoundingSphere> leaves);
    std::span<const BoundingSphere> leaves() const { return leaves_; }
    size_t size() const { return leaves_.size(); }
    bool empty() const { return leaves_.empty(); }

    struct Node {
        BoundingSphere sphere;
        uint32_t left = 0, right = 0;  // children (nodes); a leaf: left = its leaf, right = kLeaf
    };
    static constexpr uint32_t kLeaf = 0xffffffffu;
    const std::vector<Node>& nodes() const { return nodes_; }  // nodes()[0] is the root

    // A cut of the tree for cones from near `from` (TargetCones): at most
    // max_nodes nodes, whose subtrees hold every leaf once, made from the
    // root by splitting the node of the widest cone from `from` while there
    // is room. A light that emits from `from` alone (a delta position) may
    // give its `emission` cone: nodes whose cone from `from` misses it are
    // left out with their subtrees (whose cones lie inside theirs), so that
    // the cut spends no node on what the light cannot reach (all of them
    // left out: the root alone, whose cone misses too). Empty when the tree
    // has at most max_nodes leaves (the leaves themselves are then the cut).
    // In node order.
    std::vector<uint32_t> cut(const Vec3& from, size_t max_nodes, const DirectionCone& emission = {}) const;

    // The leaves whose disk along d (the projection of the sphere, with the
    // slack TargetDisks::pdf allows) holds x: the count a loop over every
    // leaf gives, exactly.
    int covering(const Vec3& x, const Vec3& d) const;

  private:
    uint32_t build(std::vector<uint32_t>& ids, size_t lo, size_t hi);
    std::vector<BoundingSphere> leaves_;
    std::vector<Node> nodes_;
};

// The directions from one emission point toward a set of bounding spheres: a
// mixture of uniform cones, one per sphere (the whole sphere of directions
// when the point is inside it), each replaced by the luminaire's emission cone
// when that is narrower and dropped when the two do not meet. Cone k is chosen
// with probability Omega_k / sum_j Omega_j (Omega: solid angle), so the
// mixture density is
//   pdf(w) = sum_k P(k) [w in cone k] / Omega_k = #{k : w in cone k} / sum_j Omega_j,
// which is also right where cones overlap. Reused across photons: build()
// allocates only when the number of spheres grows.
//
// From a tree of more than kMaxCones targets the cones are those of a cut
// of it (TargetTree::cut, made once per luminaire from its centre), each
// node's cone holding its subtree's (a node's sphere holds its children's):
// the mixture covers every target, so the estimate stays unbiased; it aims
// wider than the leaves' cones would, at a cost per photon of kMaxCones
// cones instead of one per target. With at most kMaxCones targets the cones
// are the leaves' own.
class TargetCones {
  public:
    static constexpr size_t kMaxCones = 64;

    void build(std::span<const BoundingSphere> spheres, const Vec3& p,
               const DirectionCone& emission);
    // The cones of the nodes `cut` of the tree (empty: its leaves).
    void build(const TargetTree& tree, std::span<const uint32_t> cut, const Vec3& p,
               const DirectionCone& emission);
    bool empty() const { return cones_.empty(); }
    size_t size() const { return cones_.size(); }
    // A direction from cone `uc` picks, uniform within it (u); *pdf receives
    // the mixture's solid-angle density.
    Vec3 sample(float uc, Vec2 u, float* pdf) const;
    float pdf(const Vec3& w) const;

    struct Cone {
        Vec3 axis;
        float cos_max;        // -1: the whole sphere
        float one_minus_cos;  // 1 - cos_max, exact for narrow cones
    };
    // The cone toward s from p limited by the emission cone as above; false
    // when the two do not meet.
    static bool cone_toward(const BoundingSphere& s, const Vec3& p, const DirectionCone& emission, Cone* out);

  private:
    std::vector<Cone> cones_;
    float total_solid_angle_ = 0.0f;  // sum of 2 pi (1 - cos_max)
};

// Where the parallel rays of one direction d from an infinite light
// (environment, sun) start so that they reach the spheres: a mixture of
// disks, sphere k's projection along d, chosen with probability
// r_k^2 / sum_j r_j^2 and uniform on it, so that the density per unit area
// (of the plane facing d) is
//   pdf(x) = sum_k P(k) [x in disk k] / (pi r_k^2) = #{k : x in disk k} / (pi sum_j r_j^2),
// right where disks overlap, as TargetCones' mixture is. A ray that misses
// every disk misses every sphere. The ray starts on the plane facing d
// behind the sphere `world` (which holds the scene), outside it.
class TargetDisks {
  public:
    explicit TargetDisks(std::vector<BoundingSphere> spheres);
    explicit TargetDisks(std::shared_ptr<const TargetTree> tree);  // shared with the cones
    bool empty() const { return tree_->empty(); }
    struct Origin {
        Vec3 p;
        float pdf_area = 0.0f;
    };
    Origin sample(const BoundingSphere& world, const Vec3& d, float uc, Vec2 u) const;
    // The density per unit area of sample() at the ray through x along d.
    float pdf(const Vec3& x, const Vec3& d) const;

  private:
    std::shared_ptr<const TargetTree> tree_;  // the spheres, and their hierarchy for pdf()
    Distribution1D choice_;     // by r^2
    double total_area_ = 0.0;   // pi sum r^2
};

// The start, on the plane facing d behind `world`, of the ray along d
// through x.
Vec3 behind_world(const BoundingSphere& world, const Vec3& x, const Vec3& d);

}  // namespace caustica
