// Scene loading: what the format accepts, and a clear error — file, line,
// key — for everything it must reject.
#include <gtest/gtest.h>

#include <cstdio>

#include "passes/pass_config.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::TempDir;

const std::string kHeader = R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [32, 24]
[materials.white]
type = "diffuse"
albedo = 0.5
)";

// Loads `body` after the header and returns the error message ("" if none).
std::string load_error(const std::string& body, const std::string& base = ".") {
    try {
        testing::scene_from_string(kHeader + body, base);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(SceneLoader, LoadsEveryShapeType) {
    TempDir dir;
    dir.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const Scene s = testing::scene_from_string(kHeader + R"(
[materials.glass]
type = "dielectric"
ior = 1.5
absorption = [0.1, 0.2, 0.3]
[materials.gold]
type = "conductor"
metal = "gold"
[materials.ring]
type = "conductor"
reflectance = 0.9
[materials.satin]
type = "phong"
diffuse = 0.4
specular = 0.5
exponent = 30
[[shapes]]
type = "sphere"
material = "glass"
center = [0, 1, 0]
radius = 0.5
transform = { translate = [1, 0, 0], scale = 2.0 }
[[shapes]]
type = "quad"
material = "white"
vertices = [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]
[[shapes]]
type = "disk"
material = "gold"
center = [0, 0.1, 0]
normal = [0, 1, 0]
radius = 0.2
[[shapes]]
type = "cylinder"
material = "ring"
base = [0, 0, 0]
axis = [0, 1, 0]
radius = 0.5
height = 0.25
caps = "both"
[[shapes]]
type = "mesh"
material = "satin"
file = "tri.obj"
transform = { rotate = [90, 0, 1, 0], translate = [0, 2, 0] }
[[lights]]
type = "spot"
position = [0, 2, 0]
direction = [0, -1, 0]
power = 10
cone_angle = 30
falloff = 5
)",
                                               dir.path().string());
    ASSERT_EQ(s.shapes.size(), 7u);  // the capped cylinder adds two disks
    const auto& sphere = std::get<SphereGeometry>(s.shapes[0].geometry);
    EXPECT_FLOAT_EQ(sphere.radius, 1.0f);
    EXPECT_FLOAT_EQ(sphere.center.x, 1.0f);
    EXPECT_FLOAT_EQ(sphere.center.y, 2.0f);
    const auto& mesh = std::get<MeshGeometry>(s.shapes[6].geometry);
    // rotate 90 degrees about y maps x to -z.
    EXPECT_NEAR(mesh.positions[1].z, -1.0f, 1e-6f);
    EXPECT_NEAR(mesh.positions[1].y, 2.0f, 1e-6f);
    const auto ring_it = std::find(s.material_names.begin(), s.material_names.end(), "ring");
    ASSERT_NE(ring_it, s.material_names.end());
    const auto& ring = std::get<ConductorBsdf>(s.materials[ring_it - s.material_names.begin()]);
    EXPECT_FLOAT_EQ(ring.eta.r, 1.0f);
    EXPECT_NEAR(ring.k.r, 2.0f * std::sqrt(0.9f) / std::sqrt(0.1f), 1e-4f);
    EXPECT_NEAR(light_power(s.lights[0], s.shapes).r, 10.0f, 1e-4f);
    EXPECT_TRUE(s.has_specular_shape());
}

TEST(SceneLoader, RayHitsAnalyticAndMeshShapes) {
    TempDir dir;
    dir.write("tri.obj", "v -1 -1 -2\nv 1 -1 -2\nv 0 1 -2\nf 1 2 3\n");
    const Scene s = testing::scene_from_string(kHeader + R"(
[[shapes]]
type = "sphere"
material = "white"
center = [0, 0, 0]
radius = 0.5
[[shapes]]
type = "mesh"
material = "white"
file = "tri.obj"
[[shapes]]
type = "cylinder"
material = "white"
base = [3, -1, 0]
axis = [0, 1, 0]
radius = 0.5
height = 2
)",
                                               dir.path().string());
    auto hit = s.intersect(Ray{Vec3(0, 0, 2), Vec3(0, 0, -1)}, 100.0f);
    ASSERT_TRUE(hit);
    EXPECT_EQ(hit->shape, 0u);
    EXPECT_NEAR(hit->t, 1.5f, 1e-5f);
    EXPECT_NEAR(hit->sp.ng.z, 1.0f, 1e-5f);
    hit = s.intersect(Ray{Vec3(0, 0.7f, 2), Vec3(0, 0, -1)}, 100.0f);
    ASSERT_TRUE(hit);
    EXPECT_EQ(hit->shape, 1u);
    EXPECT_NEAR(hit->t, 4.0f, 1e-5f);
    // From inside the cylinder the ray hits the far wall, normal pointing out.
    hit = s.intersect(Ray{Vec3(3, 0, 0), Vec3(1, 0, 0)}, 100.0f);
    ASSERT_TRUE(hit);
    EXPECT_EQ(hit->shape, 2u);
    EXPECT_NEAR(hit->t, 0.5f, 1e-5f);
    EXPECT_NEAR(hit->sp.ng.x, 1.0f, 1e-5f);
    // A ray leaving the sphere from its surface does not hit it again.
    const Vec3 p(0, 0, 0.5f);
    EXPECT_FALSE(s.occluded(offset_ray_origin(p, Vec3(0, 0, 1)), Vec3(0, 0, 1), 10.0f));
    // ... and a ray entering it reaches the far side.
    hit = s.intersect(Ray{offset_ray_origin(p, Vec3(0, 0, -1)), Vec3(0, 0, -1)}, 100.0f);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(hit->t, 1.0f, 1e-5f);
}

