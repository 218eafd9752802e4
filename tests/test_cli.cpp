// The command line as a user meets it: exit status 2 and a clear message for
// bad input, outputs written atomically, --set overrides checked.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::TempDir;

using testing::RunResult;

RunResult run(const std::string& args) { return testing::run_caustica(args); }

const char* const kScene = testing::kPointLitRoom;

TEST(Cli, RendersAllOutputs) {
    TempDir dir;
    const std::string scene = dir.write("room/scene.toml", kScene);
    const RunResult r = run("render " + scene + " --out " + dir.file("out") +
                            " --set gather.spp=2 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* f : {"room.exr", "room.combined.png", "room.direct.png", "room.caustic.png",
                          "room.stats.json"}) {
        EXPECT_TRUE(std::filesystem::exists(dir.file("out/") + f)) << f;
    }
    const LayeredImage image = read_image(dir.file("out/room.exr"));
    EXPECT_EQ(image.width, 16);
    EXPECT_TRUE(image.find("") && image.find("direct") && image.find("indirect") &&
                image.find("emission") && image.find("caustic"));
    EXPECT_NE(read_image_attribute(dir.file("out/room.exr"), "caustica:config").find("spp = 2"),
              std::string::npos);
    std::ifstream stats(dir.file("out/room.stats.json"));
    const std::string text((std::istreambuf_iterator<char>(stats)), {});
    for (const char* key : {"\"passes\"", "\"gather\"", "\"seconds\"", "\"rays\"", "\"traced\"",
                            "\"spp\": 2", "\"config\""}) {
        EXPECT_NE(text.find(key), std::string::npos) << key;
    }
    // No temporary file is left behind.
    for (const auto& e : std::filesystem::directory_iterator(dir.file("out"))) {
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
    }
}

const char* kGlassScene = R"([camera]
position = [0, 1, 3.6]
look_at = [0, 1, 0]
fov_y = 38
resolution = [32, 32]
[materials.white]
type = "diffuse"
albedo = 0.75
[materials.glass]
type = "dielectric"
ior = 1.5
[[shapes]]
type = "quad"
material = "white"
vertices = [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]
[[shapes]]
type = "sphere"
material = "glass"
center = [0.35, 0.4, 0.15]
radius = 0.4
[[lights]]
type = "sphere"
center = [-0.3, 1.7, -0.1]
radius = 0.08
radiance = 100
)";

TEST(Cli, RendersTheMapsAndTheirComparisonLayers) {
    TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kGlassScene);
    const RunResult r = run("render " + scene + " --out " + dir.file("out") +
                            " --set caustic.estimator=illummap" +
                            " --set caustic.compare=[photonmap,pathtraced]" +
                            " --set shoot.photons=200000 --set gather.spp=4 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const LayeredImage image = read_image(dir.file("out/glass.exr"));
    for (const char* layer : {"", "emission", "direct", "indirect", "caustic", "caustic_photonmap",
                              "caustic_pathtraced"}) {
        ASSERT_TRUE(image.find(layer)) << layer;
    }
    EXPECT_FALSE(image.find("caustic_illummap")) << "the selected estimator is the caustic layer";
    const auto& combined = image.find("")->rgb;
    const auto& caustic = image.find("caustic")->rgb;
    double caustic_lower = 0.0, caustic_upper = 0.0;
    for (size_t i = 0; i < combined.size(); ++i) {
        float sum = 0.0f;
        for (const char* layer : {"emission", "direct", "indirect", "caustic"}) {
            const float v = image.find(layer)->rgb[i];
            ASSERT_TRUE(std::isfinite(v));
            sum += v;
        }
        EXPECT_NEAR(combined[i], sum, 1e-5f * std::max(1.0f, sum));
        ((i / 3) / 32 >= 24 ? caustic_lower : caustic_upper) += caustic[i];
    }
    // The caustic lies on the floor under the sphere: the image's lowest rows.
    EXPECT_GT(caustic_lower, 0.0);
    EXPECT_GT(caustic_lower, 2.0 * caustic_upper);
    std::ifstream stats(dir.file("out/glass.stats.json"));
    const std::string text((std::istreambuf_iterator<char>(stats)), {});
    for (const char* key : {"\"emitted\": 200000", "\"stored\"", "\"photon_map_bytes\"",
                            "\"illumination_map_bytes\"", "\"shoot\"", "\"texels\""}) {
        EXPECT_NE(text.find(key), std::string::npos) << key;
    }
}

