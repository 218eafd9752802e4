// The pilot and the planner (passes/scene_pilot.h, passes/render_plan.h) on
// small synthetic scenes: each rule of docs/planner.md decides as it says;
// and the shooting pass under a deadline.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/io/image_io.h"
#include "core/process_load.h"
#include "passes/render_job.h"
#include "passes/render_plan.h"
#include "passes/scene_pilot.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;

const char* kCamera = R"(
    [camera]
    position = [0, 1.5, 3]
    look_at = [0, 0.3, 0]
    fov_y = 40
    resolution = [64, 48]
    [materials.white]
    type = "diffuse"
    albedo = 0.7
    [materials.glass]
    type = "dielectric"
    ior = 1.5
)";

const char* kFloor = R"(
    [[shapes]]
    name = "floor"
    type = "quad"
    material = "white"
    vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
)";

const char* kGlassBall = R"(
    [[shapes]]
    name = "ball"
    type = "sphere"
    material = "glass"
    center = [0, 0.6, 0]
    radius = 0.3
)";

const char* kLightAbove = R"(
    [[lights]]
    type = "point"
    position = [0, 2.5, 0]
    intensity = 10.0
)";

RenderPlan plan_for(const std::string& toml, double time_limit = 0.0) {
    const Scene scene = scene_from_string(toml);
    PassConfig config;
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    PlanInputs in;
    in.time_limit_seconds = time_limit;
    return make_plan(scene, config, pilot, in);
}

// The plan of a configuration whose estimator is set (not "auto").
RenderPlan plan_with_estimator(const std::string& toml, CausticEstimator estimator) {
    const Scene scene = scene_from_string(toml);
    PassConfig config;
    config.caustic.estimator = estimator;
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    PlanInputs in;
    in.free.estimator = false;
    return make_plan(scene, config, pilot, in);
}

const PlanRow* row(const RenderPlan& plan, const std::string& subject) {
    for (const PlanRow& r : plan.rows) {
        if (r.subject == subject) return &r;
    }
    return nullptr;
}

TEST(Planner, NoSpecularShapeMeansNoShooting) {
    const RenderPlan plan = plan_for(std::string(kCamera) + kFloor + kLightAbove);
    EXPECT_FALSE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::PathTraced);
    ASSERT_NE(row(plan, "shooting pass"), nullptr);
    EXPECT_NE(row(plan, "shooting pass")->reason.find("no specular shape"), std::string::npos);
}

TEST(Planner, SpecularShapeOutOfEveryLightsReachMeansNoShooting) {
    // The glass is below the floor's far side, the light shines down on the
    // floor from above it: no light path reaches the glass.
    const std::string toml = std::string(kCamera) + kFloor + R"(
    [[shapes]]
    type = "sphere"
    material = "glass"
    center = [0, -1, 0]
    radius = 0.3
    )" + kLightAbove;
    const RenderPlan plan = plan_for(toml);
    EXPECT_FALSE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::PathTraced);
}

TEST(Planner, LargeFloorUnderAGlassGetsIlluminationMaps) {
    const RenderPlan plan = plan_for(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    ASSERT_TRUE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    EXPECT_GT(plan.texels_per_unit, 0.0f);
    EXPECT_GT(plan.photons, 0u);
}

TEST(Planner, CausticOnlyOnASmallSphereGetsThePhotonMap) {
    // The glass ball focuses the light onto a small diffuse ball below it;
    // nothing else receives light.
    const std::string toml = std::string(kCamera) + kGlassBall + R"(
    [[shapes]]
    name = "bead"
    type = "sphere"
    material = "white"
    center = [0, 0.15, 0]
    radius = 0.04
    )" + kLightAbove;
    const RenderPlan plan = plan_for(toml);
    ASSERT_TRUE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::PhotonMap) << plan.table();
    EXPECT_NE(row(plan, "estimator")->reason.find("bead"), std::string::npos);
}

// The bead of CausticOnlyOnASmallSphereGetsThePhotonMap on a large floor
// that takes the rest of the caustic: texels for the floor, the photon map
// for the bead alone ([caustic] receivers), and no texels on the bead.
const char* kBead = R"(
    [[shapes]]
    name = "bead"
    type = "sphere"
    material = "white"
    center = [0, 0.15, 0]
    radius = 0.04
)";

TEST(Planner, ASmallBeadOnALargeFloorTakesThePhotonMapAndTheFloorTexels) {
    const std::string toml = std::string(kCamera) + kFloor + kGlassBall + kBead + kLightAbove;
    const Scene scene = scene_from_string(toml);
    const RenderPlan plan = plan_for(toml);
    ASSERT_TRUE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    ASSERT_EQ(plan.caustic_receivers.size(), 1u) << plan.table();
    EXPECT_EQ(plan.caustic_receivers[0].name, "bead");
    EXPECT_EQ(plan.caustic_receivers[0].estimator, CausticEstimator::PhotonMap);
    ASSERT_NE(row(plan, "estimator on bead"), nullptr) << plan.table();
    EXPECT_NE(row(plan, "estimator on bead")->reason.find("curved"), std::string::npos);
    EXPECT_NE(row(plan, "texels on floor"), nullptr) << plan.table();
    EXPECT_EQ(row(plan, "texels on bead"), nullptr) << plan.table();
    EXPECT_GT(plan.max_radius, 0.0f);
    // Applied, and printed back (stats.json), the same estimator on each shape.
    PassConfig config;
    config.caustic.estimator_auto = true;
    const PassConfig applied = plan.apply(config);
    const std::vector<CausticEstimator> by_shape = estimators_by_shape(scene, applied.caustic);
    ASSERT_EQ(by_shape.size(), 3u);
    EXPECT_EQ(by_shape[0], CausticEstimator::IllumMap);
    EXPECT_EQ(by_shape[2], CausticEstimator::PhotonMap);
    EXPECT_EQ(plan.estimators(scene, config), by_shape);
    const PassConfig printed = PassConfig::load(std::nullopt, {PassConfig::ConfigLayer{"stats", applied.to_toml()}}, {});
    EXPECT_EQ(estimators_by_shape(scene, printed.caustic), by_shape);
}

