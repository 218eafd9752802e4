// Rendering across processes (core/distributed.h): `mpirun -np N caustica
// render` writes the image a single process writes, bit for bit, for a
// fixed seed: every layer of the EXR, with illumination maps and light
// groups on 2 ranks, and progressive photon mapping on 3 (more ranks than
// cores: oversubscribed). Only rank 0 writes; stats.json counts the ranks.
// A time limit or a target error is kept in rounds the ranks run alike.
// Skipped when the build has no MPI or mpirun is not installed.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/distributed.h"
#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::TempDir;

bool have_mpirun() { return std::system("command -v mpirun > /dev/null 2>&1") == 0; }

// mpirun as any user (CI runs as root) on as many slots as asked; ended
// after 2 minutes (status 124), so that ranks that part ways and wait for
// each other in different collectives fail the test instead of hanging it.
std::string mpirun(int ranks) {
    return "timeout -k 5 120 mpirun --allow-run-as-root --oversubscribe -np " + std::to_string(ranks) + " ";
}

const char* kScene = R"(
[camera]
position = [0, 2.6, 2.4]
look_at = [0, 0.2, 0]
fov_y = 45
resolution = [40, 30]
[materials.white]
type = "diffuse"
albedo = 0.7
[materials.glass]
type = "dielectric"
ior = 1.5
[[shapes]]
type = "quad"
name = "floor"
material = "white"
vertices = [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]]
[[shapes]]
type = "sphere"
material = "glass"
center = [0, 0.5, 0]
radius = 0.4
[[lights]]
type = "point"
name = "key"
position = [-1, 2, 0]
power = 20
[[lights]]
type = "sphere"
name = "fill"
center = [1, 2, 0.5]
radius = 0.1
power = 10
)";

void expect_same_images(const std::string& a, const std::string& b) {
    const LayeredImage x = read_image(a), y = read_image(b);
    ASSERT_EQ(x.width, y.width);
    ASSERT_EQ(x.height, y.height);
    ASSERT_EQ(x.layers.size(), y.layers.size());
    for (size_t k = 0; k < x.layers.size(); ++k) {
        SCOPED_TRACE("layer \"" + x.layers[k].name + "\"");
        EXPECT_EQ(x.layers[k].name, y.layers[k].name);
        ASSERT_EQ(x.layers[k].rgb.size(), y.layers[k].rgb.size());
        size_t differ = 0;
        for (size_t i = 0; i < x.layers[k].rgb.size(); ++i) differ += x.layers[k].rgb[i] != y.layers[k].rgb[i];
        EXPECT_EQ(differ, 0u) << "values that differ";
    }
}

// kScene with the camera's shutter, the glass sphere moving and the
// camera too (motion blur, docs/motion.md): the photon paths' slices of
// the shutter follow their indices, and each slice's paths are summed over
// the ranks.
std::string moving_scene() {
    std::string s = kScene;
    s.replace(s.find("resolution = [40, 30]"), 21,
              "resolution = [40, 30]\nshutter = [0, 1]\nmotion = [{ time = 0, position = [0, 2.6, 2.4], look_at = [0, "
              "0.2, 0] }, { time = 1, position = [0.3, 2.6, 2.4], look_at = [0, 0.2, 0] }]");
    s.replace(s.find("radius = 0.4"), 12,
              "radius = 0.4\n[shapes.motion]\nkeyframes = [{ time = 0 }, { time = 1, translate = [0.4, 0, 0] }]");
    return s;
}

struct Case {
    const char* name;
    int ranks;
    const char* settings;
    bool moving = false;
};

class MpiRender : public ::testing::TestWithParam<Case> {};

TEST_P(MpiRender, IsTheSingleProcessImageBitForBit) {
    if (!dist::built_with_mpi()) GTEST_SKIP() << "built without MPI (CAUSTICA_MPI)";
    if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed";
    const Case& c = GetParam();
    TempDir dir;
    const std::string scene = dir.write("scene.toml", c.moving ? moving_scene() : std::string(kScene));
    const std::string args = "render " + scene + " --seed 11 --quiet " + c.settings;
    const auto one = testing::run_caustica(args + " --out " + dir.file("one"));
    ASSERT_EQ(one.status, 0) << one.output;
    const auto many =
        testing::run_command(mpirun(c.ranks) + CAUSTICA_BINARY + " " + args + " --out " + dir.file("many"));
    ASSERT_EQ(many.status, 0) << many.output;
    expect_same_images(dir.file("one/" + dir.path().filename().string() + ".exr"),
                       dir.file("many/" + dir.path().filename().string() + ".exr"));
    const nlohmann::json stats =
        nlohmann::json::parse(testing::read_text(dir.file("many/" + dir.path().filename().string() + ".stats.json")));
    EXPECT_EQ(stats["mpi"]["ranks"], c.ranks);
    EXPECT_GT(stats["mpi"]["bytes_moved"].get<uint64_t>(), 0u);
    EXPECT_EQ(stats["photons"]["stored"],
              nlohmann::json::parse(testing::read_text(dir.file("one/" + dir.path().filename().string() + ".stats.json")))["photons"]["stored"]);
}

INSTANTIATE_TEST_SUITE_P(
    Renders, MpiRender,
    ::testing::Values(Case{"illummap_groups", 2,
                           "--set caustic.estimator=illummap --set shoot.photons=60000 --set gather.spp=4 "
                           "--set 'output.light_groups=\"each\"' --set 'output.layers=[\"albedo\", \"variance\", \"radius\"]'"},
                      Case{"progressive_photonmap", 3,
                           "--set caustic.estimator=photonmap --set caustic.progressive=true "
                           "--set caustic.iterations=3 --set shoot.photons=30000 --set caustic.iteration_spp=2"},
                      Case{"motion_blur", 2,
                           "--set caustic.estimator=photonmap --set shoot.photons=60000 --set gather.spp=4 "
                           "--set shoot.time_slices=8",
                           true}),
    [](const auto& p) { return std::string(p.param.name); });

