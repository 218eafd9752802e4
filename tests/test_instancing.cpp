// Instancing (InstanceGeometry, [meshes] and shapes of type "instance"): an
// instance's surface points, normals, areas, bounds and samples are those
// of the mesh flattened where its transform puts it (mirrored and
// non-uniformly scaled too); rays hit it where they hit the flattened mesh;
// `repeat` places count instances by steps; what cannot be loaded is
// refused naming the key, a count that would not fit in memory before any
// instance is made; and an instanced scene renders as its flattened twin
// does, within the noise of either.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "apps/image_metrics.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/scene.h"
#include "passes/render_job.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;
using testing::scene_from_string;

// An octahedron of radius 1 about the origin (closed, outward,
// counter-clockwise), with vertex normals and uvs.
const char* kOctahedron = R"(
positions = [1, 0, 0,  -1, 0, 0,  0, 1, 0,  0, -1, 0,  0, 0, 1,  0, 0, -1]
indices = [0, 2, 4,  4, 2, 1,  1, 2, 5,  5, 2, 0,  4, 3, 0,  1, 3, 4,  5, 3, 1,  0, 3, 5]
normals = [1, 0, 0,  -1, 0, 0,  0, 1, 0,  0, -1, 0,  0, 0, 1,  0, 0, -1]
uvs = [0, 0,  1, 0,  0, 1,  1, 1,  0.5, 0,  0, 0.5]
)";

const char* kHeader = R"(
[camera]
position = [0, 3, 4]
look_at = [0, 0.3, 0]
fov_y = 40
resolution = [48, 36]
[materials.white]
type = "diffuse"
albedo = 0.7
[materials.glass]
type = "dielectric"
ior = 1.5
)";

// The transforms the geometry tests place the octahedron by: a similarity,
// a non-uniform scale with a rotation, and a mirror.
const char* kTransforms[] = {
    "{ scale = 0.3, rotate = [30, 0, 1, 0], translate = [0.5, 0.4, 0] }",
    "{ scale = [0.2, 0.5, 0.3], rotate = [40, 1, 1, 0], translate = [-0.5, 0.5, 0.2] }",
    "{ scale = [-0.25, 0.3, 0.35], translate = [0, 0.45, -0.5] }",
};

// The mirrored one is diffuse: a receiver of caustics, whose illumination
// maps are built on its triangles in world space.
const char* material_of(const char* transform) { return transform == kTransforms[2] ? "white" : "glass"; }

std::string instanced_scene() {
    std::string s = std::string(kHeader) + "[meshes.gem]\n" + kOctahedron;
    for (const char* t : kTransforms) {
        s += std::string("[[shapes]]\ntype = \"instance\"\nmesh = \"gem\"\nmaterial = \"") + material_of(t) +
             "\"\ntransform = " + t + "\n";
    }
    return s;
}

std::string flattened_scene() {
    std::string s = kHeader;
    for (const char* t : kTransforms) {
        s += std::string("[[shapes]]\ntype = \"mesh\"\nmaterial = \"") + material_of(t) + "\"\n" + kOctahedron +
             "transform = " + t + "\n";
    }
    return s;
}

// A face's barycentrics (u, v) on the flattened mesh: the loader flattens a
// mirrored mesh with its winding restored (vertices 1 and 2 swapped), so
// its barycentrics swap too.
Vec2 flattened_barycentrics(Vec2 b, bool mirrored) { return mirrored ? Vec2(b.y, b.x) : b; }