// A glossy plate on half of a diffuse floor, in the caustic's middle: the
// plate's glossy part needs the photon map, the floor keeps its texels.
TEST(Planner, AGlossyPlateAmongDiffuseReceiversTakesThePhotonMap) {
    const std::string toml = std::string(kCamera) + kFloor + kGlassBall + kLightAbove + R"(
    [materials.lacquer]
    type = "phong"
    diffuse = 0.3
    specular = 0.2
    exponent = 20
    [[shapes]]
    name = "plate"
    type = "quad"
    material = "lacquer"
    vertices = [[0, 0.002, -1], [0, 0.002, 1], [1, 0.002, 1], [1, 0.002, -1]]
    )";
    const RenderPlan plan = plan_for(toml);
    EXPECT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    ASSERT_EQ(plan.caustic_receivers.size(), 1u) << plan.table();
    EXPECT_EQ(plan.caustic_receivers[0].name, "plate");
    EXPECT_NE(row(plan, "estimator on plate")->reason.find("glossy"), std::string::npos);
}

// A receiver's estimator set by hand is kept and not planned: with the floor
// set to the photon map, the bead (the only receiver left to plan) decides
// the rest, and every shape takes the photon map.
TEST(Planner, AReceiversEstimatorSetByHandIsKept) {
    const std::string toml = std::string(kCamera) + kFloor + kGlassBall + kBead + kLightAbove;
    const Scene scene = scene_from_string(toml);
    PassConfig config;
    config.caustic.estimator_auto = true;
    config.caustic.receivers = {{"floor", CausticEstimator::PhotonMap, "passes.toml", 2}};
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    const RenderPlan plan = make_plan(scene, config, pilot, PlanInputs{});
    EXPECT_EQ(plan.estimator, CausticEstimator::PhotonMap) << plan.table();
    EXPECT_TRUE(plan.caustic_receivers.empty());
    const std::vector<CausticEstimator> by_shape = estimators_by_shape(scene, plan.apply(config).caustic);
    EXPECT_EQ(by_shape[0], CausticEstimator::PhotonMap);
    EXPECT_EQ(by_shape[2], CausticEstimator::PhotonMap);
    EXPECT_EQ(row(plan, "texels per unit"), nullptr) << plan.table();
    // Every main receiver set by hand: none is planned an entry of its own.
    config.caustic.receivers = {{"floor", CausticEstimator::IllumMap, "passes.toml", 2},
                                {"bead", CausticEstimator::PhotonMap, "passes.toml", 3}};
    const RenderPlan both = make_plan(scene, config, pilot, PlanInputs{});
    EXPECT_TRUE(both.caustic_receivers.empty()) << both.table();
    EXPECT_EQ(row(both, "estimator on bead"), nullptr) << both.table();
    EXPECT_EQ(row(both, "estimator")->reason.rfind("elsewhere", 0), 0u) << both.table();
    // estimator = "pathtraced" set by hand, a receiver on the photon map:
    // its photons are planned all the same.
    PassConfig traced;
    traced.caustic.estimator = CausticEstimator::PathTraced;
    traced.caustic.receivers = {{"bead", CausticEstimator::PhotonMap, "passes.toml", 2}};
    PlanInputs hand;
    hand.free.estimator = false;
    const RenderPlan rest = make_plan(scene, traced, pilot, hand);
    EXPECT_NE(row(rest, "photon paths"), nullptr) << rest.table();
    // The bead set to texels by hand: the floor is planned alone and takes them.
    config.caustic.receivers = {{"bead", CausticEstimator::IllumMap, "passes.toml", 2}};
    const RenderPlan texels = make_plan(scene, config, pilot, PlanInputs{});
    EXPECT_EQ(texels.estimator, CausticEstimator::IllumMap) << texels.table();
    EXPECT_TRUE(texels.caustic_receivers.empty());
    EXPECT_NE(row(texels, "texels on bead"), nullptr) << texels.table();
}

// The floor of LargeFloorUnderAGlassGetsIlluminationMaps made glossy: the
// texels would hold only its Lambertian part, and from the point light the
// path tracer never finds the rest, so the photon map takes it.
std::string glossy_floor_scene(double ks) {
    return std::string(kCamera) + R"(
    [materials.cloth]
    type = "phong"
    diffuse = 0.3
    specular = )" + std::to_string(ks) + R"(
    exponent = 12
    [[shapes]]
    name = "floor"
    type = "quad"
    material = "cloth"
    vertices = [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]
    )" + kGlassBall + kLightAbove;
}

TEST(Planner, AGlossyFloorUnderAGlassGetsThePhotonMap) {
    const RenderPlan plan = plan_for(glossy_floor_scene(0.1));
    ASSERT_TRUE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::PhotonMap) << plan.table();
    const std::string& why = row(plan, "estimator")->reason;
    EXPECT_NE(why.find("25 %"), std::string::npos) << why;  // 0.1 / (0.3 + 0.1)
    EXPECT_NE(why.find("floor"), std::string::npos) << why;
}

TEST(Planner, AFloorWithANegligibleGlossyLobeKeepsIlluminationMaps) {
    const RenderPlan plan = plan_for(glossy_floor_scene(0.003));  // 1 % of its reflectance
    ASSERT_TRUE(plan.shoot);
    EXPECT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
}

