// The ray engine: Embree 3 over the scene's shapes. The only file pair that
// includes Embree; the rest of caustica sees PreliminaryHit.
//
// Quads and triangle meshes are Embree's native (watertight, robust-mode)
// primitives; spheres, disks and cylinders are user geometry intersected in
// double precision by core/shapes.cpp. Embree geometry IDs equal shape
// indices. An instance (InstanceGeometry) is an Embree instance of a scene
// built once per mesh that instances share; its hits report the instance's
// shape index. A moving shape (Shape::motion) is an Embree motion-blur
// instance, with its transform's steps in decomposed (quaternion) form, of
// a scene holding the shape as placed; its hits report its shape index too.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/math.h"
#include "core/shapes.h"

namespace caustica {

// A cheap first answer from the ray engine, kept apart from the full shading
// record that Scene::intersect builds from it.
struct PreliminaryHit {
    float t;
    uint32_t shape;
    uint32_t primitive;
    Vec2 b;  // barycentrics (triangles, quads)
};

class EmbreeScene {
public:
    explicit EmbreeScene(const std::vector<Shape>& shapes);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    // `origin_shape`: the sphere or cylinder whose surface o lies on
    // (Ray::origin_shape), or kNoShape.
    //
    // A ray that the ray engine cannot take (a NaN or a component beyond
    // 1.8e18 in its origin or direction, a NaN length) is not traced: it
    // misses, and as a shadow ray it is blocked, so it adds no light. Such
    // rays are counted (dropped_rays); the first is described in a warning
    // at once, and the count in another when the scene is destroyed.
    //
    // `time`: the ray's time, normalised to the shutter (core/motion.h).
    std::optional<PreliminaryHit> intersect(const Vec3& o, const Vec3& d, float tmax,
                                            uint32_t origin_shape = kNoShape, float time = 0.0f) const;
    bool occluded(const Vec3& o, const Vec3& d, float tmax,
                  uint32_t origin_shape = kNoShape, float time = 0.0f) const;
    // A moving shape's (Shape::motion) object-to-world transform at
    // normalised time `time`, as the ray engine interpolates it for its
    // hits (an Embree motion-blur instance of the shape as placed).
    glm::mat4 motion_transform(uint32_t shape, float time) const;
    uint64_t dropped_rays() const;
    // The bytes the ray engine holds (its acceleration structures), and the
    // most it held while building them, by Embree's memory monitor.
    size_t memory_bytes() const;
    size_t peak_memory_bytes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace caustica
