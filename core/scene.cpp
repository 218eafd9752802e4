#include "core/scene.h"

#include <algorithm>
#include <sstream>
#include <tuple>
#include <unordered_set>

#include "core/embree_scene.h"
#include "core/motion.h"
#include "core/error.h"

namespace caustica {

Scene::Scene() = default;
Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

namespace {

// The colour a luminaire's radiometric values are multiples of.
Color light_color(const Light& light) {
    return std::visit(
        [](const auto& l) -> Color {
            using T = std::decay_t<decltype(l)>;
            if constexpr (std::is_same_v<T, AreaLight>) return l.L;
            else if constexpr (std::is_same_v<T, GoniometricLight>) return l.map ? l.I_per_unit * l.unit_integral() : l.I_per_unit;
            else if constexpr (std::is_same_v<T, EnvironmentLight>) return l.map ? l.L * l.map->integral : l.L;
            else if constexpr (std::is_same_v<T, DistantLight>) return l.L;
            else return l.I;
        },
        light);
}

}  // namespace

void Scene::finalize() {
    camera.prepare();
    bounds = Bounds3{};
    for (uint32_t i = 0; i < shapes.size(); ++i) bounds.extend(shape_world_bounds(i));
    for (const Light& l : lights) {
        if (const auto* p = std::get_if<PointLight>(&l)) bounds.extend(p->position);
        if (const auto* p = std::get_if<SpotLight>(&l)) bounds.extend(p->position);
        if (const auto* p = std::get_if<GoniometricLight>(&l)) bounds.extend(p->position);
    }
    // The sphere infinite lights' photons cover (lights.h).
    BoundingSphere world{Vec3(0.0f), 1.0f};
    if (!bounds.empty()) {
        world.center = bounds.center();
        world.radius = std::max(0.5f * glm::length(bounds.hi - bounds.lo), 1e-3f);
    }
    for (Light& l : lights) set_infinite_light_world(l, world);
    std::vector<float> power(lights.size());
    for (size_t i = 0; i < lights.size(); ++i) {
        power[i] = light_power(lights[i], shapes).average();
    }
    light_selection = Distribution1D(power);
    material_dispersion.resize(materials.size());
    material_spectra.clear();
    for (size_t i = 0; i < materials.size(); ++i) {
        material_spectra.push_back(make_material_spectrum(materials[i], material_dispersion[i]));
    }
    light_spectra.resize(lights.size());
    for (size_t i = 0; i < lights.size(); ++i) {
        if (light_spectra[i].empty()) light_spectra[i] = rgb_emitter_spectrum(light_color(lights[i]));
    }
    rt = std::make_shared<EmbreeScene>(shapes);
}

namespace {

// sqrt(uv area / surface area) at the hit: how many uv units a unit of
// length on the surface spans, for the texture footprint.
float uv_per_length(const Shape& shape, const SurfaceInteraction& si) {
    return std::visit(
        [&](const auto& g) -> float {
            using T = std::decay_t<decltype(g)>;
            if constexpr (std::is_same_v<T, MeshGeometry> || std::is_same_v<T, InstanceGeometry>) {
                const MeshGeometry* m;
                if constexpr (std::is_same_v<T, MeshGeometry>) m = &g;
                else m = g.mesh.get();
                const float area = triangle_area_of(shape.geometry, si.primitive);
                if (!(area > 0.0f)) return 0.0f;
                if (m->uvs.empty()) return std::sqrt(0.5f / area);
                const uint32_t* i = &m->indices[3 * size_t(si.primitive)];
                const Vec2 a = m->uvs[i[1]] - m->uvs[i[0]], b = m->uvs[i[2]] - m->uvs[i[0]];
                return std::sqrt(0.5f * std::abs(a.x * b.y - a.y * b.x) / area);
            } else {
                const float area = shape_area(shape.geometry);
                return area > 0.0f ? 1.0f / std::sqrt(area) : 0.0f;
            }
        },
        shape.geometry);
}

Color clamp_unit(const Color& c) { return {clamp01(c.r), clamp01(c.g), clamp01(c.b)}; }

}  // namespace

Material Scene::textured_material(const SurfaceInteraction& si, float width) const {
    const Shape& shape = shapes[si.shape];
    Material m = materials[shape.material];
    if (!textured(shape.material) || !textures) return m;
    const MaterialTextures& t = material_textures[shape.material];
    const float k = uv_per_length(shape, si);
    const auto value = [&](const TextureRef& r, const Color& fallback) {
        if (!r.textured()) return fallback;
        const float w = width * k * std::max(std::abs(r.uv_scale.x), std::abs(r.uv_scale.y));
        return textures->lookup(static_cast<uint32_t>(r.texture), r.uv(si.sp.uv), w) * r.scale;
    };
    if (auto* d = std::get_if<DiffuseBsdf>(&m)) {
        d->albedo = clamp_unit(value(t.a, d->albedo));
    } else if (auto* p = std::get_if<PhongBsdf>(&m)) {
        p->kd = clamp_unit(value(t.a, p->kd));
        p->ks = clamp_unit(value(t.b, p->ks));
        for (int i = 0; i < 3; ++i) {
            const float sum = p->kd[i] + p->ks[i];
            if (sum > 1.0f) {
                p->kd[i] /= sum;
                p->ks[i] /= sum;
            }
        }
        if (t.exponent.textured()) {
            p->exponent = std::clamp(value(t.exponent, Color(p->exponent)).luminance(), 0.0f, 1e6f);  // the loader's bound
        }
    }
    return m;
}

bool Scene::has_dispersion() const {
    for (const auto& d : material_dispersion) {
        if (d && d->dispersive()) return true;
    }
    return false;
}

std::optional<SurfaceInteraction> Scene::intersect(const Ray& ray, float tmax) const {
    const auto hit = rt->intersect(ray.o, ray.d, tmax, ray.origin_shape, ray.time);
    if (!hit) return std::nullopt;
    SurfaceInteraction si;
    si.t = hit->t;
    si.shape = hit->shape;
    si.primitive = hit->primitive;
    si.time = ray.time;
    const Shape& shape = shapes[hit->shape];
    // The surface coordinates are read by textures, emitters, photons and
    // lookups on receivers (non-specular shapes); a specular shape's hit
    // skips an analytic shape's trigonometry for them (surface_point). A
    // mesh's, a quad's and an instance's cost nothing: asked for without
    // looking at the material.
    const bool trig_uv = std::holds_alternative<SphereGeometry>(shape.geometry) ||
                         std::holds_alternative<DiskGeometry>(shape.geometry) ||
                         std::holds_alternative<CylinderGeometry>(shape.geometry);
    const bool with_uv =
        !trig_uv || shape.light >= 0 || !is_specular(materials[shape.material]) || textured(shape.material);
    if (!shape.motion) {
        si.sp = surface_point(shape.geometry, hit->primitive, hit->b, ray.o + hit->t * ray.d, with_uv);
        return si;
    }
    // A moving shape: its point as placed, found through the transform the
    // ray engine moved it by at the ray's time, then moved there.
    const glm::dmat4 m(rt->motion_transform(hit->shape, ray.time));
    const glm::dmat4 inv = glm::inverse(m);
    const DVec3 p_world = DVec3(ray.o) + static_cast<double>(hit->t) * DVec3(ray.d);
    const SurfacePoint local =
        surface_point(shape.geometry, hit->primitive, hit->b, Vec3(DVec3(inv * glm::dvec4(p_world, 1.0))), with_uv);
    const glm::dmat3 normal_matrix = glm::transpose(glm::dmat3(inv));
    si.sp.p = Vec3(DVec3(m * glm::dvec4(DVec3(local.p), 1.0)));
    si.sp.ng = Vec3(glm::normalize(normal_matrix * DVec3(local.ng)));
    si.sp.ns = Vec3(glm::normalize(normal_matrix * DVec3(local.ns)));
    si.sp.uv = local.uv;
    return si;
}

bool Scene::occluded(const Vec3& o, const Vec3& d, float tmax, uint32_t origin_shape, float time) const {
    return rt->occluded(o, d, tmax, origin_shape, time);
}

Ray Scene::spawn_ray(const SurfaceInteraction& si, const Vec3& w) const {
    if (spawns_from_surface(shapes[si.shape].geometry)) return Ray{si.sp.p, w, si.shape, si.time};
    return Ray{offset_ray_origin(si.sp.p, facing(si.sp.ng, w)), w, kNoShape, si.time};
}

bool Scene::has_motion() const { return camera.moves() || shapes_move(); }

bool Scene::shapes_move() const {
    for (const Shape& s : shapes) {
        if (s.motion) return true;
    }
    return false;
}

Bounds3 Scene::shape_world_bounds(uint32_t i) const {
    const Shape& s = shapes[i];
    const Bounds3 b = shape_bounds(s.geometry);
    return s.motion ? swept_bounds(b, *s.motion) : b;
}

std::vector<BoundingSphere> Scene::shape_world_spheres(uint32_t i) const {
    const Shape& s = shapes[i];
    const BoundingSphere own = bounding_sphere(s.geometry);
    if (!s.motion) return {own};
    // The shape's own sphere where its motion puts it at times close enough
    // that it moves at most a quarter of its radius from one to the next
    // (the ray engine's steps, each split so, at most 1024 in all) and at
    // the keyframes (ShapeMotion::sample_times); between two times, a
    // sphere about the midpoint of the centres holding both, widened by how
    // far a rotation between them bows the centre's path off the chord.
    const ShapeMotion& m = *s.motion;
    const auto placed = [&](double tau) {
        const MotionStep step = m.at(tau);
        const DVec3 c = DVec3(motion_matrix(step, m.pivot) * glm::dvec4(DVec3(own.center), 1.0));
        const double r = own.radius * std::max({std::abs(step.scale.x), std::abs(step.scale.y), std::abs(step.scale.z)});
        return std::tuple{step, c, r};
    };
    const int steps = m.step_count();
    const std::vector<double> times = m.sample_times([&](double t0, double t1) {
        const auto [s0, c0, r0] = placed(t0);
        const auto [s1, c1, r1] = placed(t1);
        const double r = std::max({r0, r1, 1e-30});
        return static_cast<int>(std::clamp(std::ceil(4.0 * glm::length(c1 - c0) / r), 1.0, 1024.0 / (steps - 1)));
    });
    std::vector<BoundingSphere> out;
    for (size_t k = 0; k + 1 < times.size(); ++k) {
        const auto [s0, c0, r0] = placed(times[k]);
        const auto [s1, c1, r1] = placed(times[k + 1]);
        const double half_chord = 0.5 * glm::length(c1 - c0);
        const double cos_half = std::min(1.0, std::abs(glm::dot(s0.rotation, s1.rotation)));
        const double from_pivot =
            std::max(glm::length(c0 - (m.pivot + s0.translate)), glm::length(c1 - (m.pivot + s1.translate)));
        const double r = std::max(r0, r1) + half_chord + from_pivot * (1.0 - cos_half);
        const DVec3 c = 0.5 * (c0 + c1);
        out.push_back({Vec3(c), static_cast<float>(r * (1.0 + 1e-5) + 1e-6 * glm::length(c))});
    }
    return out;
}

std::string receiver_name(const Scene& scene, uint32_t shape) {
    const std::string& name = scene.shapes[shape].name;
    return name.empty() ? "shape " + std::to_string(shape) : name;
}

size_t mesh_memory_bytes(const MeshGeometry& mesh) {
    return mesh.positions.capacity() * sizeof(Vec3) + mesh.normals.capacity() * sizeof(Vec3) +
           mesh.uvs.capacity() * sizeof(Vec2) + mesh.indices.capacity() * sizeof(uint32_t) +
           mesh.triangle_areas.capacity() * sizeof(float) + mesh.area_distribution.memory_bytes();
}

SceneMemory scene_memory(const Scene& scene) {
    SceneMemory m;
    if (scene.rt) {
        m.ray_engine_bytes = scene.rt->memory_bytes();
        m.ray_engine_peak_bytes = scene.rt->peak_memory_bytes();
    }
    std::unordered_set<const MeshGeometry*> shared;
    const auto add_mesh = [&](const MeshGeometry& mesh) {
        m.triangles += mesh.triangle_count();
        m.mesh_bytes += mesh_memory_bytes(mesh);
    };
    for (const Shape& shape : scene.shapes) {
        if (const auto* mesh = std::get_if<MeshGeometry>(&shape.geometry)) {
            add_mesh(*mesh);
            m.scene_triangles += mesh->triangle_count();
        }
        if (const auto* i = std::get_if<InstanceGeometry>(&shape.geometry)) {
            ++m.instances;
            m.scene_triangles += i->mesh->triangle_count();
            if (shared.insert(i->mesh.get()).second) add_mesh(*i->mesh);
        }
    }
    return m;
}

std::string light_name(const Scene& scene, size_t light) {
    if (light < scene.light_names.size() && !scene.light_names[light].empty()) return scene.light_names[light];
    if (const auto* a = std::get_if<AreaLight>(&scene.lights[light])) {
        if (a->shape < scene.shapes.size() && !scene.shapes[a->shape].name.empty()) {
            return scene.shapes[a->shape].name;
        }
    }
    return "light" + std::to_string(light);
}

namespace {

// Shape N of "#N" (digits only), else nullopt.
std::optional<size_t> shape_index(const std::string& name) {
    if (name.size() < 2 || name.size() > 10 || name[0] != '#') return std::nullopt;
    size_t n = 0;
    for (size_t i = 1; i < name.size(); ++i) {
        if (name[i] < '0' || name[i] > '9') return std::nullopt;
        n = 10 * n + static_cast<size_t>(name[i] - '0');
    }
    return n;
}

}  // namespace

ShapeNames::ShapeNames(const Scene& scene) : scene_(scene) {
    for (uint32_t shape = 0; shape < scene.shapes.size(); ++shape) {
        named_[receiver_name(scene, shape)].push_back(shape);
    }
}

std::vector<uint32_t> ShapeNames::shapes(const std::string& name, const std::string& file,
                                         int line, const std::string& key) const {
    const size_t n = scene_.shapes.size();
    if (const auto index = shape_index(name)) {
        if (*index >= n) {
            throw InputError(file, line, key,
                             "the scene has no shape " + name +
                                 (n == 0 ? std::string(" (it has none)")
                                         : " (it has " + std::to_string(n) + ", #0 to #" +
                                               std::to_string(n - 1) + ")"));
        }
        return {static_cast<uint32_t>(*index)};
    }
    const auto found = named_.find(name);
    if (found != named_.end()) return found->second;
    std::string names;
    for (uint32_t shape = 0; shape < n && shape < 12; ++shape) {
        names += (names.empty() ? "" : ", ") + receiver_name(scene_, shape);
    }
    if (n > 12) names += ", ...";
    throw InputError(file, line, key,
                     "no shape of the scene is named \"" + name + "\" (shapes: " + names + ")");
}

bool Scene::has_specular_shape() const {
    for (const Shape& s : shapes) {
        if (is_specular(materials[s.material])) return true;
    }
    return false;
}

std::string Scene::summary() const {
    size_t triangles = 0, instances = 0, instanced = 0;
    for (const Shape& s : shapes) {
        if (const auto* m = std::get_if<MeshGeometry>(&s.geometry)) triangles += m->triangle_count();
        if (const auto* i = std::get_if<InstanceGeometry>(&s.geometry)) {
            ++instances;
            instanced += i->mesh->triangle_count();
        }
    }
    std::ostringstream out;
    out << name << ": " << shapes.size() << " shapes (" << triangles << " mesh triangles";
    if (instances > 0) out << "; " << instances << " instances of " << instanced << " triangles";
    out << "), "
        << materials.size() << " materials, " << lights.size() << " lights, " << camera.width
        << "x" << camera.height;
    return out.str();
}

}  // namespace caustica