TEST(Planner, IllumMapsSetOnAGlossyFloorUnderAPointLightAreWarnedOf) {
    const RenderPlan plan = plan_with_estimator(glossy_floor_scene(0.1), CausticEstimator::IllumMap);
    EXPECT_EQ(plan.estimator, CausticEstimator::IllumMap);
    ASSERT_EQ(plan.warnings.size(), 1u);
    EXPECT_NE(plan.warnings[0].find("caustic.estimator"), std::string::npos) << plan.warnings[0];
    EXPECT_NE(plan.warnings[0].find("floor"), std::string::npos) << plan.warnings[0];
    // The Lambertian floor: nothing to warn of.
    EXPECT_TRUE(plan_with_estimator(std::string(kCamera) + kFloor + kGlassBall + kLightAbove,
                                    CausticEstimator::IllumMap)
                    .warnings.empty());
}

TEST(Planner, ALightWhosePhotonsNeverReachASpecularSurfaceGetsNone) {
    // A second light, a spot aimed away from the glass.
    const std::string toml = std::string(kCamera) + kFloor + kGlassBall + kLightAbove + R"(
    [[lights]]
    type = "spot"
    position = [2, 1, 0]
    look_at = [3, 0, 0]
    intensity = 50.0
    cone_angle = 20
    )";
    const RenderPlan plan = plan_for(toml);
    ASSERT_TRUE(plan.shoot);
    ASSERT_EQ(plan.light_weights.size(), 2u);
    EXPECT_GT(plan.light_weights[0], 0.0f);
    EXPECT_EQ(plan.light_weights[1], 0.0f);
    ASSERT_NE(row(plan, "light 1"), nullptr);
    EXPECT_EQ(row(plan, "light 1")->choice, "no photons");
    // A named light's row says its name too (a glTF file's lights have theirs).
    std::string named = toml;
    named.insert(named.rfind("type = \"spot\""), "name = \"away\"\n    ");
    ASSERT_NE(row(plan_for(named), "light 1 \"away\""), nullptr);
}

TEST(Planner, AnExplicitEstimatorIsKept) {
    const RenderPlan plan = plan_with_estimator(
        std::string(kCamera) + kFloor + kGlassBall + kLightAbove, CausticEstimator::PhotonMap);
    EXPECT_EQ(plan.estimator, CausticEstimator::PhotonMap);
    PassConfig config;
    config.caustic.estimator = CausticEstimator::PhotonMap;
    EXPECT_EQ(plan.apply(config).caustic.estimator, CausticEstimator::PhotonMap);
}

TEST(Planner, ATimeLimitPlansBalancedRounds) {
    const RenderPlan plan =
        plan_for(std::string(kCamera) + kFloor + kGlassBall + kLightAbove, 8.0);
    ASSERT_TRUE(plan.shoot);
    EXPECT_TRUE(plan.rounds);
    EXPECT_GE(plan.first_passes, 1);
    EXPECT_TRUE(plan.apply(PassConfig{}).caustic.progressive);
}

// Under a time limit the first round traces at most a quarter of the
// limit's photon paths at the pilot's rate, whatever the radius wants: a
// pilot as slow as a loaded machine's (or a turntable's slices wanting
// many times the paths) otherwise had the first round's shooting take the
// whole limit, and the image one sample per pixel.
TEST(Planner, ATimeLimitCapsTheFirstRoundAtAQuarterOfItsPaths) {
    Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    scene.camera.scale_resolution(64.0);  // 4096 x 3072: a fine radius, many paths
    PassConfig config;
    ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    // The paths the radius wants: a target error's first round, at a
    // pilot rate too low to raise it.
    pilot.paths_per_second = 1.0;
    PlanInputs by_error;
    by_error.target_error = 0.01;
    const RenderPlan radius = make_plan(scene, config, pilot, by_error);
    ASSERT_TRUE(radius.shoot) << radius.table();
    const double wanted = static_cast<double>(radius.photons);
    ASSERT_GT(wanted, 5.0 * 65536.0) << radius.table();
    // A rate at which a quarter of 8 s affords a fifth of them.
    pilot.paths_per_second = wanted / 5.0 / (0.25 * 8.0);
    PlanInputs in;
    in.time_limit_seconds = 8.0;
    const RenderPlan timed = make_plan(scene, config, pilot, in);
    ASSERT_TRUE(timed.shoot && timed.rounds) << timed.table();
    EXPECT_NEAR(static_cast<double>(timed.photons), wanted / 5.0, 1.0) << timed.table();
    EXPECT_NE(timed.table().find("capped at 25 % of the time limit's paths"), std::string::npos) << timed.table();
    // At a rate that affords them, at least the radius's paths.
    pilot.paths_per_second *= 100.0;
    const RenderPlan fast = make_plan(scene, config, pilot, in);
    EXPECT_GE(static_cast<double>(fast.photons), wanted) << fast.table();
    EXPECT_EQ(fast.table().find("capped at"), std::string::npos) << fast.table();
}

