// Bad-input and fault tests (docs/robustness.md): TOML files (scene, passes,
// presets, --set) and the other text inputs (IES files). Keys nested deep
// enough to overflow toml++'s stack, special files in place of an input, a
// misspelt required key, and every truncation of an IES file.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/ies.h"
#include "core/io/toml_reader.h"
#include "passes/pass_config.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

const std::string kCamera = R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[materials.white]
type = "diffuse"
albedo = 0.5
)";

std::string repeat(const std::string& s, size_t n) {
    std::string out;
    out.reserve(s.size() * n);
    for (size_t i = 0; i < n; ++i) out += s;
    return out;
}

// "a.a.a…a" with n segments.
std::string dotted(size_t n) { return "a" + repeat(".a", n - 1); }

// The message of the InputError `f` throws, "" if it throws none.
std::string input_error(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

std::string toml_error(const std::string& text) {
    return input_error([&] { parse_toml_string(text, "t.toml"); });
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

// ---- key nesting --------------------------------------------------------------

TEST(TomlDepth, DeepDottedKeyFileNamesFileLineAndPrefix) {
    TempDir dir;
    // 200 kB: far beyond what toml++ survives (it overflows the stack).
    const std::string path = dir.write("scene.toml", kCamera + dotted(100000) + " = 1\n");
    const std::string m = input_error([&] { load_scene(path); });
    EXPECT_TRUE(contains(m, path + ":9: materials.white.a.a.a.a.…: key nesting is 100002 deep, "
                                   "at most 64 allowed"))
        << m;
}

TEST(TomlDepth, DeepTableHeader) {
    const std::string header = "[" + dotted(100000) + "]\nx = 1\n";
    EXPECT_TRUE(contains(toml_error("a = 1\n" + header),
                         "t.toml:2: a.a.a.a.a.a.…: key nesting is 100000 deep"));
    EXPECT_TRUE(contains(toml_error("[[" + dotted(100000) + "]]\n"), "key nesting is 100000 deep"));
}

TEST(TomlDepth, HeaderDottedKeyAndInlineTablesAddUp) {
    // [a.b] c.d = {e = 1} nests five keys deep; 64 in all is allowed, 65 not.
    EXPECT_EQ(toml_error("[a.b]\nc.d = {e = 1}\n"), "");
    const std::string header = "[" + dotted(30) + "]\n";
    const std::string ok = header + dotted(20) + " = {" + dotted(13) + " = {z = 1}}\n";
    EXPECT_EQ(toml_error(ok), "");
    const std::string deep = header + dotted(20) + " = {" + dotted(14) + " = {z = 1}}\n";
    EXPECT_TRUE(contains(toml_error(deep), "t.toml:2: a.a.a.a.a.a.…: key nesting is 65 deep"))
        << toml_error(deep);
    // Inside arrays, across lines.
    const std::string in_array = "x = [\n  1,\n  [{" + dotted(70) + " = 1}],\n]\n";
    EXPECT_TRUE(contains(toml_error(in_array), "t.toml:3: x.a.a.a.a.a.…: key nesting is 71 deep"))
        << toml_error(in_array);
    // A later header starts afresh.
    EXPECT_EQ(toml_error(header + "[b]\n" + dotted(60) + " = 1\n"), "");
}

TEST(TomlDepth, DeepArraysAndInlineTablesAreRefused) {
    // 200 kB of brackets: toml++'s own limit of 256 nested values holds.
    const std::string arrays = "a = " + repeat("[", 100000) + repeat("]", 100000) + "\n";
    EXPECT_TRUE(contains(toml_error(arrays), "t.toml:1: TOML syntax error")) << toml_error(arrays);
    const std::string tables = "a = " + repeat("{b=", 50000) + "1" + repeat("}", 50000) + "\n";
    EXPECT_TRUE(contains(toml_error(tables), "t.toml:1: a.b.b.b.b.b.…: key nesting is 65 deep"));
    const std::string mixed = "a = " + repeat("[{b=", 30000) + "1" + repeat("}]", 30000) + "\n";
    EXPECT_TRUE(contains(toml_error(mixed), "key nesting is 65 deep"));
    // Arrays alone nest up to toml++'s limit; that is not key nesting.
    EXPECT_EQ(toml_error("a = " + repeat("[", 200) + repeat("]", 200) + "\n"), "");
}

TEST(TomlDepth, StringsCommentsAndQuotedKeysAreNotNesting) {
    const std::string deep = dotted(1000);
    // Dots inside strings, comments and quoted keys are not key separators.
    EXPECT_EQ(toml_error("s = \"" + deep + "\"\n"), "");
    EXPECT_EQ(toml_error("s = '" + deep + "'\n"), "");
    EXPECT_EQ(toml_error("# " + deep + "\n"), "");
    EXPECT_EQ(toml_error("x = 1 # " + deep + "\n"), "");
    EXPECT_EQ(toml_error("\"" + deep + "\" = 1\n"), "");
    EXPECT_EQ(toml_error("'" + deep + "'.b = 1\n"), "");
    EXPECT_EQ(toml_error("m = \"\"\"\n[" + deep + "]\n\"\"\"\n"), "");
    EXPECT_EQ(toml_error("m = '''\n" + deep + " = 1\n'''\n"), "");
    EXPECT_EQ(toml_error("s = \"\\\"" + deep + "\"\n"), "");              // an escaped quote
    EXPECT_EQ(toml_error("m = \"\"\"\\\"\"\"" + deep + "\"\"\"\n"), "");  // \""" is not the end
    EXPECT_EQ(toml_error("a = [\"]\", '}', \"" + deep + "\"]\n"), "");
    EXPECT_EQ(toml_error("t = {s = \"}\", u = '" + deep + "'}\n"), "");
    EXPECT_EQ(toml_error("d = 1979-05-27 07:32:00.999\n"), "");
    // ...but a string's end is found exactly: what follows is scanned.
    const std::string after = dotted(100) + " = 1\n";
    EXPECT_TRUE(contains(toml_error("s = \"\\\\\"\n" + after), "t.toml:2:"));
    EXPECT_TRUE(contains(toml_error("m = \"\"\"x\"\"\"\"\"\n" + after), "t.toml:2:"));
    EXPECT_TRUE(contains(toml_error("m = '''\n\n'''\n" + after), "t.toml:4:"));
    EXPECT_TRUE(contains(toml_error("'a\\' = 1\n" + after), "t.toml:2:"));
    EXPECT_TRUE(
        contains(toml_error("\"a.b\" . c . " + dotted(63) + " = 1\n"), "key nesting is 65 deep"));
}

TEST(TomlDepth, PassesPresetAndSetOverrides) {
    TempDir dir;
    const std::string deep = "[shoot]\n" + dotted(100000) + " = 1\n";
    const std::string passes = dir.write("passes.toml", deep);
    EXPECT_TRUE(contains(input_error([&] { PassConfig::load(passes, {}); }),
                         passes + ":2: shoot.a.a.a.a.a.…: key nesting is 100001 deep"));
    // A preset file is read by the binary (apps/presets).
    const std::string preset = dir.write("deep-preset.toml", deep);
    const std::string scene = dir.write("scene/scene.toml", kCamera);
    const auto r = testing::run_caustica("config " + scene + " --preset " + preset);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, preset + ":2: shoot.a.a.a.a.a.…: key nesting is 100001 deep"))
        << r.output;
    const std::string set = "shoot.photons={" + dotted(100) + "=1}";
    EXPECT_TRUE(contains(input_error([&] { PassConfig::load(std::nullopt, {set}); }),
                         "value.a.a.a.a.a.…: key nesting is 101 deep"));
    const std::string nested = "shoot.photons=" + repeat("{a=", 10000) + "1" + repeat("}", 10000);
    EXPECT_TRUE(contains(input_error([&] { PassConfig::load(std::nullopt, {nested}); }),
                         "key nesting is 65 deep"));
}

