// The pass configuration as users edit it: every key printed by
// `caustica config` reads back to the same text and is documented, presets
// lay over the scene's file, and every mistake names its file, line and key.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>

#include "passes/pass_config.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunResult;
using testing::TempDir;

using testing::read_text;
using testing::source_path;

const char* const kRoom = testing::kPointLitRoom;

TEST(PassConfigText, RoundTripsInProcess) {
    TempDir dir;
    PassConfig c = PassConfig::load(std::nullopt, {"caustic.compare=[illummap, pathtraced]",
                                                   "caustic.progressive=true",
                                                   "caustic.alpha=0.7", "illummap.splat_radius=0.01",
                                                   "output.layers=[radius, variance]",
                                                   "output.exposure=-1.5"});
    const std::string text = c.to_toml();
    const std::string file = dir.write("passes.toml", text);
    EXPECT_EQ(PassConfig::load(file, {}).to_toml(), text);
    EXPECT_NE(text.find("compare = [\"illummap\", \"pathtraced\"]"), std::string::npos) << text;
    EXPECT_NE(text.find("layers = [\"radius\", \"variance\"]"), std::string::npos) << text;
}

// print, load, print: the same text, for the defaults, every shipped scene
// and every preset, through the binary.
TEST(PassConfigText, RoundTripsThroughTheCommandLine) {
    TempDir dir;
    const std::string room = dir.write("room/scene.toml", kRoom);
    std::vector<std::string> cases = {room};
    for (const auto& e : std::filesystem::directory_iterator(source_path("scenes"))) {
        if (std::filesystem::exists(e.path() / "scene.toml")) {
            cases.push_back((e.path() / "scene.toml").string());
        }
    }
    ASSERT_GE(cases.size(), 2u);
    for (const std::string& scene : cases) {
        for (const std::string preset : {"", "preview", "final", "reference", "pathtraced",
                                          "photonmap", "illummap", "progressive"}) {
            const std::string args =
                "config " + scene + (preset.empty() ? "" : " --preset " + preset);
            const RunResult first = testing::run_caustica(args);
            ASSERT_EQ(first.status, 0) << args << "\n" << first.output;
            const std::string saved = dir.write("saved.toml", first.output);
            const RunResult second = testing::run_caustica("config " + room + " --passes " + saved);
            ASSERT_EQ(second.status, 0) << second.output;
            EXPECT_EQ(second.output, first.output) << args;
        }
    }
}

// Every key `caustica config` prints appears in scenes/README.md's tables,
// as `key` in the row of its section.
TEST(PassConfigText, EveryKeyIsDocumented) {
    const std::string doc = read_text(source_path("scenes/README.md"));
    ASSERT_FALSE(doc.empty());
    const std::string text = PassConfig::load(std::nullopt, {}).to_toml();
    std::istringstream lines(text);
    std::string line, section;
    int keys = 0;
    while (std::getline(lines, line)) {
        if (line.size() > 2 && line.front() == '[') {
            section = line.substr(1, line.size() - 2);
            EXPECT_NE(doc.find("### `[" + section + "]`"), std::string::npos) << section;
            continue;
        }
        const size_t eq = line.find(" = ");
        if (eq == std::string::npos) continue;
        const std::string key = line.substr(0, eq);
        ++keys;
        // The section's part of the document: from its heading to the next one.
        const size_t from = doc.find("### `[" + section + "]`");
        const size_t to = doc.find("\n### ", from + 1);
        const std::string part = doc.substr(from, to == std::string::npos ? to : to - from);
        EXPECT_NE(part.find("| `" + key + "` |"), std::string::npos)
            << section << "." << key << " is not in scenes/README.md";
    }
    EXPECT_GE(keys, 30);
}

TEST(Presets, LayOverTheScenesFileAndUnderTheOverrides) {
    TempDir dir;
    const std::string room = dir.write("room/scene.toml", kRoom);
    dir.write("room/passes.toml", "[gather]\nspp = 64\nmax_depth = 7\n");
    const RunResult r =
        testing::run_caustica("config " + room + " --preset preview --set shoot.photons=5000");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("spp = 4\n"), std::string::npos) << "the preset's spp wins";
    EXPECT_NE(r.output.find("max_depth = 7\n"), std::string::npos) << "the scene's depth stays";
    EXPECT_NE(r.output.find("photons = 5000\n"), std::string::npos) << "--set wins";
    const RunResult ref = testing::run_caustica("config " + room + " --preset reference");
    ASSERT_EQ(ref.status, 0) << ref.output;
    for (const char* key : {"progressive = true", "noise_estimate = true", "lookup_depth = \"all\""}) {
        EXPECT_NE(ref.output.find(key), std::string::npos) << key;
    }
    // A preset may be a file of the user's.
    const std::string mine = dir.write("mine.toml", "[gather]\nspp = 3\n");
    const RunResult own = testing::run_caustica("config " + room + " --preset " + mine);
    ASSERT_EQ(own.status, 0) << own.output;
    EXPECT_NE(own.output.find("spp = 3\n"), std::string::npos);
}

