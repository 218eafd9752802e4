// `caustica converge` through the binary: a row per render with the
// requested and actual time, the charts, and clear errors for bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunResult;
using testing::TempDir;

const char* kScene = R"([camera]
position = [0, 1, 3]
look_at = [0, 0.5, 0]
fov_y = 40
resolution = [24, 16]
[materials.white]
type = "diffuse"
albedo = 0.6
[materials.glass]
type = "dielectric"
ior = 1.5
[[shapes]]
type = "quad"
material = "white"
vertices = [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]
[[shapes]]
type = "sphere"
material = "glass"
center = [0, 0.4, 0]
radius = 0.3
[[lights]]
type = "sphere"
center = [0.2, 1.5, 0]
radius = 0.2
radiance = 20
)";

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
    std::ifstream in(path);
    std::vector<std::vector<std::string>> rows;
    std::string line;
    while (std::getline(in, line)) {
        std::vector<std::string> cells;
        std::stringstream s(line);
        std::string cell;
        while (std::getline(s, cell, ',')) cells.push_back(cell);
        if (!line.empty() && line.back() == ',') cells.push_back("");
        rows.push_back(cells);
    }
    return rows;
}

// The scene and a reference of it (256 spp), made once for all the cases,
// and one made as two halves (with its "noise" layer).
struct ConvergeScene {
    TempDir dir;
    std::string scene, reference, halves_reference;
    ConvergeScene() {
        scene = dir.write("glass/scene.toml", kScene);
        dir.write("glass/passes.toml", "[shoot]\nphotons = 20000\n[gather]\nspp = 4\n");
        const RunResult r = testing::run_caustica("render " + scene + " --out " + dir.file("ref") +
                                                  " --set gather.spp=256 --quiet");
        EXPECT_EQ(r.status, 0) << r.output;
        reference = dir.file("ref/glass.exr");
        const RunResult h = testing::run_caustica("render " + scene + " --out " + dir.file("halves") +
                                                  " --set gather.spp=64 --set output.noise_estimate=true" +
                                                  " --quiet");
        EXPECT_EQ(h.status, 0) << h.output;
        halves_reference = dir.file("halves/glass.exr");
    }
};

class Converge : public ::testing::Test {
protected:
    void SetUp() override {
        static const ConvergeScene shared;
        scene_ = shared.scene;
        reference_ = shared.reference;
        halves_reference_ = shared.halves_reference;
    }
    TempDir dir_;  // this case's output
    std::string scene_, reference_, halves_reference_;
};

TEST_F(Converge, WritesARowPerRenderAndTheCharts) {
    const RunResult r = testing::run_caustica(
        "converge " + scene_ + " --reference " + reference_ + " --methods default,pathtraced" +
        " --times 0.3,0.6 --repeats 2 --region 8,8,16,16 --out " + dir_.file("conv"));
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("[8/8] pathtraced"), std::string::npos) << r.output;
    const auto rows = read_csv(dir_.file("conv/convergence.csv"));
    ASSERT_EQ(rows.size(), 9u);
    const std::vector<std::string> header = {
        "method", "requested_seconds", "seconds", "spp", "photons", "iterations", "seed", "repeat",
        "rmse", "relmse", "mae", "mean_ratio", "ssim", "caustic_rmse", "caustic_relmse",
        "caustic_mae", "caustic_mean_ratio", "caustic_ssim", "reference_relmse",
        "reference_caustic_relmse"};
    EXPECT_EQ(rows[0], header);
    for (size_t i = 1; i < rows.size(); ++i) {
        ASSERT_EQ(rows[i].size(), header.size());
        EXPECT_EQ(rows[i][0], i <= 4 ? "default" : "pathtraced");
        EXPECT_GT(std::stod(rows[i][2]), 0.0);
        EXPECT_GE(std::stoi(rows[i][3]), 1);
        EXPECT_GT(std::stod(rows[i][9]), 0.0) << "relmse";
        EXPECT_GT(std::stod(rows[i][14]), 0.0) << "caustic relmse";
        EXPECT_EQ(rows[i][7], (i % 2) ? "0" : "1") << "repeats alternate";
        EXPECT_EQ(rows[i][6], (i % 2) ? "2" : "3") << "above the reference's seed 1";
        EXPECT_EQ(rows[i][4] == "0", rows[i][0] == "pathtraced") << "only the hybrid shoots";
        EXPECT_EQ(rows[i][18], "") << "a reference without halves: its noise is not known";
        EXPECT_EQ(rows[i][19], "");
    }
    // Each row records the budget it was given, and a longer budget never
    // takes fewer samples. (How many more depends on the machine's load at
    // the time: a timing, which belongs in the benchmarks, not here.)
    for (size_t i = 1; i < rows.size(); ++i) {
        EXPECT_EQ(std::stod(rows[i][1]), ((i - 1) % 4) < 2 ? 0.3 : 0.6) << "requested_seconds";
    }
    EXPECT_GE(std::stoi(rows[3][3]), std::stoi(rows[1][3]));
    for (const char* png : {"conv/convergence.png", "conv/convergence_caustic.png"}) {
        const LayeredImage chart = read_image(dir_.file(png));
        EXPECT_GT(chart.width, 300) << png;
    }
    // The summary: a row per method with its medians and slope.
    const std::string table = testing::read_text(dir_.file("conv/convergence.md"));
    EXPECT_NE(table.find("| method | 0.3 s | 0.6 s | slope |"), std::string::npos) << table;
    EXPECT_NE(table.find("| pathtraced | "), std::string::npos) << table;
    EXPECT_NE(table.find("## caustic region"), std::string::npos) << table;
}

