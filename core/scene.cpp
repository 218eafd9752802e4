#include "core/scene.h"

#include <sstream>

#include "core/embree_scene.h"

namespace caustica {

Scene::Scene() = default;
Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

void Scene::finalize() {
    camera.prepare();
    bounds = Bounds3{};
    for (const Shape& s : shapes) bounds.extend(shape_bounds(s.geometry));
    for (const Light& l : lights) {
        if (const auto* p = std::get_if<PointLight>(&l)) bounds.extend(p->position);
        if (const auto* p = std::get_if<SpotLight>(&l)) bounds.extend(p->position);
        if (const auto* p = std::get_if<GoniometricLight>(&l)) bounds.extend(p->position);
    }
    std::vector<float> power(lights.size());
    for (size_t i = 0; i < lights.size(); ++i) {
        power[i] = light_power(lights[i], shapes).average();
    }
    light_selection = Distribution1D(power);
    rt = std::make_shared<EmbreeScene>(shapes);
}

std::optional<SurfaceInteraction> Scene::intersect(const Ray& ray, float tmax) const {
    const auto hit = rt->intersect(ray.o, ray.d, tmax, ray.origin_shape);
    if (!hit) return std::nullopt;
    SurfaceInteraction si;
    si.t = hit->t;
    si.shape = hit->shape;
    si.primitive = hit->primitive;
    si.sp = surface_point(shapes[hit->shape].geometry, hit->primitive, hit->b,
                          ray.o + hit->t * ray.d);
    return si;
}

bool Scene::occluded(const Vec3& o, const Vec3& d, float tmax, uint32_t origin_shape) const {
    return rt->occluded(o, d, tmax, origin_shape);
}

Ray Scene::spawn_ray(const SurfaceInteraction& si, const Vec3& w) const {
    if (spawns_from_surface(shapes[si.shape].geometry)) return Ray{si.sp.p, w, si.shape};
    return Ray{offset_ray_origin(si.sp.p, facing(si.sp.ng, w)), w};
}

bool Scene::has_specular_shape() const {
    for (const Shape& s : shapes) {
        if (is_specular(materials[s.material])) return true;
    }
    return false;
}

std::string Scene::summary() const {
    size_t triangles = 0;
    for (const Shape& s : shapes) {
        if (const auto* m = std::get_if<MeshGeometry>(&s.geometry)) triangles += m->triangle_count();
    }
    std::ostringstream out;
    out << name << ": " << shapes.size() << " shapes (" << triangles << " mesh triangles), "
        << materials.size() << " materials, " << lights.size() << " lights, " << camera.width
        << "x" << camera.height;
    return out.str();
}

}  // namespace caustica