// On a loaded machine the pilot's timings (milliseconds, which a
// time-shared core gives whole) are taken as many times longer as the
// process runs slower than its CPU time: the first round's cap and the
// first pass's estimate shrink and grow by that factor, and an idle
// machine's (a slowdown of 1) plan is as before.
TEST(Planner, ALoadedMachinesSlowdownScalesThePilotsTimings) {
    ScenePilot pilot;
    pilot.shoot_seconds = 0.1;
    pilot.paths_per_second = 3e6;
    pilot.sample_seconds = 2e-6;
    pilot.texel_seconds = 1e-8;
    pilot.texel_build_seconds = 0.01;
    ScenePilot loaded = pilot;
    scale_pilot_timings(loaded, 3.0);
    EXPECT_DOUBLE_EQ(loaded.shoot_seconds, 0.3);
    EXPECT_DOUBLE_EQ(loaded.paths_per_second, 1e6);
    EXPECT_DOUBLE_EQ(loaded.sample_seconds, 6e-6);
    EXPECT_DOUBLE_EQ(loaded.texel_seconds, 3e-8);
    EXPECT_DOUBLE_EQ(loaded.texel_build_seconds, 0.03);

    // Through the plan: a third of the first round's paths where the cap
    // binds, and a first pass three times as long.
    Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    scene.camera.scale_resolution(64.0);
    PassConfig config;
    ScenePilot measured = run_pilot(scene, config.shoot, config.gather, 1);
    measured.paths_per_second = 2e5;  // a cap of 0.25 * 8 s * 2e5 = 4e5 paths
    PlanInputs in;
    in.time_limit_seconds = 8.0;
    const RenderPlan fast = make_plan(scene, config, measured, in);
    scale_pilot_timings(measured, 3.0);
    const RenderPlan slow = make_plan(scene, config, measured, in);
    ASSERT_TRUE(fast.shoot && slow.shoot) << fast.table();
    EXPECT_NEAR(static_cast<double>(fast.photons), 4e5, 1.0) << fast.table();
    EXPECT_NEAR(static_cast<double>(slow.photons), 4e5 / 3.0, 1.0) << slow.table();
}

// The slowdown is the scheduler's: the time the main thread waited for a
// core over the time it ran (/proc/self/schedstat), not wall time over CPU
// time, which a cold disk, a launcher's start or another rank's load had
// raised (an idle 2-rank render planned as on a core shared three ways).
// An idle machine's, and a thread that has run too little to tell, give
// no slowdown at all.
TEST(Planner, TheSlowdownIsTheWaitForACore) {
    EXPECT_DOUBLE_EQ(cpu_contention(0.5, 1.0), 3.0);      // a third of a core
    EXPECT_DOUBLE_EQ(cpu_contention(0.5, 0.0), 1.0);      // idle
    EXPECT_DOUBLE_EQ(cpu_contention(0.01, 1.0), 1.0);     // too little run to tell
    EXPECT_DOUBLE_EQ(cpu_contention(0.5, 100.0), 4.0);    // at most 4
    EXPECT_DOUBLE_EQ(planning_slowdown(1.1), 1.0);        // an idle start-up's noise
    EXPECT_DOUBLE_EQ(planning_slowdown(1.3), 1.3);
    testing::TempDir dir;
    // Nanoseconds on the CPU, waiting to run, time slices.
    EXPECT_DOUBLE_EQ(cpu_contention(dir.write("loaded", "600000000 1200000000 180\n")), 3.0);
    EXPECT_DOUBLE_EQ(cpu_contention(dir.write("garbled", "x\n")), 1.0);
    EXPECT_DOUBLE_EQ(cpu_contention(dir.file("missing")), 1.0);
    // This process, which has run on an idle core or a loaded one: a
    // factor in [1, 4] either way.
    const double own = cpu_contention();
    EXPECT_GE(own, 1.0);
    EXPECT_LE(own, 4.0);
}

// A floor of two triangles is covered by the pilot as finely as the quad
// of the same corners (cells within each face of about 1/4096 of the
// mesh's area), is flat, and wants about as many photon paths: covered
// face by face it was lit all over, its density 25 times too low and its
// photon count as many times too high. The two cover the same photons by
// cells of different shapes (a 64 x 64 grid, 2 x 46^2 triangles), which
// the bounds allow for.
TEST(Planner, AFloorOfTwoTrianglesIsCoveredLikeTheQuad) {
    const char* kMeshFloor = R"(
    [[shapes]]
    name = "floor"
    type = "mesh"
    material = "white"
    positions = [-4, 0, -4, -4, 0, 4, 4, 0, 4, 4, 0, -4]
    indices = [0, 1, 2, 0, 2, 3]
)";
    const Scene quad = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    const Scene mesh = scene_from_string(std::string(kCamera) + kMeshFloor + kGlassBall + kLightAbove);
    PassConfig config;
    const ScenePilot q = run_pilot(quad, config.shoot, config.gather, 1);
    const ScenePilot m = run_pilot(mesh, config.shoot, config.gather, 1);
    const ReceiverPilot* qf = q.receiver(0);
    const ReceiverPilot* mf = m.receiver(0);
    ASSERT_TRUE(qf && mf);
    ASSERT_GT(qf->photons, 1000u);
    EXPECT_FALSE(mf->curved);
    EXPECT_LT(qf->lit_area, 0.25 * qf->area);
    EXPECT_NEAR(mf->lit_area / qf->lit_area, 1.0, 0.2);
    EXPECT_NEAR(mf->density_per_path / qf->density_per_path, 1.0, 0.2);
    EXPECT_DOUBLE_EQ(mf->lit_face_area, 64.0);  // both faces hold photons: their charts
    // The plans compared on coverage alone: the mesh's pilot takes the
    // quad's timings (each pilot's own, measured apart, moved the ratio
    // by up to a quarter on a loaded machine).
    ScenePilot mt = m;
    mt.shoot_seconds = q.shoot_seconds;
    mt.paths_per_second = q.paths_per_second;
    mt.sample_seconds = q.sample_seconds;
    mt.texel_seconds = q.texel_seconds;
    mt.texel_build_seconds = q.texel_build_seconds;
    mt.seconds = q.seconds;
    PlanInputs in;
    in.time_limit_seconds = 8.0;
    const RenderPlan qp = make_plan(quad, config, q, in), mp = make_plan(mesh, config, mt, in);
    EXPECT_NEAR(static_cast<double>(mp.photons) / static_cast<double>(qp.photons), 1.0, 0.25)
        << qp.table() << mp.table();
}

