#include "core/embree_scene.h"

#include <embree3/rtcore.h>

#include <atomic>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "core/log.h"
#include "core/motion.h"
#include "core/shapes.h"

namespace caustica {

namespace {

// Embree may report errors from any thread (also while rendering): each is
// logged at once, and the first is kept for the build check.
struct ErrorSink {
    std::mutex mutex;
    std::string first;
};

void embree_error(void* user, RTCError code, const char* message) {
    auto* sink = static_cast<ErrorSink*>(user);
    const std::string text =
        "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (message ? message : "");
    log_warning(text);
    std::lock_guard lock(sink->mutex);
    if (sink->first.empty()) sink->first = text;
}

// The bytes the device holds, and the most it held (its memory monitor:
// allocations count positive, frees negative).
struct MemoryCount {
    std::atomic<int64_t> bytes{0}, peak{0};
};

bool count_memory(void* user, ssize_t bytes, bool /*post*/) {
    auto* m = static_cast<MemoryCount*>(user);
    const int64_t now = m->bytes.fetch_add(bytes, std::memory_order_relaxed) + bytes;
    int64_t peak = m->peak.load(std::memory_order_relaxed);
    while (now > peak && !m->peak.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
    }
    return true;
}

struct DeviceHandle {
    RTCDevice device = nullptr;
    ErrorSink errors;
    MemoryCount memory;
    DeviceHandle() {
        device = rtcNewDevice("verbose=0");
        if (!device) throw std::runtime_error("cannot create the Embree device");
        rtcSetDeviceErrorFunction(device, embree_error, &errors);
        rtcSetDeviceMemoryMonitorFunction(device, count_memory, &memory);
    }
    ~DeviceHandle() { rtcReleaseDevice(device); }
    std::string first_error() {
        std::lock_guard lock(errors.mutex);
        return errors.first;
    }
};

template <typename G>
void user_bounds(const RTCBoundsFunctionArguments* args) {
    const auto* g = static_cast<const G*>(args->geometryUserPtr);
    const Bounds3 b = primitive_bounds(ShapeGeometry(*g), 0);
    // Pad by a relative epsilon so that the double-precision hit is inside.
    const Vec3 pad = 1e-5f * (glm::abs(b.lo) + glm::abs(b.hi) + Vec3(1e-3f));
    args->bounds_o->lower_x = b.lo.x - pad.x;
    args->bounds_o->lower_y = b.lo.y - pad.y;
    args->bounds_o->lower_z = b.lo.z - pad.z;
    args->bounds_o->upper_x = b.hi.x + pad.x;
    args->bounds_o->upper_y = b.hi.y + pad.y;
    args->bounds_o->upper_z = b.hi.z + pad.z;
}

// Embree's intersection context, extended (as Embree allows) by the shape
// whose surface the ray's origin lies on (Ray::origin_shape).
struct RayContext {
    RTCIntersectContext context;
    uint32_t origin_shape;
};
static_assert(std::is_standard_layout_v<RayContext> && offsetof(RayContext, context) == 0,
              "Embree hands the callbacks a pointer to the context member");

bool from_surface(const RTCIntersectContext* context, unsigned geom_id) {
    return reinterpret_cast<const RayContext*>(context)->origin_shape == geom_id;
}

std::optional<double> user_hit(const SphereGeometry& g, const DVec3& o, const DVec3& d, double t0,
                               double t1, bool on_surface) {
    return intersect_sphere(g, o, d, t0, t1, on_surface);
}
std::optional<double> user_hit(const DiskGeometry& g, const DVec3& o, const DVec3& d, double t0,
                               double t1, bool) {
    return intersect_disk(g, o, d, t0, t1);
}
std::optional<double> user_hit(const CylinderGeometry& g, const DVec3& o, const DVec3& d,
                               double t0, double t1, bool on_surface) {
    return intersect_cylinder(g, o, d, t0, t1, on_surface);
}

template <typename G>
void user_intersect(const RTCIntersectFunctionNArguments* args) {
    if (!args->valid[0]) return;
    auto* rayhit = reinterpret_cast<RTCRayHit*>(args->rayhit);
    RTCRay& ray = rayhit->ray;
    const DVec3 o(ray.org_x, ray.org_y, ray.org_z), d(ray.dir_x, ray.dir_y, ray.dir_z);
    const auto t = user_hit(*static_cast<const G*>(args->geometryUserPtr), o, d, ray.tnear,
                            ray.tfar, from_surface(args->context, args->geomID));
    if (!t) return;
    ray.tfar = static_cast<float>(*t);
    rayhit->hit.u = rayhit->hit.v = 0.0f;
    rayhit->hit.Ng_x = rayhit->hit.Ng_y = rayhit->hit.Ng_z = 0.0f;
    rayhit->hit.primID = args->primID;
    rayhit->hit.geomID = args->geomID;
    rayhit->hit.instID[0] = args->context->instID[0];
}

template <typename G>
void user_occluded(const RTCOccludedFunctionNArguments* args) {
    if (!args->valid[0]) return;
    auto* ray = reinterpret_cast<RTCRay*>(args->ray);
    const DVec3 o(ray->org_x, ray->org_y, ray->org_z), d(ray->dir_x, ray->dir_y, ray->dir_z);
    if (user_hit(*static_cast<const G*>(args->geometryUserPtr), o, d, ray->tnear, ray->tfar,
                 from_surface(args->context, args->geomID))) {
        ray->tfar = -std::numeric_limits<float>::infinity();
    }
}

template <typename G>
RTCGeometry make_user_geometry(RTCDevice device, const G& g) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geom, 1);
    rtcSetGeometryUserData(geom, const_cast<G*>(&g));
    rtcSetGeometryBoundsFunction(geom, user_bounds<G>, nullptr);
    rtcSetGeometryIntersectFunction(geom, user_intersect<G>);
    rtcSetGeometryOccludedFunction(geom, user_occluded<G>);
    return geom;
}

