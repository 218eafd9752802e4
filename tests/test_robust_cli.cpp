// Bad-input and fault tests (docs/robustness.md): command-line values of
// every command (numbers, seeds, thread counts, lists, --set values, input
// files) and the files the small commands read (compare's images,
// converge's CSVs). Each bad value exits with status 2, names the option and
// the value, and writes nothing.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;
using testing::RunResult;
using testing::TempDir;

RunResult run(const std::string& args) { return testing::run_caustica(args); }

bool contains(const std::string& text, const std::string& what) {
    return text.find(what) != std::string::npos;
}

// Whether `folder` is missing or empty: nothing was written into it.
bool nothing_in(const fs::path& folder) {
    std::error_code ec;
    return !fs::exists(folder, ec) || fs::is_empty(folder, ec);
}

// Should the binary block on opening a FIFO, this opens it for writing
// after a few seconds and closes it again, so that the reader sees its end
// and the test fails on its expectations instead of hanging.
class FifoUnblocker {
public:
    explicit FifoUnblocker(std::string path)
        : path_(std::move(path)), thread_([this] { loop(); }) {}
    ~FifoUnblocker() {
        done_ = true;
        thread_.join();
    }

private:
    void loop() {
        const auto start = std::chrono::steady_clock::now();
        while (!done_) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            if (std::chrono::steady_clock::now() - start < std::chrono::seconds(5)) continue;
            const int fd = ::open(path_.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
            if (fd >= 0) ::close(fd);
        }
    }
    std::string path_;
    std::atomic<bool> done_{false};
    std::thread thread_;
};

// A scene folder "s" in `dir` (the point-lit room, 16 x 12 pixels).
std::string write_scene(const TempDir& dir) {
    return dir.write("s/scene.toml", testing::kPointLitRoom);
}

// ---- numbers: finite, in range ---------------------------------------------

struct BadValue {
    const char* command;  // "render", "converge", "bench gather", ...: SCENE and OUT replaced
    const char* args;
    const char* expect;   // in the message, with the option's name and the value
};

class CliRefusesValue : public ::testing::TestWithParam<BadValue> {};

TEST_P(CliRefusesValue, WithStatusTwoNamingOptionAndValue) {
    TempDir dir;
    const std::string scene = write_scene(dir);
    fs::create_directories(dir.path() / "out");  // mesh --out needs its folder
    std::string args = std::string(GetParam().command) + " " + GetParam().args;
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"SCENE", scene},
                                   {"OUT", dir.file("out")}}) {
        for (size_t at; (at = args.find(from)) != std::string::npos;) args.replace(at, from.size(), to);
    }
    const RunResult r = run(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.output;
    EXPECT_TRUE(contains(r.output, GetParam().expect)) << args << "\n" << r.output;
    EXPECT_TRUE(nothing_in(dir.path() / "out")) << args;
}