struct ConfigErrorCase {
    const char* args_after_scene;
    const char* passes_toml;  // beside the scene when non-empty
    const char* preset_toml;  // written as preset.toml and passed with --preset when non-empty
    const char* expect;
};

class ConfigRejects : public ::testing::TestWithParam<ConfigErrorCase> {};

TEST_P(ConfigRejects, WithStatusTwoNamingFileLineAndKey) {
    TempDir dir;
    const std::string scene = dir.write("s/scene.toml", kRoom);
    if (*GetParam().passes_toml) dir.write("s/passes.toml", GetParam().passes_toml);
    std::string args = GetParam().args_after_scene;
    if (*GetParam().preset_toml) {
        args += " --preset " + dir.write("preset.toml", GetParam().preset_toml);
    }
    for (const char* command : {"config", "render"}) {
        const std::string out = std::string(command) == "render" ? " --out " + dir.file("out") : "";
        const RunResult r =
            testing::run_caustica(std::string(command) + " " + scene + out + " " + args);
        EXPECT_EQ(r.status, 2) << command << ": " << r.output;
        EXPECT_NE(r.output.find(GetParam().expect), std::string::npos) << command << ": " << r.output;
    }
    EXPECT_FALSE(std::filesystem::exists(dir.file("out")));
}

INSTANTIATE_TEST_SUITE_P(
    Errors, ConfigRejects,
    ::testing::Values(
        ConfigErrorCase{"", "[output]\nlayer = []\n", "",
                        "passes.toml:2: output.layer: unknown key; did you mean \"layers\"?"},
        ConfigErrorCase{"", "[output]\nlayers = [\"radius\", \"noise\"]\n", "",
                        "passes.toml:2: output.layers: unknown layer \"noise\""},
        ConfigErrorCase{"", "[output]\npng = \"yes\"\n", "", "passes.toml:2: output.png"},
        ConfigErrorCase{"", "[output]\nexposure = 40\n", "",
                        "passes.toml:2: output.exposure: must be in [-20, 20]"},
        ConfigErrorCase{"", "[caustic]\nprogresive = true\n", "",
                        "caustic.progresive: unknown key; did you mean \"progressive\"?"},
        ConfigErrorCase{"", "[caustic]\nalpha = 1.0\n", "", "passes.toml:2: caustic.alpha"},
        ConfigErrorCase{"", "[caustic]\nalpha = 0\n", "", "caustic.alpha: must be in (0, 1]"},
        ConfigErrorCase{"", "[caustic]\niterations = 0\n", "", "caustic.iterations: must be in [1"},
        ConfigErrorCase{"", "[caustic]\ninitial_radius = -1\n", "", "caustic.initial_radius"},
        ConfigErrorCase{"", "[caustic]\nestimator = \"pathtraced\"\nprogressive = true\n", "",
                        "caustic.progressive: needs a map estimator"},
        ConfigErrorCase{"--set caustic.compare=[photonmap,magic]", "", "",
                        "--set caustic.compare=[photonmap,magic]: caustic.compare: unknown value"},
        ConfigErrorCase{"--set caustic.compare=[photonmap,photonmap]", "", "", "listed twice"},
        ConfigErrorCase{"--preset nosuch", "", "", "--preset: nosuch: no such preset (built in: preview, final, "
                                                   "reference, pathtraced, photonmap, illummap, progressive)"},
        ConfigErrorCase{"", "", "[gather]\n\nspp = 0\n", "preset.toml:3: gather.spp: must be in"},
        ConfigErrorCase{"", "", "[gather]\nsp = 2\n", "preset.toml:2: gather.sp: unknown key"},
        ConfigErrorCase{"", "", "spp = 2\n", "preset.toml:1: spp: expected a section"},
        ConfigErrorCase{"", "[shoot]\nphotons = 1e20\n", "", "passes.toml:2: shoot.photons"}),
    [](const auto& param) {
        return std::to_string(param.index) + "_" +
               testing::test_name(param.param.expect).substr(0, 40);
    });

TEST(Presets, HelpNamesThem) {
    for (const char* command : {"render", "config"}) {
        const RunResult r = testing::run_caustica(std::string(command) + " --help");
        EXPECT_EQ(r.status, 0);
        EXPECT_NE(r.output.find("preview, final, reference"), std::string::npos) << r.output;
    }
}

}  // namespace
}  // namespace caustica