// Rays leave spheres and cylinders from their surface without an offset
// (core/shapes.h): the intersector skips the origin by the direction. A ray
// reflected inside keeps its angle of incidence bounce after bounce, as
// total internal reflection needs; with the 256-ulp offset a 2 mm ball lost
// 3e-3 of sin(theta) per bounce and its trapped light escaped.
TEST(SceneLoader, InternalReflectionKeepsItsAngleOnSpheresAndCylinders) {
    const Scene s = testing::scene_from_string(kHeader + R"(
        [materials.glass]
        type = "dielectric"
        [[shapes]]
        type = "sphere"
        material = "glass"
        center = [0, 1, 0]
        radius = 0.002
        [[shapes]]
        type = "cylinder"
        material = "glass"
        base = [3, 0, 0]
        radius = 0.002
        height = 2
    )");
    struct Case {
        Vec3 o, d;
        Vec3 center;  // a point on the axis (cylinder) or the centre
        bool cylinder;
    };
    for (const Case& c : {Case{Vec3(0.0018f, 1.0f, 0.0f), glm::normalize(Vec3(0.2f, 1.0f, 0.1f)),
                               Vec3(0, 1, 0), false},
                          Case{Vec3(3.0018f, 1.0f, 0.0f), glm::normalize(Vec3(0.2f, 1e-4f, 1.0f)),
                               Vec3(3, 1, 0), true}}) {
        Ray ray{c.o, c.d};
        double sin_first = 0.0, sin_last = 0.0;
        int bounces = 0;
        for (; bounces < 1000; ++bounces) {
            const auto hit = s.intersect(ray, 1e30f);
            ASSERT_TRUE(hit) << "bounce " << bounces;
            const Vec3 n = hit->sp.ng;  // outward
            Vec3 d = ray.d;
            if (c.cylinder) d.y = 0.0f;  // the angle in the cross-section
            const double cos_i = glm::dot(glm::normalize(DVec3(d)), DVec3(n));
            sin_last = std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i));
            if (bounces == 0) sin_first = sin_last;
            const Vec3 wi = reflect(-ray.d, n);
            ray = s.spawn_ray(*hit, wi);
            EXPECT_EQ(ray.origin_shape, hit->shape);
        }
        // Float positions 1 to 3 units from the origin resolve 1e-7 to 2.4e-7:
        // 6e-5 to 1.2e-4 of the radius, the random error of each bounce's
        // normal. The old offset took 3e-3 (sphere) and 3e-2 (cylinder) of
        // sin(theta) per bounce.
        EXPECT_NEAR(sin_last, sin_first, 1e-3 * sin_first)
            << (c.cylinder ? "cylinder" : "sphere") << " after " << bounces << " bounces";
        // Leaving the surface outward meets nothing of the shape itself.
        const auto hit = s.intersect(ray, 1e30f);
        ASSERT_TRUE(hit);
        const Ray out = s.spawn_ray(*hit, hit->sp.ng);
        EXPECT_FALSE(s.occluded(out.o, out.d, 10.0f, out.origin_shape));
        EXPECT_FALSE(s.intersect(out, 1e30f));
    }
}