TEST(Instancing, GeometryIsTheFlattenedMeshs) {
    const Scene inst = scene_from_string(instanced_scene());
    const Scene flat = scene_from_string(flattened_scene());
    ASSERT_EQ(inst.shapes.size(), flat.shapes.size());
    Rng rng(5);
    for (size_t k = 0; k < inst.shapes.size(); ++k) {
        const auto& g = std::get<InstanceGeometry>(inst.shapes[k].geometry);
        const auto& m = std::get<MeshGeometry>(flat.shapes[k].geometry);
        EXPECT_EQ(g.mirrored, k == 2);
        EXPECT_NEAR(shape_area(inst.shapes[k].geometry), m.total_area, 1e-5 * m.total_area);
        const Bounds3 box = shape_bounds(inst.shapes[k].geometry);
        const BoundingSphere sphere = bounding_sphere(inst.shapes[k].geometry);
        for (const Vec3& p : m.positions) {
            for (int i = 0; i < 3; ++i) {
                EXPECT_GE(p[i], box.lo[i] - 1e-6f);
                EXPECT_LE(p[i], box.hi[i] + 1e-6f);
            }
            EXPECT_LE(glm::distance(p, sphere.center), sphere.radius * (1 + 1e-6f));
        }
        for (uint32_t f = 0; f < 8; ++f) {
            EXPECT_NEAR(triangle_area_of(inst.shapes[k].geometry, f), m.triangle_areas[f], 1e-6f);
            for (int n = 0; n < 4; ++n) {
                Vec2 b(rng.uniform(), rng.uniform());
                if (b.x + b.y > 1.0f) b = Vec2(1.0f) - b;
                const SurfacePoint a = surface_point(inst.shapes[k].geometry, f, b, Vec3(0.0f));
                const SurfacePoint c = surface_point(flat.shapes[k].geometry, f, flattened_barycentrics(b, g.mirrored), Vec3(0.0f));
                EXPECT_LT(glm::distance(a.p, c.p), 1e-6f);
                EXPECT_GT(glm::dot(a.ng, c.ng), 1.0f - 1e-5f) << "shape " << k << " face " << f;
                EXPECT_GT(glm::dot(a.ns, c.ns), 1.0f - 1e-5f);
                EXPECT_LT(glm::distance(a.uv, c.uv), 1e-6f);
                // Outward: the octahedron's centre lies behind every face.
                EXPECT_GT(glm::dot(a.ng, a.p - g.point(Vec3(0.0f))), 0.0f);
                Vec3 outward;
                ASSERT_TRUE(outward_normal(inst.shapes[k].geometry, f, a.p, &outward));
                EXPECT_GT(glm::dot(glm::normalize(outward), a.ng), 1.0f - 1e-5f);
            }
        }
        // Area samples: on the surface, outward, density per world area.
        for (int n = 0; n < 64; ++n) {
            const AreaSample s = sample_area(inst.shapes[k].geometry, rng.uniform(), Vec2(rng.uniform(), rng.uniform()));
            const SurfacePoint a = surface_point(inst.shapes[k].geometry, s.primitive, s.b, Vec3(0.0f));
            EXPECT_LT(glm::distance(a.p, s.p), 1e-6f);
            EXPECT_GT(glm::dot(a.ng, s.n), 1.0f - 1e-5f);
            const float pmf = g.mesh->triangle_areas[s.primitive] / static_cast<float>(g.mesh->total_area);
            EXPECT_NEAR(s.pdf_area, pmf / m.triangle_areas[s.primitive], 1e-4f * s.pdf_area);
        }
    }
}

TEST(Instancing, RaysHitWhereTheyHitTheFlattenedMesh) {
    const Scene inst = scene_from_string(instanced_scene());
    const Scene flat = scene_from_string(flattened_scene());
    Rng rng(9);
    int hits = 0;
    for (int n = 0; n < 4000; ++n) {
        const Vec3 o(rng.uniform() * 2 - 1, 2.0f, rng.uniform() * 2 - 1);
        const Vec3 target(rng.uniform() * 1.6f - 0.8f, 0.4f, rng.uniform() * 1.6f - 0.8f);
        const Ray ray{o, glm::normalize(target - o)};
        const auto a = inst.intersect(ray, 1e30f);
        const auto b = flat.intersect(ray, 1e30f);
        ASSERT_EQ(a.has_value(), b.has_value());
        if (!a) continue;
        ++hits;
        EXPECT_EQ(a->shape, b->shape);
        EXPECT_EQ(a->primitive, b->primitive);
        EXPECT_NEAR(a->t, b->t, 1e-5f * b->t);
        EXPECT_LT(glm::distance(a->sp.p, b->sp.p), 1e-5f);
        EXPECT_GT(glm::dot(a->sp.ng, b->sp.ng), 1.0f - 1e-4f);
        EXPECT_EQ(inst.occluded(o, ray.d, a->t * 1.001f), true);
    }
    EXPECT_GT(hits, 400);
    const SceneMemory m = scene_memory(inst);
    EXPECT_EQ(m.instances, 3u);
    EXPECT_EQ(m.triangles, 8u) << "the shared mesh once";
    EXPECT_EQ(m.scene_triangles, 24u);
}

std::string repeated(const std::string& entry) {
    return std::string(kHeader) + "[meshes.gem]\n" + kOctahedron +
           "[[shapes]]\nname = \"ring\"\ntype = \"instance\"\nmesh = \"gem\"\nmaterial = \"glass\"\n" + entry;
}