INSTANTIATE_TEST_SUITE_P(
    Numbers, CliRefusesValue,
    ::testing::Values(
        // NaN passed CLI11's range checks; huge budgets ran for ever.
        BadValue{"render", "SCENE --out OUT --time-limit nan",
                 "--time-limit: expected a finite number in (0, 1e6], got \"nan\""},
        BadValue{"render", "SCENE --out OUT --time-limit 1e308",
                 "--time-limit: expected a finite number in (0, 1e6], got \"1e308\""},
        BadValue{"render", "SCENE --out OUT --time-limit 1000001", "got \"1000001\""},
        BadValue{"render", "SCENE --out OUT --time-limit inf", "--time-limit"},
        BadValue{"render", "SCENE --out OUT --time-limit -1", "--time-limit"},
        // Exit status 1 and silence before: a usage mistake is status 2.
        BadValue{"render", "SCENE --out OUT --mask-emitters 20", "--mask-emitters requires --reference"},
        BadValue{"render", "SCENE --out OUT --target-error 0.01 --set shoot.photons=1000",
                 "--target-error: needs shoot.photons = \"auto\""},
        // 1e6 is an integer; 1e30 is one too large, not "a number".
        BadValue{"config", "SCENE --set shoot.photons=1e30",
                 "shoot.photons: expected an integer, found a whole number too large for one (1e+30)"},
        // 0 was taken for no limit at all.
        BadValue{"render", "SCENE --out OUT --time-limit 0",
                 "--time-limit: expected a finite number in (0, 1e6], got \"0\""},
        BadValue{"plan", "SCENE --time-limit 0", "--time-limit: expected a finite number in (0, 1e6]"},
        BadValue{"render", "SCENE --out OUT --time-limit 5s",
                 "--time-limit: expected a number in (0, 1e6], got \"5s\""},
        // strtod reads hexadecimal: 0x10 was taken as 16 s.
        BadValue{"render", "SCENE --out OUT --time-limit 0x10",
                 "--time-limit: expected a number in (0, 1e6], got \"0x10\""},
        // A limit the writes alone overrun: a 3840 x 3840 render at 20 s took 46 s.
        BadValue{"render", "SCENE --out OUT --scale 16 --time-limit 0.1",
                 "--time-limit: 0.1 s cannot be kept at 256x192: writing the EXR and the PNG "
                 "previews of its"},
        BadValue{"render", "SCENE --out OUT --scale nan",
                 "--scale: expected a finite number in [0.001, 16], got \"nan\""},
        BadValue{"render", "SCENE --out OUT --scale -inf", "--scale"},
        BadValue{"converge", "SCENE --reference r.exr --methods default --times 1 --out OUT "
                             "--mask-emitters nan",
                 "--mask-emitters: expected a finite number"},
        BadValue{"converge", "SCENE --reference r.exr --methods default --times 1 --out OUT "
                             "--repeats 1001",
                 "--repeats: expected an integer in [1, 1000], got \"1001\""},
        BadValue{"bench gather", "SCENE --repeats 0", "--repeats: expected an integer in [1, 1000]"},
        BadValue{"bench shoot", "SCENE --repeats 1e3", "--repeats: expected an integer"},
        BadValue{"bench illummap", "SCENE --time-limit nan",
                 "--time-limit: expected a finite number in (0, 1e6], got \"nan\""},
        BadValue{"compare", "SCENE SCENE --mask-emitters nan", "--mask-emitters"},
        // Seeds: -1 wrapped to 2^64 - 1, 2^64 and more clamped.
        BadValue{"render", "SCENE --out OUT --seed -1",
                 "--seed: expected an integer in [0, 9223372036854775807], got \"-1\""},
        BadValue{"render", "SCENE --out OUT --seed 18446744073709551616",
                 "got \"18446744073709551616\""},
        BadValue{"render", "SCENE --out OUT --seed 9223372036854775808",
                 "got \"9223372036854775808\""},
        BadValue{"render", "SCENE --out OUT --seed 1.5", "--seed: expected an integer"},
        BadValue{"converge", "SCENE --reference r.exr --methods default --times 1 --out OUT "
                             "--seed -1",
                 "--seed: expected an integer in [0, 9223372036854775807], got \"-1\""},
        // Thread counts: 100000 quietly became 257.
        BadValue{"render", "SCENE --out OUT --threads 100000",
                 "--threads: expected an integer in [0, "},
        BadValue{"render", "SCENE --out OUT --threads -1", "--threads"},
        BadValue{"bench gather", "SCENE --threads 100000", "--threads: expected an integer"},
        BadValue{"bench shoot", "SCENE --threads 100000", "--threads: expected an integer"},
        BadValue{"converge", "SCENE --reference r.exr --methods default --times 1 --out OUT "
                             "--threads 100000",
                 "--threads: expected an integer"},
        // Meshes: the lift overflowed into "profile is not counter-clockwise".
        BadValue{"mesh", "tumbler --out OUT/x.ply --lift 1e39",
                 "--lift: expected a finite number in [-1000, 1000], got \"1e39\""},
        BadValue{"mesh", "brilliant --out OUT/x.ply --lift nan", "--lift"},
        BadValue{"mesh", "tumbler --out OUT/x.ply --scale 1e39",
                 "--scale: expected a finite number in [0.001, 1000], got \"1e39\""},
        BadValue{"mesh", "bowl --out OUT/x.ply --scale 1e-9", "--scale"},
        BadValue{"mesh", "tumbler --out OUT/x.ply --segments 2147483648",
                 "--segments: expected an integer in [3, 4096], got \"2147483648\""},
        BadValue{"mesh", "wineglass --out OUT/x.ply --segments 2000",
                 "--segments: 2000 segments make a wineglass of"},
        BadValue{"mesh", "brilliant --out OUT/x.ply --lift 100",
                 "--lift: at --lift 100 and --scale 1 the brilliant's detail is lost"}),
    [](const auto& p) { return std::to_string(p.index); });