TEST(Camera, ThinLensFocusesOnThePlaneInFocus) {
    Camera c;
    c.position = Vec3(0, 1, 3);
    c.look_at = Vec3(0, 1, 0);
    c.fov_y = 40.0f;
    c.width = 64;
    c.height = 48;
    c.lens_radius = 0.1f;
    c.focus_distance = 2.0f;
    c.prepare();
    // Rays through one film point from different lens points meet on the
    // focus plane (z = 1, 2 units in front of the camera) and nowhere else.
    for (const Vec2 film : {Vec2(32, 24), Vec2(3.5f, 40.2f), Vec2(60, 2)}) {
        const Ray a = c.generate_ray(film, Vec2(0.1f, 0.2f));
        const Ray b = c.generate_ray(film, Vec2(0.9f, 0.7f));
        EXPECT_GT(glm::length(a.o - b.o), 0.01f);
        const Vec3 pa = a.o + ((1.0f - a.o.z) / a.d.z) * a.d;
        const Vec3 pb = b.o + ((1.0f - b.o.z) / b.d.z) * b.d;
        EXPECT_NEAR(glm::length(pa - pb), 0.0f, 1e-5f);
        const Vec3 qa = a.o + ((0.0f - a.o.z) / a.d.z) * a.d;
        const Vec3 qb = b.o + ((0.0f - b.o.z) / b.d.z) * b.d;
        EXPECT_GT(glm::length(qa - qb), 0.01f) << "out of focus elsewhere";
    }
    // A pinhole (lens_radius 0) ignores the lens sample; image +x is the right.
    c.lens_radius = 0.0f;
    const Ray r = c.generate_ray(Vec2(64, 24), Vec2(0.3f, 0.8f));
    EXPECT_EQ(r.o, c.position);
    EXPECT_GT(r.d.x, 0.0f);
}

struct BadInput {
    const char* what;
    const char* body;
    const char* expect;  // substring of the message: "line: key: ..."
};

class SceneLoaderRejects : public ::testing::TestWithParam<BadInput> {};

TEST_P(SceneLoaderRejects, WithFileLineAndKey) {
    const std::string message = load_error(GetParam().body);
    EXPECT_NE(message.find(GetParam().expect), std::string::npos)
        << GetParam().what << ": got \"" << message << "\"";
    EXPECT_NE(message.find("test.toml"), std::string::npos) << message;
}

