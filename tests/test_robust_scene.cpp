// Bad-input and fault tests (docs/robustness.md): scene contents (camera,
// shapes, transforms, lights, materials) and rays the ray engine cannot take.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/embree_scene.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::TempDir;

// Seven lines; the body's first line is line 8.
const std::string kHeader = R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [16, 12]
[materials.white]
type = "diffuse"
)";

// A floor and a light after the header, for bodies that add to the scene.
const std::string kFloor = R"([[shapes]]
type = "quad"
material = "white"
vertices = [[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]]
)";

std::string load_error(const std::string& text, const std::string& base = ".") {
    try {
        testing::scene_from_string(text, base);
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

struct BadScene {
    const char* what;
    std::string text;    // the whole scene
    const char* expect;  // "file:line: key: message" or a prefix of it
};

std::string camera_scene(const std::string& camera_lines) {
    return "[camera]\n" + camera_lines + "resolution = [16, 12]\n[materials.white]\n" +
           "type = \"diffuse\"\n" + kFloor + "[[lights]]\ntype = \"point\"\n" +
           "position = [0, 1, 0]\nintensity = 1\n";
}

class RobustSceneRejects : public ::testing::TestWithParam<BadScene> {};

TEST_P(RobustSceneRejects, NamingFileLineAndKey) {
    const std::string message = load_error(GetParam().text);
    EXPECT_EQ(message.rfind(GetParam().expect, 0), 0u)
        << GetParam().what << ": got \"" << message << "\"";
}

// The camera: its frame and every quantity derived from it.
INSTANTIATE_TEST_SUITE_P(
    Camera, RobustSceneRejects,
    ::testing::Values(
        BadScene{"zero up",
                 camera_scene("position = [0, 1, 3]\nlook_at = [0, 1, 0]\nup = [0, 0, 0]\n"
                              "fov_y = 40\n"),
                 "test.toml:4: camera.up: must not be the zero vector"},
        BadScene{"parallel up",
                 camera_scene("position = [0, 1, 3]\nlook_at = [0, 1, 0]\nup = [0, 0, -2]\n"
                              "fov_y = 40\n"),
                 "test.toml:4: camera.up: must not be parallel"},
        BadScene{"position 1e20",
                 camera_scene("position = [0, 1, 1e20]\nlook_at = [0, 1, 0]\nfov_y = 40\n"),
                 "test.toml:2: camera.position: coordinates must be within +-1e+12"},
        BadScene{"position 1e39",
                 camera_scene("position = [1e39, 1, 3]\nlook_at = [0, 1, 0]\nfov_y = 40\n"),
                 "test.toml:2: camera.position: coordinates must be within +-1e+12"},
        BadScene{"look_at 1e39",
                 camera_scene("position = [0, 1, 3]\nlook_at = [0, -1e39, 0]\nfov_y = 40\n"),
                 "test.toml:3: camera.look_at: coordinates must be within +-1e+12"},
        BadScene{"look_at a hair from position",
                 camera_scene("position = [0, 0, 0]\nlook_at = [1e-30, 0, 0]\nfov_y = 40\n"),
                 "test.toml:3: camera.look_at: must be at least 1e-12 from position"},
        BadScene{"lens radius 1e30",
                 camera_scene("position = [0, 1, 3]\nlook_at = [0, 1, 0]\nfov_y = 40\n"
                              "lens_radius = 1e30\n"),
                 "test.toml:5: camera.lens_radius: must be in [1e-12, 1e+12]"},
        BadScene{"focus distance that flushes to zero",
                 camera_scene("position = [0, 1, 3]\nlook_at = [0, 1, 0]\nfov_y = 40\n"
                              "lens_radius = 0.1\nfocus_distance = 1e-50\n"),
                 "test.toml:6: camera.focus_distance: must be in [1e-12, 1e+12]"},
        BadScene{"fov_y that rounds to 180",
                 camera_scene("position = [0, 1, 3]\nlook_at = [0, 1, 0]\nfov_y = 179.999999999\n"),
                 "test.toml:4: camera.fov_y: must be in (0, 180) degrees, not so close"}),
    [](const auto& p) { return testing::test_name(p.param.what); });

// Shapes and transforms: every point within the coordinate bound, where the
// transform puts it; every length in range; no degenerate transform or quad.
INSTANTIATE_TEST_SUITE_P(
    Shapes, RobustSceneRejects,
    ::testing::Values(
        // A name the system cannot look up escaped as a filesystem error
        // (found fuzzing pbrt files, whose meshes load the same way).
        BadScene{"mesh file name too long",
                 kHeader + "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\nfile = \"" + std::string(300, 'w') +
                     ".ply\"\n",
                 "test.toml:11: shapes[0].file: "},
        BadScene{"sphere centre 1e39",
                 kHeader + "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                           "center = [0, 1e39, 0]\nradius = 1\n",
                 "test.toml:11: shapes[0].center: coordinates must be within +-1e+12"},
        BadScene{"sphere radius 1e39",
                 kHeader + "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                           "center = [0, 0, 0]\nradius = 1e39\n",
                 "test.toml:12: shapes[0].radius: must be in [1e-12, 1e+12]"},
        BadScene{"tiny radius",
                 kHeader + "[[shapes]]\ntype = \"disk\"\nmaterial = \"white\"\n"
                           "center = [0, 0, 0]\nradius = 1e-30\n",
                 "test.toml:12: shapes[0].radius: must be in [1e-12, 1e+12]"},
        BadScene{"negative height",
                 kHeader + "[[shapes]]\ntype = \"cylinder\"\nmaterial = \"white\"\n"
                           "base = [0, 0, 0]\nradius = 1\nheight = -1\n",
                 "test.toml:13: shapes[0].height: must be > 0"},
        BadScene{"quad vertex 1e20",
                 kHeader + "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                           "vertices = [[0, 0, 0], [1, 0, 0], [1, 1e20, 0], [0, 1, 0]]\n",
                 "test.toml:11: shapes[0].vertices: coordinates must be within +-1e+12"},
        BadScene{"transform moves the centre out",
                 kHeader + "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                           "center = [9e11, 0, 0]\nradius = 1\n"
                           "transform = { translate = [9e11, 0, 0] }\n",
                 "test.toml:11: shapes[0].center: coordinates must be within +-1e+12 after the "
                 "transform"},
        BadScene{"transform scales the radius out",
                 kHeader + "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                           "center = [0, 0, 0]\nradius = 1e-9\n"
                           "transform = { scale = 1e-6 }\n",
                 "test.toml:12: shapes[0].radius: must be in [1e-12, 1e+12] after the transform"},
        BadScene{"scale that overflows a float",
                 kHeader + "[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                           "center = [0, 0, 0]\nradius = 1\ntransform = { scale = 1e39 }\n",
                 "test.toml:13: shapes[0].transform.scale: must be at most 3.4e38 in magnitude"},
        BadScene{"singular matrix",
                 kHeader + "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                           "vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\n"
                           "transform = { matrix = [1,1,0,0, 1,1,0,0, 0,0,1,0, 0,0,0,1] }\n",
                 "test.toml:12: shapes[0].transform.matrix: the transform is singular"},
        BadScene{"bowtie quad",
                 kHeader + "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\nname = \"tie\"\n"
                           "vertices = [[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]]\n",
                 "test.toml:12: shapes[0].vertices: the quad is not convex"},
        BadScene{"dart quad",
                 kHeader + "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                           "vertices = [[0, 0, 0], [2, 0, 0], [0.5, 0.5, 0], [0, 2, 0]]\n",
                 "test.toml:11: shapes[0].vertices: the quad is not convex"}),
    [](const auto& p) { return testing::test_name(p.param.what); });

// Lights: positions, directions, cones; power that is not finite names the
// light's own key and line.
INSTANTIATE_TEST_SUITE_P(
    Lights, RobustSceneRejects,
    ::testing::Values(
        BadScene{"point light at 1e39",
                 kHeader + kFloor +
                     "[[lights]]\ntype = \"point\"\nposition = [0, 1e39, 0]\n"
                     "intensity = 1\n",
                 "test.toml:14: lights[0].position: coordinates must be within +-1e+12"},
        BadScene{"spot look_at 1e39",
                 kHeader + kFloor +
                     "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\n"
                     "look_at = [0, -1e39, 0]\ncone_angle = 30\nintensity = 1\n",
                 "test.toml:15: lights[0].look_at: coordinates must be within +-1e+12"},
        BadScene{"spot cone too narrow for a float",
                 kHeader + kFloor +
                     "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\n"
                     "cone_angle = 1e-6\nintensity = 1\n",
                 "test.toml:15: lights[0].cone_angle: is too narrow for single precision"},
        BadScene{"sphere light radius 1e39",
                 kHeader + kFloor +
                     "[[lights]]\ntype = \"sphere\"\ncenter = [0, 1, 0]\n"
                     "radius = 1e39\nradiance = 1\n",
                 "test.toml:15: lights[0].radius: must be in [1e-12, 1e+12]"},
        BadScene{"infinite power of a point light, after an emitting shape",
                 kHeader + kFloor + "emitter = { radiance = 1 }\n" +
                     "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = 1e38\n",
                 "test.toml:16: lights[0].intensity: the light's power is not finite"},
        BadScene{"infinite power of an emitting shape",
                 kHeader + kFloor + "emitter = { radiance = 3e38 }\n",
                 "test.toml:12: shapes[0].emitter.radiance: the light's power is not finite"},
        BadScene{"radiance that overflows a float",
                 kHeader + kFloor + "emitter = { radiance = 1e39 }\n",
                 "test.toml:12: shapes[0].emitter.radiance: must be at most 3.4e38 in magnitude"},
        BadScene{"power on an emitter too small to carry it",
                 kHeader + "[[lights]]\ntype = \"disk\"\ncenter = [0, 1, 0]\n"
                           "radius = 1e-12\npower = 1e30\n",
                 "test.toml:12: lights[0].power: the radiance is not finite"}),
    [](const auto& p) { return testing::test_name(p.param.what); });

// Materials: numbers that cannot become floats, or are no material.
INSTANTIATE_TEST_SUITE_P(
    Materials, RobustSceneRejects,
    ::testing::Values(
        BadScene{"absorption 1e300",
                 kHeader + "[materials.glass]\ntype = \"dielectric\"\nabsorption = 1e300\n",
                 "test.toml:10: materials.glass.absorption: must be at most 3.4e38 in magnitude"},
        BadScene{"absorption 1e30",
                 kHeader + "[materials.glass]\ntype = \"dielectric\"\n"
                           "absorption = [0, 1e30, 0]\n",
                 "test.toml:10: materials.glass.absorption: must not exceed 1e+12"},
        BadScene{"ior that flushes to zero",
                 kHeader + "[materials.glass]\ntype = \"dielectric\"\nior = 1e-50\n",
                 "test.toml:10: materials.glass.ior: must be in [0.1, 10]"},
        BadScene{"phong exponent 1e39",
                 kHeader + "[materials.satin]\ntype = \"phong\"\nexponent = 1e39\n",
                 "test.toml:10: materials.satin.exponent: must be in [0, 1e+06]"},
        BadScene{"conductor without eta or k in a channel",
                 kHeader + "[materials.metal]\ntype = \"conductor\"\n"
                           "eta = [1, 0, 1]\nk = [1, 0, 1]\n",
                 "test.toml:10: materials.metal.eta: eta and k must not both be 0"}),
    [](const auto& p) { return testing::test_name(p.param.what); });

TEST(RobustScene, MeshVerticesAreCheckedWhereTheTransformPutsThem) {
    TempDir dir;
    dir.write("far.obj", "v 0 0 0\nv 1e11 0 0\nv 0 1 0\nf 1 2 3\n");
    const std::string shape =
        "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\n"
        "file = \"far.obj\"\n";
    EXPECT_EQ(load_error(kHeader + shape, dir.path().string()), "(no error)");
    const std::string message =
        load_error(kHeader + shape + "transform = { scale = 100 }\n", dir.path().string());
    EXPECT_EQ(message.rfind("test.toml:12: shapes[0].transform: ", 0), 0u) << message;
    EXPECT_NE(message.find("far.obj: vertex 1 lies outside +-1e+12 after the transform"),
              std::string::npos)
        << message;
}

// An angle is reduced before it becomes a float: cos and sin of a float
// overflowed to infinity would make the light's frame NaN.
TEST(RobustScene, HugeIesRotationGivesAFiniteFrame) {
    const Scene scene =
        testing::scene_from_string(kHeader + kFloor + "[[lights]]\ntype = \"ies\"\nfile = \"" +
                                   testing::source_path("scenes/crystal-cabinet/downlight.ies") +
                                   "\"\nposition = [0, 1, 0]\nrotate = 1e300\n");
    const auto& g = std::get<GoniometricLight>(scene.lights.at(0));
    EXPECT_TRUE(is_finite(g.frame.s) && is_finite(g.frame.t) && is_finite(g.frame.n));
}

// A light direction as small as 1e-300 is still a direction: normalised in
// double, it does not underflow to a zero vector (or a NaN frame).
TEST(RobustScene, TinyDirectionIsNormalisedInDouble) {
    const Scene scene =
        testing::scene_from_string(kHeader + kFloor +
                                   "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\n"
                                   "direction = [0, -1e-300, 0]\ncone_angle = 30\nintensity = 1\n");
    const auto& s = std::get<SpotLight>(scene.lights.at(0));
    EXPECT_FLOAT_EQ(s.frame.n.y, -1.0f);
}

TEST(RobustScene, ConvexQuadsInEitherWindingStillLoad) {
    // Convex quads in either winding and a parallelogram pass the bowtie check.
    EXPECT_EQ(load_error(kHeader + "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                                   "vertices = [[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]]\n"
                                   "[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                                   "vertices = [[0, 0, 0], [2, 0, 0], [3, 1, 0], [1, 1, 0]]\n"),
              "(no error)");
}

// A far and tiny sphere light: the squared sine of the cone it subtends
// flushes to zero in single precision, where cone sampling divided 0 by 0.
TEST(RobustScene, TinyFarSphereLightSamplesNoNaN) {
    const Scene scene =
        testing::scene_from_string(kHeader + kFloor +
                                   "[[lights]]\ntype = \"sphere\"\ncenter = [9e11, 0, 0]\n"
                                   "radius = 1e-12\nradiance = 1\n");
    const Light& light = scene.lights.at(0);
    const auto ls = sample_li(light, scene.shapes, Vec3(-9e11f, 0.0f, 0.0f), 0.5f, Vec2(0.3f, 0.7f));
    ASSERT_TRUE(ls.has_value());
    EXPECT_TRUE(is_finite(ls->wi)) << ls->wi.x;
    EXPECT_FALSE(std::isnan(ls->pdf));
    EXPECT_FALSE(
        std::isnan(pdf_li(light, scene.shapes, Vec3(-9e11f, 0.0f, 0.0f), ls->p_light, ls->n_light)));
}

// The last line of defence: whatever made it, a ray the ray engine cannot
// take is not handed to it (Embree asserts, exit 134), but counted and
// treated as a miss, or as blocked for a shadow ray.
TEST(RobustScene, RayEngineDropsNonFiniteRays) {
    ::testing::internal::CaptureStderr();
    {
        const Scene scene = testing::scene_from_string(testing::kPointLitRoom);
        const float nan = std::numeric_limits<float>::quiet_NaN();
        const float inf = std::numeric_limits<float>::infinity();
        const Vec3 down(0.0f, -1.0f, 0.0f), above(0.0f, 1.0f, 0.0f);
        // A good ray first: it hits the floor and counts nothing.
        EXPECT_TRUE(scene.intersect(Ray{above, down}, inf).has_value());
        EXPECT_EQ(scene.rt->dropped_rays(), 0u);
        EXPECT_FALSE(scene.intersect(Ray{Vec3(0.0f, nan, 0.0f), down}, inf).has_value());
        EXPECT_FALSE(scene.intersect(Ray{above, Vec3(nan)}, inf).has_value());
        EXPECT_FALSE(scene.intersect(Ray{above, down}, nan).has_value());
        // Finite but beyond Embree's range (1.8e18).
        EXPECT_FALSE(scene.intersect(Ray{Vec3(0.0f, 1e20f, 0.0f), down}, inf).has_value());
        EXPECT_FALSE(scene.intersect(Ray{above, Vec3(0.0f, -inf, 0.0f)}, inf).has_value());
        EXPECT_TRUE(scene.occluded(Vec3(nan), down, 1.0f));
        EXPECT_TRUE(scene.occluded(above, down, nan));
        EXPECT_EQ(scene.rt->dropped_rays(), 7u);
        // Good rays still work after.
        EXPECT_TRUE(scene.occluded(above, down, 2.0f));
        EXPECT_FALSE(scene.occluded(above, -down, 2.0f));
        EXPECT_EQ(scene.rt->dropped_rays(), 7u);
    }
    // The first such ray is described at once, the count when the scene goes.
    const std::string log = ::testing::internal::GetCapturedStderr();
    EXPECT_NE(log.find("warning: a ray with origin (0, nan, 0)"), std::string::npos) << log;
    EXPECT_NE(log.find("warning: 7 rays were not traced: not finite or beyond the ray engine's "
                       "range"),
              std::string::npos)
        << log;
}

TEST(RobustScene, EveryLightAtZeroPowerWarns) {
    ::testing::internal::CaptureStderr();
    testing::scene_from_string(kHeader + kFloor + "emitter = { power = 0 }\n" +
                               "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\n"
                               "intensity = 0\n");
    const std::string zero = ::testing::internal::GetCapturedStderr();
    EXPECT_NE(zero.find("test.toml: every light has zero power; the image will be black"),
              std::string::npos)
        << zero;
    // One light with power is enough.
    ::testing::internal::CaptureStderr();
    testing::scene_from_string(kHeader + kFloor + "emitter = { power = 0 }\n" +
                               "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\n"
                               "intensity = 1\n");
    const std::string lit = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(lit.find("zero power"), std::string::npos) << lit;
}

TEST(RobustScene, LumensWithABlackColourWarn) {
    ::testing::internal::CaptureStderr();
    testing::scene_from_string(kHeader + kFloor +
                               "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\n"
                               "lumens = 800\ncolor = [0, 0, 0]\n");
    const std::string out = ::testing::internal::GetCapturedStderr();
    EXPECT_NE(out.find("test.toml:16: lights[0].color: has no luminance, so the lumens give no "
                       "light"),
              std::string::npos)
        << out;
    EXPECT_NE(out.find("every light has zero power"), std::string::npos) << out;
}

// Through the binary: before the camera checks these aborted inside the ray
// engine (exit 134).
struct CameraCase {
    const char* what;
    const char* lines;   // camera lines before resolution
    const char* expect;  // "line: key: message" prefix
};

class RobustSceneCameraCli : public ::testing::TestWithParam<CameraCase> {};

TEST_P(RobustSceneCameraCli, ExitsTwoWithoutACrash) {
    TempDir dir;
    const std::string scene = dir.write("cam/scene.toml", camera_scene(GetParam().lines));
    const testing::RunResult r = testing::run_caustica(
        "render " + scene + " --out " + dir.file("out") + " --set gather.spp=1 --quiet");
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("scene.toml:" + std::string(GetParam().expect)), std::string::npos)
        << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out/cam.exr")));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RobustSceneCameraCli,
    ::testing::Values(
        CameraCase{"zero up",
                   "position = [0, 1, 3]\nlook_at = [0, 1, 0]\nup = [0, 0, 0]\nfov_y = 40\n",
                   "4: camera.up: must not be the zero vector"},
        CameraCase{"position 1e20", "position = [0, 1, 1e20]\nlook_at = [0, 1, 0]\nfov_y = 40\n",
                   "2: camera.position: coordinates must be within"},
        CameraCase{"position 1e39", "position = [0, 1e39, 3]\nlook_at = [0, 1, 0]\nfov_y = 40\n",
                   "2: camera.position: coordinates must be within"},
        CameraCase{"lens radius 1e30",
                   "position = [0, 1, 3]\nlook_at = [0, 1, 0]\nfov_y = 40\nlens_radius = 1e30\n",
                   "5: camera.lens_radius: must be in"}),
    [](const auto& p) { return testing::test_name(p.param.what); });

TEST(RobustScene, AllLightsBlackWarnsThroughTheBinary) {
    TempDir dir;
    const std::string scene =
        dir.write("dark/scene.toml", kHeader + kFloor +
                                         "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\n"
                                         "intensity = 0\n");
    const testing::RunResult r = testing::run_caustica(
        "render " + scene + " --out " + dir.file("out") + " --set gather.spp=1 --quiet");
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("warning: " + scene +
                            ": every light has zero power; the image will be black"),
              std::string::npos)
        << r.output;
}

}  // namespace
}  // namespace caustica