TEST(CliValues, IntegersAreDecimalAndTheLimitsAreUsable) {
    // CLI11 alone reads 010 as octal 8; the checked value is decimal.
    TempDir dir;
    const std::string scene = write_scene(dir);
    const RunResult r = run("render " + scene + " --out " + dir.file("out") +
                            " --set gather.spp=1 --quiet --seed 010 --threads 010");
    ASSERT_EQ(r.status, 0) << r.output;
    const nlohmann::json stats = nlohmann::json::parse(testing::read_text(dir.file("out/s.stats.json")));
    EXPECT_EQ(stats["seed"], 10);
    EXPECT_EQ(stats["threads"], 10);
    const RunResult top = run("render " + scene + " --out " + dir.file("top") +
                              " --set gather.spp=1 --quiet --seed 9223372036854775807 --threads 256");
    ASSERT_EQ(top.status, 0) << top.output;
    const nlohmann::json s2 = nlohmann::json::parse(testing::read_text(dir.file("top/s.stats.json")));
    EXPECT_EQ(s2["seed"].get<uint64_t>(), 9223372036854775807ull);
}

// A limit that every pixel's first sample overruns, with the writes well
// inside it: the camera inside a mirror sphere, each of 256 x 192 samples
// 1024 bounces on one thread (about 11 s a pass where the writes take
// 0.08 s), refused at 2 s before anything is written. (At 0.5 s a start
// slowed by a loaded machine, 0.45 s of it, was refused by the watchdog
// first, rightly but with another message.)
TEST(CliValues, ALimitOnePassWouldOverrunIsRefused) {
    TempDir dir;
    const std::string scene = dir.write("m/scene.toml", R"([camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov_y = 40
resolution = [16, 12]
[materials.silver]
type = "mirror"
[materials.white]
type = "diffuse"
albedo = 0.5
[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "silver"
[[shapes]]
type = "quad"
material = "white"
vertices = [[-0.1, -0.5, -0.1], [-0.1, -0.5, 0.1], [0.1, -0.5, 0.1], [0.1, -0.5, -0.1]]
[[lights]]
type = "point"
position = [0, 0.5, 0]
intensity = 1
)");
    const RunResult r = run("render " + scene + " --out " + dir.file("out") +
                            " --scale 16 --threads 1 --set gather.max_depth=1024 --set "
                            "gather.rr_depth=1024 --set output.png=false --time-limit 2");
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "--time-limit: 2.0 s cannot be kept at 256x192: every pixel's "
                                   "first camera sample is expected to take about"))
        << r.output;
    EXPECT_TRUE(contains(r.output, "on 1 thread(s), and writing the EXR of its 5 layers about"))
        << r.output;
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
}

TEST(CliValues, HelpStatesTheLimits) {
    const RunResult render = run("render --help");
    EXPECT_EQ(render.status, 0);
    for (const char* s : {"at most 1e6 s", "0 to 2^63-1", "at most 256", "0.001 to 16"}) {
        EXPECT_TRUE(contains(render.output, s)) << s << "\n" << render.output;
    }
    const RunResult mesh = run("mesh --help");
    for (const char* s : {"0.001 to 1000", "-1000 to 1000", "3 to 4096"}) {
        EXPECT_TRUE(contains(mesh.output, s)) << s << "\n" << mesh.output;
    }
    const RunResult converge = run("converge --help");
    EXPECT_TRUE(contains(converge.output, "each in (0, 1e6]")) << converge.output;
}

// ---- --set values -----------------------------------------------------------

class CliSetRefuses : public ::testing::TestWithParam<const char*> {};

TEST_P(CliSetRefuses, ControlCharactersNamingTheSet) {
    // A newline ended the TOML value: "gather.spp=2\ngather.max_depth=3"
    // set only spp and dropped the rest silently.
    TempDir dir;
    const std::string scene = write_scene(dir);
    std::string command = GetParam();
    for (size_t at; (at = command.find("SCENE")) != std::string::npos;) command.replace(at, 5, scene);
    for (size_t at; (at = command.find("OUT")) != std::string::npos;) {
        command.replace(at, 3, dir.file("out"));
    }
    const RunResult r = run(command + " --set 'gather.spp=2\ngather.max_depth=3'");
    EXPECT_EQ(r.status, 2) << command << "\n" << r.output;
    EXPECT_TRUE(contains(r.output, "--set: control character 0x0a at position 13 of "
                                   "\"gather.spp=2\\ngather.max_depth=3\": a --set holds one key "
                                   "and one value on a single line"))
        << command << "\n" << r.output;
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
}

