// The scene: camera, materials, shapes, luminaires and the ray engine over
// them. Built by core/io/scene_loader.cpp from scene.toml.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/bsdf.h"
#include "core/camera.h"
#include "core/lights.h"
#include "core/spectral.h"
#include "core/texture.h"
#include "core/sampling.h"
#include "core/shapes.h"

namespace caustica {

class EmbreeScene;

// What a camera or photon ray hit, with everything shading needs.
struct SurfaceInteraction {
    SurfacePoint sp;
    float t = 0.0f;
    uint32_t shape = 0;
    uint32_t primitive = 0;
    float time = 0.0f;  // the ray's (Ray::time); a moving shape's point is where it is then
};

struct Scene {
    std::string file;  // scene.toml path, for messages
    std::string name;  // output name: the scene's folder for scene.toml, else the stem
    Camera camera;
    std::vector<Material> materials;
    std::vector<std::string> material_names;
    std::vector<Shape> shapes;
    std::vector<Light> lights;
    // By light, the name scene.toml gave it (`name`); empty or missing: none
    // (light_name gives the name a light goes by).
    std::vector<std::string> light_names;
    Distribution1D light_selection;  // lights by power, for next-event estimation
    Bounds3 bounds;
    std::shared_ptr<EmbreeScene> rt;

    // Spectral rendering (core/spectral.h; the passes' configurations say
    // whether a render is spectral). The spectra are the scene's either
    // way: a dielectric's index by wavelength (by material,
    // set by the loader; none: its constant ior), every material's
    // reflectance spectra (finalize), every luminaire's emission spectrum
    // (by light: the loader's for an emitter given a spectrum or a
    // temperature; finalize upsamples the RGB colour of the others).
    std::vector<std::optional<Dispersion>> material_dispersion;
    std::vector<MaterialSpectrum> material_spectra;
    std::vector<EmitterSpectrum> light_spectra;
    // Image textures (core/texture.h): the lookups, and each material's
    // textured parameters (by material; empty when nothing is textured).
    std::shared_ptr<const TextureLookup> textures;
    std::vector<MaterialTextures> material_textures;
    bool textured(uint32_t material) const {
        return material < material_textures.size() && material_textures[material].any();
    }
    // The material of the hit with its textures looked up at the hit's uv,
    // filtered over a footprint `width` wide (scene units; 0: the finest
    // level). Reflectances are clamped to [0, 1], a Phong kd + ks scaled back
    // to at most 1 per channel.
    Material textured_material(const SurfaceInteraction& si, float width) const;
    // True when some dielectric's index varies with wavelength.
    bool has_dispersion() const;

    Scene();
    ~Scene();
    Scene(Scene&&) noexcept;
    Scene& operator=(Scene&&) noexcept;

    // Builds the light distribution, bounds and the ray engine. Call once
    // after shapes and lights are filled in.
    void finalize();

    std::optional<SurfaceInteraction> intersect(const Ray& ray, float tmax) const;
    // True when anything blocks the segment (0, tmax) along the ray, at
    // normalised shutter time `time`.
    bool occluded(const Vec3& o, const Vec3& d, float tmax,
                  uint32_t origin_shape = kNoShape, float time = 0.0f) const;
    // A ray leaving the surface point of `si` in direction w (or, for a
    // shadow ray, toward w's side): from the point itself on spheres and
    // cylinders (their intersectors skip the origin, core/shapes.h), else
    // from the point offset off the surface (offset_ray_origin). It carries
    // the time of si.
    Ray spawn_ray(const SurfaceInteraction& si, const Vec3& w) const;
    // Whether some shape moves or the camera does (motion blur,
    // core/motion.h): only then do rays carry times.
    bool has_motion() const;
    // Whether some shape moves (the photons' paths then carry times too).
    bool shapes_move() const;
    // Shape i's bounds over the whole shutter (its swept bounds when it moves).
    Bounds3 shape_world_bounds(uint32_t i) const;
    // Spheres that together hold shape i over the whole shutter: its
    // bounding sphere when it holds still, else one for each step of its
    // motion (core/motion.h) holding the shape from that step to the next.
    std::vector<BoundingSphere> shape_world_spheres(uint32_t i) const;

    const Material& material_of(const SurfaceInteraction& si) const {
        return materials[shapes[si.shape].material];
    }
    bool has_specular_shape() const;
    std::string summary() const;
};

// What the scene's geometry takes in memory: the ray engine's structures
// (Embree's memory monitor) and the meshes' own arrays (positions, normals,
// uvs, indices, areas and sampling tables), and the triangles they hold.
// A mesh that instances share counts once in `mesh_bytes` and `triangles`;
// `scene_triangles` counts the triangles as placed (each instance's own).
struct SceneMemory {
    size_t ray_engine_bytes = 0;
    size_t ray_engine_peak_bytes = 0;  // while it was built
    size_t mesh_bytes = 0;
    uint64_t triangles = 0;  // stored: the meshes' and the shared meshes' once
    uint64_t instances = 0;
    uint64_t scene_triangles = 0;  // the meshes' and every instance's
    // (ray engine + meshes) per triangle; 0 without triangles.
    double bytes_per_triangle() const {
        return triangles ? static_cast<double>(ray_engine_bytes + mesh_bytes) / static_cast<double>(triangles) : 0.0;
    }
    // (ray engine + meshes) per triangle as placed.
    double bytes_per_scene_triangle() const {
        return scene_triangles ? static_cast<double>(ray_engine_bytes + mesh_bytes) / static_cast<double>(scene_triangles) : 0.0;
    }
};
SceneMemory scene_memory(const Scene& scene);
// A mesh's arrays: positions, normals, uvs, indices, areas, sampling table.
size_t mesh_memory_bytes(const MeshGeometry& mesh);

// A shape's name in passes.toml's per-receiver tables ([illummap]
// receivers, [caustic] receivers) and in messages: its name, or "shape N".
std::string receiver_name(const Scene& scene, uint32_t shape);

// The name light `light` goes by in output.light_groups and messages: the
// one scene.toml gave it, else its emitting shape's name for an area light,
// else "lightN" (N its index in the scene's lights).
std::string light_name(const Scene& scene, size_t light);

// The shapes a per-receiver entry names: every shape of that name (as
// receiver_name gives it), or "#N" for shape N alone. One map of the
// scene's names, built once, serves every entry.
class ShapeNames {
public:
    explicit ShapeNames(const Scene& scene);
    // Throws InputError(file, line, key) for a name no shape has, or a "#N"
    // beyond the scene's shapes; `key` is the entry's dotted key
    // ("illummap.receivers.floor").
    std::vector<uint32_t> shapes(const std::string& name, const std::string& file, int line,
                                 const std::string& key) const;
    // f(shape, entry) for every shape each entry of a receivers table names
    // (entries with name, file and line), in order; `table` is the table's
    // dotted key ("caustic.receivers"), for errors.
    template <typename Entry, typename F>
    void each(const std::vector<Entry>& entries, const std::string& table, F f) const {
        for (const Entry& e : entries) {
            for (const uint32_t shape : shapes(e.name, e.file, e.line, table + "." + e.name)) f(shape, e);
        }
    }

private:
    const Scene& scene_;
    std::unordered_map<std::string, std::vector<uint32_t>> named_;
};

}  // namespace caustica