// Line numbers count from the header's 8 lines.
INSTANTIATE_TEST_SUITE_P(
    Errors, SceneLoaderRejects,
    ::testing::Values(
        BadInput{"unknown key", "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                                "center = [0, 0, 0]\nradius = 1\nradiuss = 2\n",
                 ":14: shapes[0].radiuss: unknown key; did you mean \"radius\"?"},
        BadInput{"wrong type", "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                               "center = [0, 0, 0]\nradius = \"big\"\n",
                 ":13: shapes[0].radius: expected a number, found a string"},
        BadInput{"nan vertex", "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                               "vertices = [[0, 0, 0], [1, 0, nan], [1, 1, 0], [0, 1, 0]]\n",
                 ":12: shapes[0].vertices: coordinates must be finite"},
        BadInput{"infinite centre", "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                                    "center = [0, inf, 0]\nradius = 1\n",
                 ":12: shapes[0].center: every element must be finite"},
        BadInput{"negative albedo", "[materials.bad]\ntype = \"diffuse\"\nalbedo = [0.5, -0.1, 0.5]\n",
                 ":11: materials.bad.albedo: must not be negative"},
        BadInput{"albedo above one", "[materials.bad]\ntype = \"diffuse\"\nalbedo = 1.5\n",
                 ":11: materials.bad.albedo: must not exceed 1"},
        BadInput{"unknown material type", "[materials.bad]\ntype = \"difuse\"\n",
                 ":10: materials.bad.type: unknown value \"difuse\""},
        BadInput{"missing material", "[[shapes]]\ntype = \"sphere\"\nmaterial = \"steel\"\n"
                                     "center = [0, 0, 0]\nradius = 1\n",
                 ":11: shapes[0].material: no material named \"steel\""},
        BadInput{"zero radius", "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                                "center = [0, 0, 0]\nradius = 0\n",
                 ":13: shapes[0].radius: must be > 0"},
        BadInput{"missing mesh", "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\n"
                                 "file = \"nowhere.ply\"\n",
                 ":12: shapes[0].file: mesh file not found"},
        BadInput{"missing IES", "[[lights]]\ntype = \"ies\"\nfile = \"nowhere.ies\"\n"
                                "position = [0, 1, 0]\n",
                 ":11: lights[0].file: IES file not found"},
        BadInput{"non-planar quad", "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                                    "vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0]]\n",
                 ":12: shapes[0].vertices: the 4 vertices must lie in one plane"},
        BadInput{"two emitter quantities",
                 "[[lights]]\ntype = \"sphere\"\ncenter = [0, 1, 0]\nradius = 0.1\n"
                 "radiance = 1\npower = 2\n",
                 "lights[0].radiance: an emitter needs exactly one of radiance, power, lumens"},
        BadInput{"spot falloff too wide",
                 "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\nintensity = 1\n"
                 "cone_angle = 20\nfalloff = 15\n",
                 ":14: lights[0].falloff: must be in [0, cone_angle / 2] degrees"},
        BadInput{"non-uniform scale of a sphere",
                 "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\ncenter = [0, 0, 0]\n"
                 "radius = 1\ntransform = { scale = [1, 2, 1] }\n",
                 "shapes[0].transform: analytic shapes take only rotation"},
        BadInput{"unknown winding", "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\n"
                                    "positions = [0, 0, 0, 1, 0, 0, 0, 1, 0]\nindices = [0, 1, 2]\nwinding = \"cw\"\n",
                 ":14: shapes[0].winding: unknown value \"cw\""},
        BadInput{"TOML syntax", "[[shapes]\ntype = \"sphere\"\n", ":9: TOML syntax error"}),
    [](const auto& param) { return testing::test_name(param.param.what); });

TEST(SceneLoader, MeshWithNaNVertexNamesTheFile) {
    TempDir dir;
    dir.write("bad.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    const std::string message = load_error(
        "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\nfile = \"bad.obj\"\n",
        dir.path().string());
    EXPECT_NE(message.find("shapes[0].file"), std::string::npos) << message;
    EXPECT_NE(message.find("bad.obj"), std::string::npos) << message;
}

TEST(SceneLoader, DropsDegenerateTriangles) {
    TempDir dir;
    dir.write("mesh.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n");
    const Scene s = testing::scene_from_string(
        kHeader + "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\nfile = \"mesh.obj\"\n",
        dir.path().string());
    EXPECT_EQ(std::get<MeshGeometry>(s.shapes[0].geometry).triangle_count(), 1u);
}

// A mesh triangle faces its counter-clockwise side; `winding = "normals"`
// its vertex normals' side whatever its winding; `reverse` the other side,
// normals negated too.
TEST(SceneLoader, AMeshFacesItsWindingItsNormalsOrTheOtherSide) {
    // Two triangles in z = 0: the first wound to face +z, the second -z; normals +z.
    const std::string mesh = "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\n"
                             "positions = [0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 3, 0, 0, 2, 1, 0]\n"
                             "indices = [0, 1, 2, 3, 5, 4]\nnormals = [0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1]\n";
    const auto facing = [&](const std::string& keys) {
        const Scene s = testing::scene_from_string(kHeader + mesh + keys, ".");
        const auto& m = std::get<MeshGeometry>(s.shapes[0].geometry);
        std::vector<float> z;
        for (size_t t = 0; t < m.triangle_count(); ++t) {
            const Vec3 a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]], c = m.positions[m.indices[3 * t + 2]];
            z.push_back(glm::normalize(glm::cross(b - a, c - a)).z);
        }
        z.push_back(m.normals[0].z);
        return z;
    };
    EXPECT_EQ(facing(""), (std::vector<float>{1.0f, -1.0f, 1.0f}));
    EXPECT_EQ(facing("winding = \"counter-clockwise\"\n"), (std::vector<float>{1.0f, -1.0f, 1.0f}));
    EXPECT_EQ(facing("winding = \"normals\"\n"), (std::vector<float>{1.0f, 1.0f, 1.0f}));
    EXPECT_EQ(facing("winding = \"normals\"\nreverse = true\n"), (std::vector<float>{-1.0f, -1.0f, -1.0f}));
    EXPECT_EQ(facing("reverse = true\n"), (std::vector<float>{-1.0f, 1.0f, -1.0f}));
    // Under a mirroring transform the normals go with the surface: still its side.
    EXPECT_EQ(facing("winding = \"normals\"\ntransform = { scale = [1, 1, -1] }\n"), (std::vector<float>{-1.0f, -1.0f, -1.0f}));
}

