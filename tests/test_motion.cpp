// Motion blur (core/motion.h, docs/motion.md): the interpolation of a
// shape's keyframes and the ray engine's agree; rays meet a moving shape
// where it is at their time; a still scene with a shutter renders as one
// without; a translating glass sphere's caustic is the mean of still renders
// along its way; a receiver sliding in its own plane under a still caustic
// keeps the caustic where it is in the world; renders are deterministic;
// bad keyframes are refused naming the key.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "apps/image_metrics.h"
#include "core/embree_scene.h"
#include "core/error.h"
#include "core/motion.h"
#include "core/rng.h"
#include "core/scene.h"
#include "passes/render_job.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;
using testing::scene_from_string;

ShapeMotion turning_motion(bool on_grid) {
    ShapeMotion m;
    m.pivot = DVec3(0.5, 0.0, -0.25);
    const double t1 = on_grid ? 0.25 : 0.3;
    m.keys.push_back({0.0, DVec3(0.0), glm::angleAxis(0.0, DVec3(0, 1, 0)), DVec3(1.0)});
    m.keys.push_back({t1, DVec3(0.2, 0.1, 0.0), glm::angleAxis(glm::radians(80.0), DVec3(0, 1, 0)), DVec3(1.5, 1.0, 0.8)});
    m.keys.push_back({1.0, DVec3(-0.3, 0.4, 0.2), glm::angleAxis(glm::radians(150.0), glm::normalize(DVec3(1, 1, 0))),
                      DVec3(0.7)});
    return m;
}

