#include "passes/scene_pilot.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <vector>

#include "core/rng.h"
#include "core/scattering.h"
#include "mapping/illumination_map.h"

namespace caustica {

double ScenePilot::caustic_flux() const {
    double sum = 0.0;
    for (const LightPilot& l : lights) sum += l.caustic_flux;
    return sum;
}

double ScenePilot::light_power() const {
    double sum = 0.0;
    for (const LightPilot& l : lights) sum += l.power;
    return sum;
}

const ReceiverPilot* ScenePilot::receiver(uint32_t shape) const {
    for (const ReceiverPilot& r : receivers) {
        if (r.shape == shape) return &r;
    }
    return nullptr;
}

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kUvCells = 64;  // per direction, for the photons' coverage of an analytic shape
constexpr uint64_t kCameraStream = 0x70696c6f74ULL;  // "pilot"

// Where one shape's pilot photons fell: cells of its (u, v) square, or
// for a mesh cells within its faces.
struct Coverage {
    std::unordered_map<uint64_t, uint64_t> cells;
    uint64_t photons = 0;
    double flux = 0.0;
};

// A mesh face is cut into n x n congruent triangles (its edges in n
// parts), n such that each is about as large as a cell of an analytic
// shape: 1/kUvCells^2 of the mesh's area. A floor of two triangles is then
// covered as finely as a quad; a face smaller than that is one cell. The
// faces alone took a 64 m^2 floor of two triangles lit over 2.5 m^2 for
// lit all over, and its photon density for 25 times too low.
struct MeshCells {
    double target = 0.0;  // a cell's area (m^2)
    uint32_t cuts(double face_area) const {
        if (!(target > 0.0) || !(face_area > target)) return 1;
        return static_cast<uint32_t>(std::min(std::ceil(std::sqrt(face_area / target)), 1024.0));
    }
};

void face_vertices(const ShapeGeometry& g, uint32_t f, Vec3 out[3]) {
    if (const auto* m = std::get_if<MeshGeometry>(&g)) {
        for (int k = 0; k < 3; ++k) out[k] = m->positions[m->indices[3 * size_t{f} + k]];
    } else {
        std::get<InstanceGeometry>(g).triangle(f, out);
    }
}

// The cell of face f's n x n subdivision holding p: the lattice square
// (i, j) of its barycentric coordinates times n, and which of the square's
// two triangles.
uint64_t face_cell(const ShapeGeometry& g, uint32_t f, uint32_t n, const Vec3& p) {
    if (n <= 1) return uint64_t{f} << 32;
    Vec3 v[3];
    face_vertices(g, f, v);
    const glm::dvec3 e1 = glm::dvec3(v[1]) - glm::dvec3(v[0]), e2 = glm::dvec3(v[2]) - glm::dvec3(v[0]);
    const glm::dvec3 d = glm::dvec3(p) - glm::dvec3(v[0]);
    const double d11 = glm::dot(e1, e1), d12 = glm::dot(e1, e2), d22 = glm::dot(e2, e2);
    const double det = d11 * d22 - d12 * d12;
    double b1 = 0.0, b2 = 0.0;
    if (det > 0.0) {
        const double p1 = glm::dot(d, e1), p2 = glm::dot(d, e2);
        b1 = std::clamp((d22 * p1 - d12 * p2) / det, 0.0, 1.0);
        b2 = std::clamp((d11 * p2 - d12 * p1) / det, 0.0, 1.0 - b1);
    }
    const double s = b1 * n, t = b2 * n;
    uint32_t i = std::min(static_cast<uint32_t>(s), n - 1), j = std::min(static_cast<uint32_t>(t), n - 1);
    bool upper = (s - i) + (t - j) > 1.0;
    if (i + j > n - 1) j = n - 1 - i, upper = false;  // rounding past the far edge
    if (i + j == n - 1) upper = false;                // the far edge's squares are half in
    return (uint64_t{f} << 32) | ((uint64_t{i} * n + j) * 2 + (upper ? 1 : 0));
}

uint64_t coverage_cell(const Shape& shape, const MeshCells& mesh, const Photon& p) {  // p.uv: that of primitive 0 (mapping/photons.h)
    if (is_triangle_shape(shape.geometry)) {
        return face_cell(shape.geometry, p.primitive, mesh.cuts(triangle_area_of(shape.geometry, p.primitive)), p.position);
    }
    const auto cell = [](float u) {
        return static_cast<uint64_t>(std::clamp(static_cast<int>(u * kUvCells), 0, kUvCells - 1));
    };
    return cell(p.uv.x) * kUvCells + cell(p.uv.y);
}

double cell_area(const Shape& shape, const MeshCells& mesh, uint64_t cell) {
    if (is_triangle_shape(shape.geometry)) {
        const double a = triangle_area_of(shape.geometry, static_cast<uint32_t>(cell >> 32));
        const double n = mesh.cuts(a);
        return a / (n * n);
    }
    return shape_area(shape.geometry) / (kUvCells * kUvCells);
}

// The lit area, and the density around a typical photon (each photon
// weighs the density of its cell), per pilot path.
void finish_coverage(const Shape& shape, const MeshCells& mesh, const Coverage& c, uint64_t paths,
                     ReceiverPilot& r) {
    r.photons = c.photons;
    r.flux = c.flux;
    double lit = 0.0, weighted = 0.0, face_area = 0.0;
    std::unordered_map<uint32_t, bool> faces;
    for (const auto& [cell, n] : c.cells) {
        const double a = std::max(cell_area(shape, mesh, cell), 1e-30);
        lit += a;
        weighted += static_cast<double>(n) * (static_cast<double>(n) / a);
        if (is_triangle_shape(shape.geometry) && faces.emplace(static_cast<uint32_t>(cell >> 32), true).second) {
            face_area += triangle_area_of(shape.geometry, static_cast<uint32_t>(cell >> 32));
        }
    }
    r.lit_area = lit;
    r.lit_faces = faces.size();
    r.lit_face_area = is_triangle_shape(shape.geometry) ? face_area : lit;
    if (c.photons > 0 && paths > 0) {
        r.density_per_path = weighted / static_cast<double>(c.photons) / static_cast<double>(paths);
    }
}

// Quads, disks, and meshes whose vertices lie in one plane (within 1e-5
// of their extent; an instance's transform keeps a plane flat), such as
// the floors of imported scenes.
bool flat(const ShapeGeometry& g) {
    if (std::holds_alternative<QuadGeometry>(g) || std::holds_alternative<DiskGeometry>(g)) return true;
    const MeshGeometry* m = std::get_if<MeshGeometry>(&g);
    if (const auto* inst = std::get_if<InstanceGeometry>(&g)) m = inst->mesh.get();
    if (!m || m->triangle_count() == 0) return false;
    // The plane of the largest face.
    uint32_t big = 0;
    for (uint32_t f = 1; f < m->triangle_count(); ++f) {
        if (m->triangle_areas[f] > m->triangle_areas[big]) big = f;
    }
    const glm::dvec3 a(m->positions[m->indices[3 * size_t{big}]]), b(m->positions[m->indices[3 * size_t{big} + 1]]),
        c(m->positions[m->indices[3 * size_t{big} + 2]]);
    const glm::dvec3 cross = glm::cross(b - a, c - a);
    const double len = glm::length(cross);
    if (!(len > 0.0)) return false;
    const glm::dvec3 n = cross / len;
    Bounds3 box;
    for (const Vec3& p : m->positions) box.extend(p);
    const double tolerance = 1e-5 * glm::length(glm::dvec3(box.hi) - glm::dvec3(box.lo));
    for (const Vec3& p : m->positions) {
        if (std::abs(glm::dot(glm::dvec3(p) - a, n)) > tolerance) return false;
    }
    return true;
}

ReceiverPilot& receiver_of(std::vector<ReceiverPilot>& all, std::vector<int>& index,
                           const Scene& scene, uint32_t shape) {
    if (index[shape] < 0) {
        index[shape] = static_cast<int>(all.size());
        ReceiverPilot r;
        r.shape = shape;
        r.area = shape_area(scene.shapes[shape].geometry);
        r.curved = !flat(scene.shapes[shape].geometry);
        all.push_back(r);
    }
    return all[static_cast<size_t>(index[shape])];
}

void photon_pilot(const Scene& scene, const ShootingConfig& shoot, uint64_t seed,
                  const PilotConfig& config, ScenePilot& out, std::vector<int>& index,
                  PhotonList& photons) {
    std::vector<Coverage> coverage(scene.shapes.size());
    // A mesh's cell size once a photon lands on it (an instance's area is
    // summed face by face).
    std::vector<MeshCells> mesh_cells(scene.shapes.size());
    ShootingConfig c = shoot;
    c.photons = config.paths_per_light;
    c.max_depth = std::min(c.max_depth, config.max_depth);
    const auto start = Clock::now();
    std::vector<uint64_t> paths(scene.lights.size(), 0);
    uint64_t path_rays = 0;
    for (size_t l = 0; l < scene.lights.size(); ++l) {
        LightPilot& lp = out.lights[l];  // its power set by run_pilot
        if (!(lp.power > 0.0)) continue;
        std::vector<float> only(scene.lights.size(), 0.0f);
        only[l] = 1.0f;
        ShootStats stats;
        const PhotonList list =
            ShootingPass(scene, c, hash_values(seed, l), Distribution1D(only)).run(&stats);
        paths[l] = stats.paths_emitted;
        out.paths += stats.paths_emitted;
        path_rays += stats.rays;
        // In the first list's unit, so that equal units copy the records
        // as they are rather than round them again.
        if (photons.photons.empty()) photons.photons.scale_power(list.photons.scale() / photons.photons.scale());
        photons.photons.append(list.photons);
        photons.paths_emitted += stats.paths_emitted;
        for (const Photon& p : list.photons) {
            const double y = p.power.luminance();
            lp.caustic_flux += y;
            ++lp.photons;
            Coverage& cov = coverage[p.surface];
            if (cov.photons == 0 && is_triangle_shape(scene.shapes[p.surface].geometry)) {
                mesh_cells[p.surface].target = shape_area(scene.shapes[p.surface].geometry) / (kUvCells * kUvCells);
            }
            ++cov.cells[coverage_cell(scene.shapes[p.surface], mesh_cells[p.surface], p)];
            ++cov.photons;
            cov.flux += y;
        }
    }
    out.shoot_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    out.rays_per_path = out.paths > 0 ? static_cast<double>(path_rays) / static_cast<double>(out.paths) : 0.0;
    out.paths_per_second =
        out.shoot_seconds > 0.0 ? static_cast<double>(out.paths) / out.shoot_seconds : 0.0;
    // Stored photons per path when the lights shoot by caustic flux (the
    // plan's selection): sum_l p_l photons_l / paths_l.
    const double total = out.caustic_flux();
    for (size_t l = 0; l < scene.lights.size(); ++l) {
        if (total > 0.0 && paths[l] > 0) {
            out.photons_per_path += out.lights[l].caustic_flux / total *
                                    static_cast<double>(out.lights[l].photons) /
                                    static_cast<double>(paths[l]);
        }
    }
    // Photon densities are per path of the whole render: the photons of a
    // receiver come from the lights in proportion p_l, so per render path a
    // receiver gets sum_l p_l photons_l / paths_l of them; the pilot's
    // mix of lights (equal paths each) is close enough for a plan.
    const uint64_t mean_paths = scene.lights.empty() ? 0 : out.paths / scene.lights.size();
    for (uint32_t s = 0; s < scene.shapes.size(); ++s) {
        if (coverage[s].photons == 0) continue;
        finish_coverage(scene.shapes[s], mesh_cells[s], coverage[s], mean_paths,
                        receiver_of(out.receivers, index, scene, s));
    }
}

// A camera ray followed through specular surfaces to its first diffuse
// vertex: the shape and the side of a pixel there, or nullopt (it left).
struct CameraHit {
    uint32_t shape;
    double footprint;
};

std::optional<CameraHit> camera_path(const Scene& scene, Ray ray, double pixel_angle,
                                     int max_depth, Rng& rng) {
    double length = 0.0;
    for (int depth = 0; depth <= max_depth; ++depth) {
        const auto si = scene.intersect(ray, std::numeric_limits<float>::infinity());
        if (!si) return std::nullopt;
        length += si->t;
        const Material& m = scene.material_of(*si);
        if (!is_specular(m)) {
            const double cos = std::abs(glm::dot(si->sp.ng, ray.d));
            return CameraHit{si->shape, length * pixel_angle / std::max(cos, 0.25)};
        }
        const Frame frame(si->sp.ns);
        const auto bs = bsdf_sample(m, frame.to_local(-ray.d), rng.uniform(), rng.uniform2(),
                                    TransportMode::Radiance);
        if (!bs || !(bs->pdf > 0.0f)) return std::nullopt;
        ray = scene.spawn_ray(*si, frame.to_world(bs->wi));
    }
    return std::nullopt;
}

// The grid's pixels path traced once each, timed and their rays counted:
// the cost of a camera sample before any cache exists (lookups add to it).
double time_camera_samples(const Scene& scene, const GatherConfig& gather, uint64_t seed, int gx,
                           int gy, double& rays_per_sample) {
    const GatheringPass pass(scene, gather, CausticSetup{}, seed);
    GatherScratch scratch;
    const auto start = Clock::now();
    const Camera& cam = scene.camera;
    for (int j = 0; j < gy; ++j) {
        for (int i = 0; i < gx; ++i) {
            (void)pass.sample_pixel(i * cam.width / gx, j * cam.height / gy, 0, scratch);
        }
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    rays_per_sample = static_cast<double>(scratch.counters.rays) / static_cast<double>(gx * gy);
    return seconds / static_cast<double>(gx * gy);
}

// The camera pilot's grid: config.camera_grid along the longer side.
void camera_grid(const Camera& cam, const PilotConfig& config, int& gx, int& gy) {
    const int longer = std::max(cam.width, cam.height);
    gx = std::max(1, config.camera_grid * cam.width / longer);
    gy = std::max(1, config.camera_grid * cam.height / longer);
}

void camera_pilot(const Scene& scene, const GatherConfig& gather, uint64_t seed,
                  const PilotConfig& config, ScenePilot& out, std::vector<int>& index) {
    const Camera& cam = scene.camera;
    int gx = 1, gy = 1;
    camera_grid(cam, config, gx, gy);
    // The angle one pixel subtends at the image centre.
    const double pixel_angle = 2.0 * cam.tan_half_fov / cam.height;
    Rng rng(hash_values(seed, kCameraStream));
    std::vector<std::vector<double>> footprints(scene.shapes.size());
    for (int j = 0; j < gy; ++j) {
        for (int i = 0; i < gx; ++i) {
            const Vec2 film((i + 0.5f) * cam.width / gx, (j + 0.5f) * cam.height / gy);
            const Ray ray = cam.generate_ray(film, Vec2(0.5f));
            if (const auto hit = camera_path(scene, ray, pixel_angle, config.max_depth, rng)) {
                footprints[hit->shape].push_back(hit->footprint);
            }
        }
    }
    out.sample_seconds = time_camera_samples(scene, gather, seed, gx, gy, out.rays_per_sample);
    for (uint32_t s = 0; s < scene.shapes.size(); ++s) {
        std::vector<double>& f = footprints[s];
        if (f.empty()) continue;
        ReceiverPilot& r = receiver_of(out.receivers, index, scene, s);
        r.camera_hits = f.size();
        // The finest fifth of what is seen sets the detail it needs.
        const size_t k = f.size() / 5;
        std::nth_element(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(k), f.end());
        r.pixel_footprint = f[k];
    }
}

// Seconds of an illumination-map build of the pilot's photons over about
// `texels` texels on the receivers (their exact count in *built).
double timed_texel_build(const Scene& scene, const PhotonList& photons, double area, double texels,
                         double* built) {
    IllumMapConfig c;
    c.texels_per_unit = static_cast<float>(std::clamp(std::sqrt(texels / area), 1.0, 1e6));
    c.max_texels = static_cast<uint32_t>(4.0 * texels);
    const IlluminationMaps maps(scene, photons, c);
    *built = static_cast<double>(maps.stats().texels);
    return maps.stats().build_seconds;
}

// A large build's texel arrays are fresh zero pages, first touched as it
// fills them, at up to about 1 ns a byte (0.9 to 1.1 ns here for 64 to 732
// MiB without huge pages; ten times less when the kernel has huge pages,
// and a timed build's few MiB mostly do): 12 bytes a texel, a third of
// that for the coarse lattices, about as much for the density pyramid.
constexpr double kColdTexelSeconds = 20.0 * 1e-9;

// The cost of a build as seconds per texel plus seconds per build, from two
// builds of the pilot's photons, over PilotConfig::kTimedTexels texels and
// four times as many: the slope is what a texel costs (zeroing, density
// pyramid, tables) once a build's fixed work (threads, allocation, the
// splats) is paid, which a single small build would spread over its few
// texels (about 4 times too much on the shipped scenes), and no less than
// kColdTexelSeconds.
void time_texel_build(const Scene& scene, const PhotonList& photons, ScenePilot& pilot) {
    double area = 0.0;
    for (const ReceiverPilot& r : pilot.receivers) area += r.photons > 0 ? r.area : 0.0;
    if (!(area > 0.0) || photons.photons.empty()) return;
    double n1 = 0.0, n2 = 0.0;
    const double t1 = timed_texel_build(scene, photons, area, PilotConfig::kTimedTexels, &n1);
    const double t2 = timed_texel_build(scene, photons, area, 4.0 * PilotConfig::kTimedTexels, &n2);
    if (!(n2 > 0.0)) return;
    const double slope = n2 > 1.5 * n1 ? (t2 - t1) / (n2 - n1) : 0.0;
    // A slope below a quarter of the bound t2 / n2 is taken for timing noise.
    // A large build's texels are fresh pages, which the small timed builds,
    // their arrays in a few huge pages and in cache, hardly pay for: with
    // coarse lattices taking the wide footprints, the two builds' slope
    // predicted 0.35 s for 64 M texels that a render built in 2.1 s.
    pilot.texel_seconds = std::max({slope, 0.25 * t2 / n2, kColdTexelSeconds});
    pilot.texel_build_seconds = std::max(0.0, t2 - pilot.texel_seconds * n2);
}

}  // namespace

ScenePilot run_pilot(const Scene& scene, const ShootingConfig& shoot, const GatherConfig& gather,
                     uint64_t seed, const PilotConfig& config) {
    const auto start = Clock::now();
    ScenePilot out;
    out.has_specular = scene.has_specular_shape();
    out.lights.resize(scene.lights.size());
    std::vector<int> index(scene.shapes.size(), -1);
    for (size_t l = 0; l < scene.lights.size(); ++l) {
        out.lights[l].power = light_power(scene.lights[l], scene.shapes).luminance();
    }
    PhotonList photons;
    if (out.has_specular) photon_pilot(scene, shoot, seed, config, out, index, photons);
    camera_pilot(scene, gather, seed, config, out, index);
    if (config.time_texels) time_texel_build(scene, photons, out);
    std::sort(out.receivers.begin(), out.receivers.end(),
              [](const ReceiverPilot& a, const ReceiverPilot& b) {
                  return a.flux != b.flux ? a.flux > b.flux : a.shape < b.shape;
              });
    out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return out;
}

void scale_pilot_timings(ScenePilot& pilot, double slowdown) {
    if (!(slowdown > 1.0)) return;
    pilot.shoot_seconds *= slowdown;
    pilot.paths_per_second /= slowdown;
    pilot.sample_seconds *= slowdown;
    pilot.texel_seconds *= slowdown;
    pilot.texel_build_seconds *= slowdown;
}

double sample_pass_seconds(double sample_seconds, const Camera& camera, double threads_inverse) {
    return sample_seconds * threads_inverse * camera.width * camera.height;
}

double estimate_sample_pass_seconds(const Scene& scene, const GatherConfig& gather, uint64_t seed,
                                    int threads, const PilotConfig& config) {
    int gx = 1, gy = 1;
    camera_grid(scene.camera, config, gx, gy);
    double rays = 0.0;
    const double sample = time_camera_samples(scene, gather, seed, gx, gy, rays);
    return sample_pass_seconds(sample, scene.camera, 1.0 / std::max(1, threads));
}

}  // namespace caustica
