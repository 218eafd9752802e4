// What a render tells the tools that read it: `caustica --version` names the
// commit; the EXR header carries the version, the caustic layer's
// estimator, spp, photons and time (as stats.json has them), and `compare
// --layer caustic_<estimator>` finds the caustic layer by it;
// output.auto_exposure scales each preview by itself.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::run_caustica;
using testing::TempDir;

TEST(Outputs, VersionNamesTheCommit) {
    const auto r = run_caustica("--version");
    EXPECT_EQ(r.status, 0);
    EXPECT_TRUE(std::regex_search(r.output, std::regex(R"(^caustica \d+\.\d+\.\d+ \(commit ([0-9a-f]{12}(-dirty)?|unknown)\))")))
        << r.output;
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

TEST(Outputs, HeaderNamesEstimatorSppPhotonsAndCompareFindsIt) {
    TempDir dir;
    const std::string scene = std::string(CAUSTICA_SOURCE_DIR) + "/scenes/cornell-glass/scene.toml";
    const auto r = run_caustica("render " + scene + " --preset preview --scale 0.08 --set caustic.estimator=illummap --out " +
                                dir.file("a") + " --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string exr = dir.file("a/cornell-glass.exr");
    const nlohmann::json stats = nlohmann::json::parse(slurp(dir.file("a/cornell-glass.stats.json")));
    EXPECT_EQ(read_image_attribute(exr, "caustica:caustic_estimator"), "illummap");
    EXPECT_EQ(read_image_attribute(exr, "caustica:spp"), std::to_string(stats["gather"]["spp"].get<int>()));
    EXPECT_EQ(read_image_attribute(exr, "caustica:photons"), std::to_string(stats["photons"]["emitted"].get<uint64_t>()));
    EXPECT_NEAR(std::stod(read_image_attribute(exr, "caustica:render_seconds")), stats["total_seconds"].get<double>(), 1e-5);
    EXPECT_EQ(read_image_attribute(exr, "caustica:version"), run_caustica("--version").output.substr(0, read_image_attribute(exr, "caustica:version").size()));
    ASSERT_TRUE(read_chromaticities(exr));

    // caustic_illummap is this render's caustic layer; caustic_photonmap is no layer of it.
    const auto same = run_caustica("compare " + exr + " " + exr + " --layer caustic_illummap --json");
    ASSERT_EQ(same.status, 0) << same.output;
    const nlohmann::json j = nlohmann::json::parse(same.output);
    EXPECT_EQ(j["caustic_estimator"]["image"], "illummap");
    EXPECT_EQ(j["layers"][0]["relmse"].get<double>(), 0.0);
    const auto other = run_caustica("compare " + exr + " " + exr + " --layer caustic_photonmap");
    EXPECT_EQ(other.status, 2) << other.output;
    EXPECT_NE(other.output.find("no layer \"caustic_photonmap\""), std::string::npos) << other.output;
    const auto table = run_caustica("compare " + exr + " " + exr + " --layer caustic");
    EXPECT_NE(table.output.find("caustic    made by illummap (image), illummap (reference)"), std::string::npos) << table.output;
}

TEST(Outputs, AutoExposureScalesEachPreview) {
    TempDir dir;
    const std::string scene = std::string(CAUSTICA_SOURCE_DIR) + "/scenes/cornell-glass/scene.toml";
    for (const char* name : {"plain", "auto"}) {
        const std::string set = std::string(name) == "auto" ? " --set output.auto_exposure=true" : "";
        const auto r = run_caustica("render " + scene + " --preset preview --scale 0.08 --seed 3 --out " + dir.file(name) +
                                    set + " --quiet");
        ASSERT_EQ(r.status, 0) << r.output;
    }
    // The EXR is the same; the caustic preview is brighter.
    const LayeredImage plain = read_image(dir.file("plain/cornell-glass.caustic.png"));
    const LayeredImage scaled = read_image(dir.file("auto/cornell-glass.caustic.png"));
    double sp = 0, sa = 0;
    for (float v : plain.layers[0].rgb) sp += v;
    for (float v : scaled.layers[0].rgb) sa += v;
    EXPECT_GT(sa, 2.0 * sp) << "mean preview value " << sp / plain.layers[0].rgb.size() << " -> " << sa / scaled.layers[0].rgb.size();
    const LayeredImage ea = read_image(dir.file("plain/cornell-glass.exr")), eb = read_image(dir.file("auto/cornell-glass.exr"));
    EXPECT_EQ(ea.find("caustic")->rgb, eb.find("caustic")->rgb);
}

// A quad at z = -2 facing a camera at the origin that looks down -z, over
// the image's left half: alpha 1 there and 0 on the right, the depth
// exactly 2 and the normal +z on the quad; depth and radius one channel
// each (Z, radius.Y), the alpha the channel A.
TEST(Outputs, CompositingLayersAlphaNormalDepth) {
    TempDir dir;
    std::filesystem::create_directories(dir.file("quad"));
    dir.write("quad/scene.toml", R"(
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov_y = 40
resolution = [32, 16]
[materials.white]
type = "diffuse"
[[shapes]]
type = "quad"
material = "white"
vertices = [[-10, -10, -2], [0, -10, -2], [0, 10, -2], [-10, 10, -2]]
[[lights]]
type = "point"
position = [0, 0, 0]
intensity = 1
)");
    const auto r = run_caustica("render " + dir.file("quad/scene.toml") + " --preset preview --out " + dir.file("out") +
                                " --set 'output.layers=[\"normal\", \"depth\", \"radius\", \"albedo\"]' --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string exr = dir.file("out/quad.exr");
    const LayeredImage im = read_image(exr);
    const ImageLayer* depth = im.find("depth");
    const ImageLayer* normal = im.find("normal");
    const ImageLayer* radius = im.find("radius");
    ASSERT_TRUE(depth && normal && radius && im.find("albedo"));
    EXPECT_TRUE(depth->scalar);
    EXPECT_TRUE(radius->scalar);
    EXPECT_FALSE(normal->scalar);
    ASSERT_EQ(im.alpha.size(), size_t(32 * 16));
    for (int y = 0; y < 16; ++y) {
        for (int x = 0; x < 32; ++x) {
            const size_t i = size_t(y) * 32 + x;
            if (x < 15) {
                EXPECT_EQ(im.alpha[i], 1.0f) << x << "," << y;
                EXPECT_NEAR(depth->rgb[3 * i], 2.0f, 1e-5f) << x << "," << y;
                EXPECT_NEAR(normal->rgb[3 * i + 2], 1.0f, 1e-6f);
            } else if (x > 16) {
                EXPECT_EQ(im.alpha[i], 0.0f) << x << "," << y;
                EXPECT_EQ(depth->rgb[3 * i], 0.0f);
                EXPECT_EQ(normal->rgb[3 * i + 2], 0.0f);
            }
        }
    }
    // The file's channels: one each for the scalar layers, A for the alpha.
    LayeredImage copy = im;
    copy.layers.erase(std::remove_if(copy.layers.begin(), copy.layers.end(), [](const ImageLayer& l) { return !l.name.empty() && l.name != "depth"; }),
                      copy.layers.end());
    write_exr(dir.file("two.exr"), copy);
    const LayeredImage back = read_image(dir.file("two.exr"));
    ASSERT_EQ(back.layers.size(), 2u);
    EXPECT_EQ(back.alpha, im.alpha);
    EXPECT_EQ(back.find("depth")->rgb, depth->rgb);
    // compare reads the scalar layers as the others.
    const auto c = run_caustica("compare " + exr + " " + exr + " --layer depth --json");
    EXPECT_EQ(c.status, 0) << c.output;
}

}  // namespace
}  // namespace caustica
