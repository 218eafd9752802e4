// `caustica view` (apps/cmd_view.cpp): its errors from the command line, and
// the page in a real browser. The browser test renders two small images,
// reads what the page must show straight from the EXR files (read_image) and
// from `caustica compare --json`, and runs tests/browser/view_check.mjs,
// which drives Debian's Chromium (headless, through npm's playwright-core)
// over the served page and over the --html file: the layer list, the pixel
// inspector, A/B flipping, the error numbers of a region, and screenshots
// (written to build/tests/view-screenshots/). Skipped, with
// a message, where Chromium, Node.js or playwright-core is missing
// (scripts/install-test-deps.sh installs them).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <signal.h>

#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using testing::run_caustica;
using testing::TempDir;

std::string chromium_path() {
    if (const char* c = std::getenv("CAUSTICA_CHROMIUM")) return c;
    return "/usr/bin/chromium";
}

std::string find_node() {
    for (const char* p : {"/usr/bin/node", "/usr/local/bin/node"}) {
        if (fs::exists(p)) return p;
    }
    return "";
}

fs::path browser_dir() { return fs::path(CAUSTICA_SOURCE_DIR) / "tests" / "browser"; }

TEST(Viewer, CommandLineErrors) {
    TempDir dir;
    auto r = run_caustica("view " + dir.file("none.exr"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("no such file or folder"), std::string::npos) << r.output;
    fs::create_directories(dir.file("empty"));
    r = run_caustica("view " + dir.file("empty"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("holds no .exr image"), std::string::npos) << r.output;
    dir.write("bad.exr", "not an image");
    r = run_caustica("view " + dir.file("bad.exr") + " --html " + dir.file("v.html"));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("bad.exr"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir.file("v.html"))) << "nothing written";
    r = run_caustica("view " + dir.file("empty") + " --port 70000");
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("--port"), std::string::npos) << r.output;
}

// A port another viewer serves on is in use: the second viewer exits 1
// saying so (with the library's default socket options it listened beside
// the first, and the kernel split the requests between the two); the
// server answers a favicon request and indices past the end, however
// long, with no error.
TEST(Viewer, APortAnotherViewerServesIsInUse) {
    TempDir dir;
    const std::string image = write_exr_image(dir, "a.exr", 4, 3, [](int x, int y) { return Color(float(x + y)); });
    // The shell prints its pid and becomes the first viewer.
    const std::string cmd = "echo $$; exec " + std::string(CAUSTICA_BINARY) + " view " + image + " --port 0 2>&1";
    FILE* first = ::popen(cmd.c_str(), "r");
    ASSERT_NE(first, nullptr);
    char line[512];
    ASSERT_NE(std::fgets(line, sizeof line, first), nullptr);
    const int pid = std::atoi(line);
    std::string port;
    while (port.empty() && std::fgets(line, sizeof line, first)) {
        const std::string text = line;
        const size_t at = text.find("http://127.0.0.1:");
        if (at != std::string::npos) port = text.substr(at + 17, text.find('/', at + 17) - at - 17);
    }
    ASSERT_FALSE(port.empty());
    const auto second = run_caustica("view " + image + " --port " + port);
    EXPECT_EQ(second.status, 1) << second.output;
    EXPECT_NE(second.output.find("cannot listen on 127.0.0.1:" + port + " (in use?"), std::string::npos)
        << second.output;
    const auto status = [&port](const std::string& path) {
        const std::string curl = "curl -s -o /dev/null -w '%{http_code}' http://127.0.0.1:" + port + path;
        FILE* p = ::popen(curl.c_str(), "r");
        char code[16] = "";
        if (p && !std::fgets(code, sizeof code, p)) code[0] = 0;
        if (p) ::pclose(p);
        return std::string(code);
    };
    if (std::system("command -v curl > /dev/null") == 0) {
        EXPECT_EQ(status("/favicon.ico"), "204");
        EXPECT_EQ(status("/layer/99999999999999999999999/0"), "404");
        EXPECT_EQ(status("/layer/0/18446744073709551616"), "404");
        EXPECT_EQ(status("/layer/0/0"), "200");
    }
    ::kill(pid, SIGTERM);
    ::pclose(first);
}

// Renders NAME with `seed` into dir/NAME (two images of the same scene).
std::string render(const TempDir& dir, const std::string& name, int seed) {
    const std::string scene = std::string(CAUSTICA_SOURCE_DIR) + "/scenes/cornell-glass/scene.toml";
    const auto r = run_caustica("render " + scene + " --preset preview --scale 0.08 --seed " + std::to_string(seed) +
                                " --out " + dir.file(name) + " --quiet");
    EXPECT_EQ(r.status, 0) << r.output;
    return dir.file(name + "/cornell-glass.exr");
}