INSTANTIATE_TEST_SUITE_P(
    EveryCommand, CliSetRefuses,
    ::testing::Values("render SCENE --out OUT",
                      "converge SCENE --reference r.exr --methods default --times 1 --out OUT",
                      "config SCENE", "bench gather SCENE", "bench shoot SCENE"),
    [](const auto& p) { return std::to_string(p.index); });

TEST(CliSet, RefusesATab) {
    TempDir dir;
    const RunResult tab = run("config " + write_scene(dir) + " --set 'gather.spp=2\t'");
    EXPECT_EQ(tab.status, 2) << tab.output;
    EXPECT_TRUE(contains(tab.output, "--set: control character 0x09 at position 13 of "
                                     "\"gather.spp=2\\t\""))
        << tab.output;
}

// ---- the pass configuration: a regular file or nothing -----------------------

TEST(CliPasses, RefusesAFolderGivenAsPasses) {
    TempDir dir;
    const std::string scene = write_scene(dir);
    fs::create_directories(dir.path() / "p.toml");
    for (const std::string& command : {"render " + scene + " --out " + dir.file("out"),
                                       "config " + scene, "bench gather " + scene}) {
        const RunResult r = run(command + " --passes " + dir.file("p.toml"));
        EXPECT_EQ(r.status, 2) << command << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, "--passes: " + dir.file("p.toml") +
                                           ": the pass configuration file is a directory"))
            << r.output;
    }
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
}

TEST(CliPasses, RefusesAFolderNamedPassesTomlBesideTheScene) {
    // It was skipped while stats.json named it as the configuration's source.
    TempDir dir;
    const std::string scene = write_scene(dir);
    fs::create_directories(dir.path() / "s" / "passes.toml");
    for (const std::string& command : {"render " + scene + " --out " + dir.file("out"),
                                       "config " + scene}) {
        const RunResult r = run(command);
        EXPECT_EQ(r.status, 2) << command << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, dir.file("s/passes.toml") +
                                           ": the pass configuration file is a directory, not a "
                                           "regular file"))
            << r.output;
    }
    // So is a symlink to nothing: not silently "no passes.toml".
    fs::remove(dir.path() / "s" / "passes.toml");
    fs::create_symlink(dir.path() / "nowhere.toml", dir.path() / "s" / "passes.toml");
    const RunResult dangling = run("config " + scene);
    EXPECT_EQ(dangling.status, 2) << dangling.output;
    EXPECT_TRUE(contains(dangling.output, "passes.toml: cannot open the pass configuration file"))
        << dangling.output;
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
}

TEST(CliPasses, RefusesAFifoWithoutBlocking) {
    TempDir dir;
    const std::string scene = write_scene(dir);
    const std::string fifo = dir.file("fifo.toml");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const FifoUnblocker unblocker(fifo);
    const RunResult given = run("render " + scene + " --out " + dir.file("out") + " --passes " + fifo);
    EXPECT_EQ(given.status, 2) << given.output;
    EXPECT_TRUE(contains(given.output, "--passes: " + fifo + ": the pass configuration file is a FIFO"))
        << given.output;
    const std::string beside = dir.file("s/passes.toml");
    ASSERT_EQ(::mkfifo(beside.c_str(), 0600), 0);
    const FifoUnblocker unblocker2(beside);
    const RunResult found = run("render " + scene + " --out " + dir.file("out"));
    EXPECT_EQ(found.status, 2) << found.output;
    EXPECT_TRUE(contains(found.output, beside + ": the pass configuration file is a FIFO"))
        << found.output;
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
}

TEST(CliScene, RefusesAFolderOrFifoAsTheSceneOfEveryCommand) {
    TempDir dir;
    const std::string fifo = dir.file("scene.toml");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const FifoUnblocker unblocker(fifo);
    for (const std::string& command :
         {"render " + fifo + " --out " + dir.file("out"), "config " + fifo, "bench shoot " + fifo,
          "converge " + fifo + " --reference r.exr --methods default --times 1 --out " +
              dir.file("out"),
          "render " + dir.path().string() + " --out " + dir.file("out")}) {
        const RunResult r = run(command);
        EXPECT_EQ(r.status, 2) << command << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, "scene: ") && contains(r.output, "the scene file is a "))
            << command << "\n" << r.output;
    }
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
}