TEST(SceneLoader, FindsTheLineOfADottedKey) {
    TempDir dir;
    const std::string scene =
        dir.write("s.toml", "name = \"x\"\n\n[camera]\nfov = 40\nresolution = [8, 8]\n");
    EXPECT_EQ(scene_key_line(scene, "camera.resolution"), 5);
    EXPECT_EQ(scene_key_line(scene, "name"), 1);
    EXPECT_EQ(scene_key_line(scene, "camera.position"), 0);
    EXPECT_EQ(scene_key_line(scene, "name.x"), 0);  // not a table
    EXPECT_EQ(scene_key_line(dir.file("missing.toml"), "camera.resolution"), 0);
}

// ------------------------------------------------------- canonical scenes
//
// The shipped scenes/ring-caustic and scenes/crystal-spot express
// ../shared/scenes/{ring-caustic,crystal-spot}.json number for number; these
// tests hold the key numbers of those files (no /work/shared needed).

std::string shipped(const std::string& name, const std::string& file) {
    return (std::filesystem::path(CAUSTICA_SOURCE_DIR) / "scenes" / name / file).string();
}

const Shape& shape_named(const Scene& s, const std::string& name) {
    for (const Shape& shape : s.shapes) {
        if (shape.name == name) return shape;
    }
    ADD_FAILURE() << "no shape " << name;
    return s.shapes.front();
}

// Where a world point lands on the image, in pixels (x right, y down).
Vec2 project(const Camera& c, const Vec3& p) {
    const Vec3 d = p - c.position;
    const float z = glm::dot(d, c.forward);
    const float aspect = static_cast<float>(c.width) / static_cast<float>(c.height);
    const float x = glm::dot(d, c.right) / (z * c.tan_half_fov * aspect);
    const float y = glm::dot(d, c.true_up) / (z * c.tan_half_fov);
    return {0.5f * (x + 1.0f) * c.width, 0.5f * (1.0f - y) * c.height};
}

void expect_camera(const Camera& c, Vec3 position, Vec3 look_at, float fov_y, int w, int h) {
    EXPECT_EQ(c.position, position);
    EXPECT_EQ(c.look_at, look_at);
    EXPECT_EQ(c.up, Vec3(0, 1, 0));
    EXPECT_EQ(c.fov_y, fov_y);
    EXPECT_EQ(c.width, w);
    EXPECT_EQ(c.height, h);
    EXPECT_EQ(c.lens_radius, 0.0f) << "pinhole";
}