// A hand-set texel density is kept unless its build would not fit the time
// limit; then it is lowered to what a quarter of the time affords at the
// pilot's seconds per texel, with a warning.
TEST(Planner, AHandSetTexelDensityIsLoweredOnlyWhenItsBuildWouldOverrun) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    PassConfig config;
    config.caustic.estimator = CausticEstimator::IllumMap;
    config.illummap.texels_per_unit = 2000.0f;  // 256 M texels on the 8 x 8 floor
    ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    pilot.texel_seconds = 1e-6;
    PlanInputs in;
    in.free = PlanFreedom{false, false, false, true};
    in.time_limit_seconds = 10.0;  // affords 2.5 M texels
    const RenderPlan tight = make_plan(scene, config, pilot, in);
    ASSERT_EQ(tight.warnings.size(), 1u);
    const float lowered = tight.apply(config).illummap.texels_per_unit;
    EXPECT_NEAR(lowered, 2000.0 * std::sqrt(2.5e6 / 256e6), 0.02 * lowered);
    EXPECT_EQ(tight.apply(config).shoot.photons, config.shoot.photons);
    in.time_limit_seconds = 1e4;
    const RenderPlan ample = make_plan(scene, config, pilot, in);
    EXPECT_TRUE(ample.warnings.empty());
    EXPECT_EQ(ample.apply(config).illummap.texels_per_unit, 2000.0f);
}

// A back wall behind the glass ball, lit only by the light the ball
// reflects, faint and sparse.
const char* kBackWall = R"(
    [[shapes]]
    name = "wall"
    type = "quad"
    material = "white"
    vertices = [[-4, 0, -4], [4, 0, -4], [4, 4, -4], [-4, 4, -4]]
)";

// A faint glossy receiver beside the main one (the back wall, lit by the
// ball's reflection): from the point light its glossy caustic is found by
// photons only, so it takes the photon map though it is not a main
// receiver; a diffuse one keeps the texels.
TEST(Planner, AFaintGlossyReceiverUnderAPointLightTakesThePhotonMap) {
    const std::string glossy = R"(
    [materials.lacquer]
    type = "phong"
    diffuse = 0.3
    specular = 0.2
    exponent = 20
    [[shapes]]
    name = "wall"
    type = "quad"
    material = "lacquer"
    vertices = [[-4, 0, -4], [4, 0, -4], [4, 4, -4], [-4, 4, -4]]
    )";
    const RenderPlan plan = plan_for(std::string(kCamera) + kFloor + kGlassBall + kLightAbove + glossy);
    EXPECT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    ASSERT_NE(row(plan, "receiver wall"), nullptr) << plan.table();
    ASSERT_EQ(plan.caustic_receivers.size(), 1u) << plan.table();
    EXPECT_EQ(plan.caustic_receivers[0].name, "wall");
    EXPECT_NE(row(plan, "estimator on wall")->reason.find("point-like"), std::string::npos) << plan.table();
    const RenderPlan diffuse = plan_for(std::string(kCamera) + kFloor + kGlassBall + kLightAbove + kBackWall);
    EXPECT_TRUE(diffuse.caustic_receivers.empty()) << diffuse.table();
}

// The density the plan recorded for `shape` (plan.receivers, by name or
// "#N"), 0 where it recorded none.
float planned_texels(const Scene& scene, const RenderPlan& plan, uint32_t shape) {
    IllumMapConfig c;
    c.texels_per_unit = 0.0f;
    c.receivers = plan.receivers;
    return texels_by_shape(scene, c)[shape];
}

// Each receiver's texels from its own photons: the floor's bright caustic
// under the ball at its pixels' footprint, the wall's faint one at its
// splat radius, much coarser; the rest of the scene at the coarsest.
TEST(Planner, EachReceiverGetsTheTexelsItsOwnPhotonsNeed) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove + kBackWall);
    PassConfig config;
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    const RenderPlan plan = make_plan(scene, config, pilot, PlanInputs{});
    ASSERT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    const float floor = planned_texels(scene, plan, 0), wall = planned_texels(scene, plan, 2);
    EXPECT_GT(floor, 0.0f);
    EXPECT_GT(wall, 0.0f);
    EXPECT_LT(wall, 0.75f * floor) << plan.table();
    EXPECT_EQ(plan.texels_per_unit, std::min(floor, wall));
    ASSERT_NE(row(plan, "texels on wall"), nullptr) << plan.table();
    EXPECT_NE(row(plan, "texels on wall")->reason.find("splat radii"), std::string::npos) << plan.table();
    EXPECT_NE(row(plan, "texels on floor")->reason.find("pixel footprints"), std::string::npos) << plan.table();
    const std::vector<float> applied = texels_by_shape(scene, plan.apply(config).illummap);
    EXPECT_EQ(applied[0], floor);
    EXPECT_EQ(applied[1], plan.texels_per_unit);  // the ball: no photons of its own
    EXPECT_EQ(applied[2], wall);
    // The configuration printed (stats.json) names them: it renders the
    // same densities again.
    const PassConfig printed = PassConfig::load(
        std::nullopt, {PassConfig::ConfigLayer{"stats.json", plan.apply(config).to_toml()}}, {});
    const std::vector<float> again = texels_by_shape(scene, printed.illummap);
    for (size_t i = 0; i < applied.size(); ++i) EXPECT_FLOAT_EQ(again[i], applied[i]) << "shape " << i;
}

