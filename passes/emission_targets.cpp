#include "passes/emission_targets.h"

#include <algorithm>

#include "core/error.h"

namespace caustica {

namespace {

// sin of the cone angle from its cosine.
float sin_from_cos(float c) { return safe_sqrt(1.0f - c * c); }

}  // namespace

std::vector<BoundingSphere> specular_bounding_spheres(const Scene& scene) {
    std::vector<BoundingSphere> spheres;
    for (uint32_t i = 0; i < scene.shapes.size(); ++i) {
        if (!is_specular(scene.materials[scene.shapes[i].material])) continue;
        // A moving caster: spheres that hold it over the whole shutter.
        for (BoundingSphere b : scene.shape_world_spheres(i)) {
            // A little slack, so that float round-off in the cone test never
            // excludes a ray that grazes the shape.
            b.radius = b.radius * 1.0001f + 1e-6f * max_component(glm::abs(b.center));
            spheres.push_back(b);
        }
    }
    return spheres;
}

bool TargetCones::cone_toward(const BoundingSphere& s, const Vec3& p, const DirectionCone& emission, Cone* out) {
    const Vec3 to_center = s.center - p;
    const float d2 = glm::dot(to_center, to_center);
    const float r2 = s.radius * s.radius;
    Cone cone{Vec3(0.0f, 0.0f, 1.0f), -1.0f, 2.0f};  // p inside: every direction
    if (d2 > r2) {
        const float sin2_max = r2 / d2;
        const float cos_max = safe_sqrt(1.0f - sin2_max);
        cone = Cone{to_center / std::sqrt(d2), cos_max, subtended_cone_one_minus_cos(sin2_max)};
    }
    if (emission.cos_max > -1.0f) {
        if (cone.cos_max > -1.0f) {
            // The cones are disjoint when the angle between their axes
            // exceeds the sum a + b of their half-angles, which needs
            // a + b < pi, i.e. cos a + cos b > 0:
            //   cos(axes) < cos(a + b) = cos a cos b - sin a sin b.
            const float cos_sum =
                cone.cos_max * emission.cos_max - sin_from_cos(cone.cos_max) * sin_from_cos(emission.cos_max);
            if (cone.cos_max + emission.cos_max > 0.0f && glm::dot(cone.axis, emission.axis) < cos_sum - 1e-6f) {
                return false;
            }
        }
        const float emission_omc = 1.0f - emission.cos_max;
        if (emission_omc < cone.one_minus_cos) cone = Cone{emission.axis, emission.cos_max, emission_omc};
    }
    *out = cone;
    return true;
}

void TargetCones::build(std::span<const BoundingSphere> spheres, const Vec3& p,
                        const DirectionCone& emission) {
    cones_.clear();
    total_solid_angle_ = 0.0f;
    for (const BoundingSphere& s : spheres) {
        Cone cone;
        if (!cone_toward(s, p, emission, &cone)) continue;
        cones_.push_back(cone);
        total_solid_angle_ += cone_solid_angle(cone.one_minus_cos);
    }
    if (!(total_solid_angle_ > 0.0f)) cones_.clear();
}

void TargetCones::build(const TargetTree& tree, std::span<const uint32_t> cut, const Vec3& p,
                        const DirectionCone& emission) {
    if (cut.empty()) return build(tree.leaves(), p, emission);
    cones_.clear();
    total_solid_angle_ = 0.0f;
    for (const uint32_t n : cut) {
        Cone cone;
        if (!cone_toward(tree.nodes()[n].sphere, p, emission, &cone)) continue;
        cones_.push_back(cone);
        total_solid_angle_ += cone_solid_angle(cone.one_minus_cos);
    }
    if (!(total_solid_angle_ > 0.0f)) cones_.clear();
}

Vec3 TargetCones::sample(float uc, Vec2 u, float* pdf) const {
    DCHECK(!cones_.empty());
    // Cone k with probability Omega_k / sum Omega.
    float target = uc * total_solid_angle_;
    size_t k = 0;
    for (; k + 1 < cones_.size(); ++k) {
        const float omega = cone_solid_angle(cones_[k].one_minus_cos);
        if (target < omega) break;
        target -= omega;
    }
    const Cone& chosen = cones_[k];
    const Vec3 w = Frame(chosen.axis).to_world(sample_cone(u, chosen.one_minus_cos));
    // The chosen cone always counts, whatever round-off says about w.
    int inside = 1;
    for (size_t j = 0; j < cones_.size(); ++j) {
        if (j != k && glm::dot(w, cones_[j].axis) >= cones_[j].cos_max) ++inside;
    }
    *pdf = static_cast<float>(inside) / total_solid_angle_;
    return w;
}

float TargetCones::pdf(const Vec3& w) const {
    if (cones_.empty()) return 0.0f;
    int inside = 0;
    for (const Cone& c : cones_) inside += glm::dot(w, c.axis) >= c.cos_max;
    return static_cast<float>(inside) / total_solid_angle_;
}

TargetDisks::TargetDisks(std::vector<BoundingSphere> spheres)
    : TargetDisks(std::make_shared<const TargetTree>(std::move(spheres))) {}

TargetDisks::TargetDisks(std::shared_ptr<const TargetTree> tree) : tree_(std::move(tree)) {
    const auto leaves = tree_->leaves();
    std::vector<float> r2(leaves.size());
    for (size_t k = 0; k < leaves.size(); ++k) {
        r2[k] = leaves[k].radius * leaves[k].radius;
        total_area_ += double(kPi) * r2[k];
    }
    choice_ = Distribution1D(r2);
}

Vec3 behind_world(const BoundingSphere& world, const Vec3& x, const Vec3& d) {
    return x - d * (glm::dot(x - world.center, d) + world.radius * 1.001f);
}

TargetDisks::Origin TargetDisks::sample(const BoundingSphere& world, const Vec3& d, float uc, Vec2 u) const {
    Origin o;
    if (tree_->empty() || !(total_area_ > 0.0)) return o;
    float pmf = 0.0f;
    const size_t k = choice_.sample_discrete(uc, &pmf);
    const BoundingSphere& s = tree_->leaves()[k];
    const Frame f(d);
    const Vec2 q = sample_uniform_disk_concentric(u) * s.radius;
    const Vec3 x = s.center + f.s * q.x + f.t * q.y;
    o.p = behind_world(world, x, d);
    o.pdf_area = pdf(x, d);
    return o;
}

float TargetDisks::pdf(const Vec3& x, const Vec3& d) const {
    if (!(total_area_ > 0.0)) return 0.0f;
    return static_cast<float>(tree_->covering(x, d) / total_area_);
}

namespace {

// Whether x lies within the disk of s along d, with the slack the leaves
// have (the sampled point's own disk holds it up to round-off: the slack
// of specular_bounding_spheres keeps it inside).
bool disk_holds(const BoundingSphere& s, const Vec3& x, const Vec3& d) {
    const Vec3 q = x - s.center;
    const Vec3 perpendicular = q - d * glm::dot(q, d);
    return glm::dot(perpendicular, perpendicular) <= s.radius * s.radius * 1.0001f;
}

// The smallest sphere holding a and b, widened by the leaves' slack.
BoundingSphere merged(const BoundingSphere& a, const BoundingSphere& b) {
    const Vec3 ab = b.center - a.center;
    const float d = glm::length(ab);
    BoundingSphere out;
    if (d + b.radius <= a.radius) {
        out = a;
    } else if (d + a.radius <= b.radius) {
        out = b;
    } else {
        out.radius = 0.5f * (d + a.radius + b.radius);
        out.center = d > 0.0f ? a.center + ab * ((out.radius - a.radius) / d) : a.center;
    }
    out.radius = out.radius * 1.0001f + 1e-6f * max_component(glm::abs(out.center));
    return out;
}

}  // namespace

TargetTree::TargetTree(std::vector<BoundingSphere> leaves) : leaves_(std::move(leaves)) {
    if (leaves_.empty()) return;
    // The loader keeps every coordinate finite (and the median split needs
    // an order of the centres).
    for (const BoundingSphere& s : leaves_) CHECK(is_finite(s.center) && std::isfinite(s.radius));
    std::vector<uint32_t> ids(leaves_.size());
    for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<uint32_t>(i);
    nodes_.reserve(2 * leaves_.size());
    build(ids, 0, ids.size());
}

uint32_t TargetTree::build(std::vector<uint32_t>& ids, size_t lo, size_t hi) {
    const uint32_t index = static_cast<uint32_t>(nodes_.size());
    nodes_.emplace_back();
    if (hi - lo == 1) {
        nodes_[index] = Node{leaves_[ids[lo]], ids[lo], kLeaf};
        return index;
    }
    Bounds3 centres;
    for (size_t i = lo; i < hi; ++i) centres.extend(leaves_[ids[i]].center);
    const Vec3 extent = centres.hi - centres.lo;
    const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : extent.y >= extent.z ? 1 : 2;
    const size_t mid = lo + (hi - lo) / 2;
    // By centre along the axis, ties by index: the same tree on any machine.
    std::nth_element(ids.begin() + lo, ids.begin() + mid, ids.begin() + hi, [&](uint32_t a, uint32_t b) {
        const float ca = leaves_[a].center[axis], cb = leaves_[b].center[axis];
        return ca < cb || (ca == cb && a < b);
    });
    const uint32_t left = build(ids, lo, mid);
    const uint32_t right = build(ids, mid, hi);
    nodes_[index] = Node{merged(nodes_[left].sphere, nodes_[right].sphere), left, right};
    return index;
}

std::vector<uint32_t> TargetTree::cut(const Vec3& from, size_t max_nodes, const DirectionCone& emission) const {
    std::vector<uint32_t> out;
    if (leaves_.size() <= max_nodes) return out;
    // (solid angle from `from`, node), widest first; leaves at -1.
    std::vector<std::pair<float, uint32_t>> heap;
    const auto push = [&](uint32_t n) {
        const BoundingSphere& s = nodes_[n].sphere;
        TargetCones::Cone cone;
        if (!TargetCones::cone_toward(s, from, emission, &cone)) return;
        const Vec3 to_center = s.center - from;
        const float d2 = glm::dot(to_center, to_center), r2 = s.radius * s.radius;
        float omega = 4.0f * kPi;
        if (d2 > r2) omega = cone_solid_angle(subtended_cone_one_minus_cos(r2 / d2));
        heap.emplace_back(nodes_[n].right == kLeaf ? -1.0f : omega, n);
        std::push_heap(heap.begin(), heap.end());
    };
    push(0);
    while (!heap.empty() && heap.size() < max_nodes && heap.front().first >= 0.0f) {
        std::pop_heap(heap.begin(), heap.end());
        const uint32_t n = heap.back().second;
        heap.pop_back();
        push(nodes_[n].left);
        push(nodes_[n].right);
    }
    for (const auto& [omega, n] : heap) out.push_back(n);
    if (out.empty()) out.push_back(0);  // nothing reachable: the root, which misses too
    std::sort(out.begin(), out.end());
    return out;
}

int TargetTree::covering(const Vec3& x, const Vec3& d) const {
    if (nodes_.empty()) return 0;
    int count = 0;
    uint32_t stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& n = nodes_[stack[--top]];
        if (n.right == kLeaf) {
            count += disk_holds(leaves_[n.left], x, d);
            continue;
        }
        // A node's disk holds its leaves' (its sphere holds theirs, with
        // the leaves' slack and a little more).
        if (!disk_holds(BoundingSphere{n.sphere.center, n.sphere.radius * 1.0001f}, x, d)) continue;
        stack[top++] = n.left;
        stack[top++] = n.right;
    }
    return count;
}

}  // namespace caustica