// The swept bounds hold every corner of a box turning and scaling at once
// (the bound pads the chords between its samples), over random motions.
TEST(Motion, SweptBoundsHoldTheBoxAtEveryTime) {
    Rng rng(17);
    const Bounds3 box{Vec3(-0.3f, -0.1f, -0.5f), Vec3(0.4f, 0.6f, 0.2f)};
    for (int c = 0; c < 200; ++c) {
        ShapeMotion m;
        m.pivot = DVec3(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
        const int keys = 2 + c % 3;
        for (int k = 0; k < keys; ++k) {
            MotionKey key;
            key.time = k == 0 ? 0.0 : k == keys - 1 ? 1.0 : (k + 0.3 * rng.uniform()) / (keys - 1);
            key.translate = DVec3(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
            const DVec3 axis = glm::normalize(DVec3(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5));
            key.rotation = glm::angleAxis(glm::radians(179.0 * rng.uniform()) * k, axis);
            if (k > 0 && glm::dot(m.keys.back().rotation, key.rotation) < 0.0) key.rotation = -key.rotation;
            key.scale = DVec3(0.3 + 3.0 * rng.uniform(), 0.3 + 3.0 * rng.uniform(), 0.3 + 3.0 * rng.uniform());
            m.keys.push_back(key);
        }
        const Bounds3 b = swept_bounds(box, m);
        for (int i = 0; i <= 400; ++i) {
            const glm::dmat4 mt = m.matrix(i / 400.0);
            for (int k = 0; k < 8; ++k) {
                const DVec3 p = DVec3(mt * glm::dvec4(DVec3(box.corner(k)), 1.0));
                for (int a = 0; a < 3; ++a) {
                    ASSERT_GE(p[a], b.lo[a] - 1e-6) << "motion " << c << " time " << i / 400.0;
                    ASSERT_LE(p[a], b.hi[a] + 1e-6) << "motion " << c << " time " << i / 400.0;
                }
            }
        }
    }
}

TEST(Motion, InterpolatesTheKeyframesAndHoldsOutsideThem) {
    ShapeMotion m = turning_motion(true);
    EXPECT_EQ(m.step_count(), 5);  // keys at 0, 1/4, 1
    EXPECT_EQ(turning_motion(false).step_count(), 11);  // 0.3 = 3/10
    m.keys[1].time = 0.123456789;
    EXPECT_EQ(m.step_count(), ShapeMotion::kFineSteps);
    // At a key, its transform; between, the parts interpolated.
    const ShapeMotion g = turning_motion(true);
    const DVec3 x(0.3, -0.2, 0.7);
    const DVec3 at_key = DVec3(g.matrix(0.25) * glm::dvec4(x, 1.0));
    const DVec3 expect = g.pivot + g.keys[1].translate + g.keys[1].rotation * (g.keys[1].scale * (x - g.pivot));
    EXPECT_LT(glm::length(at_key - expect), 1e-12);
    const MotionStep half = g.at(0.125);
    EXPECT_LT(glm::length(half.translate - DVec3(0.1, 0.05, 0.0)), 1e-12);
    EXPECT_NEAR(glm::angle(half.rotation), glm::radians(40.0), 1e-9);
    // Held before the first key and after the last.
    ShapeMotion late = g;
    late.keys[0].time = 0.5;
    late.keys.erase(late.keys.begin() + 1);
    EXPECT_EQ(late.matrix(0.1), late.matrix(0.5));
}

// The ray engine's transform at time t (what it meets rays by) equals the
// interpolation: exactly, up to float, when the keys fall on its steps;
// within the fine steps' chords otherwise.
TEST(Motion, RayEngineTransformEqualsTheInterpolation) {
    for (const bool on_grid : {true, false}) {
        std::vector<Shape> shapes(1);
        shapes[0].geometry = QuadGeometry::make(Vec3(-1, 0, -1), Vec3(-1, 0, 1), Vec3(1, 0, 1), Vec3(1, 0, -1));
        auto motion = std::make_shared<ShapeMotion>(turning_motion(on_grid));
        shapes[0].motion = motion;
        const EmbreeScene rt(shapes);
        double worst = 0.0;
        for (int i = 0; i <= 200; ++i) {
            const float t = static_cast<float>(i) / 200.0f;
            const glm::dmat4 a(rt.motion_transform(0, t));
            const glm::dmat4 b = motion->matrix(t);
            for (int c = 0; c < 4; ++c) {
                for (int r = 0; r < 3; ++r) worst = std::max(worst, std::abs(a[c][r] - b[c][r]));
            }
        }
        std::printf("%s keys: largest difference %.3g\n", on_grid ? "on-grid" : "off-grid", worst);
        // On the grid: float rounding of the steps. Off it: slerp over a
        // step of at most 80/10 degrees against the keys' own segments.
        EXPECT_LT(worst, on_grid ? 2e-6 : 2e-3);
    }
}

// A sphere translating and turning: rays aimed at its centre at time t hit
// it at distance |o - c(t)| - r, and the surface point lies on the sphere
// where it is then, its normal radial.
TEST(Motion, RaysMeetAMovingShapeWhereItIsAtTheirTime) {
    const Scene scene = scene_from_string(R"(
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]
fov_y = 40
resolution = [8, 8]
shutter = [2, 6]
[materials.white]
type = "diffuse"
albedo = 0.5
[[shapes]]
type = "sphere"
material = "white"
center = [0, 0, 0]
radius = 0.5
[shapes.motion]
pivot = [0.2, 0, 0]
keyframes = [{ time = 2, translate = [-1, 0, 0] },
             { time = 4, translate = [0, 0.5, 0], rotate = [90, 0, 0, 1] },
             { time = 6, translate = [1, 0, 0], rotate = [170, 0, 0, 1], scale = [1.2, 1.2, 1.2] }]
)");
    ASSERT_TRUE(scene.has_motion());
    const ShapeMotion& m = *scene.shapes[0].motion;
    Rng rng(5);
    for (int i = 0; i < 500; ++i) {
        const float t = rng.uniform();
        const glm::dmat4 mt(scene.rt->motion_transform(0, t));
        const DVec3 c = DVec3(mt * glm::dvec4(0, 0, 0, 1));
        const double r = 0.5 * glm::length(DVec3(mt[0]));
        EXPECT_LT(glm::length(c - DVec3(m.matrix(t) * glm::dvec4(0, 0, 0, 1))), 1e-4);
        const Vec3 o(rng.uniform() * 4 - 2, rng.uniform() * 4 - 2, 4.0f);
        Ray ray{o, glm::normalize(Vec3(c) - o)};
        ray.time = t;
        const auto si = scene.intersect(ray, 100.0f);
        ASSERT_TRUE(si) << "time " << t;
        EXPECT_NEAR(si->t, glm::length(DVec3(o) - c) - r, 1e-4);
        EXPECT_NEAR(glm::length(DVec3(si->sp.p) - c), r, 1e-4);
        EXPECT_LT(glm::length(DVec3(si->sp.ng) - glm::normalize(DVec3(si->sp.p) - c)), 1e-4);
        EXPECT_EQ(si->time, t);
        // At another time the sphere is elsewhere: the same ray misses it
        // or meets it at another distance.
        ray.time = std::fmod(t + 0.5f, 1.0f);
        const auto other = scene.intersect(ray, 100.0f);
        EXPECT_TRUE(!other || std::abs(other->t - si->t) > 1e-3);
    }
    // The photon targets hold the sphere at every time: some target sphere
    // holds it whole.
    const std::vector<BoundingSphere> targets = scene.shape_world_spheres(0);
    for (int i = 0; i <= 1000; ++i) {
        const glm::dmat4 mt = m.matrix(i / 1000.0);
        const DVec3 c = DVec3(mt * glm::dvec4(0, 0, 0, 1));
        const double r = 0.5 * glm::length(DVec3(mt[0]));
        bool held = false;
        for (const BoundingSphere& t : targets) held |= glm::length(DVec3(t.center) - c) + r <= t.radius * (1 + 1e-6);
        EXPECT_TRUE(held) << "time " << i / 1000.0;
    }
    // The bounds hold the sphere over the whole shutter.
    const Bounds3 b = scene.shape_world_bounds(0);
    for (int i = 0; i <= 100; ++i) {
        const glm::dmat4 mt = m.matrix(i / 100.0);
        const DVec3 c = DVec3(mt * glm::dvec4(0, 0, 0, 1));
        const double r = 0.5 * glm::length(DVec3(mt[0]));
        for (int a = 0; a < 3; ++a) {
            EXPECT_LE(b.lo[a], c[a] - r + 1e-5);
            EXPECT_GE(b.hi[a], c[a] + r - 1e-5);
        }
    }
}

// A glass sphere over a floor under a point light; `motion` is the
// sphere's [shapes.motion] (or nothing), `shutter` the camera's.
std::string ball_scene(const std::string& shutter, const std::string& ball, const std::string& motion,
                       const std::string& floor_motion = "") {
    return R"(
[camera]
position = [0, 2.4, 1.2]
look_at = [0, 0, 0]
fov_y = 40
resolution = [48, 48]
)" + shutter + R"(
[materials.floor]
type = "diffuse"
albedo = 0.7
[materials.glass]
type = "dielectric"
ior = 1.5
[[shapes]]
type = "quad"
name = "floor"
material = "floor"
vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
)" + floor_motion + R"(
[[shapes]]
type = "sphere"
name = "ball"
material = "glass"
)" + ball + R"(
radius = 0.25
)" + motion + R"(
[[lights]]
type = "point"
position = [0, 3, 0]
intensity = 20
)";
}