TEST(CanonicalScene, RingCausticMatchesItsJson) {
    const Scene s = load_scene(shipped("ring-caustic", "scene.toml"));
    expect_camera(s.camera, {0.0f, 1.9f, 1.6f}, {0.0f, 0.0f, -0.05f}, 40.0f, 400, 300);
    ASSERT_EQ(s.shapes.size(), 3u) << "floor, ring (open: no cap disks), light sphere";

    const Shape& floor = shape_named(s, "floor");
    const auto& quad = std::get<QuadGeometry>(floor.geometry);
    EXPECT_EQ(quad.v[0], Vec3(-4, 0, -4));
    EXPECT_EQ(quad.v[2], Vec3(4, 0, 4));
    EXPECT_EQ(std::get<DiffuseBsdf>(s.materials[floor.material]).albedo, Color(0.8f));

    const Shape& ring = shape_named(s, "ring");
    const auto& cylinder = std::get<CylinderGeometry>(ring.geometry);  // analytic, not a mesh
    EXPECT_EQ(cylinder.base, Vec3(0.0f));
    EXPECT_EQ(cylinder.axis, Vec3(0, 1, 0));
    EXPECT_EQ(cylinder.radius, 0.5f);
    EXPECT_EQ(cylinder.height, 0.25f);
    // Normal-incidence reflectance 0.9: eta = 1, k = 2 sqrt(0.9) / sqrt(0.1) = 6.
    const auto& mirror = std::get<ConductorBsdf>(s.materials[ring.material]);
    EXPECT_EQ(mirror.eta, Color(1.0f));
    EXPECT_NEAR(mirror.k.g, 6.0f, 1e-5f);
    EXPECT_NEAR(fresnel_conductor(1.0f, mirror.eta, mirror.k).g, 0.9f, 1e-6f);
    EXPECT_NEAR(fresnel_conductor(1e-4f, mirror.eta, mirror.k).g, 1.0f, 1e-3f);

    ASSERT_EQ(s.lights.size(), 1u);
    const auto& lamp = std::get<AreaLight>(s.lights[0]);
    const Shape& bulb = s.shapes[lamp.shape];
    EXPECT_EQ(bulb.name, "light_sphere");
    const auto& sphere = std::get<SphereGeometry>(bulb.geometry);
    EXPECT_EQ(sphere.center, Vec3(1.8f, 0.9f, 0.0f));
    EXPECT_EQ(sphere.radius, 0.05f);
    EXPECT_EQ(lamp.L, Color(1500.0f));
    EXPECT_FALSE(lamp.two_sided) << "emits outward only";
    EXPECT_TRUE(material_albedo(s.materials[bulb.material]).is_black()) << "reflects nothing";
    // The JSON's equivalent_total_power_W = L pi (4 pi r^2).
    EXPECT_NEAR(light_power(s.lights[0], s.shapes).r, 148.04407f, 1e-3f);
    // The JSON: the light (+x) is off-screen to the right.
    EXPECT_GT(project(s.camera, sphere.center - Vec3(sphere.radius, 0, 0)).x, 400.0f);
}