TEST(Instancing, RepeatPlacesCountInstancesBySteps) {
    // 12 around the y axis, in 3 tiers 0.1 lower and 0.9 times as wide each.
    const Scene s = scene_from_string(repeated(R"(
transform = { scale = 0.05, translate = [1, 0, 0] }
repeat = [{ count = 12, transform = { rotate = [30, 0, 1, 0] } },
          { count = 3, transform = { scale = 0.9, translate = [0, -0.1, 0] } }]
)"));
    ASSERT_EQ(s.shapes.size(), 36u);
    for (size_t k = 0; k < s.shapes.size(); ++k) {
        const auto& g = std::get<InstanceGeometry>(s.shapes[k].geometry);
        EXPECT_EQ(s.shapes[k].name, "ring");
        EXPECT_EQ(g.mesh.get(), std::get<InstanceGeometry>(s.shapes[0].geometry).mesh.get());
        const size_t i = k % 12, tier = k / 12;
        const double a = glm::radians(30.0 * double(i)), w = std::pow(0.9, double(tier));
        // Tier j: the step S(p) = 0.9 p - (0, 0.1, 0) j times after the
        // rotation: S^j(p) = 0.9^j p - (0, 1 - 0.9^j, 0).
        const Vec3 expected(float(w * std::cos(a)), float(-(1 - w)), float(-w * std::sin(a)));
        EXPECT_LT(glm::distance(g.translation, expected), 1e-5f) << "instance " << k;
        EXPECT_NEAR(shape_area(s.shapes[k].geometry), 8 * std::sqrt(3.0) / 2 * 0.0025 * w * w, 1e-6);
    }
}

std::string load_error(const std::string& text) {
    try {
        scene_from_string(text);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(Instancing, RefusesWhatCannotLoadNamingTheKey) {
    const auto expect = [](const std::string& entry, const std::string& key, const std::string& words) {
        const std::string e = load_error(repeated(entry));
        EXPECT_NE(e.find(key), std::string::npos) << e;
        EXPECT_NE(e.find(words), std::string::npos) << e;
    };
    EXPECT_EQ(load_error(repeated("")), "");
    EXPECT_NE(load_error(std::string(kHeader) + "[[shapes]]\ntype = \"instance\"\nmesh = \"none\"\nmaterial = \"glass\"\n")
                  .find("shapes[0].mesh: no mesh named \"none\" in [meshes] (the scene has none)"),
              std::string::npos);
    {
        const std::string e = load_error(repeated("").replace(repeated("").find("mesh = \"gem\""), 12, "mesh = \"gen\""));
        EXPECT_NE(e.find("shapes[0].mesh: no mesh named \"gen\" in [meshes] (it has \"gem\")"), std::string::npos) << e;
    }
    expect("emitter = { power = 1 }\n", "shapes[0].emitter", "an instance cannot emit light");
    expect("repeat = { transform = { translate = [1, 0, 0] } }\n", "shapes[0].repeat.count", "is required");
    expect("repeat = { count = 0, transform = { translate = [1, 0, 0] } }\n", "shapes[0].repeat.count", "must be in [1, ");
    expect("repeat = { count = 4 }\n", "shapes[0].repeat.transform", "is required");
    expect("repeat = { count = 4, transform = { translate = [1, 0, 0] }, every = 2 }\n", "shapes[0].repeat.every",
           "unknown key");
    expect("transform = { scale = [1, 0, 1] }\n", "shapes[0].transform.scale", "must not be zero");
    expect("transform = { translate = [nan, 0, 0] }\n", "shapes[0].transform.translate", "");
    // Steps that grow the instances past the scale bound, or out of the scene's range.
    expect("transform = { scale = 0.05 }\nrepeat = { count = 40, transform = { scale = 10 } }\n", "shapes[0].repeat",
           "scale factors must be in");
    expect("repeat = { count = 20, transform = { translate = [1e11, 0, 0] } }\n", "shapes[0].repeat",
           "(instance 10), outside +-");
    // Nesting beyond 8 levels; and a long name, which every instance copies,
    // counted in what they take.
    {
        std::string r = "repeat = [";
        for (int k = 0; k < 9; ++k) r += std::string(k ? ", " : "") + "{ count = 1, transform = { translate = [0, 0, 0] } }";
        const std::string e = load_error(repeated(r + "]\n"));
        EXPECT_NE(e.find("shapes[0].repeat: at most 8 nested repeats (found 9)"), std::string::npos) << e;
        std::string named = repeated("repeat = { count = 1000000, transform = { translate = [0, 0, 1e-6] } }\n");
        named.replace(named.find("name = \"ring\""), 13, "name = \"" + std::string(200000, 'x') + "\"");
        const std::string big = load_error(named);
        EXPECT_NE(big.find("(200640 bytes each"), std::string::npos) << big.substr(0, 300);
    }
    // Counts that could not fit, refused before any instance is made: 2^40
    // instances pass the shapes a scene can index, 10^9 of them (below that)
    // the memory they would take.
    {
        const std::string e = load_error(repeated("repeat = { count = 1099511627776, transform = { translate = [0, 0, 0.001] } }\n"));
        EXPECT_NE(e.find("shapes[0].repeat: 1099511627776 instances of mesh \"gem\" (8 triangles: 8.796e+12 instanced triangles) would take the scene beyond"),
                  std::string::npos) << e;
    }
    {
        const std::string e = load_error(repeated("repeat = [{ count = 1000, transform = { rotate = [1, 0, 1, 0] } },\n"
                                                  "          { count = 1000000, transform = { translate = [0, 0.001, 0] } }]\n"));
        EXPECT_NE(e.find("shapes[0].repeat: 1000000000 instances of mesh \"gem\" (8 triangles: 8e+09 instanced triangles) would take"),
                  std::string::npos) << e;
        EXPECT_NE(e.find("GiB"), std::string::npos) << e;
    }
    // [meshes] entries are checked as mesh shapes are.
    EXPECT_NE(load_error(std::string(kHeader) + "[meshes.gem]\nfile = \"missing.ply\"\n").find("meshes.gem.file"),
              std::string::npos);
    EXPECT_NE(load_error(std::string(kHeader) + "[meshes.gem]\n" + kOctahedron + "colour = 1\n").find("meshes.gem.colour"),
              std::string::npos);
}

double layer_mean(const LayeredImage& image, const std::string& name) {
    const ImageLayer* layer = image.find(name);
    double sum = 0.0;
    for (size_t i = 0; i < layer->rgb.size(); i += 3) {
        sum += Color(layer->rgb[i], layer->rgb[i + 1], layer->rgb[i + 2]).luminance();
    }
    return sum / static_cast<double>(layer->rgb.size() / 3);
}

// Layer `name`'s relative MSE (caustica compare's relmse).
double rel_mse(const LayeredImage& a, const LayeredImage& b, const std::string& name) {
    return compare_layers(*a.find(name), *b.find(name), CompareDomain::whole(a.width, a.height)).relmse;
}

// The octahedra over a floor under a small sphere light, instanced and
// flattened. With the same seed the renders differ only where a path's
// float rounding differs (the ray engine meets an instance in its own
// space, so a path refracted many times may take another way): their
// difference must stay well below the noise between two seeds (a quarter
// of it; measured: 1/470 with illumination maps, 1/10 with the photon map,
// whose k nearest photons change where one photon moves). Over 6 seeds each, the image means of the combined
// image and of the caustic agree within 4.5 standard errors.
TEST(Instancing, RendersAsTheFlattenedSceneWithinNoise) {
    const std::string floor_and_light = R"(
[[shapes]]
type = "quad"
material = "white"
vertices = [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]]
[[shapes]]
type = "sphere"
material = "white"
center = [0.3, 2.2, 0.2]
radius = 0.05
emitter = { power = 40 }
)";
    const Scene inst = scene_from_string(instanced_scene() + floor_and_light);
    const Scene flat = scene_from_string(flattened_scene() + floor_and_light);
    for (const std::string estimator : {"illummap", "photonmap"}) {
        const PassConfig config = PassConfig::load(
            std::nullopt, {"caustic.estimator=" + estimator, "shoot.photons=100000", "gather.spp=8"});
        RunningStats combined[2], caustic[2];
        for (uint64_t seed = 1; seed <= 6; ++seed) {
            const LayeredImage a = render_scene(inst, config, seed, RenderControl{}).film.to_image();
            const LayeredImage b = render_scene(flat, config, seed, RenderControl{}).film.to_image();
            combined[0].add(layer_mean(a, ""));
            combined[1].add(layer_mean(b, ""));
            caustic[0].add(layer_mean(a, "caustic"));
            caustic[1].add(layer_mean(b, "caustic"));
            if (seed == 1) {
                const LayeredImage c = render_scene(flat, config, 99, RenderControl{}).film.to_image();
                for (const char* layer : {"", "caustic"}) {
                    const double same = rel_mse(a, b, layer), noise = rel_mse(c, b, layer);
                    std::printf("%s %s: same seed relMSE %.3g, another seed %.3g\n", estimator.c_str(), layer, same, noise);
                    EXPECT_GT(noise, 0.0);
                    EXPECT_LT(same, noise / 4) << estimator << " layer \"" << layer << "\"";
                }
            }
        }
        for (RunningStats* p : {combined, caustic}) {
            const double se = std::hypot(p[0].standard_error(), p[1].standard_error());
            std::printf("%s %s: instanced %.6g, flattened %.6g, %.2f standard errors\n", estimator.c_str(),
                        p == combined ? "combined" : "caustic", p[0].mean, p[1].mean, (p[0].mean - p[1].mean) / se);
            EXPECT_GT(p[1].mean, 0.0);
            EXPECT_LE(std::abs(p[0].mean - p[1].mean), 4.5 * se + 1e-12);
        }
    }
}

}  // namespace
}  // namespace caustica