// A mesh or an image given as the scene is said to be one (it was read as
// TOML, a syntax error at its first byte); a reference of another size,
// and an empty --out, are usage mistakes (status 2, they were 1).
TEST(CliScene, RefusesAMeshAsTheSceneAndAReferenceOfAnotherSize) {
    TempDir dir;
    const std::string mesh = dir.write("drop.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    RunResult r = run("render " + mesh + " --out " + dir.file("out"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "drop.obj: a .obj file is not a scene")) << r.output;
    EXPECT_TRUE(contains(r.output, "type = \"mesh\"")) << r.output;
    // A JSON scene (another renderer's) is said to be one, not a TOML syntax error.
    r = run("render " + dir.write("scene.json", "{\"camera\": {}}\n") + " --out " + dir.file("out"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "scene.json: a .json file is not a scene")) << r.output;
    const std::string scene = write_scene(dir);
    const std::string ref = testing::write_exr_image(dir, "ref.exr", 8, 8, [](int, int) { return Color(0.5f); });
    r = run("render " + scene + " --time-limit 5 --reference " + ref + " --out " + dir.file("out"));  // 16 x 12
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "ref.exr: the reference is 8x8, the render 16x12")) << r.output;
    EXPECT_TRUE(nothing_in(dir.path() / "out"));
    r = run("render " + scene + " --out ''");
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "--out: an empty folder name")) << r.output;
}

// ---- converge: lists and CSV files ------------------------------------------

class ConvergeInput : public ::testing::Test {
protected:
    TempDir dir_;
    std::string scene_ = write_scene(dir_);
    std::string out_ = dir_.file("conv");

    RunResult converge(const std::string& args) {
        return run("converge " + scene_ + " --out " + out_ + " --no-chart " + args);
    }
};

struct ConvergeCase {
    std::string args_or_text;
    std::string expect;
};

class ConvergeRefusesList : public ConvergeInput,
                            public ::testing::WithParamInterface<ConvergeCase> {};

TEST_P(ConvergeRefusesList, NamingTheItem) {
    const RunResult r = converge("--reference r.exr " + GetParam().args_or_text);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, GetParam().expect)) << r.output;
    EXPECT_TRUE(nothing_in(out_));
}

INSTANTIATE_TEST_SUITE_P(
    Items, ConvergeRefusesList,
    ::testing::Values(
        ConvergeCase{"--methods default --times 0.2,,0.3",
                     "command line: --times: item 2 of \"0.2,,0.3\" is empty"},
        ConvergeCase{"--methods default --times 0.2,", "--times: item 2 of \"0.2,\" is empty"},
        ConvergeCase{"--methods default --times ''", "--times: item 1 of \"\" is empty"},
        ConvergeCase{"--methods default --times 0.2,0.3,0.2",
                     "--times: item 3 of \"0.2,0.3,0.2\" repeats \"0.2\""},
        ConvergeCase{"--methods default --times 0.2 --times 0.20",
                     "--times: the time \"0.20\" repeats"},
        ConvergeCase{"--methods default --times 0.2,x",
                     "--times: every time must be a positive number of seconds up to 1e6, got \"x\""},
        ConvergeCase{"--methods default --times -1", "--times: every time must be a positive number of seconds up to 1e6, got \"-1\""},
        ConvergeCase{"--methods default --times 0", "got \"0\""},
        ConvergeCase{"--methods default --times nan", "got \"nan\""},
        // Ran for ever, announced as "about -2147483648 s".
        ConvergeCase{"--methods default --times 1e308", "got \"1e308\""},
        ConvergeCase{"--methods default,,pathtraced --times 1",
                     "--methods: item 2 of \"default,,pathtraced\" is empty"},
        ConvergeCase{"--methods default,pathtraced,default --times 1",
                     "--methods: item 3 of \"default,pathtraced,default\" repeats \"default\""}),
    [](const auto& p) { return std::to_string(p.index); });

class ConvergeRefusesBaseline : public ConvergeInput,
                                public ::testing::WithParamInterface<ConvergeCase> {};