const ImageLayer& layer_of(const LayeredImage& image, const std::string& name) {
    const ImageLayer* l = image.find(name);
    EXPECT_TRUE(l) << name;
    return *l;
}

TEST(Motion, StillSceneWithAShutterRendersAsWithout) {
    const PassConfig config = PassConfig::load(std::nullopt, {"shoot.photons=20000", "gather.spp=4"});
    const Scene without = scene_from_string(ball_scene("", "center = [0, 0.6, 0]", ""));
    const Scene with = scene_from_string(ball_scene("shutter = [0, 0.02]", "center = [0, 0.6, 0]", ""));
    EXPECT_FALSE(with.has_motion());
    const LayeredImage a = render_scene(without, config, 3, RenderControl{}).film.to_image();
    const LayeredImage b = render_scene(with, config, 3, RenderControl{}).film.to_image();
    // Nothing moves, so no time is drawn: the very same numbers.
    for (const char* name : {"", "caustic"}) EXPECT_EQ(layer_of(a, name).rgb, layer_of(b, name).rgb) << name;
}

// The caustic layer summed down each column of the image (the sphere
// moves along x, so its caustic spreads over columns).
std::vector<double> column_profile(const LayeredImage& image) {
    const ImageLayer& l = layer_of(image, "caustic");
    std::vector<double> p(image.width, 0.0);
    for (int y = 0; y < image.height; ++y) {
        for (int x = 0; x < image.width; ++x) {
            const size_t i = 3 * (size_t(y) * image.width + x);
            p[x] += Color(l.rgb[i], l.rgb[i + 1], l.rgb[i + 2]).luminance();
        }
    }
    return p;
}