// Through the binary: exit 2, the file and line named, nothing written.
TEST(TomlDepth, BinaryExitsTwoAndWritesNothing) {
    TempDir dir;
    const std::string scene = dir.write("deep.toml", kCamera + "[" + dotted(100000) + "]\n");
    const auto r = testing::run_caustica("render " + scene + " --out " + dir.file("out"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, scene + ":9: a.a.a.a.a.a.…: key nesting is 100000 deep"))
        << r.output;
    EXPECT_FALSE(fs::exists(dir.file("out")) && !fs::is_empty(dir.file("out")));
}

// ---- special files and sizes ----------------------------------------------------

// A FIFO (nobody writes to it), a device, a symlink to the device, a directory.
struct SpecialFiles {
    TempDir dir;
    std::vector<std::pair<std::string, std::string>> paths;  // path, expected kind
    SpecialFiles() {
        const std::string fifo = dir.file("fifo");
        EXPECT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
        const std::string link = dir.file("zero-link");
        fs::create_symlink("/dev/zero", link);
        fs::create_directory(dir.file("folder"));
        paths = {{fifo, "is a FIFO"},
                 {"/dev/zero", "is a character device"},
                 {link, "is a character device"},
                 {dir.file("folder"), "is a directory"}};
    }
};

TEST(TomlSpecialFiles, SceneFileIsRefused) {
    SpecialFiles s;
    for (const auto& [path, kind] : s.paths) {
        const std::string m = input_error([&] { load_scene(path); });
        EXPECT_TRUE(contains(m, path + ": the scene file " + kind + ", not a regular file")) << m;
    }
}