RTCGeometry make_quad(RTCDevice device, const QuadGeometry& q) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_QUAD);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float), 4));
    for (int i = 0; i < 4; ++i) {
        v[3 * i] = q.v[i].x;
        v[3 * i + 1] = q.v[i].y;
        v[3 * i + 2] = q.v[i].z;
    }
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT4, 4 * sizeof(uint32_t), 1));
    for (uint32_t i = 0; i < 4; ++i) idx[i] = i;
    return geom;
}

RTCGeometry make_mesh(RTCDevice device, const MeshGeometry& m) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Vec3 is three packed floats; Embree reads them in place (it may read
    // 4 bytes past the last vertex, hence the shared buffer with padding).
    static_assert(sizeof(Vec3) == 3 * sizeof(float));
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, sizeof(Vec3),
                                                          m.positions.size()));
    std::memcpy(v, m.positions.data(), m.positions.size() * sizeof(Vec3));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                               RTC_FORMAT_UINT3, 3 * sizeof(uint32_t),
                                                               m.triangle_count()));
    std::memcpy(idx, m.indices.data(), m.indices.size() * sizeof(uint32_t));
    return geom;
}

// What Embree accepts (RayK::valid, asserted in rtcIntersect1 and
// rtcOccluded1): every origin and direction component within FLT_LARGE
// (1.844e18; NaN fails the comparison), tnear and tfar not NaN. tnear is 0
// here, and tfar may be infinite.
bool traceable(const Vec3& o, const Vec3& d, float tmax) {
    constexpr float kLarge = 1.844e18f;
    for (int i = 0; i < 3; ++i) {
        if (!(std::abs(o[i]) <= kLarge && std::abs(d[i]) <= kLarge)) return false;
    }
    return !std::isnan(tmax);
}

}  // namespace

