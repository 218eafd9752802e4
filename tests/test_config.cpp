// The pass configuration as users edit it: every key printed by
// `caustica config` reads back to the same text and is documented, presets
// lay over the scene's file, and every mistake names its file, line and key.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "core/error.h"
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

// A bad value in a file is an error naming its line even where --set
// replaces the key (it was silently overridden); a good one is replaced.
TEST(PassConfigText, AFilesBadValueIsAnErrorUnderASetOfTheSameKey) {
    TempDir dir;
    const std::string bad = dir.write("passes.toml", "[gather]\nspp = \"many\"\n");
    try {
        (void)PassConfig::load(bad, {"gather.spp=1"});
        FAIL() << "the file's spp = \"many\" was accepted";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("passes.toml:2: gather.spp"), std::string::npos) << e.what();
    }
    const std::string negative = dir.write("neg.toml", "[gather]\nspp = -5\n");
    EXPECT_THROW((void)PassConfig::load(negative, {"gather.spp=1"}), InputError);
    const std::string unknown = dir.write("unknown.toml", "[gather]\nspp = 4\nsamples = 3\n");
    EXPECT_THROW((void)PassConfig::load(unknown, {"gather.spp=1"}), InputError);
    const std::string good = dir.write("good.toml", "[gather]\nspp = 4\n");
    EXPECT_EQ(PassConfig::load(good, {"gather.spp=1"}).gather.spp, 1);
}

// The largest splat radius the key accepts is one the maps accept once
// stored as a float (1e30 rounds up; it was refused later by a message
// quoting [0, 1e30]).
TEST(PassConfigText, TheLargestSplatRadiusAcceptedIsValidAsStored) {
    const PassConfig c = PassConfig::load(std::nullopt, {"illummap.splat_radius=1e30"});
    EXPECT_NO_THROW(c.illummap.validate());
    EXPECT_THROW((void)PassConfig::load(std::nullopt, {"illummap.splat_radius=2e30"}), InputError);
}

TEST(PassConfigText, ConvertsToJsonWithTheSameValues) {
    const PassConfig c = PassConfig::load(std::nullopt, {"photonmap.k=17", "caustic.alpha=0.7"});
    const nlohmann::json json = nlohmann::json::parse(config_toml_to_json(c.to_toml()));
    EXPECT_EQ(json["photonmap"]["k"], 17) << json;
    EXPECT_EQ(json["caustic"]["alpha"], 0.7) << json;
    // Left out of every file: the planner's (docs/planner.md).
    EXPECT_EQ(json["caustic"]["estimator"], "auto") << json;
    EXPECT_EQ(json["shoot"]["photons"], "auto") << json;
    EXPECT_EQ(json["illummap"]["texels_per_unit"], "auto") << json;
    EXPECT_EQ(json.size(), pass_config_sections().size()) << json;
}