// A receiver's density set by hand is kept and counted; the others are
// still planned; a name the scene lacks fails, naming the entry.
TEST(Planner, AReceiverSetByHandKeepsItsDensity) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove + kBackWall);
    PassConfig config;
    config.illummap.receivers = {{"wall", 3.0f, "passes.toml", 2}};
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    const RenderPlan plan = make_plan(scene, config, pilot, PlanInputs{});
    ASSERT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    EXPECT_EQ(planned_texels(scene, plan, 2), 0.0f);
    EXPECT_GT(planned_texels(scene, plan, 0), 3.0f);
    ASSERT_NE(row(plan, "texels on wall"), nullptr) << plan.table();
    EXPECT_NE(row(plan, "texels on wall")->reason.find("set in the configuration"), std::string::npos);
    const std::vector<float> applied = texels_by_shape(scene, plan.apply(config).illummap);
    EXPECT_EQ(applied[2], 3.0f);
    EXPECT_EQ(applied[0], planned_texels(scene, plan, 0));

    config.illummap.receivers = {{"wal", 3.0f, "passes.toml", 2}};
    EXPECT_THROW(make_plan(scene, config, pilot, PlanInputs{}), InputError);
    testing::TempDir dir;
    const std::string file =
        dir.write("glass/scene.toml", std::string(kCamera) + kFloor + kGlassBall + kLightAbove + kBackWall);
    dir.write("glass/passes.toml", "[gather]\nspp = 1\n[illummap]\nreceivers = { wal = 3 }\n");
    for (const std::string& args : {"plan " + file, "render " + file + " --out " + dir.file("out")}) {
        const testing::RunResult r = testing::run_caustica(args);
        EXPECT_EQ(r.status, 2) << r.output;
        EXPECT_NE(r.output.find("passes.toml:4: illummap.receivers.wal: no shape of the scene is "
                                "named \"wal\" (shapes: floor, ball, wall)"),
                  std::string::npos)
            << r.output;
    }
    EXPECT_FALSE(std::filesystem::exists(dir.file("out")));
}

// Hand-set receivers that fill the cap leave the planned ones as fine as
// they would be alone (not finer); a time limit that cannot afford them
// lowers them, with a warning; and a hand-set texels_per_unit already at
// its floor of 1 still has the receivers set with it lowered.
TEST(Planner, HandSetReceiversAreCountedAndLoweredWithTheTime) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove + kBackWall);
    PassConfig config;
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    const RenderPlan alone = make_plan(scene, config, pilot, PlanInputs{});
    // 64 m^2 at 5000 per unit: 1.6e9 texels, the whole cap of a side.
    config.illummap.receivers = {{"floor", 5000.0f, "passes.toml", 2}};
    const RenderPlan full = make_plan(scene, config, pilot, PlanInputs{});
    ASSERT_EQ(full.estimator, CausticEstimator::IllumMap) << full.table();
    EXPECT_GT(planned_texels(scene, full, 2), 0.0f);
    EXPECT_FLOAT_EQ(planned_texels(scene, full, 2), planned_texels(scene, alone, 2)) << full.table();
    EXPECT_EQ(texels_by_shape(scene, full.apply(config).illummap)[0], 5000.0f);

    ScenePilot timed = pilot;
    timed.texel_seconds = 1e-6;
    timed.texel_build_seconds = 0.0;
    PlanInputs in;
    in.time_limit_seconds = 10.0;  // rounds' builds: 0.1 x 10 s / 8 = 125 000 texels
    const RenderPlan tight = make_plan(scene, config, timed, in);
    ASSERT_EQ(tight.estimator, CausticEstimator::IllumMap) << tight.table();
    ASSERT_EQ(tight.warnings.size(), 1u) << tight.table();
    EXPECT_NE(tight.warnings[0].find("illummap.receivers make"), std::string::npos) << tight.warnings[0];
    const float lowered = texels_by_shape(scene, tight.apply(config).illummap)[0];
    // Half the cap for the hand-set ones: 62 500 texels over 64 m^2.
    EXPECT_NEAR(lowered, std::sqrt(62500.0 / 64.0), 0.02 * lowered) << tight.table();

    PassConfig hand;
    hand.caustic.estimator = CausticEstimator::IllumMap;
    hand.illummap.texels_per_unit = 1.0f;
    hand.illummap.receivers = config.illummap.receivers;
    in.free = PlanFreedom{false, false, false, true};
    const RenderPlan budget = make_plan(scene, hand, timed, in);
    ASSERT_EQ(budget.warnings.size(), 1u) << budget.table();
    const std::vector<float> applied = texels_by_shape(scene, budget.apply(hand).illummap);
    // One build's 2.5 M texels over the floor's 64 m^2.
    EXPECT_NEAR(applied[0], std::sqrt(2.5e6 / 64.0), 0.03 * applied[0]) << budget.table();
    EXPECT_EQ(applied[2], 1.0f);
}

// Shapes of one name get their own densities, recorded by index ("#N"),
// so that the configuration printed renders them again.
TEST(Planner, ReceiversOfOneNameAreRecordedByIndex) {
    const Scene scene = scene_from_string(std::string(kCamera) + R"(
    [[shapes]]
    name = "floor"
    type = "quad"
    material = "white"
    vertices = [[-4, 0, -4], [-4, 0, 4], [0, 0, 4], [0, 0, -4]]
    [[shapes]]
    name = "floor"
    type = "quad"
    material = "white"
    vertices = [[0, 0, -4], [0, 0, 4], [4, 0, 4], [4, 0, -4]]
    )" + kGlassBall + kLightAbove);
    PassConfig config;
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    const RenderPlan plan = make_plan(scene, config, pilot, PlanInputs{});
    ASSERT_EQ(plan.estimator, CausticEstimator::IllumMap) << plan.table();
    const PassConfig applied = plan.apply(config);
    const std::string text = applied.to_toml();
    // (Quoted keys, in double quotes as every string printed: "#0".)
    EXPECT_NE(text.find("\"#0\" = "), std::string::npos) << text;
    EXPECT_NE(text.find("\"#1\" = "), std::string::npos) << text;
    const PassConfig printed =
        PassConfig::load(std::nullopt, {PassConfig::ConfigLayer{"stats.json", text}}, {});
    const std::vector<float> want = texels_by_shape(scene, applied.illummap);
    const std::vector<float> again = texels_by_shape(scene, printed.illummap);
    ASSERT_EQ(want.size(), 3u);
    for (size_t i = 0; i < want.size(); ++i) EXPECT_FLOAT_EQ(again[i], want[i]) << "shape " << i;
    config.illummap.receivers = {{"#3", 10.0f, "passes.toml", 7}};
    try {
        make_plan(scene, config, pilot, PlanInputs{});
        ADD_FAILURE() << "no error for #3 of 3 shapes";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("passes.toml:7: illummap.receivers.#3: the scene has "
                                             "no shape #3 (it has 3, #0 to #2)"),
                  std::string::npos)
            << e.what();
    }
}