TEST(CanonicalScene, CrystalSpotMatchesItsJson) {
    const Scene s = load_scene(shipped("crystal-spot", "scene.toml"));
    expect_camera(s.camera, {-0.1f, 0.34f, 0.95f}, {0.0f, 0.12f, -0.08f}, 30.0f, 400, 300);
    ASSERT_EQ(s.shapes.size(), 3u) << "table, back wall, wine glass";

    for (const char* name : {"table", "back_wall"}) {
        const Shape& shape = shape_named(s, name);
        EXPECT_TRUE(std::holds_alternative<QuadGeometry>(shape.geometry)) << name;
        EXPECT_EQ(std::get<DiffuseBsdf>(s.materials[shape.material]).albedo, Color(0.75f)) << name;
    }
    EXPECT_EQ(std::get<QuadGeometry>(shape_named(s, "table").geometry).v[1], Vec3(-1.0f, 0, 1.2f));
    EXPECT_EQ(std::get<QuadGeometry>(shape_named(s, "back_wall").geometry).v[2],
              Vec3(1.0f, 1.0f, -0.35f));

    // ../shared/scenes/meshes/wineglass.json: 6002 vertices, 12000 flat
    // triangles, world space, bbox y in [0.001, 0.31225].
    const Shape& glass = shape_named(s, "wine_glass");
    const auto& mesh = std::get<MeshGeometry>(glass.geometry);
    EXPECT_EQ(mesh.positions.size(), 6002u);
    EXPECT_EQ(mesh.triangle_count(), 12000u);
    EXPECT_TRUE(mesh.normals.empty()) << "flat facets";
    Bounds3 box;
    for (const Vec3& p : mesh.positions) box.extend(p);
    EXPECT_NEAR(box.lo.y, 0.001f, 1e-6f);
    EXPECT_NEAR(box.hi.y, 0.31225f, 1e-6f);
    EXPECT_NEAR(box.hi.x, 0.0469966f, 1e-6f);
    const auto& crystal = std::get<DielectricBsdf>(s.materials[glass.material]);
    EXPECT_EQ(crystal.eta, 1.5f);
    EXPECT_TRUE(crystal.absorption.is_black());

    ASSERT_EQ(s.lights.size(), 1u);
    const auto& spot = std::get<SpotLight>(s.lights[0]);
    EXPECT_EQ(spot.position, Vec3(0.55f, 1.1f, 0.8f));
    const Vec3 axis = glm::normalize(Vec3(0.0f, 0.15f, 0.0f) - spot.position);
    EXPECT_NEAR(glm::dot(spot.frame.n, axis), 1.0f, 1e-6f);
    EXPECT_EQ(spot.I, Color(6.0f));
    EXPECT_NEAR(spot.cos_inner, std::cos(radians(7.5f)), 1e-6f);
    EXPECT_NEAR(spot.cos_outer, std::cos(radians(12.5f)), 1e-6f);
    // Full intensity within 7.5 degrees, none beyond 12.5, smoothstep between.
    const auto intensity_at = [&](double degrees) {
        const Frame f(axis);
        const float t = static_cast<float>(degrees * kPi / 180.0);
        return delta_intensity(s.lights[0], f.to_world({std::sin(t), 0.0f, std::cos(t)})).g;
    };
    EXPECT_NEAR(intensity_at(7.0), 6.0f, 1e-5f);
    EXPECT_NEAR(intensity_at(13.0), 0.0f, 1e-6f);
    const double c10 = std::cos(10.0 * kPi / 180.0), ci = std::cos(7.5 * kPi / 180.0),
                 co = std::cos(12.5 * kPi / 180.0);
    const double t = (c10 - co) / (ci - co);
    EXPECT_NEAR(intensity_at(10.0), 6.0 * t * t * (3.0 - 2.0 * t), 2e-3);
    const double power = 2.0 * kPi * 6.0 * ((1.0 - ci) + 0.5 * (ci - co));
    EXPECT_NEAR(light_power(s.lights[0], s.shapes).b, power, 1e-5 * power);
}

// The shipped passes.toml files load, keep the paths within the JSON's
// max_path_depth_bounces (8 and 16 scattering events): the gathering pass by
// max_depth, the photons by shoot.max_depth = max_depth - 1 (exact for the
// caustic at the first diffuse vertex), and leave the estimator, photon count
// and texel density to the planner.
TEST(CanonicalScene, PassesKeepTheReferenceDepth) {
    const std::pair<const char*, int> scenes[] = {{"ring-caustic", 8}, {"crystal-spot", 16}};
    for (const auto& [name, depth] : scenes) {
        const PassConfig c = PassConfig::load(shipped(name, "passes.toml"), {});
        EXPECT_EQ(c.gather.max_depth, depth) << name;
        EXPECT_EQ(c.shoot.max_depth, depth - 1) << name;
        // The rest is the planner's: the estimator, photons and texel density.
        EXPECT_TRUE(c.caustic.estimator_auto) << name;
        EXPECT_TRUE(c.shoot.photons_auto) << name;
        EXPECT_TRUE(c.illummap.texels_per_unit_auto) << name;
        EXPECT_TRUE(c.caustic.lookup_all) << name << ": the caustic also after diffuse bounces";
    }
}