TEST(Viewer, PageInChromium) {
    const std::string node = find_node();
    if (!fs::exists(chromium_path()) || node.empty() || !fs::exists(browser_dir() / "node_modules" / "playwright-core")) {
        GTEST_SKIP() << "needs Chromium (" << chromium_path() << "), Node.js and tests/browser/node_modules/playwright-core: "
                     << "bash scripts/install-test-deps.sh installs them";
    }
    TempDir dir;
    const std::string a = render(dir, "a", 1), b = render(dir, "b", 2);
    const LayeredImage ia = read_image(a), ib = read_image(b);
    ASSERT_GE(ia.layers.size(), 4u);

    json check;
    check["chromium"] = chromium_path();
    check["screenshots"] = (fs::path(CAUSTICA_TEST_OUTPUT_DIR) / "view-screenshots").string();
    json files = json::array();
    for (const LayeredImage* im : {&ia, &ib}) {
        json layers = json::array();
        for (const ImageLayer& l : im->layers) layers.push_back(l.name.empty() ? "combined" : l.name);
        if (!im->alpha.empty()) layers.push_back("alpha");  // the page shows the alpha as a layer
        files.push_back({{"name", "cornell-glass.exr"}, {"layers", layers}});
    }
    check["files"] = files;
    // Pixels of both files, every layer's values from the EXR.
    json pixels = json::array();
    const int w = ia.width, h = ia.height;
    for (const auto& [file, x, y] : {std::tuple{0, w / 2, h / 2}, std::tuple{0, 3, h - 4}, std::tuple{1, w / 3, h / 4}}) {
        const LayeredImage& im = file == 0 ? ia : ib;
        json layers = json::object();
        for (const ImageLayer& l : im.layers) {
            const size_t i = 3 * (size_t(y) * size_t(w) + size_t(x));
            layers[l.name.empty() ? "combined" : l.name] = {l.rgb[i], l.rgb[i + 1], l.rgb[i + 2]};
        }
        if (!im.alpha.empty()) {
            const float cover = im.alpha[size_t(y) * size_t(w) + size_t(x)];
            layers["alpha"] = {cover, cover, cover};
        }
        pixels.push_back({{"file", file}, {"x", x}, {"y", y}, {"layers", layers}});
    }
    check["pixels"] = pixels;
    // The numbers of caustica compare for a region of the caustic layers.
    const std::string region = std::to_string(w / 4) + "," + std::to_string(h / 3) + "," + std::to_string(w - 2) + "," +
                               std::to_string(h - 1);
    const auto cmp = run_caustica("compare " + a + " " + b + " --layer caustic --json --region " + region);
    ASSERT_EQ(cmp.status, 0) << cmp.output;
    const json cj = json::parse(cmp.output);
    int caustic_index = -1;
    for (size_t l = 0; l < ia.layers.size(); ++l) {
        if (ia.layers[l].name == "caustic") caustic_index = int(l);
    }
    ASSERT_GE(caustic_index, 0);
    check["compare"] = {{"a", {0, caustic_index}}, {"b", {1, caustic_index}}, {"region", cj["region"]},
                        {"metrics", cj["layers"][0]}};
    check["stats_words"] = {"spp", "estimator", "photons emitted"};

    // A converge folder's CSV with three repeats at each time, given out of
    // order: the chart's line joins their medians (at their median
    // seconds), not every repeat in turn.
    const std::string head = "method,requested_seconds,seconds,spp,photons,iterations,seed,repeat,rmse,relmse,mae,"
                             "mean_ratio,ssim,caustic_rmse,caustic_relmse,caustic_mae,caustic_mean_ratio,"
                             "caustic_ssim,reference_relmse,reference_caustic_relmse\n";
    std::string csv = head;
    const auto row = [&](const char* method, double requested, double seconds, int repeat, double relmse) {
        char line[256];
        std::snprintf(line, sizeof line, "%s,%g,%.3f,4,1000,1,%d,%d,0.1,%g,0.1,1,0.9,0.1,0.2,0.1,1,0.9,,\n", method,
                      requested, seconds, 7 + repeat, repeat, relmse);
        csv += line;
    };
    row("illummap", 2, 2.10, 0, 0.040);
    row("illummap", 1, 1.05, 0, 0.090);
    row("illummap", 2, 2.02, 1, 0.030);
    row("illummap", 1, 1.01, 1, 0.070);
    row("illummap", 2, 2.30, 2, 0.050);
    row("illummap", 1, 1.20, 2, 0.080);
    row("photonmap", 1, 1.10, 0, 0.100);
    row("photonmap", 1, 1.00, 1, 0.120);
    dir.write("conv/convergence.csv", csv);
    check["converge_lines"] = {{"illummap", {{1.05, 0.080}, {2.10, 0.040}}}, {"photonmap", {{1.05, 0.110}}}};

    const auto run_check = [&](const std::string& name, const json& how) {
        json c = check;
        c["name"] = name;
        c.update(how);
        const std::string path = dir.write(name + ".json", c.dump(1));
        const std::string cmd = node + " " + (browser_dir() / "view_check.mjs").string() + " " + path + " 2>&1";
        FILE* p = ::popen(cmd.c_str(), "r");
        ASSERT_TRUE(p);
        std::string out;
        char buf[4096];
        while (size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
        const int status = ::pclose(p);
        EXPECT_EQ(status, 0) << name << ":\n" << out;
        std::printf("%s", out.c_str());
    };
    // Served on a free port...
    run_check("served", {{"serve", {CAUSTICA_BINARY, "view", dir.file("a"), dir.file("b"), dir.file("conv"), "--port", "0"}}});
    // ... and as one offline file.
    const auto html = run_caustica("view " + dir.file("a") + " " + dir.file("b") + " " + dir.file("conv") + " --html " + dir.file("view.html"));
    ASSERT_EQ(html.status, 0) << html.output;
    run_check("offline", {{"url", "file://" + dir.file("view.html")}});
}

}  // namespace
}  // namespace caustica