TEST_P(ConvergeRefusesBaseline, NamingItsLine) {
    // The chart script skipped what it could not read.
    const std::string baseline = dir_.write("baseline.csv", GetParam().args_or_text);
    const RunResult r =
        converge("--reference r.exr --methods default --times 1 --baseline " + baseline);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, baseline + GetParam().expect)) << r.output;
    EXPECT_TRUE(nothing_in(out_));
}

INSTANTIATE_TEST_SUITE_P(
    Files, ConvergeRefusesBaseline,
    ::testing::Values(
        ConvergeCase{"garbage\n", ":1: expected the header method,seconds,relmse,caustic_relmse"},
        ConvergeCase{"method,relmse,seconds,caustic_relmse\nx,1,1,1\n", ":1: expected the header"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\npbrt,60,0.04\n",
                     ":2: has 3 cells, expected 4"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\npbrt,60,0.04,0.1,9\n",
                     ":2: has 5 cells"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\npbrt,sixty,0.04,0.1\n",
                     ":2: seconds: expected a finite number > 0, got \"sixty\""},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\npbrt,0,0.04,0.1\n", ":2: seconds"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\npbrt,60,nan,0.1\n",
                     ":2: relmse: expected a finite number >= 0, got \"nan\""},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\npbrt,60,0.1,-1\n",
                     ":2: caustic_relmse"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\n\npbrt,60,,\n",
                     ":3: gives neither relmse nor caustic_relmse"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\n,60,0.1,0.1\n", ":2: method: is empty"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\n\"a,b\",60,0.1,0.1\n",
                     ":2: quoted cells are not supported"},
        ConvergeCase{"method,seconds,relmse,caustic_relmse\n", ": holds no point"},
        ConvergeCase{"", ": holds no point"}),
    [](const auto& p) { return std::to_string(p.index); });

TEST_F(ConvergeInput, RefusesAFolderAsBaseline) {
    fs::create_directories(dir_.path() / "folder.csv");
    const RunResult folder = converge("--reference r.exr --methods default --times 1 --baseline " +
                                      dir_.file("folder.csv"));
    EXPECT_EQ(folder.status, 2) << folder.output;
    EXPECT_TRUE(contains(folder.output, "--baseline: " + dir_.file("folder.csv") +
                                            ": the baseline CSV is a directory"))
        << folder.output;
    EXPECT_TRUE(nothing_in(out_));
}

// Two methods the results would call alike (their files' stems) are
// refused: their rows, chart line and kept renders were one method's.
TEST_F(ConvergeInput, RefusesTwoMethodsOfOneName) {
    const std::string a = dir_.write("a/fast.toml", "[gather]\nspp = 1\n");
    const std::string b = dir_.write("b/fast.toml", "[gather]\nspp = 2\n");
    const std::string d = dir_.write("c/default.toml", "[gather]\nspp = 2\n");
    for (const std::string& methods : {a + "," + b, "default," + d}) {
        const RunResult r = converge("--reference " + dir_.file("missing.exr") + " --methods " + methods + " --times 1");
        EXPECT_EQ(r.status, 2) << r.output;
        EXPECT_TRUE(contains(r.output, "--methods: ") && contains(r.output, "rename one")) << r.output;
        EXPECT_TRUE(nothing_in(out_));
    }
}

TEST_F(ConvergeInput, AcceptsTheShippedBaseline) {
    // The documented format, as docs/accuracy.md uses it (read before the
    // missing reference is noticed).
    const RunResult r = converge("--reference " + dir_.file("missing.exr") +
                                 " --methods default --times 1 --baseline " +
                                 testing::source_path("docs/accuracy/pbrt-cornell-glass.csv"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "missing.exr: no such file")) << r.output;
}

// A reference of the point-lit room, made once for the cases below.
struct KeptReference {
    TempDir dir;
    std::string path = dir.file("ref/s.exr");
    KeptReference() {
        const RunResult r = run("render " + write_scene(dir) + " --out " + dir.file("ref") +
                                " --set gather.spp=1 --quiet --seed 5");
        EXPECT_EQ(r.status, 0) << r.output;
    }
};

class ConvergeRefusesKeptCsv : public ConvergeInput,
                               public ::testing::WithParamInterface<ConvergeCase> {};

TEST_P(ConvergeRefusesKeptCsv, NamingItsLine) {
    // std::stoi read "4x" as 4; a short or foreign file was taken as rows.
    static const KeptReference reference;
    fs::create_directories(dir_.path() / "kept");
    dir_.write("kept/convergence.csv", GetParam().args_or_text);
    const RunResult r = converge("--reference " + reference.path + " --from " + dir_.file("kept"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, dir_.file("kept/convergence.csv") + GetParam().expect))
        << r.output;
    EXPECT_TRUE(nothing_in(out_));
}