// Under a time limit the ranks plan from the slowest rank's timings and
// run the same balanced rounds, the deadline the slowest rank's
// (passes/render_schedule.cpp): the render keeps the limit, runs several
// rounds, and its image is the single process's within noise (the mean of
// the per-pixel differences within 5 of its standard errors). A target
// error is kept alike.
TEST(MpiRender, KeepsATimeLimitInSynchronisedRounds) {
    if (!dist::built_with_mpi()) GTEST_SKIP() << "built without MPI (CAUSTICA_MPI)";
    if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed";
    TempDir dir;
    const std::string scene = dir.write("scene.toml", kScene);
    const std::string name = dir.path().filename().string();
    const std::string args = "render " + scene + " --seed 5 --quiet --time-limit 4 --set shoot.photons=auto";
    const auto many = testing::run_command(mpirun(2) + CAUSTICA_BINARY + " " + args + " --out " + dir.file("many"));
    ASSERT_EQ(many.status, 0) << many.output;
    const auto one = testing::run_caustica(args + " --out " + dir.file("one"));
    ASSERT_EQ(one.status, 0) << one.output;
    const nlohmann::json stats = nlohmann::json::parse(testing::read_text(dir.file("many/" + name + ".stats.json")));
    EXPECT_EQ(stats["mpi"]["ranks"], 2);
    EXPECT_LE(stats["total_seconds"].get<double>(), 4.0) << "the limit kept";
    ASSERT_TRUE(stats.contains("rounds"));
    EXPECT_GE(stats["rounds"].size(), 2u) << "balanced rounds, sized alike on both ranks";
    const LayeredImage a = read_image(dir.file("many/" + name + ".exr"));
    const LayeredImage b = read_image(dir.file("one/" + name + ".exr"));
    ASSERT_EQ(a.layers[0].rgb.size(), b.layers[0].rgb.size());
    testing::RunningStats d;
    for (size_t i = 0; i < a.layers[0].rgb.size(); ++i) {
        ASSERT_TRUE(std::isfinite(a.layers[0].rgb[i]));
        d.add(static_cast<double>(a.layers[0].rgb[i]) - static_cast<double>(b.layers[0].rgb[i]));
    }
    EXPECT_LT(std::abs(d.mean), 5.0 * d.standard_error()) << "mean difference " << d.mean;

    // Progressive photon mapping, iterations until the deadline: the first
    // iteration's radii from the whole image, the stop the slowest rank's.
    const auto progressive = testing::run_command(
        mpirun(2) + CAUSTICA_BINARY + " render " + scene +
        " --seed 5 --quiet --time-limit 3 --set caustic.estimator=photonmap --set caustic.progressive=true"
        " --set shoot.photons=20000 --out " + dir.file("progressive"));
    ASSERT_EQ(progressive.status, 0) << progressive.output;
    const nlohmann::json p =
        nlohmann::json::parse(testing::read_text(dir.file("progressive/" + name + ".stats.json")));
    EXPECT_LE(p["total_seconds"].get<double>(), 3.0);
    EXPECT_GE(p["caustic"]["iterations"].get<int>(), 2);

    const auto target = testing::run_command(mpirun(2) + CAUSTICA_BINARY + " render " + scene +
                                             " --seed 5 --quiet --target-error 0.05 --set shoot.photons=auto --out " +
                                             dir.file("target"));
    ASSERT_EQ(target.status, 0) << target.output;
    const nlohmann::json t = nlohmann::json::parse(testing::read_text(dir.file("target/" + name + ".stats.json")));
    ASSERT_TRUE(t.contains("rounds"));
    EXPECT_GE(t["rounds"].size(), 1u);
}

// A rank whose command line is wrong (its scene missing on its node) ends
// every rank, which waited for it forever; and ranks given different seeds
// are refused, whose image was neither seed's.
TEST(MpiRender, ARanksOwnMistakeEndsEveryRank) {
    if (!dist::built_with_mpi()) GTEST_SKIP() << "built without MPI (CAUSTICA_MPI)";
    if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed";
    TempDir dir;
    const std::string scene = dir.write("scene.toml", kScene);
    const std::string mpmd = "timeout -k 5 60 mpirun --allow-run-as-root --oversubscribe ";
    const auto missing = testing::run_command(
        mpmd + "-np 1 " + CAUSTICA_BINARY + " render " + scene + " --quiet --out " + dir.file("a") + " : -np 1 " +
        CAUSTICA_BINARY + " render " + dir.file("nosuch.toml") + " --quiet --out " + dir.file("a"));
    EXPECT_NE(missing.status, 0) << missing.output;
    EXPECT_NE(missing.status, 124) << "a rank waited for the one that failed: " << missing.output;
    EXPECT_NE(missing.output.find("nosuch.toml"), std::string::npos) << missing.output;
    const auto seeds = testing::run_command(
        mpmd + "-np 1 " + CAUSTICA_BINARY + " render " + scene + " --quiet --set gather.spp=2 --out " +
        dir.file("b") + " : -np 1 " + CAUSTICA_BINARY + " render " + scene +
        " --quiet --set gather.spp=2 --seed 5 --out " + dir.file("b"));
    EXPECT_NE(seeds.status, 0) << seeds.output;
    EXPECT_NE(seeds.status, 124) << seeds.output;
    EXPECT_NE(seeds.output.find("different seeds (--seed)"), std::string::npos) << seeds.output;
}

}  // namespace
}  // namespace caustica