// A time limit of days plans no more photon paths than the shooting pass
// takes (its configuration would be refused).
TEST(Planner, AHugeTimeLimitPlansAValidPhotonCount) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    PassConfig config;
    const ScenePilot pilot = run_pilot(scene, config.shoot, config.gather, 1);
    PlanInputs in;
    in.time_limit_seconds = 1e6;
    const RenderPlan plan = make_plan(scene, config, pilot, in);
    ASSERT_TRUE(plan.shoot);
    EXPECT_LE(plan.photons, ShootingConfig::kMaxPhotons);
    EXPECT_NO_THROW(plan.apply(config).shoot.validate());
}

TEST(Planner, ThePilotIsDeterministic) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    PassConfig config;
    const ScenePilot a = run_pilot(scene, config.shoot, config.gather, 3);
    const ScenePilot b = run_pilot(scene, config.shoot, config.gather, 3);
    ASSERT_EQ(a.receivers.size(), b.receivers.size());
    for (size_t i = 0; i < a.receivers.size(); ++i) {
        EXPECT_EQ(a.receivers[i].photons, b.receivers[i].photons);
        EXPECT_EQ(a.receivers[i].flux, b.receivers[i].flux);
        EXPECT_EQ(a.receivers[i].pixel_footprint, b.receivers[i].pixel_footprint);
    }
}

// Under a deadline the shooting pass traces a prefix of its paths and
// divides the powers by that count: the same total flux as a full pass,
// within the noise of the smaller one.
TEST(ShootingDeadline, StopsEarlyWithTheFluxUnchanged) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    ShootingConfig shoot;
    shoot.photons = 400'000;
    ShootStats full_stats;
    const PhotonList full = ShootingPass(scene, shoot, 7).run(&full_stats);
    shoot.photons = ShootingConfig::kMaxPhotons;  // far more than fits before the deadline
    ShootControl control;
    control.deadline = std::chrono::steady_clock::now();  // already passed: one batch only
    ShootStats cut_stats;
    const PhotonList cut = ShootingPass(scene, shoot, 7).run(&cut_stats, control);
    EXPECT_LT(cut_stats.paths_emitted, shoot.photons);
    EXPECT_GT(cut_stats.paths_emitted, 0u);
    EXPECT_EQ(cut.paths_emitted, cut_stats.paths_emitted);
    ASSERT_GT(cut.photons.size(), 1000u);
    // The relative standard error of a total flux over n photons of nearly
    // equal power is about 1 / sqrt(n) times their spread; 5 sigma of the
    // smaller pass, with a spread of powers of at most 1 (measured 0.3).
    const double a = full.total_power().luminance(), b = cut.total_power().luminance();
    EXPECT_NEAR(b / a, 1.0, 5.0 / std::sqrt(static_cast<double>(cut.photons.size())));
}

TEST(ShootingDeadline, ReportsProgressBetweenBatches) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    ShootingConfig shoot;
    shoot.photons = 100'000;
    ShootControl control;
    uint64_t last = 0;
    int calls = 0;
    control.progress = [&](uint64_t done, uint64_t planned, double) {
        EXPECT_EQ(planned, shoot.photons);
        EXPECT_GT(done, last);
        last = done;
        ++calls;
    };
    ShootStats stats;
    (void)ShootingPass(scene, shoot, 7).run(&stats, control);
    EXPECT_GE(calls, 1);
    EXPECT_EQ(last, shoot.photons);
    EXPECT_EQ(stats.paths_emitted, shoot.photons);
}