const char* const kKeptHeader =
    "method,requested_seconds,seconds,spp,photons,iterations,seed,repeat,rmse\n";

INSTANTIATE_TEST_SUITE_P(
    Files, ConvergeRefusesKeptCsv,
    ::testing::Values(
        ConvergeCase{"method,seconds\n", ":1: expected the header of a converge CSV"},
        ConvergeCase{std::string(kKeptHeader) + "default,1,1.0,4,0,1,1,0\n",
                     ":2: has 8 cells, the header 9"},
        ConvergeCase{std::string(kKeptHeader) + "default,1,1.0,4x,0,1,1,0,0.1\n",
                     ":2: spp: expected an integer in [0, 2147483647], got \"4x\""},
        ConvergeCase{std::string(kKeptHeader) + "default,nan,1.0,4,0,1,1,0,0.1\n",
                     ":2: requested_seconds: expected a finite number > 0, got \"nan\""},
        ConvergeCase{std::string(kKeptHeader) + "default,1e308,1.0,4,0,1,1,0,0.1\n",
                     ":2: requested_seconds"},
        ConvergeCase{std::string(kKeptHeader) + "default,1,1.0,4,0,1,-1,0,0.1\n", ":2: seed"},
        ConvergeCase{kKeptHeader, ": holds no render"}),
    [](const auto& p) { return std::to_string(p.index); });

TEST_F(ConvergeInput, QuotesPathsForTheChartScript) {
    // A quote in --out broke the shell command that runs the chart script.
    static const KeptReference reference;
    const std::string out = dir_.file("it's");
    const RunResult r = run("converge " + scene_ + " --reference " + reference.path +
                            " --methods default --times 0.05 --out \"" + out + "\"");
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(fs::exists(fs::path(out) / "convergence.png")) << r.output;
}

// ---- compare and converge: image inputs ---------------------------------------

constexpr int kW = 8, kH = 6;

ImageLayer layer_of(const std::string& name, float value) {
    return {name, std::vector<float>(size_t(3) * kW * kH, value)};
}

std::string write_image(const TempDir& dir, const std::string& name, std::vector<ImageLayer> layers,
                        int w = kW, int h = kH) {
    LayeredImage image;
    image.width = w;
    image.height = h;
    image.layers = std::move(layers);
    const std::string path = dir.file(name);
    write_exr(path, image);
    return path;
}

TEST(CompareInput, RefusesNonFinitePixelsNamingFileLayerCountAndFirstPixel) {
    TempDir dir;
    const std::string good = write_image(dir, "good.exr", {layer_of("", 0.5f), layer_of("caustic", 0.1f)});
    ImageLayer nan_layer = layer_of("caustic", 0.1f);
    nan_layer.rgb[3 * (2 * kW + 5) + 1] = std::numeric_limits<float>::quiet_NaN();  // pixel 5,2 G
    nan_layer.rgb[3 * (4 * kW + 1)] = std::numeric_limits<float>::infinity();
    const std::string bad = write_image(dir, "bad.exr", {layer_of("", 0.5f), nan_layer});
    // Printed nan with exit 0.
    const RunResult a = run("compare " + bad + " " + good);
    EXPECT_EQ(a.status, 2) << a.output;
    EXPECT_TRUE(contains(a.output, bad + ": layer \"caustic\" has 2 NaN or infinite values (the "
                                         "first at pixel 5,2, G = nan)"))
        << a.output;
    const RunResult b = run("compare " + good + " " + bad + " --layer caustic --json");
    EXPECT_EQ(b.status, 2) << b.output;
    EXPECT_TRUE(contains(b.output, bad + ": layer \"caustic\" has 2 NaN")) << b.output;
    // The layer not compared does not matter.
    const RunResult c = run("compare " + bad + " " + good + " --layer combined");
    EXPECT_EQ(c.status, 0) << c.output;
    ImageLayer inf_combined = layer_of("", 0.5f);
    inf_combined.rgb[0] = -std::numeric_limits<float>::infinity();
    const std::string ref = write_image(dir, "ref.exr", {inf_combined, layer_of("caustic", 0.1f)});
    const RunResult masked = run("compare " + good + " " + ref + " --layer caustic --mask-emitters 1");
    EXPECT_EQ(masked.status, 2) << masked.output;
    EXPECT_TRUE(contains(masked.output, ref + ": layer \"combined\" has 1 NaN or infinite values "
                                              "(the first at pixel 0,0, R = -inf)"))
        << masked.output;
}