// The caustic of a sphere translating over the shutter equals the mean of
// N still renders with the sphere where it is at the midpoints of N equal
// parts of the shutter: column by column, over several seeds each, within
// 4.5 standard errors (the seeds' spread); and it is not the caustic of the
// sphere held at mid-shutter.
TEST(Motion, TranslatingGlassSphereCausticIsTheMeanOfStills) {
    constexpr int kStills = 8, kSeeds = 5;
    const PassConfig moving_config =
        PassConfig::load(std::nullopt, {"caustic.estimator=photonmap", "shoot.photons=160000", "gather.spp=16",
                                        "shoot.time_slices=8"});
    const PassConfig still_config =
        PassConfig::load(std::nullopt, {"caustic.estimator=photonmap", "shoot.photons=20000", "gather.spp=2"});
    const Scene moving = scene_from_string(ball_scene(
        "shutter = [0, 1]", "center = [-0.3, 0.45, 0]",
        "[shapes.motion]\nkeyframes = [{ time = 0, translate = [0, 0, 0] }, { time = 1, translate = [0.6, 0, 0] }]"));
    std::vector<Scene> stills;
    for (int i = 0; i < kStills; ++i) {
        const double x = -0.3 + 0.6 * (i + 0.5) / kStills;
        stills.push_back(scene_from_string(ball_scene("", "center = [" + std::to_string(x) + ", 0.45, 0]", "")));
    }
    const Scene middle = scene_from_string(ball_scene("", "center = [0, 0.45, 0]", ""));
    const int w = moving.camera.width;
    std::vector<RunningStats> a(w), b(w), mid(w);
    for (int seed = 1; seed <= kSeeds; ++seed) {
        const std::vector<double> pa = column_profile(render_scene(moving, moving_config, seed, RenderControl{}).film.to_image());
        std::vector<double> pb(w, 0.0);
        for (int i = 0; i < kStills; ++i) {
            const std::vector<double> p =
                column_profile(render_scene(stills[i], still_config, 100 * seed + i, RenderControl{}).film.to_image());
            for (int x = 0; x < w; ++x) pb[x] += p[x] / kStills;
        }
        const std::vector<double> pm =
            column_profile(render_scene(middle, moving_config, seed, RenderControl{}).film.to_image());
        for (int x = 0; x < w; ++x) {
            a[x].add(pa[x]);
            b[x].add(pb[x]);
            mid[x].add(pm[x]);
        }
    }
    double worst = 0.0, total = 0.0, apart = 0.0;
    for (int x = 0; x < w; ++x) {
        const double se = std::hypot(a[x].standard_error(), b[x].standard_error());
        const double z = std::abs(a[x].mean - b[x].mean) / (se + 1e-12);
        worst = std::max(worst, z);
        total += b[x].mean;
        const double se_mid = std::hypot(a[x].standard_error(), mid[x].standard_error());
        apart = std::max(apart, std::abs(a[x].mean - mid[x].mean) / (se_mid + 1e-12));
        EXPECT_LE(z, 4.5) << "column " << x << ": moving " << a[x].mean << ", mean of stills " << b[x].mean;
    }
    std::printf("largest column difference %.2f standard errors; against the still at mid-shutter %.1f\n", worst, apart);
    EXPECT_GT(total, 0.0);
    EXPECT_GT(apart, 10.0);  // the blur is there: not the still sphere's caustic
}