// A reference made as two halves carries its noise layer; converge reports
// the reference's own relative MSE from it: over the whole image exactly the
// figure the render put in stats.json, and over the region a number of its own.
TEST_F(Converge, ReportsTheReferencesOwnNoise) {
    const RunResult r = testing::run_caustica(
        "converge " + scene_ + " --reference " + halves_reference_ + " --methods default" +
        " --times 0.3 --region 8,8,16,16 --no-chart --out " + dir_.file("conv"));
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("the reference's own noise"), std::string::npos) << r.output;
    const auto rows = read_csv(dir_.file("conv/convergence.csv"));
    ASSERT_EQ(rows.size(), 2u);
    ASSERT_EQ(rows[1].size(), 20u);
    EXPECT_EQ(rows[1][6], "3") << "above the seeds 1 and 2 of the reference's halves";
    std::ifstream in(std::filesystem::path(halves_reference_).replace_extension(".stats.json"));
    const std::string stats((std::istreambuf_iterator<char>(in)), {});
    const size_t at = stats.find("\"estimated_relmse\": ");
    ASSERT_NE(at, std::string::npos) << stats;
    const double recorded = std::stod(stats.substr(at + 20));
    EXPECT_NEAR(std::stod(rows[1][18]), recorded, 1e-5 * recorded);
    const double region = std::stod(rows[1][19]);
    EXPECT_GT(region, 0.0);
    EXPECT_NE(rows[1][19], rows[1][18]);
}