TEST(TomlSpecialFiles, PassesFileIsRefused) {
    SpecialFiles s;
    for (const auto& [path, kind] : s.paths) {
        const std::string m = input_error([&] { PassConfig::load(path, {}); });
        EXPECT_TRUE(contains(m, path + ": the pass configuration file " + kind)) << m;
    }
}

// A folder named passes.toml beside the scene is an error, not silently no
// configuration (while stats.json named it as the source).
TEST(TomlSpecialFiles, BinaryRefusesAPassesFolderBesideTheScene) {
    TempDir dir;
    const std::string scene = dir.write("scene.toml", kCamera);
    fs::create_directory(dir.file("passes.toml"));
    const auto r = testing::run_caustica("config " + scene);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(
        contains(r.output, dir.file("passes.toml") +
                               ": the pass configuration file is a directory, not a regular file"))
        << r.output;
}

TEST(TomlSpecialFiles, PresetFileIsRefused) {
    SpecialFiles s;
    const std::string scene = s.dir.write("scene.toml", kCamera);
    // Through the binary, which reads presets; the FIFO and the symlink suffice.
    for (const size_t k : {0, 2}) {
        const auto& [path, kind] = s.paths[k];
        const auto r = testing::run_caustica("config " + scene + " --preset " + path);
        EXPECT_EQ(r.status, 2) << r.output;
        EXPECT_TRUE(contains(r.output, path + ": the preset file " + kind)) << r.output;
    }
}

TEST(TomlSpecialFiles, IesFileIsRefused) {
    SpecialFiles s;
    for (const auto& [path, kind] : s.paths) {
        const std::string m = input_error([&] { load_ies(path); });
        EXPECT_TRUE(contains(m, path + ": the IES file " + kind)) << m;
        // From a scene: the light's line and key, then the file's problem.
        const std::string body =
            "[[lights]]\ntype = \"ies\"\nposition = [0, 2, 0]\nfile = \"" + path + "\"\n";
        const std::string sm = input_error([&] { testing::scene_from_string(kCamera + body); });
        EXPECT_TRUE(
            contains(sm, "test.toml:12: lights[0].file: " + path + ": the IES file " + kind))
            << sm;
    }
}

TEST(TomlSpecialFiles, BinaryRefusesAFifoScene) {
    TempDir dir;
    const std::string fifo = dir.file("scene.toml");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const auto r = testing::run_caustica("render " + fifo + " --out " + dir.file("out"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, fifo + ": the scene file is a FIFO")) << r.output;
}