// A floor sliding in its own plane under a still sphere and light: the
// caustic stays where it is in the world (it smears in the floor's own
// frame, not in the image), as the photon map holds photons in the world.
TEST(Motion, ReceiverSlidingUnderAStillCausticKeepsItInPlace) {
    const PassConfig config = PassConfig::load(std::nullopt, {"shoot.photons=60000", "gather.spp=8"});
    const std::string floor_motion =
        "[shapes.motion]\nkeyframes = [{ time = 0, translate = [-0.5, 0, 0] }, { time = 1, translate = [0.5, 0, 0] }]";
    const Scene sliding = scene_from_string(ball_scene("shutter = [0, 1]", "center = [0, 0.45, 0]", "", floor_motion));
    const Scene still = scene_from_string(ball_scene("", "center = [0, 0.45, 0]", ""));
    const int w = still.camera.width;
    std::vector<RunningStats> a(w), b(w);
    for (int seed = 1; seed <= 4; ++seed) {
        const std::vector<double> pa = column_profile(render_scene(sliding, config, seed, RenderControl{}).film.to_image());
        const std::vector<double> pb = column_profile(render_scene(still, config, 50 + seed, RenderControl{}).film.to_image());
        for (int x = 0; x < w; ++x) {
            a[x].add(pa[x]);
            b[x].add(pb[x]);
        }
    }
    double total = 0.0;
    for (int x = 0; x < w; ++x) {
        const double se = std::hypot(a[x].standard_error(), b[x].standard_error());
        total += b[x].mean;
        EXPECT_LE(std::abs(a[x].mean - b[x].mean), 4.5 * se + 1e-9)
            << "column " << x << ": sliding " << a[x].mean << ", still " << b[x].mean;
    }
    EXPECT_GT(total, 0.0);
}

// The caustic layer's relative MSE (caustica compare's relmse).
double caustic_rel_mse(const LayeredImage& a, const LayeredImage& b) {
    return compare_layers(layer_of(a, "caustic"), layer_of(b, "caustic"), CompareDomain::whole(a.width, a.height)).relmse;
}

// A tracking shot: the camera moves with a glass sphere under parallel
// light, so the sphere and its caustic hold still in the image, which is a
// still render's. Caches that ignored time (one slice) would gather every
// time's photons at each point and smear the caustic along the whole way;
// slices of the shutter keep it in place (docs/motion.md measures the
// error against the number of slices).
TEST(Motion, TrackingShotKeepsTheCausticSharpWithSlices) {
    const std::string body = R"(
[materials.floor]
type = "diffuse"
albedo = 0.7
[materials.glass]
type = "dielectric"
ior = 1.5
[[shapes]]
type = "quad"
material = "floor"
vertices = [[-20, 0, -20], [-20, 0, 20], [20, 0, 20], [20, 0, -20]]
[[shapes]]
type = "sphere"
material = "glass"
center = [-0.4, 0.45, 0]
radius = 0.25
MOTION
[[lights]]
type = "distant"
direction = [0.3, -1.0, -0.2]
angular_diameter = 0
irradiance = 3.0
)";
    const std::string camera = R"(
[camera]
position = [-0.4, 1.5, 1.1]
look_at = [-0.4, 0.0, 0.0]
fov_y = 34
resolution = [48, 36]
)";
    const std::string moving_camera =
        camera + "shutter = [0, 1]\nmotion = [{ time = 0, position = [-0.4, 1.5, 1.1], look_at = [-0.4, 0, 0] }, "
                 "{ time = 1, position = [0.4, 1.5, 1.1], look_at = [0.4, 0, 0] }]\n";
    auto with = [&](const std::string& cam, const std::string& motion) {
        std::string b = body;
        b.replace(b.find("MOTION"), 6, motion);
        return scene_from_string(cam + b);
    };
    const Scene still = with(camera, "");
    const Scene tracking =
        with(moving_camera, "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, translate = [0.8, 0, 0] }]");
    const auto config = [](int slices, int photons) {
        return PassConfig::load(std::nullopt, {"caustic.estimator=photonmap", "shoot.photons=" + std::to_string(photons),
                                               "gather.spp=16", "shoot.time_slices=" + std::to_string(slices)});
    };
    const LayeredImage reference = render_scene(still, config(1, 400000), 1, RenderControl{}).film.to_image();
    const double noise = caustic_rel_mse(render_scene(still, config(1, 100000), 2, RenderControl{}).film.to_image(), reference);
    const double one = caustic_rel_mse(render_scene(tracking, config(1, 400000), 3, RenderControl{}).film.to_image(), reference);
    const double sixteen =
        caustic_rel_mse(render_scene(tracking, config(16, 400000), 3, RenderControl{}).film.to_image(), reference);
    std::printf("caustic relMSE against the still: 1 slice %.3g, 16 slices %.3g; a still of 1/4 the photons %.3g\n", one,
                sixteen, noise);
    // Measured: 1 slice 0.32, 16 slices 0.0021 (25 000 paths each), a
    // still of 100 000 paths 0.0074 (its noise against the reference).
    EXPECT_GT(one, 30.0 * noise);
    EXPECT_LT(sixteen, 4.0 * noise);
}