TEST(Presets, ALayerFromAFileIsReadAsConfigurationFilesAre) {
    TempDir dir;
    const std::string file = dir.write("p.toml", "[photonmap]\nk = 9\n");
    const PassConfig::ConfigLayer layer = PassConfig::ConfigLayer::from_file(file, "preset file");
    EXPECT_EQ(layer.source, file);
    EXPECT_EQ(layer.text, "[photonmap]\nk = 9\n");
    EXPECT_EQ(PassConfig::load(std::nullopt, {layer}, {}).photonmap.k, 9);
    const std::string big = dir.write("big.toml", std::string((8 << 20) + 1, '#'));
    EXPECT_THROW(PassConfig::ConfigLayer::from_file(big, "preset file"), InputError);
    EXPECT_THROW(PassConfig::ConfigLayer::from_file(dir.path().string(), "preset file"),
                 InputError);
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
                                          "photonmap", "illummap", "progressive", "spectral", "rgb"}) {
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

// Every key of the sections' field tables appears in scenes/README.md's
// tables, as `key` in the rows of its section.
TEST(PassConfigText, EveryKeyIsDocumented) {
    const std::string doc = read_text(source_path("scenes/README.md"));
    ASSERT_FALSE(doc.empty());
    int keys = 0;
    for (const PassConfigSection& section : pass_config_sections()) {
        // The section's part of the document: from its heading to the next one.
        const size_t from = doc.find("### `[" + section.name + "]`");
        ASSERT_NE(from, std::string::npos) << section.name;
        const size_t to = doc.find("\n### ", from + 1);
        const std::string part = doc.substr(from, to == std::string::npos ? to : to - from);
        for (const std::string& key : section.keys) {
            ++keys;
            EXPECT_NE(part.find("| `" + key + "` |"), std::string::npos)
                << section.name << "." << key << " is not in scenes/README.md";
        }
    }
    EXPECT_GE(keys, 30);
}

// `caustica config` prints the keys of those tables, section by section, in
// their order, and nothing else.
TEST(PassConfigText, PrintsTheKeysOfTheFieldTables) {
    std::string expected;
    for (const PassConfigSection& section : pass_config_sections()) {
        expected += (expected.empty() ? "[" : "\n[") + section.name + "]\n";
        for (const std::string& key : section.keys) expected += key + "\n";
    }
    std::istringstream lines(PassConfig::load(std::nullopt, {}).to_toml());
    std::string line, printed;
    while (std::getline(lines, line)) {
        const size_t eq = line.find(" = ");
        printed += (eq == std::string::npos ? line : line.substr(0, eq)) + "\n";
    }
    EXPECT_EQ(printed, expected);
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
    // A method preset is that method on every receiver, whatever the
    // scene's passes.toml sets per receiver.
    dir.write("room/passes.toml", "[caustic]\nreceivers = { floor = \"photonmap\" }\n");
    for (const char* method : {"pathtraced", "photonmap", "illummap", "progressive", "reference"}) {
        const RunResult m = testing::run_caustica("config " + room + " --preset " + method);
        ASSERT_EQ(m.status, 0) << m.output;
        const size_t caustic = m.output.find("[caustic]");
        ASSERT_NE(caustic, std::string::npos);
        EXPECT_EQ(m.output.find("receivers = {}", caustic), m.output.find("receivers", caustic)) << method << m.output;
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
                                                   "reference, pathtraced, photonmap, illummap, progressive, spectral, rgb)"},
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

// ------------------------------------------------- sections one at a time

// The configuration read from `text` alone, as a passes.toml named
// "passes.toml" over the defaults, with every check of PassConfig::load.
PassConfig parse_passes(const std::string& text) {
    return PassConfig::load(std::nullopt, {PassConfig::ConfigLayer{"passes.toml", text}}, {});
}

// The error message parse_passes throws, or "(no error)".
std::string passes_error(const std::string& text) {
    try {
        parse_passes(text);
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

PhotonMapConfig parse_photonmap(const std::string& text) { return parse_passes(text).photonmap; }
IllumMapConfig parse_illummap(const std::string& text) { return parse_passes(text).illummap; }
ShootingConfig parse_shoot(const std::string& text) { return parse_passes(text).shoot; }

TEST(PhotonMapConfigTest, ParsesEveryKey) {
    const PhotonMapConfig c = parse_photonmap(
        "[photonmap]\nk = 32\nmax_radius = 0.02\nkernel = \"cone\"\nnormal_cos = 0.5\n"
        "plane_tolerance = 0.25\n");
    EXPECT_EQ(c.k, 32);
    EXPECT_FLOAT_EQ(c.max_radius, 0.02f);
    EXPECT_EQ(c.kernel, KernelType::Cone);
    EXPECT_FLOAT_EQ(c.normal_cos, 0.5f);
    EXPECT_FLOAT_EQ(c.plane_tolerance, 0.25f);
    c.validate();
}

TEST(PhotonMapConfigTest, DefaultsAndRoundTrip) {
    const PhotonMapConfig defaults = parse_photonmap("[photonmap]\n");
    EXPECT_EQ(defaults.k, 64);
    EXPECT_EQ(defaults.kernel, KernelType::Epanechnikov);
    PhotonMapConfig c;
    c.k = 100;
    c.max_radius = 0.125f;
    c.kernel = KernelType::Biweight;
    c.normal_cos = -1.0f;
    c.plane_tolerance = 3.0f;
    const PhotonMapConfig back = parse_photonmap(to_toml(c));
    EXPECT_EQ(back.k, c.k);
    EXPECT_EQ(back.max_radius, c.max_radius);
    EXPECT_EQ(back.kernel, c.kernel);
    EXPECT_EQ(back.normal_cos, c.normal_cos);
    EXPECT_EQ(back.plane_tolerance, c.plane_tolerance);
    EXPECT_EQ(to_toml(back), to_toml(c));
}

TEST(PhotonMapConfigTest, BadValuesNameFileLineAndKey) {
    EXPECT_NE(
        passes_error("[photonmap]\nmax_radius = 0.1\nk = 0\n").find("passes.toml:3: photonmap.k:"),
        std::string::npos);
    EXPECT_NE(passes_error("[photonmap]\nk = 5000\n").find("photonmap.k:"), std::string::npos);
    EXPECT_NE(passes_error("[photonmap]\nk = 2.5\n").find("photonmap.k:"), std::string::npos);
    EXPECT_NE(passes_error("[photonmap]\nmax_radius = 0\n").find("photonmap.max_radius:"),
              std::string::npos);
    EXPECT_NE(passes_error("[photonmap]\nmax_radius = -1\n").find("photonmap.max_radius:"),
              std::string::npos);
    const std::string kernel = passes_error("[photonmap]\nkernel = \"gauss\"\n");
    EXPECT_NE(kernel.find("photonmap.kernel:"), std::string::npos) << kernel;
    EXPECT_NE(kernel.find("biweight"), std::string::npos) << kernel;
    EXPECT_NE(passes_error("[photonmap]\nnormal_cos = 1.5\n").find("photonmap.normal_cos:"),
              std::string::npos);
    EXPECT_NE(
        passes_error("[photonmap]\nplane_tolerance = -0.1\n").find("photonmap.plane_tolerance:"),
        std::string::npos);
    const std::string typo = passes_error("[photonmap]\nmax_raduis = 0.1\n");
    EXPECT_NE(typo.find("max_raduis"), std::string::npos) << typo;
    EXPECT_NE(typo.find("max_radius"), std::string::npos) << typo;  // the suggestion
}

TEST(IllumMapConfig, ParsesEveryKeyAndRoundTrips) {
    const IllumMapConfig c = parse_illummap(
        "[illummap]\ntexels_per_unit = 128\nmax_texels = 1_000_000\nsplat_radius = 0.01\n"
        "adaptive_k = 48\nkernel = \"biweight\"\n");
    EXPECT_EQ(c.texels_per_unit, 128.0f);
    EXPECT_EQ(c.max_texels, 1'000'000u);
    EXPECT_EQ(c.splat_radius, 0.01f);
    EXPECT_EQ(c.adaptive_k, 48);
    EXPECT_EQ(c.kernel, KernelType::Biweight);
    c.validate();
    const IllumMapConfig back = parse_illummap(to_toml(c));
    EXPECT_EQ(to_toml(back), to_toml(c));
    IllumMapConfig defaults = parse_illummap("[illummap]\n");
    // A file's default density is the planner's; the value beneath it is
    // the struct's.
    EXPECT_TRUE(defaults.texels_per_unit_auto);
    defaults.texels_per_unit_auto = false;
    EXPECT_EQ(to_toml(defaults), to_toml(IllumMapConfig()));
    EXPECT_EQ(defaults.texels_per_unit, 256.0f);
    EXPECT_EQ(defaults.splat_radius, 0.0f);
}

// Per-receiver densities: a table of shape names, printed back as one
// inline table and laid over by --set like any key.
TEST(IllumMapConfig, ReceiversParseRoundTripAndOverride) {
    const IllumMapConfig c = parse_illummap(
        "[illummap]\n\nreceivers = { table = 1600, \"shape 2\" = 40.5 }\n");
    ASSERT_EQ(c.receivers.size(), 2u);
    // In key order.
    EXPECT_EQ(c.receivers[0].name, "shape 2");
    EXPECT_EQ(c.receivers[0].texels_per_unit, 40.5f);
    EXPECT_EQ(c.receivers[1].name, "table");
    EXPECT_EQ(c.receivers[1].texels_per_unit, 1600.0f);
    EXPECT_EQ(c.receivers[1].file, "passes.toml");
    EXPECT_EQ(c.receivers[1].line, 3);
    EXPECT_NO_THROW(c.validate());
    const std::string text = to_toml(c);
    EXPECT_NE(text.find("receivers = { "), std::string::npos) << text;
    const IllumMapConfig back = parse_illummap(text);
    ASSERT_EQ(back.receivers.size(), 2u);
    EXPECT_EQ(back.receivers[0].texels_per_unit, 40.5f);
    EXPECT_EQ(back.receivers[1].name, "table");
    EXPECT_EQ(to_toml(back), text);
    EXPECT_NE(to_toml(IllumMapConfig()).find("receivers = {}"), std::string::npos)
        << to_toml(IllumMapConfig());
    const PassConfig set = PassConfig::load(std::nullopt, {"illummap.receivers={ floor = 12 }"});
    ASSERT_EQ(set.illummap.receivers.size(), 1u);
    EXPECT_EQ(set.illummap.receivers[0].name, "floor");
    EXPECT_EQ(set.illummap.receivers[0].texels_per_unit, 12.0f);
    const nlohmann::json json = nlohmann::json::parse(config_toml_to_json(set.to_toml()));
    EXPECT_EQ(json["illummap"]["receivers"]["floor"], 12.0) << json;
}

TEST(IllumMapConfig, BadValuesNameTheKey) {
    const std::pair<const char*, const char*> cases[] = {
        {"texels_per_unit = 0", "illummap.texels_per_unit:"},
        {"texels_per_unit = -3", "illummap.texels_per_unit:"},
        {"max_texels = 0", "illummap.max_texels:"},
        {"max_texels = 2.5", "illummap.max_texels:"},
        {"splat_radius = -0.1", "illummap.splat_radius:"},
        {"splat_radius = nan", "illummap.splat_radius:"},
        {"adaptive_k = 0", "illummap.adaptive_k:"},
        {"adaptive_k = 100000", "illummap.adaptive_k:"},
        {"kernel = \"gauss\"", "illummap.kernel:"},
        {"texels_per_units = 3", "illummap.texels_per_units:"},
        {"receivers = { table = 0 }", "illummap.receivers.table: must be in (0, 1e+06]"},
        {"receivers = { table = 1e-50 }", "illummap.receivers.table: must be in (0, 1e+06]"},
        {"receivers = { table = -5 }", "illummap.receivers.table:"},
        {"receivers = { table = inf }", "illummap.receivers.table:"},
        {"receivers = { table = \"fine\" }", "illummap.receivers.table:"},
        {"receivers = { table = { tpu = 3 } }", "illummap.receivers.table:"},
        {"receivers = { \"\" = 3 }", "illummap.receivers: a receiver needs the name of a shape"},
        {"receivers = 300", "illummap.receivers: expected a table"},
        {"receivers = [\"table\"]", "illummap.receivers: expected a table"},
    };
    for (const auto& [line, key] : cases) {
        const std::string err = passes_error(std::string("[illummap]\n") + line + "\n");
        EXPECT_NE(err.find(std::string("passes.toml:2: ") + key), std::string::npos)
            << line << " -> " << err;
    }
}

TEST(CausticConfig, ReceiversParseRoundTripAndOverride) {
    const PassConfig c = parse_passes(
        "[caustic]\nestimator = \"illummap\"\nreceivers = { cloth = \"photonmap\", \"#3\" = \"pathtraced\" }\n");
    ASSERT_EQ(c.caustic.receivers.size(), 2u);
    // In key order.
    EXPECT_EQ(c.caustic.receivers[0].name, "#3");
    EXPECT_EQ(c.caustic.receivers[0].estimator, CausticEstimator::PathTraced);
    EXPECT_EQ(c.caustic.receivers[1].name, "cloth");
    EXPECT_EQ(c.caustic.receivers[1].estimator, CausticEstimator::PhotonMap);
    EXPECT_EQ(c.caustic.receivers[1].file, "passes.toml");
    EXPECT_EQ(c.caustic.receivers[1].line, 3);
    EXPECT_TRUE(c.caustic.needs(CausticCache::PhotonMap));
    EXPECT_TRUE(c.caustic.needs(CausticCache::IllumMaps));
    const std::string text = to_toml(c.caustic);
    EXPECT_NE(text.find("receivers = { \"#3\" = \"pathtraced\", cloth = \"photonmap\" }"), std::string::npos)
        << text;
    EXPECT_EQ(to_toml(parse_passes(text).caustic), text);
    EXPECT_NE(to_toml(CausticConfig()).find("receivers = {}"), std::string::npos);
    const PassConfig set = PassConfig::load(std::nullopt, {"caustic.receivers={ bead = \"photonmap\" }"});
    ASSERT_EQ(set.caustic.receivers.size(), 1u);
    EXPECT_EQ(set.caustic.receivers[0].name, "bead");
    const nlohmann::json json = nlohmann::json::parse(config_toml_to_json(set.to_toml()));
    EXPECT_EQ(json["caustic"]["receivers"]["bead"], "photonmap") << json;
    // Resolved against a scene: every shape of the name, "#N" for shape N.
    const Scene scene = testing::scene_from_string(R"(
        [camera]
        position = [0, 1, 3]
        look_at = [0, 0, 0]
        fov_y = 40
        resolution = [32, 24]
        [materials.white]
        type = "diffuse"
        [[shapes]]
        name = "cloth"
        type = "quad"
        material = "white"
        vertices = [[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]]
        [[shapes]]
        type = "sphere"
        material = "white"
        center = [0, 1, 0]
        radius = 0.1
    )");
    PassConfig two = parse_passes("[caustic]\nestimator = \"illummap\"\nreceivers = { cloth = \"photonmap\", \"#1\" = \"pathtraced\" }\n");
    const std::vector<CausticEstimator> by_shape = estimators_by_shape(scene, two.caustic);
    ASSERT_EQ(by_shape.size(), 2u);
    EXPECT_EQ(by_shape[0], CausticEstimator::PhotonMap);
    EXPECT_EQ(by_shape[1], CausticEstimator::PathTraced);
    EXPECT_TRUE(estimators_by_shape(scene, CausticConfig()).empty());
    // A name the scene lacks: the entry's file, line and key.
    for (const char* wrong : {"table", "#2"}) {
        PassConfig bad = parse_passes(std::string("[caustic]\n\nreceivers = { \"") + wrong + "\" = \"photonmap\" }\n");
        try {
            check_receivers(scene, bad);
            ADD_FAILURE() << wrong << " was accepted";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(std::string("passes.toml:3: caustic.receivers.") + wrong),
                      std::string::npos)
                << e.what();
        }
    }
}

TEST(CausticConfig, BadReceiversNameTheKey) {
    const std::pair<const char*, const char*> cases[] = {
        {"receivers = { cloth = \"texels\" }", "caustic.receivers.cloth:"},
        {"receivers = { cloth = 3 }", "caustic.receivers.cloth:"},
        {"receivers = { cloth = \"auto\" }", "caustic.receivers.cloth:"},
        {"receivers = { \"\" = \"photonmap\" }", "caustic.receivers: a receiver needs the name of a shape"},
        {"receivers = \"cloth\"", "caustic.receivers: expected a table"},
    };
    for (const auto& [line, key] : cases) {
        const std::string err = passes_error(std::string("[caustic]\n") + line + "\n");
        EXPECT_NE(err.find(std::string("passes.toml:2: ") + key), std::string::npos)
            << line << " -> " << err;
    }
    // The illumination maps sum photons of every depth: no depth budget on
    // a receiver that reads them.
    const std::string budget = passes_error(
        "[caustic]\nestimator = \"photonmap\"\ndepth_budget = \"path\"\nreceivers = { floor = \"illummap\" }\n");
    EXPECT_NE(budget.find("caustic.depth_budget"), std::string::npos) << budget;
}

TEST(Shooting, ConfigParsesChecksAndPrints) {
    const ShootingConfig c = parse_shoot(
        "[shoot]\nphotons = 2_000_000\ntarget_specular = false\nmax_depth = 8\nrr_depth = 2\n");
    EXPECT_EQ(c.photons, 2000000u);
    EXPECT_FALSE(c.target_specular);
    EXPECT_EQ(c.max_depth, 8);
    EXPECT_EQ(c.rr_depth, 2);
    const ShootingConfig round = parse_shoot(to_toml(c));
    EXPECT_EQ(to_toml(round), to_toml(c));
    EXPECT_NO_THROW(c.validate());

    EXPECT_NE(passes_error("[shoot]\nphotons = 0\n").find("photons"), std::string::npos);
    EXPECT_NE(passes_error("[shoot]\nphotons = -5\n").find("photons"), std::string::npos);
    const std::string huge = passes_error("[shoot]\nphotons = 600_000_000\n");
    EXPECT_NE(huge.find("photons"), std::string::npos) << huge;
    EXPECT_NE(huge.find("17 GiB"), std::string::npos) << huge;
    EXPECT_NE(passes_error("[shoot]\nphotons = 4294967297\n").find("photons"), std::string::npos)
        << "no wrap-around into range";
    EXPECT_EQ(passes_error("[shoot]\nphotons = 268435456\n"), "(no error)");
    EXPECT_NE(passes_error("[shoot]\nmax_depth = 0\n").find("max_depth"), std::string::npos);
    EXPECT_NE(passes_error("[shoot]\nmax_depth = 4294967297\n").find("max_depth"),
              std::string::npos);
    EXPECT_NE(passes_error("[shoot]\nrr_depth = 0\n").find("rr_depth"), std::string::npos);
    EXPECT_NE(passes_error("[shoot]\ntarget_specular = 1\n").find("target_specular"),
              std::string::npos);
    EXPECT_NE(passes_error("[shoot]\nphoton = 5\n").find("photon"), std::string::npos)
        << "unknown keys are errors";
}

}  // namespace
}  // namespace caustica