TEST(TomlSpecialFiles, OversizedFileIsRefusedUnread) {
    TempDir dir;
    // Sparse: its size is refused before a byte is read.
    const std::string big = dir.write("big.toml", "");
    fs::resize_file(big, kMaxTomlBytes + 1);
    EXPECT_TRUE(contains(input_error([&] { load_scene(big); }),
                         big + ": the scene file is 8388609 bytes (8.0 MiB), more than the 8 MiB allowed"));
    const auto r =
        testing::run_caustica("config " + dir.write("scene.toml", kCamera) + " --preset " + big);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "more than the 8 MiB allowed")) << r.output;
    const std::string ies = dir.write("big.ies", "");
    fs::resize_file(ies, (uint64_t(16) << 20) + 1);
    EXPECT_TRUE(contains(input_error([&] { load_ies(ies); }), "more than the 16 MiB allowed"));
}

// ---- misspelt required keys -----------------------------------------------------

struct Typo {
    const char* what;
    const char* body;
    const char* expect;
    friend void PrintTo(const Typo& t, std::ostream* os) { *os << t.what; }
};

class TypoOfRequiredKey : public ::testing::TestWithParam<Typo> {};

TEST_P(TypoOfRequiredKey, IsReportedAsUnknownWithTheSuggestion) {
    const std::string m = input_error([&] { testing::scene_from_string(GetParam().body); });
    EXPECT_TRUE(contains(m, GetParam().expect)) << GetParam().what << ": got \"" << m << "\"";
}

INSTANTIATE_TEST_SUITE_P(
    Toml, TypoOfRequiredKey,
    ::testing::Values(
        Typo{"shape", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[materials.white]
type = "diffuse"
[[shapes]]
type = "sphere"
material = "white"
center = [0, 0, 0]
radiuss = 1
)",
             "test.toml:12: shapes[0].radiuss: unknown key; did you mean \"radius\"?"},
        Typo{"light", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[[lights]]
type = "spot"
positon = [0, 2, 0]
intensity = 1
cone_angle = 30
)",
             "test.toml:8: lights[0].positon: unknown key; did you mean \"position\"?"},
        Typo{"light's file", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[[lights]]
type = "ies"
position = [0, 2, 0]
fiel = "lamp.ies"
)",
             "test.toml:9: lights[0].fiel: unknown key; did you mean \"file\"?"},
        Typo{"camera", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov = 40
resolution = [4, 3]
)",
             "test.toml:4: camera.fov: unknown key; did you mean \"fov_y\"?"},
        Typo{"type", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[[shapes]]
typ = "sphere"
)",
             "test.toml:7: shapes[0].typ: unknown key; did you mean \"type\"?"},
        // The same for every error about an absent key, not only "required".
        Typo{"camera table", R"([camra]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
)",
             "test.toml:1: camra: unknown key; did you mean \"camera\"?"},
        Typo{"resolution", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolutoin = [4, 3]
)",
             "test.toml:5: camera.resolutoin: unknown key; did you mean \"resolution\"?"},
        Typo{"one of a light's intensities", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[[lights]]
type = "point"
position = [0, 2, 0]
intensty = 1
)",
             "test.toml:9: lights[0].intensty: unknown key; did you mean \"intensity\"?"},
        Typo{"one of an emitter's radiances", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[materials.white]
type = "diffuse"
[[shapes]]
type = "sphere"
material = "white"
center = [0, 0, 0]
radius = 1
emitter = { radiannce = 1 }
)",
             "test.toml:13: shapes[0].emitter.radiannce: unknown key; did you mean \"radiance\"?"},
        // Nothing near the missing key: it is reported missing.
        Typo{"missing", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
resolution = [4, 3]
)",
             "test.toml:1: camera.fov_y: is required (a number)"},
        Typo{"missing type", R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [4, 3]
[[shapes]]
radius = 1
)",
             "shapes[0].type: is required (one of \"sphere\", \"quad\""}),
    [](const auto& param) { return testing::test_name(param.param.what); });

// ---- numbers beyond float range ------------------------------------------------