TEST(Motion, RendersAreDeterministicForASeed) {
    const PassConfig config = PassConfig::load(std::nullopt, {"shoot.photons=20000", "gather.spp=4"});
    const Scene scene = scene_from_string(ball_scene(
        "shutter = [0, 1]\nmotion = [{ time = 0, position = [0, 2.4, 1.2], look_at = [0, 0, 0] }, "
        "{ time = 1, position = [0.2, 2.4, 1.2], look_at = [0, 0, 0] }]",
        "center = [-0.3, 0.45, 0]",
        "[shapes.motion]\nkeyframes = [{ time = 0, rotate = [0, 0, 1, 0] }, { time = 1, rotate = [60, 0, 1, 0] }]"));
    const LayeredImage a = render_scene(scene, config, 9, RenderControl{}).film.to_image();
    const LayeredImage b = render_scene(scene, config, 9, RenderControl{}).film.to_image();
    const LayeredImage c = render_scene(scene, config, 10, RenderControl{}).film.to_image();
    EXPECT_EQ(layer_of(a, "").rgb, layer_of(b, "").rgb);
    EXPECT_NE(layer_of(a, "").rgb, layer_of(c, "").rgb);
}

// From the command line: the render's stats.json says what moved and the
// slices of the shutter its caches were built for.
TEST(Motion, StatsSayWhatMoved) {
    testing::TempDir dir;
    const std::string scene = dir.write(
        "moving.toml", ball_scene("shutter = [2, 3]", "center = [-0.3, 0.45, 0]",
                                  "[shapes.motion]\nkeyframes = [{ time = 2 }, { time = 3, translate = [0.6, 0, 0] }]"));
    const auto r = testing::run_caustica("render " + scene + " --out " + dir.file("out") +
                                         " --set shoot.photons=20000 --set gather.spp=2 --set shoot.time_slices=4 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const nlohmann::json stats = nlohmann::json::parse(testing::read_text(dir.file("out/moving.stats.json")));
    EXPECT_EQ(stats["motion"]["shutter"], nlohmann::json({2.0, 3.0}));
    EXPECT_EQ(stats["motion"]["moving_shapes"], 1);
    EXPECT_EQ(stats["motion"]["camera_moves"], false);
    EXPECT_EQ(stats["motion"]["time_slices"], 4);
}

std::string load_error(const std::string& toml) {
    try {
        scene_from_string(toml);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(Motion, BadKeyframesAreRefusedNamingTheKey) {
    const auto sphere = [](const std::string& shutter, const std::string& motion) {
        return ball_scene(shutter, "center = [0, 0.5, 0]", motion);
    };
    const std::string shutter = "shutter = [0, 2]";
    struct Case {
        std::string toml, expect;
    };
    const std::vector<Case> cases = {
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 3 }]"), "within the camera's shutter"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = -1 }, { time = 1 }]"), "within the camera's shutter"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = nan }, { time = 1 }]"), "must be finite"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 1 }]"), "at least two keyframes"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 1 }, { time = 1 }]"), "later than the keyframe"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 1 }, { time = 0.5 }]"), "later than the keyframe"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ translate = [0, 0, 0] }, { time = 1 }]"), "time"},
        {sphere("", "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1 }]"), "needs the camera's shutter"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, rotate = [180, 0, 1, 0] }]"),
         "half a turn"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, scale = [1, 0, 1] }]"), "scale"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, translate = [nan, 0, 0] }]"),
         "translate"},
        {sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 0, spin = 3 }, { time = 1 }]"), "spin"},
        {sphere(shutter, "[shapes.motion]\npivot = [0, 1]\nkeyframes = [{ time = 0 }, { time = 1 }]"), "pivot"},
        {sphere("shutter = [2, 1]", ""), "shutter"},
        {sphere("shutter = [0, inf]", ""), "shutter"},
        {sphere("shutter = [0]", ""), "shutter"},
        {sphere("motion = [{ time = 0, position = [0, 2, 1], look_at = [0, 0, 0] }, "
                "{ time = 1, position = [0, 2, 1], look_at = [0, 0, 0] }]",
                ""),
         "needs a shutter"},
        {sphere(shutter + "\nmotion = [{ time = 0, position = [0, 2, 1], look_at = [0, 0, 0] }]", ""),
         "at least two keyframes"},
    };
    for (const Case& c : cases) {
        const std::string error = load_error(c.toml);
        EXPECT_NE(error.find(c.expect), std::string::npos) << "expected \"" << c.expect << "\", got: " << error;
        EXPECT_NE(error.find(":"), std::string::npos) << error;  // file:line: key
    }
    // Turns as written: 0 to 200 or 360 degrees in one step would go the
    // other way or nowhere; in steps of 90 they are kept.
    for (const char* turn : {"200", "360", "-190"}) {
        const std::string e = load_error(sphere(shutter, std::string("[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, rotate = [") +
                                                             turn + ", 0, 1, 0] }]"));
        EXPECT_NE(e.find("half a turn"), std::string::npos) << turn << ": " << e;
    }
    EXPECT_EQ(load_error(sphere(shutter, "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 0.5, rotate = [90, 0, 1, 0] }, "
                                         "{ time = 1, rotate = [180, 0, 1, 0] }, { time = 1.5, rotate = [270, 0, 1, 0] }, "
                                         "{ time = 2, rotate = [360, 0, 1, 0] }]")),
              "");
    // A moving camera that passes through its look_at between keyframes.
    const std::string through = load_error(sphere(shutter + "\nmotion = [{ time = 0, position = [0, 2, 1], look_at = [0, 0, 0] }, "
                                                            "{ time = 2, position = [0, -2, -1], look_at = [0, 0, 0] }]",
                                                  ""));
    EXPECT_NE(through.find("between keyframes"), std::string::npos) << through;
    // An emitter cannot move.
    const std::string emitter = ball_scene(shutter, "center = [0, 0.5, 0]\nemitter = { power = 1 }",
                                           "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1 }]");
    EXPECT_NE(load_error(emitter).find("cannot move"), std::string::npos) << load_error(emitter);
}