TEST(CompareInput, RefusesSpecialFilesWithoutBlocking) {
    TempDir dir;
    const std::string good = write_image(dir, "good.exr", {layer_of("", 0.5f)});
    const std::string fifo = dir.file("fifo.exr");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const FifoUnblocker unblocker(fifo);
    fs::create_symlink("/dev/zero", dir.path() / "zero.exr");
    struct Case {
        std::string args, expect;
    };
    for (const Case& c : {
             Case{fifo + " " + good, fifo + ": the image is a FIFO, not a regular file"},
             Case{good + " " + fifo, fifo + ": the image is a FIFO"},
             Case{"/dev/zero " + good, "/dev/zero: the image is a character device"},
             Case{good + " " + dir.file("zero.exr"),
                  dir.file("zero.exr") + ": the image is a character device"},
             Case{dir.path().string() + " " + good, ": the image is a directory"},
         }) {
        const RunResult r = run("compare " + c.args);
        EXPECT_EQ(r.status, 2) << c.args << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, c.expect)) << c.args << "\n" << r.output;
    }
}

// An image file declares its own size; a 1 KB file claiming 10^10 pixels
// used to be allocated (bad_alloc, or the machine pushed into swap).
TEST(CompareInput, RefusesADeclaredSizeThatCannotFitInMemory) {
    if (physical_memory_bytes() > (uint64_t(400) << 30)) GTEST_SKIP() << "447 GiB would fit here";
    TempDir dir;
    const std::string good = write_image(dir, "good.exr", {layer_of("", 0.5f)});
    const std::string huge =
        dir.write("huge.pfm", "PF\n100000 100000\n-1.0\n" + std::string(1000, '\0'));
    const RunResult r = run("compare " + huge + " " + good);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, huge + ": the image's declared size needs about 223.5 GiB to "
                                          "read, more than the"))
        << r.output;
    // In process too: read_image refuses it before allocating.
    try {
        read_image(huge);
        ADD_FAILURE() << "read_image accepted " << huge;
    } catch (const InputError& e) {
        EXPECT_TRUE(contains(e.what(), "half the physical memory")) << e.what();
    }
}

TEST(CompareInput, RefusesImagesOfDifferentSizes) {
    TempDir dir;
    const std::string a = write_image(dir, "a.exr", {layer_of("", 0.5f)});
    LayeredImage wide;
    wide.width = kW + 1;
    wide.height = kH;
    wide.layers = {{"", std::vector<float>(size_t(3) * (kW + 1) * kH, 0.5f)}};
    const std::string b = dir.file("b.exr");
    write_exr(b, wide);
    const RunResult r = run("compare " + a + " " + b);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, b + ": its size 9x6 differs from " + a + "'s 8x6")) << r.output;
}

TEST(ConvergeImages, RefusesANonFiniteOrSpecialReference) {
    TempDir dir;
    const std::string scene = dir.write("s/scene.toml", testing::kPointLitRoom);
    LayeredImage ref;
    ref.width = 16;
    ref.height = 12;
    ref.layers = {{"", std::vector<float>(size_t(3) * 16 * 12, 0.5f)}};
    ref.layers[0].rgb[3 * 17 + 2] = std::numeric_limits<float>::quiet_NaN();
    write_exr(dir.file("ref.exr"), ref);
    const RunResult r = run("converge " + scene + " --reference " + dir.file("ref.exr") +
                            " --methods default --times 1 --no-chart --out " + dir.file("conv"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, dir.file("ref.exr") +
                                       ": layer \"combined\" has 1 NaN or infinite values (the "
                                       "first at pixel 1,1, B = nan)"))
        << r.output;
    const RunResult folder = run("converge " + scene + " --reference " + dir.path().string() +
                                 " --methods default --times 1 --no-chart --out " + dir.file("conv"));
    EXPECT_EQ(folder.status, 2) << folder.output;
    EXPECT_TRUE(contains(folder.output, "the reference image is a directory")) << folder.output;
    EXPECT_TRUE(nothing_in(dir.path() / "conv"));
}

}  // namespace
}  // namespace caustica