// The reference preset through the command line: progressive iterations
// until the time limit, two halves and their noise in stats.json, the
// diagnostic layers asked for, and no PNG with output.png = false.
TEST(Cli, ReferencePresetRecordsItsNoiseAndDiagnostics) {
    TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kGlassScene);
    const RunResult r = run("render " + scene + " --out " + dir.file("out") +
                            " --preset reference --time-limit 3 --set shoot.photons=20000" +
                            " --set output.layers=[illummap_texels,photon_density,radius,albedo,variance]" +
                            " --set output.png=false --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const LayeredImage image = read_image(dir.file("out/glass.exr"));
    for (const char* layer : {"", "caustic", "illummap_texels", "photon_density", "radius",
                              "albedo", "variance", "noise"}) {
        const ImageLayer* l = image.find(layer);
        ASSERT_TRUE(l) << layer;
        for (float v : l->rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << layer;
    }
    EXPECT_FALSE(std::filesystem::exists(dir.file("out/glass.combined.png")));
    std::ifstream in(dir.file("out/glass.stats.json"));
    const nlohmann::json stats = nlohmann::json::parse(in);
    EXPECT_TRUE(stats["caustic"]["progressive"].get<bool>());
    EXPECT_GE(stats["caustic"]["iterations"].get<int>(), 4) << "two halves of >= 2 iterations";
    EXPECT_LT(stats["caustic"]["final_radius_scale"].get<double>(), 1.0);
    EXPECT_GT(stats["noise"]["halves_relmse"].get<double>(), 0.0);
    const double halves = stats["noise"]["halves_relmse"].get<double>();
    if (stats["gather"]["last_pass_partial"].get<bool>()) {
        // The deadline cut a half's last pass: each pixel's share is
        // n_a n_b / (n_a + n_b)^2, a quarter where the counts are equal.
        EXPECT_LE(stats["noise"]["estimated_relmse"].get<double>(), halves / 4.0 * (1.0 + 1e-12));
        EXPECT_GT(stats["noise"]["estimated_relmse"].get<double>(), halves / 4.0 * 0.5);
    } else {
        EXPECT_DOUBLE_EQ(stats["noise"]["estimated_relmse"].get<double>(), halves / 4.0);
    }
    EXPECT_LT(stats["total_seconds"].get<double>(), 3.0 + 2.0) << "the time limit holds";
    EXPECT_NE(stats["config_source"].get<std::string>().find("preset reference"), std::string::npos);
}

TEST(Cli, SkipsTheShootingPassWithoutSpecularShapes) {
    TempDir dir;
    const std::string scene = dir.write("room/scene.toml", kScene);
    const RunResult r = run("render " + scene + " --out " + dir.file("out") +
                            " --set caustic.estimator=photonmap --set gather.spp=1");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("no specular shape in the scene: skipping the shooting pass"),
              std::string::npos)
        << r.output;
}

TEST(Cli, PlanShowsTheKeysSetAndPlansTheRest) {
    TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kGlassScene);
    const RunResult planned = run("plan " + scene);
    ASSERT_EQ(planned.status, 0) << planned.output;
    EXPECT_EQ(planned.output.find("set in the configuration"), std::string::npos) << planned.output;
    const RunResult set = run("plan " + scene + " --set caustic.estimator=photonmap");
    ASSERT_EQ(set.status, 0) << set.output;
    const size_t row = set.output.find("\nestimator");
    ASSERT_NE(row, std::string::npos) << set.output;
    const std::string line = set.output.substr(row + 1, set.output.find('\n', row + 1) - row - 1);
    EXPECT_NE(line.find("photonmap"), std::string::npos) << line;
    EXPECT_NE(line.find("set in the configuration"), std::string::npos) << line;
}