TEST(Motion, LightGroupsAreRefusedWhileShapesMove) {
    const Scene scene = scene_from_string(ball_scene(
        "shutter = [0, 1]", "center = [0, 0.45, 0]",
        "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, translate = [0.1, 0, 0] }]"));
    for (const char* slices : {"1", "16"}) {
        const PassConfig config = PassConfig::load(
            std::nullopt, {"output.light_groups=\"each\"", "shoot.photons=1000", "gather.spp=1",
                           std::string("shoot.time_slices=") + slices});
        try {
            render_scene(scene, config, 1, RenderControl{});
            FAIL() << "light groups rendered with a moving shape, " << slices << " slice(s)";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("output.light_groups"), std::string::npos) << e.what();
        }
    }
}

TEST(Motion, MovingReceiverOnIlluminationMapsIsRefused) {
    const Scene scene = scene_from_string(ball_scene(
        "shutter = [0, 1]", "center = [0, 0.45, 0]", "",
        "[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, translate = [0.1, 0, 0] }]"));
    const PassConfig config =
        PassConfig::load(std::nullopt, {"caustic.estimator=illummap", "shoot.photons=1000", "gather.spp=1"});
    try {
        render_scene(scene, config, 1, RenderControl{});
        FAIL() << "a moving receiver on illumination maps rendered";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("floor"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("photonmap"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace caustica