// The glass scene rendered with these passes under --time-limit 2: the run
// and its wall time.
struct TimedRender {
    testing::RunResult run;
    double wall = 0.0;
};
TimedRender render_glass_in_two_seconds(testing::TempDir& dir, const std::string& passes) {
    const std::string scene =
        dir.write("glass/scene.toml", std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    dir.write("glass/passes.toml", passes);
    const auto start = std::chrono::steady_clock::now();
    TimedRender t;
    t.run = testing::run_caustica("render " + scene + " --time-limit 2 --out " + dir.file("out"));
    t.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return t;
}

// The time limit covers a hand-set photon count that would take minutes:
// the shooting pass stops at its deadline and the render, files written,
// ends near the limit. (A timing, with a tolerance far above the contract's
// 3 % + 0.5 s, so that a loaded machine does not fail it.)
// A render whose time left after the pilot cannot hold every pixel's
// first sample is refused then, naming --time-limit, before any pass (on a
// loaded core a 2 s limit left 0.3 s after loading and planning, and the
// render took 3.8 s). Here the limit is gone by the time the plan is made.
TEST(TimeLimit, ARenderThePilotFindsOutOfTimeIsRefused) {
    const Scene scene = scene_from_string(std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    const PassConfig config = PassConfig::load(std::nullopt, {});
    RenderControl control;
    control.time_limit_seconds = 1e-3;
    try {
        (void)render_scene(scene, config, 1, control);
        FAIL() << "rendered in 1 ms";
    } catch (const InputError& e) {
        EXPECT_EQ(e.key(), "--time-limit") << e.what();
        EXPECT_NE(e.message().find("cannot be kept"), std::string::npos) << e.what();
    }
}

// A scene that takes longer to load than the limit allows is refused when
// too little of the limit is left, not when loading ends (a 1.2 M-triangle
// glTF took 7.7 s to load under --time-limit 3, and was refused then):
// here a mesh of 2 M triangles against a limit of 0.2 s. The message says
// what the time went on; no output is written.
TEST(TimeLimit, ASceneThatLoadsPastTheLimitIsRefusedWithinIt) {
    testing::TempDir dir;
    constexpr int n = 1000;  // n x n quads
    std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string((n + 1) * (n + 1)) +
                      "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                      std::to_string(2 * n * n) + "\nproperty list uchar int vertex_indices\nend_header\n";
    const auto put = [&ply](const void* p, size_t bytes) { ply.append(static_cast<const char*>(p), bytes); };
    for (int j = 0; j <= n; ++j) {
        for (int i = 0; i <= n; ++i) {
            const float v[3] = {float(i) / n - 0.5f, 0.0f, float(j) / n - 0.5f};
            put(v, sizeof v);
        }
    }
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            for (const std::array<int, 3>& t : {std::array<int, 3>{a, c, b}, std::array<int, 3>{b, c, d}}) {
                const uint8_t three = 3;
                put(&three, 1);
                put(t.data(), 12);
            }
        }
    }
    dir.write("big/floor.ply", ply);
    const std::string scene = dir.write(
        "big/scene.toml", std::string(kCamera) + kLightAbove +
                              "[[shapes]]\ntype = \"mesh\"\nmaterial = \"white\"\nfile = \"floor.ply\"\n");
    const auto start = std::chrono::steady_clock::now();
    const testing::RunResult r = testing::run_caustica("render " + scene + " --time-limit 0.2 --out " + dir.file("out"));
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("--time-limit: 0.2 s cannot be kept"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("while loading the scene"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out/big.exr")));
    // Loading it whole takes several times the limit; the refusal comes
    // within it, with a tolerance for a loaded test machine.
    EXPECT_LT(wall, 0.2 + 1.0) << r.output;
}

TEST(TimeLimit, CoversAShootingPassThatWouldTakeMinutes) {
    testing::TempDir dir;
    const auto [r, wall] = render_glass_in_two_seconds(
        dir, "[shoot]\nphotons = 200_000_000\n[caustic]\nestimator = \"photonmap\"\n");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("the time limit stopped the shooting pass"), std::string::npos)
        << r.output;
    EXPECT_LT(wall, 2.0 * 1.5 + 1.0) << r.output;
}

// A hand-set texel density whose maps would take longer to build than the
// time limit allows is sized down before the build: the render keeps its
// deadline (generous tolerance: a test machine may be loaded).
TEST(TimeLimit, SizesDownAHandSetTexelDensityThatWouldOverrun) {
    testing::TempDir dir;
    const auto [r, wall] = render_glass_in_two_seconds(
        dir, "[shoot]\nphotons = 2_000_000\n[caustic]\nestimator = \"illummap\"\n"
             "[illummap]\ntexels_per_unit = 1000\nmax_texels = 70_000_000\n");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("texels_per_unit = 1000 makes 64 M texels"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("lowered to"), std::string::npos) << r.output;
    EXPECT_LT(wall, 2.0 * 1.5 + 1.0) << r.output;
}

// "auto" keys: the render runs the pilot, logs the plan and records it in
// stats.json, and the configuration recorded is the one rendered.
TEST(TimeLimit, AutoKeysArePlannedAndRecorded) {
    testing::TempDir dir;
    const std::string scene =
        dir.write("glass/scene.toml", std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    dir.write("glass/passes.toml",
              "[shoot]\nphotons = \"auto\"\n[caustic]\nestimator = \"auto\"\n"
              "[illummap]\ntexels_per_unit = \"auto\"\n[gather]\nspp = 2\n");
    const testing::RunResult r = testing::run_caustica("render " + scene + " --out " + dir.file("out"));
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("plan: estimator: illummap"), std::string::npos) << r.output;
    const std::string stats = testing::read_text(dir.file("out/glass.stats.json"));
    EXPECT_NE(stats.find("\"plan\""), std::string::npos);
    EXPECT_NE(stats.find("\"estimator\": \"illummap\""), std::string::npos) << stats;
    EXPECT_EQ(stats.find("\"auto\""), std::string::npos) << "the rendered configuration has values";
}

// Without a time limit the plan counts rays, not seconds: the same plan and
// the same image for a seed with one thread and with two.
TEST(TimeLimit, AnUntimedPlanIsTheSameForAnyThreadCount) {
    testing::TempDir dir;
    const std::string scene =
        dir.write("glass/scene.toml", std::string(kCamera) + kFloor + kGlassBall + kLightAbove);
    dir.write("glass/passes.toml", "[gather]\nspp = 2\n");
    std::vector<float> pixels[2];
    for (int t = 0; t < 2; ++t) {
        const std::string out = dir.file("out" + std::to_string(t));
        const testing::RunResult r = testing::run_caustica("render " + scene + " --threads " +
                                                           std::to_string(t + 1) + " --out " + out);
        ASSERT_EQ(r.status, 0) << r.output;
        EXPECT_NE(r.output.find("plan: photon paths"), std::string::npos) << r.output;
        const LayeredImage image = read_image(out + "/glass.exr");
        ASSERT_NE(image.find(""), nullptr);
        pixels[t] = image.find("")->rgb;
    }
    EXPECT_EQ(pixels[0], pixels[1]);
}

}  // namespace
}  // namespace caustica