// Where physics puts the caustics, from the photons themselves: inside the
// ring on the floor, on the half away from the light (x < 0), where the far
// inner wall focuses it (measured: 87 % of the power); on the table beyond
// the glass, away from the spot (measured: 77 %; the rest is the foot's and
// the bowl's light thrown sideways and forward).
TEST(CanonicalScene, CausticPhotonsLandAwayFromTheLight) {
    {
        const Scene s = load_scene(shipped("ring-caustic", "scene.toml"));
        ShootingConfig shoot;
        shoot.photons = 100000;
        const PhotonList list = ShootingPass(s, shoot, 3).run(nullptr);
        double inside = 0.0, away = 0.0;
        for (const Photon& p : list.photons) {
            if (s.shapes[p.surface].name != "floor") continue;
            if (p.position.x * p.position.x + p.position.z * p.position.z > 0.25f) continue;
            inside += p.power.g;
            if (p.position.x < 0.0f) away += p.power.g;
        }
        ASSERT_GT(inside, 0.0);
        std::printf("ring-caustic: %.3f of the caustic inside the ring on its far half\n",
                    away / inside);
        EXPECT_GT(away / inside, 0.8) << "ring: share of the caustic inside it on the far half";
    }
    {
        const Scene s = load_scene(shipped("crystal-spot", "scene.toml"));
        ShootingConfig shoot;
        shoot.photons = 100000;
        const PhotonList list = ShootingPass(s, shoot, 3).run(nullptr);
        const Vec3 light = std::get<SpotLight>(s.lights[0]).position;
        const Vec3 toward = glm::normalize(Vec3(light.x, 0.0f, light.z));  // from the glass
        double total = 0.0, beyond = 0.0;
        for (const Photon& p : list.photons) {
            if (s.shapes[p.surface].name != "table") continue;
            total += p.power.g;
            if (glm::dot(p.position, toward) < 0.0f) beyond += p.power.g;
        }
        ASSERT_GT(total, 0.0);
        std::printf("crystal-spot: %.3f of the table's caustic beyond the glass\n", beyond / total);
        EXPECT_GT(beyond / total, 0.65) << "crystal-spot: share of the table caustic beyond";
    }
}

}  // namespace
}  // namespace caustica

namespace caustica {
namespace {

// An n x n grid of quads, 2 n^2 triangles, as an inline mesh.
std::string grid_scene(int n) {
    std::string positions, indices;
    for (int j = 0; j <= n; ++j) {
        for (int i = 0; i <= n; ++i) {
            positions += std::to_string(-1.0 + 2.0 * i / n) + ", 0, " + std::to_string(-1.0 + 2.0 * j / n) + ", ";
        }
    }
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            indices += std::to_string(a) + ", " + std::to_string(c) + ", " + std::to_string(b) + ", " +
                       std::to_string(b) + ", " + std::to_string(c) + ", " + std::to_string(d) + ", ";
        }
    }
    return R"(
        [camera]
        position = [0, 2, 2]
        look_at = [0, 0, 0]
        fov_y = 40
        resolution = [8, 8]
        [materials.white]
        type = "diffuse"
        [[shapes]]
        type = "mesh"
        material = "white"
        positions = [)" + positions + R"(]
        indices = [)" + indices + R"(]
        [[lights]]
        type = "point"
        position = [0, 1, 0]
        power = 1
    )";
}

// The scene's memory (stats.json's memory.ray_engine_bytes, mesh_bytes,
// triangles, bytes_per_triangle): the ray engine's bytes grow with the
// triangles, about in proportion, and a triangle costs tens of bytes, not
// none and not kilobytes.
TEST(SceneMemory, GrowsWithTheTriangles) {
    const Scene small = testing::scene_from_string(grid_scene(40));
    const Scene large = testing::scene_from_string(grid_scene(160));
    const SceneMemory a = scene_memory(small), b = scene_memory(large);
    EXPECT_EQ(a.triangles, 2u * 40 * 40);
    EXPECT_EQ(b.triangles, 2u * 160 * 160);
    EXPECT_GE(a.ray_engine_peak_bytes, a.ray_engine_bytes);
    EXPECT_GT(a.mesh_bytes, a.triangles * (3 * 4 + 4));  // indices and areas at least
    const double ratio = static_cast<double>(b.ray_engine_bytes) / static_cast<double>(a.ray_engine_bytes);
    std::printf("ray engine: %zu and %zu bytes (ratio %.2f for 16 times the triangles); %.1f and %.1f bytes per triangle\n",
                a.ray_engine_bytes, b.ray_engine_bytes, ratio, a.bytes_per_triangle(), b.bytes_per_triangle());
    EXPECT_GT(ratio, 8.0);
    EXPECT_LT(ratio, 24.0);
    EXPECT_GT(b.bytes_per_triangle(), 20.0);
    EXPECT_LT(b.bytes_per_triangle(), 1000.0);
}

}  // namespace
}  // namespace caustica