// --from measures a --keep run's renders again without rendering: against
// the same reference it reproduces the run's CSV cell for cell; against
// another (here the one made as two halves) it gives other errors and that
// reference's own noise.
TEST_F(Converge, MeasuresKeptRendersAgainstAnotherReference) {
    const RunResult r = testing::run_caustica(
        "converge " + scene_ + " --reference " + reference_ + " --methods default,pathtraced" +
        " --times 0.3 --region 8,8,16,16 --keep --no-chart --out " + dir_.file("conv"));
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(std::filesystem::exists(dir_.file("conv/pathtraced-0.3s-0.exr")));
    // Each kept render has its statistics beside it, as a render's: the
    // row's samples and seed, the method's estimator, its time limit.
    const auto kept = read_csv(dir_.file("conv/convergence.csv"));
    ASSERT_EQ(kept.size(), 3u);
    for (size_t i = 1; i < kept.size(); ++i) {
        const std::string stats_file = dir_.file("conv/" + kept[i][0] + "-0.3s-0.stats.json");
        ASSERT_TRUE(std::filesystem::exists(stats_file)) << stats_file;
        const auto stats = nlohmann::json::parse(testing::read_text(stats_file));
        EXPECT_EQ(std::to_string(stats["gather"]["spp"].get<int>()), kept[i][3]);
        EXPECT_EQ(std::to_string(stats["seed"].get<uint64_t>()), kept[i][6]);
        EXPECT_DOUBLE_EQ(stats["time_limit_seconds"].get<double>(), 0.3);
        if (kept[i][0] == "pathtraced") {
            EXPECT_EQ(stats["caustic"]["estimator"], "pathtraced");
        }
        EXPECT_TRUE(stats.contains("config_toml"));
    }
    const RunResult same = testing::run_caustica(
        "converge " + scene_ + " --reference " + reference_ + " --region 8,8,16,16 --no-chart" +
        " --from " + dir_.file("conv") + " --out " + dir_.file("same"));
    ASSERT_EQ(same.status, 0) << same.output;
    EXPECT_EQ(testing::read_text(dir_.file("same/convergence.csv")),
              testing::read_text(dir_.file("conv/convergence.csv")));
    const RunResult other = testing::run_caustica(
        "converge " + scene_ + " --reference " + halves_reference_ + " --region 8,8,16,16" +
        " --from " + dir_.file("conv") + " --out " + dir_.file("other"));
    ASSERT_EQ(other.status, 0) << other.output;
    const auto first = read_csv(dir_.file("conv/convergence.csv"));
    const auto again = read_csv(dir_.file("other/convergence.csv"));
    ASSERT_EQ(again.size(), 3u);
    for (size_t i = 1; i < again.size(); ++i) {
        for (size_t c = 0; c < 8; ++c) EXPECT_EQ(again[i][c], first[i][c]) << "column " << c;
        EXPECT_NE(again[i][9], first[i][9]) << "another reference, another error";
        EXPECT_GT(std::stod(again[i][18]), 0.0) << "its own noise";
    }
    EXPECT_TRUE(std::filesystem::exists(dir_.file("other/convergence.png")));
}

struct ConvergeError {
    const char* args;
    const char* expect;
};

class ConvergeRejects : public Converge, public ::testing::WithParamInterface<ConvergeError> {};

TEST_P(ConvergeRejects, WithStatusTwo) {
    std::string args = GetParam().args;
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"SCENE", scene_},
                                   {"REF", reference_}}) {
        for (size_t at; (at = args.find(from)) != std::string::npos;) args.replace(at, from.size(), to);
    }
    const RunResult r = testing::run_caustica("converge " + args + " --out " + dir_.file("conv"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(GetParam().expect), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir_.file("conv/convergence.csv")));
}

INSTANTIATE_TEST_SUITE_P(
    Errors, ConvergeRejects,
    ::testing::Values(
        ConvergeError{"SCENE --reference REF --methods magic --times 1", "magic: no such preset"},
        ConvergeError{"SCENE --reference REF --methods default --times 0", "--times: every time"},
        ConvergeError{"SCENE --reference /nonexistent.exr --methods default --times 1",
                      "/nonexistent.exr: no such file"},
        ConvergeError{"SCENE --reference REF --methods default --times 1 --region 0,0,99,99",
                      "--region"},
        ConvergeError{"SCENE --reference REF --methods default --times 1 --caustic-layer nope",
                      "no layer \"nope\""},
        ConvergeError{"SCENE --reference REF --methods default --times 1 --set gather.sp=2",
                      "gather.sp: unknown key"},
        ConvergeError{"SCENE --reference REF --times 1", "--methods: name at least one method"},
        ConvergeError{"SCENE --reference REF --methods default --times 1 --seed 1",
                      "include a seed of the reference (1), whose random numbers they would share; "
                      "use --seed 2 or above"},
        ConvergeError{"SCENE --reference REF --methods default --times 1 --from /tmp",
                      "give no --methods or --times"},
        ConvergeError{"SCENE --reference REF --from /", "cannot read"}),
    [](const auto& p) { return std::to_string(p.index); });

}  // namespace
}  // namespace caustica