struct EmbreeScene::Impl {
    DeviceHandle device;
    RTCScene scene = nullptr;
    // One scene per mesh that instances share, by the mesh.
    std::map<const MeshGeometry*, RTCScene> instanced;
    std::atomic<uint64_t> dropped{0};
    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        for (auto& [mesh, s] : instanced) rtcReleaseScene(s);
        for (RTCScene s : moving) rtcReleaseScene(s);
    }
    // The scene of `mesh` for its instances: built on first use.
    RTCScene instanced_scene(const MeshGeometry& mesh) {
        RTCScene& s = instanced[&mesh];
        if (s) return s;
        s = rtcNewScene(device.device);
        rtcSetSceneFlags(s, RTC_SCENE_FLAG_ROBUST);
        rtcSetSceneBuildQuality(s, RTC_BUILD_QUALITY_HIGH);
        RTCGeometry geom = make_mesh(device.device, mesh);
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(s, geom, 0);
        rtcReleaseGeometry(geom);
        rtcCommitScene(s);
        return s;
    }
    RTCGeometry make_instance(const InstanceGeometry& g) {
        RTCGeometry geom = rtcNewGeometry(device.device, RTC_GEOMETRY_TYPE_INSTANCE);
        rtcSetGeometryInstancedScene(geom, instanced_scene(*g.mesh));
        float xfm[12];  // 3x4, column major
        for (int c = 0; c < 3; ++c) {
            for (int r = 0; r < 3; ++r) xfm[3 * c + r] = g.linear[c][r];
        }
        for (int r = 0; r < 3; ++r) xfm[9 + r] = g.translation[r];
        rtcSetGeometryTransform(geom, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
        return geom;
    }
    // Moving shapes' scenes (each the shape as placed, by its shape ID).
    std::vector<RTCScene> moving;
    // A motion-blur instance of `geom` (attached to a scene of its own by
    // `id`) moved by `motion`.
    RTCGeometry make_moving(RTCGeometry geom, uint32_t id, const ShapeMotion& motion) {
        RTCScene s = rtcNewScene(device.device);
        moving.push_back(s);
        rtcSetSceneFlags(s, RTC_SCENE_FLAG_ROBUST);
        rtcSetSceneBuildQuality(s, RTC_BUILD_QUALITY_HIGH);
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(s, geom, id);
        rtcReleaseGeometry(geom);
        rtcCommitScene(s);
        RTCGeometry inst = rtcNewGeometry(device.device, RTC_GEOMETRY_TYPE_INSTANCE);
        rtcSetGeometryInstancedScene(inst, s);
        const std::vector<MotionStep> steps = motion.steps();
        rtcSetGeometryTimeStepCount(inst, static_cast<unsigned>(steps.size()));
        for (size_t i = 0; i < steps.size(); ++i) {
            // T R S, S the scale with the shift that takes the pivot to
            // the origin first (Embree's RTCQuaternionDecomposition).
            const MotionStep& m = steps[i];
            RTCQuaternionDecomposition qd;
            rtcInitQuaternionDecomposition(&qd);
            qd.scale_x = static_cast<float>(m.scale.x);
            qd.scale_y = static_cast<float>(m.scale.y);
            qd.scale_z = static_cast<float>(m.scale.z);
            qd.shift_x = static_cast<float>(-m.scale.x * motion.pivot.x);
            qd.shift_y = static_cast<float>(-m.scale.y * motion.pivot.y);
            qd.shift_z = static_cast<float>(-m.scale.z * motion.pivot.z);
            qd.quaternion_r = static_cast<float>(m.rotation.w);
            qd.quaternion_i = static_cast<float>(m.rotation.x);
            qd.quaternion_j = static_cast<float>(m.rotation.y);
            qd.quaternion_k = static_cast<float>(m.rotation.z);
            qd.translation_x = static_cast<float>(motion.pivot.x + m.translate.x);
            qd.translation_y = static_cast<float>(motion.pivot.y + m.translate.y);
            qd.translation_z = static_cast<float>(motion.pivot.z + m.translate.z);
            rtcSetGeometryTransformQuaternion(inst, static_cast<unsigned>(i), &qd);
        }
        return inst;
    }
    // Counts a ray that cannot be traced; the first is described at once.
    void drop(const Vec3& o, const Vec3& d, float tmax) {
        if (dropped.fetch_add(1, std::memory_order_relaxed) > 0) return;
        char buf[512];
        std::snprintf(buf, sizeof buf,
                      "a ray with origin (%g, %g, %g), direction (%g, %g, %g) and length %g "
                      "is not finite or beyond the ray engine's range; it and any like it are "
                      "not traced (a miss; a shadow ray counts as blocked)",
                      o.x, o.y, o.z, d.x, d.y, d.z, tmax);
        log_warning(buf);
    }
};