// bench illummap builds the maps a render would: the keys left "auto"
// planned as `caustica plan` plans them (the first round under a time
// limit), the keys set kept as they are.
TEST(Cli, BenchIllumMapBuildsWhatThePlanDecides) {
    TempDir dir;
    const std::string scene = dir.write("glass/scene.toml", kGlassScene);
    const RunResult plan = run("plan " + scene);
    ASSERT_EQ(plan.status, 0) << plan.output;
    const size_t row = plan.output.find("\nphoton paths");
    ASSERT_NE(row, std::string::npos) << plan.output;
    std::istringstream fields(plan.output.substr(row + 1));
    std::string photon, paths, planned_paths;
    fields >> photon >> paths >> planned_paths;
    const RunResult bench = run("bench illummap " + scene + " --repeats 1");
    ASSERT_EQ(bench.status, 0) << bench.output;
    EXPECT_NE(bench.output.find("planned: " + planned_paths + " photon paths"), std::string::npos)
        << plan.output << bench.output;
    EXPECT_NE(bench.output.find(": " + planned_paths + " photon paths,"), std::string::npos)
        << bench.output;

    const RunResult timed = run("bench illummap " + scene + " --repeats 1 --time-limit 4");
    ASSERT_EQ(timed.status, 0) << timed.output;
    EXPECT_NE(timed.output.find("planned (first round of 4 s): "), std::string::npos) << timed.output;

    const RunResult set = run("bench illummap " + scene +
                              " --repeats 1 --set shoot.photons=20000 --set caustic.estimator=illummap"
                              " --set illummap.texels_per_unit=64");
    ASSERT_EQ(set.status, 0) << set.output;
    EXPECT_EQ(set.output.find("planned"), std::string::npos) << set.output;
    EXPECT_NE(set.output.find(": 20000 photon paths,"), std::string::npos) << set.output;
    EXPECT_NE(set.output.find("texels_per_unit 64,"), std::string::npos) << set.output;
}

struct CliError {
    const char* args_after_scene;
    const char* passes_toml;  // written as passes.toml beside the scene when non-empty
    const char* expect;
};

class CliRejects : public ::testing::TestWithParam<CliError> {};

TEST_P(CliRejects, WithStatusTwoAndLocation) {
    TempDir dir;
    const std::string scene = dir.write("s/scene.toml", kScene);
    if (*GetParam().passes_toml) dir.write("s/passes.toml", GetParam().passes_toml);
    const RunResult r = run("render " + scene + " --out " + dir.file("out") + " " +
                            GetParam().args_after_scene);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(GetParam().expect), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out/s.exr")));
}

INSTANTIATE_TEST_SUITE_P(
    Errors, CliRejects,
    ::testing::Values(
        CliError{"", "[gather]\nspp = 4\nmax_dept = 3\n",
                 "passes.toml:3: gather.max_dept: unknown key; did you mean \"max_depth\"?"},
        CliError{"", "[gather]\nspp = \"many\"\n",
                 "passes.toml:2: gather.spp: expected an integer, found a string"},
        CliError{"", "[gathr]\nspp = 4\n", "passes.toml:1: gathr: unknown key; did you mean"},
        CliError{"--set gather.spp=0", "", "--set gather.spp=0: gather.spp: must be in [1, 16777216]"},
        CliError{"--set gather.sp=4", "", "gather.sp: unknown key; did you mean \"spp\"?"},
        CliError{"--set gather", "", "expected section.key=value"},
        CliError{"--set caustic.estimator=magic", "", "caustic.estimator: unknown value \"magic\""},
        CliError{"", "[caustic]\nestimator = \"illummap\"\ndepth_budget = \"path\"\n",
                 "passes.toml:3: caustic.depth_budget: \"path\" needs estimator = \"photonmap\""},
        CliError{"", "[shoot]\nmax_depth = 4\n[caustic]\ndepth_budget = \"path\"\n",
                 "passes.toml:4: caustic.depth_budget: \"path\" needs shoot.max_depth >= "
                 "gather.max_depth - 1 = 9"},
        CliError{"--passes /nonexistent/passes.toml", "", "passes"}),
    [](const auto& param) {
        return std::to_string(param.index) + "_" +
               testing::test_name(param.param.expect).substr(0, 40);
    });

TEST(Cli, MissingSceneFails) {
    const RunResult r = run("render /nonexistent/scene.toml");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.output.find("/nonexistent/scene.toml"), std::string::npos) << r.output;
}

TEST(Cli, BadSceneKeyFailsWithLine) {
    TempDir dir;
    std::string text = kScene;
    text += "color = [1, 1, 1]\n";  // not a key of a point light
    const std::string scene = dir.write("bad.toml", text);
    const RunResult r = run("render " + scene + " --out " + dir.file("out"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("bad.toml:17: lights[0].color"), std::string::npos) << r.output;
}

TEST(Cli, HelpListsTheRenderOptions) {
    const RunResult r = run("render --help");
    EXPECT_EQ(r.status, 0);
    for (const char* opt : {"--passes", "--set", "--out", "--threads", "--seed", "--time-limit",
                            "--quiet"}) {
        EXPECT_NE(r.output.find(opt), std::string::npos) << opt;
    }
}

}  // namespace
}  // namespace caustica