// Finite as a double, infinite as the float a vector or colour holds.
TEST(TomlFloatRange, VectorsColoursAndPointListsFail) {
    auto error = [](const std::string& body) {
        return input_error([&] { testing::scene_from_string(kCamera + body); });
    };
    EXPECT_TRUE(contains(error("[[shapes]]\ntype = \"sphere\"\nmaterial = \"white\"\n"
                               "center = [1e39, 0, 0]\nradius = 1\n"),
                         "test.toml:12: shapes[0].center: coordinates must be within +-1e+12"));
    EXPECT_TRUE(contains(error("[[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n"
                               "vertices = [[0, 0, 0], [1, 0, 0], [1, -1e300, 0], [0, 1, 0]]\n"),
                         "test.toml:12: shapes[0].vertices: coordinates must be at most 3.4e38"));
    EXPECT_TRUE(contains(error("[[lights]]\ntype = \"point\"\nposition = [0, 2, 0]\n"
                               "intensity = 1e39\n"),
                         "test.toml:12: lights[0].intensity: must be at most 3.4e38"));
    EXPECT_TRUE(
        contains(error("[[lights]]\ntype = \"point\"\nposition = [0, 2, 0]\n"
                       "intensity = [1, 1e39, 1]\n"),
                 "test.toml:12: lights[0].intensity: every element must be at most 3.4e38"));
}

// ---- IES files ------------------------------------------------------------------

// Every prefix of a small valid file is an InputError or a valid profile:
// never a crash, never a non-finite value.
TEST(IesTruncation, EveryPrefixFailsCleanlyOrParses) {
    const std::string files[] = {
        "IESNA:LM-63-2002\n[TEST]truncation\nTILT=NONE\n"
        "1 1000 1 3 2 1 1 0.1 0.2 0.05\n1 1 12.5\n0 45 90\n0 90\n100 80 10\n100 70 5\n",
        "IESNA91\n[TEST]tilt\nTILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.8\n"
        "1 -1 2 2 1 1 2 0 0 0\n1.0 1.0 10\n0 90\n0\n50 25\n",
    };
    for (const std::string& text : files) {
        ASSERT_NO_THROW(parse_ies(text, "t.ies"));
        int parsed = 0;
        for (size_t n = 0; n <= text.size(); ++n) {
            try {
                const IesProfile p = parse_ies(text.substr(0, n), "t.ies");
                ++parsed;
                for (float c : p.candela) EXPECT_TRUE(std::isfinite(c) && c >= 0.0f) << n;
                EXPECT_TRUE(std::isfinite(p.total_lumens())) << n;
                EXPECT_TRUE(std::isfinite(p.intensity(30.0f, 45.0f))) << n;
            } catch (const InputError& e) {
                EXPECT_TRUE(contains(e.what(), "t.ies")) << e.what();
            }
        }
        // The whole file and the cuts inside its last number.
        EXPECT_GE(parsed, 1);
    }
}

// Counts that the file cannot hold fail before the table is allocated (here
// 10^10 values, 40 GB), and values the renderer's floats cannot carry fail.
TEST(IesLimits, TableLargerThanTheFileAndHugeCandela) {
    std::string angles_v, angles_h;
    for (int i = 0; i < 100000; ++i) angles_v += std::to_string(i * 0.0018) + " ";
    for (int i = 0; i < 100000; ++i) angles_h += std::to_string(i * 0.0009) + " ";
    const std::string big = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 100000 100000 1 1 0 0 0\n1 1 0\n" +
                            angles_v + "\n" + angles_h + "\n1 2 3\n";
    const std::string m = input_error([&] { parse_ies(big, "t.ies"); });
    EXPECT_TRUE(contains(m,
                         "t.ies:6: candela: 100000 x 100000 = 10000000000 values expected, "
                         "more than the rest of the file holds"))
        << m;
    const std::string head = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 10 2 1 1 1 0 0 0\n1 1 0\n0 90\n0\n";
    EXPECT_TRUE(contains(input_error([&] { parse_ies(head + "100 1e38\n", "t.ies"); }),
                         "t.ies:7: candela: 1e+38 times the multipliers (10) exceeds 1e+15 cd"));
    EXPECT_NO_THROW(parse_ies(head + "100 1e9\n", "t.ies"));
}

}  // namespace
}  // namespace caustica