EmbreeScene::EmbreeScene(const std::vector<Shape>& shapes) : impl_(std::make_unique<Impl>()) {
    RTCDevice device = impl_->device.device;
    impl_->scene = rtcNewScene(device);
    rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
    for (uint32_t id = 0; id < shapes.size(); ++id) {
        const ShapeGeometry& g = shapes[id].geometry;
        RTCGeometry geom = std::visit(
            [&](const auto& s) -> RTCGeometry {
                using T = std::decay_t<decltype(s)>;
                if constexpr (std::is_same_v<T, QuadGeometry>) {
                    return make_quad(device, s);
                } else if constexpr (std::is_same_v<T, MeshGeometry>) {
                    return make_mesh(device, s);
                } else if constexpr (std::is_same_v<T, InstanceGeometry>) {
                    return impl_->make_instance(s);
                } else {
                    return make_user_geometry(device, s);
                }
            },
            g);
        if (shapes[id].motion) geom = impl_->make_moving(geom, id, *shapes[id].motion);
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(impl_->scene, geom, id);
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(impl_->scene);
    if (const std::string error = impl_->device.first_error(); !error.empty()) {
        throw std::runtime_error("building the ray engine's scene: " + error);
    }
}

EmbreeScene::~EmbreeScene() {
    if (const uint64_t n = dropped_rays(); n > 0) {
        log_warning(std::to_string(n) + (n == 1 ? " ray was" : " rays were") +
                    " not traced: not finite or beyond the ray engine's range");
    }
}

size_t EmbreeScene::memory_bytes() const {
    return static_cast<size_t>(std::max<int64_t>(0, impl_->device.memory.bytes.load()));
}

size_t EmbreeScene::peak_memory_bytes() const {
    return static_cast<size_t>(std::max<int64_t>(0, impl_->device.memory.peak.load()));
}

uint64_t EmbreeScene::dropped_rays() const {
    return impl_->dropped.load(std::memory_order_relaxed);
}

std::optional<PreliminaryHit> EmbreeScene::intersect(const Vec3& o, const Vec3& d, float tmax,
                                                     uint32_t origin_shape, float time) const {
    if (!traceable(o, d, tmax)) {
        impl_->drop(o, d, tmax);
        return std::nullopt;
    }
    RayContext context;
    rtcInitIntersectContext(&context.context);
    context.origin_shape = origin_shape;
    RTCRayHit rh;
    rh.ray.org_x = o.x;
    rh.ray.org_y = o.y;
    rh.ray.org_z = o.z;
    rh.ray.dir_x = d.x;
    rh.ray.dir_y = d.y;
    rh.ray.dir_z = d.z;
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = tmax;
    rh.ray.time = time;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &context.context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
    // A hit in an instance's mesh: the instance is the shape.
    const uint32_t shape = rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0] : rh.hit.geomID;
    return PreliminaryHit{rh.ray.tfar, shape, rh.hit.primID, Vec2(rh.hit.u, rh.hit.v)};
}

bool EmbreeScene::occluded(const Vec3& o, const Vec3& d, float tmax,
                           uint32_t origin_shape, float time) const {
    if (!traceable(o, d, tmax)) {
        impl_->drop(o, d, tmax);
        return true;
    }
    RayContext context;
    rtcInitIntersectContext(&context.context);
    context.origin_shape = origin_shape;
    RTCRay ray;
    ray.org_x = o.x;
    ray.org_y = o.y;
    ray.org_z = o.z;
    ray.dir_x = d.x;
    ray.dir_y = d.y;
    ray.dir_z = d.z;
    ray.tnear = 0.0f;
    ray.tfar = tmax;
    ray.time = time;
    ray.mask = 0xffffffffu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(impl_->scene, &context.context, &ray);
    return ray.tfar < 0.0f;
}

glm::mat4 EmbreeScene::motion_transform(uint32_t shape, float time) const {
    float xfm[16];  // 4x4, column major
    rtcGetGeometryTransform(rtcGetGeometry(impl_->scene, shape), time, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, xfm);
    glm::mat4 m;
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) m[c][r] = xfm[4 * c + r];
    }
    return m;
}

}  // namespace caustica
