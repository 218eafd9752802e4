// Image comparison: the metrics on synthetic images whose differences are
// known in closed form, regions and the emitter mask, the relative-error
// diagram, and `caustica compare` through the binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>

#include "apps/image_metrics.h"
#include "core/io/image_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::TempDir;

constexpr int kW = 16, kH = 12;

ImageLayer make_layer(const std::string& name, int w, int h,
                      const std::function<float(int x, int y, int c)>& value) {
    ImageLayer layer{name, std::vector<float>(size_t(w) * size_t(h) * 3)};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            for (int c = 0; c < 3; ++c)
                layer.rgb[(size_t(y) * size_t(w) + size_t(x)) * 3 + size_t(c)] = value(x, y, c);
        }
    }
    return layer;
}

ImageLayer constant_layer(float v, int w = kW, int h = kH) {
    return make_layer("", w, h, [v](int, int, int) { return v; });
}

// A structured image with dyadic values (exact in float and in sums), some
// of them above 1 so that SSIM's tone map clamps.
float pattern(int x, int y, int c) { return 0.125f * float((x * 3 + y * 5 + c * 7) % 13); }

ImageLayer pattern_layer(const std::string& name = "") { return make_layer(name, kW, kH, pattern); }

// ---- metrics ----------------------------------------------------------------

TEST(ImageMetrics, IdenticalImagesHaveNoError) {
    const ImageLayer a = pattern_layer();
    const ImageMetrics m = compare_layers(a, a, CompareDomain::whole(kW, kH));
    EXPECT_EQ(m.rmse, 0.0);
    EXPECT_EQ(m.relmse, 0.0);
    EXPECT_EQ(m.mae, 0.0);
    EXPECT_EQ(m.mean_ratio, 1.0);
    EXPECT_EQ(m.ssim, 1.0);
    EXPECT_EQ(m.pixels, uint64_t(kW * kH));
}

TEST(ImageMetrics, ConstantOffsetGivesTheOffset) {
    // x = r + 0.5 over a structured reference: every |x - r| is exactly 0.5.
    const ImageLayer r = pattern_layer();
    const ImageLayer x =
        make_layer("", kW, kH, [](int px, int py, int c) { return pattern(px, py, c) + 0.5f; });
    const ImageMetrics m = compare_layers(x, r, CompareDomain::whole(kW, kH));
    EXPECT_EQ(m.rmse, 0.5);
    EXPECT_EQ(m.mae, 0.5);
    EXPECT_EQ(m.pixels, uint64_t(kW * kH));
    EXPECT_LT(m.ssim, 1.0);
}

TEST(ImageMetrics, NoiseRelmseByHand) {
    // noise 0.1 over reference 0: 0.01 / (0 + 0.01) = 1; over reference 0.5:
    // 0.01 / 0.26; a rectangle of the right half sees only the second.
    const ImageLayer noise = constant_layer(0.1f);
    const ImageLayer ref = make_layer("", kW, kH, [](int x, int, int) { return x < kW / 2 ? 0.0f : 0.5f; });
    CompareDomain d = CompareDomain::whole(kW, kH);
    EXPECT_NEAR(noise_relmse(noise, ref, d), 0.5 * (1.0 + 0.01 / 0.26), 1e-6);
    d.region = {kW / 2, 0, kW, kH};
    EXPECT_NEAR(noise_relmse(noise, ref, d), 0.01 / 0.26, 1e-6);
    d.excluded.assign(size_t(kW) * kH, 1);
    EXPECT_TRUE(std::isnan(noise_relmse(noise, ref, d))) << "no pixel left";
}

TEST(ImageMetrics, ConstantImagesByHand) {
    // r = 0.5, x = 1: rmse = mae = 0.5, relmse = 0.25 / (0.25 + 0.01),
    // mean ratio 2; SSIM of two flat fields is (2 mu_x mu_r + C1) / (mu_x^2 +
    // mu_r^2 + C1) with mu the tone-mapped luma 0.5^(1/2.2) and 1.
    const ImageMetrics m =
        compare_layers(constant_layer(1.0f), constant_layer(0.5f), CompareDomain::whole(kW, kH));
    EXPECT_EQ(m.rmse, 0.5);
    EXPECT_EQ(m.mae, 0.5);
    EXPECT_NEAR(m.relmse, 0.9615384615384615, 1e-13);  // 576 equal terms summed: ~n eps
    EXPECT_EQ(m.mean_ratio, 2.0);
    const double mu = std::pow(0.5, 1.0 / 2.2), c1 = 1e-4;
    EXPECT_NEAR(m.ssim, (2.0 * mu + c1) / (mu * mu + 1.0 + c1), 1e-12);
}

TEST(ImageMetrics, RelativeMseFormulaPerChannel) {
    // One pixel, r = (0, 1, 2), x = (0.125, 1, 1.5):
    // relmse = (0.125^2/0.01 + 0 + 0.5^2/4.01) / 3 = (1.5625 + 0.0623441...) / 3
    //        = 0.5416147132169576;
    // rmse = sqrt((0.015625 + 0.25) / 3); mae = 0.625 / 3; ratio = 2.625 / 3.
    const ImageLayer r = make_layer("", 1, 1, [](int, int, int c) { return float(c); });
    const ImageLayer x = make_layer("", 1, 1, [](int, int, int c) {
        return std::array<float, 3>{0.125f, 1.0f, 1.5f}[size_t(c)];
    });
    const ImageMetrics m = compare_layers(x, r, CompareDomain::whole(1, 1));
    EXPECT_NEAR(m.relmse, 0.5416147132169576, 1e-15);
    EXPECT_NEAR(m.rmse, 0.2975595178559521, 1e-15);
    EXPECT_NEAR(m.mae, 0.625 / 3.0, 1e-15);
    EXPECT_NEAR(m.mean_ratio, 0.875, 1e-15);
    EXPECT_EQ(m.pixels, 1u);
}

TEST(ImageMetrics, SsimIsSymmetricAndSeesOnlyToneMappedLuma) {
    const ImageLayer a = pattern_layer();
    ImageLayer b = a;
    for (size_t i = 0; i < b.rgb.size(); i += 7) b.rgb[i] *= 0.5f;
    const CompareDomain all = CompareDomain::whole(kW, kH);
    const double ab = structural_similarity(a, b, all);
    EXPECT_LT(ab, 1.0);
    EXPECT_GT(ab, 0.0);
    EXPECT_EQ(ab, structural_similarity(b, a, all));
    // Above 1 everything tone-maps to white: 2 and 5 look the same.
    EXPECT_EQ(structural_similarity(constant_layer(2.0f), constant_layer(5.0f), all), 1.0);
}

// A reference with grey 21 (luminance 21 > 20) at `bright`, 0.5 elsewhere.
ImageLayer reference_with_emitters(const std::vector<std::pair<int, int>>& bright) {
    return make_layer("", kW, kH, [&](int x, int y, int) {
        for (const auto& [bx, by] : bright) {
            if (x == bx && y == by) return 21.0f;
        }
        return 0.5f;
    });
}

// SSIM straight from its definition: for each included pixel, the 11x11
// Gaussian window (sigma 1.5) over the included pixels around it, normalised.
double brute_force_ssim(const ImageLayer& a, const ImageLayer& b, const CompareDomain& d) {
    auto luma = [&](const ImageLayer& l, int x, int y) {
        return ssim_luma(&l.rgb[(size_t(y) * size_t(d.width) + size_t(x)) * 3]);
    };
    double sum = 0.0;
    int n = 0;
    for (int y = 0; y < d.height; ++y) {
        for (int x = 0; x < d.width; ++x) {
            if (!d.includes(x, y)) continue;
            double w = 0, ma = 0, mb = 0, aa = 0, bb = 0, ab = 0;
            for (int dy = -5; dy <= 5; ++dy) {
                for (int dx = -5; dx <= 5; ++dx) {
                    if (!d.includes(x + dx, y + dy)) continue;
                    const double g = std::exp(-(dx * dx + dy * dy) / (2.0 * 1.5 * 1.5));
                    const double va = luma(a, x + dx, y + dy), vb = luma(b, x + dx, y + dy);
                    w += g, ma += g * va, mb += g * vb;
                    aa += g * va * va, bb += g * vb * vb, ab += g * va * vb;
                }
            }
            ma /= w, mb /= w;
            const double sa = aa / w - ma * ma, sb = bb / w - mb * mb, sab = ab / w - ma * mb;
            const double c1 = 1e-4, c2 = 9e-4;
            sum +=
                (2 * ma * mb + c1) * (2 * sab + c2) / ((ma * ma + mb * mb + c1) * (sa + sb + c2));
            ++n;
        }
    }
    return sum / n;
}

TEST(ImageMetrics, SsimMatchesItsDefinition) {
    const ImageLayer a = pattern_layer();
    const ImageLayer b = make_layer(
        "", kW, kH, [](int x, int y, int c) { return 0.1f * float((x * 7 + y * 3 + c) % 11); });
    CompareDomain d = CompareDomain::whole(kW, kH);
    EXPECT_NEAR(structural_similarity(a, b, d), brute_force_ssim(a, b, d), 1e-12);
    d.region = {1, 2, 15, 11};
    d.excluded = emitter_mask(reference_with_emitters({{6, 6}}), kW, kH, 20.0);
    EXPECT_NEAR(structural_similarity(a, b, d), brute_force_ssim(a, b, d), 1e-12);
}

TEST(ImageMetrics, RegionIsTheCroppedImage) {
    const ImageLayer r = pattern_layer();
    // Differs by 0.25 inside the region 4,3,12,9 and by 3 outside it.
    const PixelRect rect{4, 3, 12, 9};
    const ImageLayer x = make_layer("", kW, kH, [&](int px, int py, int c) {
        return pattern(px, py, c) + (rect.contains(px, py) ? 0.25f : 3.0f);
    });
    CompareDomain domain = CompareDomain::whole(kW, kH);
    domain.region = rect;
    const ImageMetrics m = compare_layers(x, r, domain);
    EXPECT_EQ(m.rmse, 0.25);
    EXPECT_EQ(m.mae, 0.25);
    EXPECT_EQ(m.pixels, 48u);
    // The same as comparing the crops on their own.
    auto crop = [&](const ImageLayer& l) {
        return make_layer("", 8, 6, [&](int px, int py, int c) {
            return l.rgb[(size_t(py + 3) * kW + size_t(px + 4)) * 3 + size_t(c)];
        });
    };
    const ImageMetrics mc = compare_layers(crop(x), crop(r), CompareDomain::whole(8, 6));
    EXPECT_EQ(m.ssim, mc.ssim);
    EXPECT_EQ(m.relmse, mc.relmse);
}

TEST(ImageMetrics, RegionProblems) {
    EXPECT_EQ(region_problem({0, 0, kW, kH}, kW, kH), "");
    EXPECT_EQ(region_problem({3, 2, 4, 3}, kW, kH), "");
    EXPECT_NE(region_problem({4, 0, 4, 5}, kW, kH).find("empty"), std::string::npos);
    EXPECT_NE(region_problem({5, 0, 2, 5}, kW, kH).find("empty"), std::string::npos);
    EXPECT_NE(region_problem({0, 0, kW + 1, kH}, kW, kH).find("outside the 16x12 image"),
              std::string::npos);
    EXPECT_NE(region_problem({-1, 0, 3, 3}, kW, kH).find("outside"), std::string::npos);
    EXPECT_NE(region_problem({0, 0, 3, kH + 1}, kW, kH).find("outside"), std::string::npos);
}

TEST(ImageMetrics, EmitterMaskIsAFiveByFiveDilation) {
    const ImageLayer r = reference_with_emitters({{7, 5}, {0, 11}});
    const std::vector<uint8_t> mask = emitter_mask(r, kW, kH, 20.0);
    int count = 0;
    for (int y = 0; y < kH; ++y) {
        for (int x = 0; x < kW; ++x) {
            const bool near_centre = std::abs(x - 7) <= 2 && std::abs(y - 5) <= 2;
            const bool near_corner = x <= 2 && y >= 9;  // clipped at the border: 3x3
            EXPECT_EQ(mask[size_t(y) * kW + size_t(x)], (near_centre || near_corner) ? 1 : 0)
                << x << "," << y;
            count += mask[size_t(y) * kW + size_t(x)];
        }
    }
    EXPECT_EQ(count, 25 + 9);
    // Grey 19 (luminance 19) is not above 20; a threshold of 19 catches 21.
    const ImageLayer dim =
        make_layer("", kW, kH, [](int x, int y, int) { return x == 3 && y == 3 ? 19.0f : 0.5f; });
    for (uint8_t v : emitter_mask(dim, kW, kH, 20.0)) EXPECT_EQ(v, 0);
    const std::vector<uint8_t> tight = emitter_mask(r, kW, kH, 19.0, 0);
    EXPECT_EQ(std::count(tight.begin(), tight.end(), 1), 2);
}

TEST(ImageMetrics, MaskedPixelsAreLeftOut) {
    const ImageLayer r = reference_with_emitters({{7, 5}});
    // x differs from r only next to the emitter, within the mask.
    ImageLayer x = r;
    x.rgb[(size_t(6) * kW + 8) * 3 + 1] += 4.0f;  // pixel (8, 6)
    CompareDomain domain = CompareDomain::whole(kW, kH);
    EXPECT_GT(compare_layers(x, r, domain).rmse, 0.0);
    domain.excluded = emitter_mask(r, kW, kH, 20.0);
    EXPECT_EQ(domain.excluded_count(), 25u);
    const ImageMetrics m = compare_layers(x, r, domain);
    EXPECT_EQ(m.pixels, uint64_t(kW * kH - 25));
    EXPECT_EQ(m.rmse, 0.0);
    EXPECT_EQ(m.relmse, 0.0);
    EXPECT_EQ(m.ssim, 1.0);
    // With a region: only the part of the mask inside it counts.
    domain.region = {0, 0, 8, kH};
    EXPECT_EQ(domain.excluded_count(), 15u);
    EXPECT_EQ(compare_layers(x, r, domain).pixels, uint64_t(8 * kH - 15));
}

TEST(ImageMetrics, NothingLeftGivesNaN) {
    CompareDomain domain = CompareDomain::whole(kW, kH);
    domain.excluded.assign(kW * kH, 1);
    const ImageMetrics m = compare_layers(constant_layer(1.0f), constant_layer(1.0f), domain);
    EXPECT_EQ(m.pixels, 0u);
    EXPECT_TRUE(std::isnan(m.rmse) && std::isnan(m.relmse) && std::isnan(m.ssim));
}

// ---- relative-error diagram -------------------------------------------------

TEST(ErrorDiagram, RelativeErrorPerPixel) {
    // |2 - 1| / (1 + 0.01) in every channel.
    const std::vector<float> e =
        relative_error_map(constant_layer(2.0f), constant_layer(1.0f), kW, kH);
    ASSERT_EQ(e.size(), size_t(kW * kH));
    EXPECT_NEAR(e[0], 1.0 / 1.01, 1e-6);
}

TEST(ErrorDiagram, ColoursBarAndLabels) {
    const int w = 40, h = 30;
    std::vector<float> error(size_t(w) * h, 10.0f);  // the top of the scale: viridis yellow
    error[0] = 0.001f;                               // the bottom: viridis purple
    error[1] = std::nanf("");
    CompareDomain domain = CompareDomain::whole(w, h);
    domain.excluded.assign(size_t(w) * h, 0);
    domain.excluded[2] = 1;
    const Rgb8Image d = render_error_diagram(error, domain);
    ASSERT_GT(d.width, w);
    ASSERT_GE(d.height, h);
    ASSERT_EQ(d.rgb.size(), size_t(d.width) * size_t(d.height) * 3);
    auto at = [&](int x, int y) {
        const uint8_t* p = &d.rgb[(size_t(y) * size_t(d.width) + size_t(x)) * 3];
        return std::array<int, 3>{p[0], p[1], p[2]};
    };
    EXPECT_EQ(at(0, 0), (std::array<int, 3>{68, 1, 84}));
    EXPECT_EQ(at(1, 0), (std::array<int, 3>{255, 0, 255}));
    EXPECT_EQ(at(3, 0), (std::array<int, 3>{253, 231, 37}));
    EXPECT_EQ(at(2, 0), (std::array<int, 3>{253 * 3 / 10, 231 * 3 / 10, 37 * 3 / 10}));
    // The panel holds both ends of the colour bar and light label pixels.
    bool top = false, bottom = false, ink = false;
    for (int y = 0; y < d.height; ++y) {
        for (int x = w; x < d.width; ++x) {
            top |= at(x, y) == std::array<int, 3>{253, 231, 37};
            bottom |= at(x, y) == std::array<int, 3>{68, 1, 84};
            ink |= at(x, y) == std::array<int, 3>{225, 225, 225};
        }
    }
    EXPECT_TRUE(top && bottom && ink);
}

// ---- the command line -------------------------------------------------------

using testing::RunResult;

RunResult run(const std::string& args) { return testing::run_caustica(args); }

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

ImageLayer offset_layer(const std::string& name, float offset) {
    return make_layer(name, kW, kH,
                      [offset](int x, int y, int c) { return pattern(x, y, c) + offset; });
}

bool contains(const std::string& text, const std::string& what) {
    return text.find(what) != std::string::npos;
}

int occurrences(const std::string& text, const std::string& what) {
    int n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

TEST(CompareCli, TableOfTheCommonLayers) {
    TempDir dir;
    const std::string a =
        write_image(dir, "a.exr", {offset_layer("", 0.5f), offset_layer("caustic", 0.25f)});
    const std::string b = write_image(
        dir, "b.exr",
        {offset_layer("", 0.0f), offset_layer("caustic", 0.0f), offset_layer("direct", 0.0f)});
    const RunResult r = run("compare " + a + " " + b);
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* s : {"layer", "rmse", "relmse", "mae", "mean_ratio", "ssim", "pixels",
                          "\ncombined  0.5 ", "\ncaustic   0.25 ", " 192\n", "mask       none"}) {
        EXPECT_TRUE(contains(r.output, s)) << s << "\n" << r.output;
    }
    EXPECT_FALSE(contains(r.output, "direct")) << r.output;
}

TEST(CompareCli, JsonWithRegionAndNamedLayer) {
    TempDir dir;
    const std::string a =
        write_image(dir, "a.exr", {offset_layer("", 0.5f), offset_layer("caustic", 0.25f)});
    const std::string b =
        write_image(dir, "b.exr", {offset_layer("", 0.0f), offset_layer("caustic", 0.0f)});
    const RunResult r = run("compare " + a + " " + b + " --layer caustic --region 2,1,6,4 --json");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(r.output.front(), '{') << r.output;
    for (const char* s : {"\"layer\": \"caustic\"", "\"layer_b\": \"caustic\"", "\"rmse\": 0.25",
                          "\"mae\": 0.25", "\"pixels\": 12", "\"mask_emitters\": null",
                          "\"region\": [\n    2,\n    1,\n    6,\n    4\n  ]"}) {
        EXPECT_TRUE(contains(r.output, s)) << s << "\n" << r.output;
    }
    EXPECT_FALSE(contains(r.output, "\"combined\"")) << r.output;
    // "combined" names the plain R,G,B layer.
    const RunResult c = run("compare " + a + " " + b + " --layer combined --json");
    ASSERT_EQ(c.status, 0) << c.output;
    EXPECT_TRUE(contains(c.output, "\"rmse\": 0.5")) << c.output;
}

// Files made as two halves carry a "noise" layer: compare reports each
// file's own noise instead of comparing the noise layers as images.
TEST(CompareCli, ReportsEachFilesOwnNoise) {
    TempDir dir;
    ImageLayer noise = constant_layer(0.1f);
    noise.name = "noise";
    const std::string a = write_image(dir, "a.exr", {offset_layer("", 0.5f), noise});
    const std::string b = write_image(dir, "b.exr", {constant_layer(0.0f)});
    const RunResult r = run("compare " + a + " " + b);
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "noise      own relmse from the noise layers (two halves): image 1, "
                                   "reference unknown"))
        << r.output;
    EXPECT_EQ(occurrences(r.output, "\nnoise "), 1) << "no row for the noise layer\n" << r.output;
    const RunResult j = run("compare " + a + " " + b + " --json");
    ASSERT_EQ(j.status, 0) << j.output;
    EXPECT_TRUE(contains(j.output, "\"image_noise_relmse\": 1.0")) << j.output;
    EXPECT_TRUE(contains(j.output, "\"reference_noise_relmse\": null")) << j.output;
}

TEST(CompareCli, TwoLayersOfOneFile) {
    TempDir dir;
    const std::string f =
        write_image(dir, "one.exr",
                    {offset_layer("", 0.0f), offset_layer("caustic_photonmap", 0.125f),
                     offset_layer("caustic_pathtraced", 0.0f)});
    const RunResult r =
        run("compare " + f + " " + f + " --layer caustic_photonmap --layer-b caustic_pathtraced");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "\ncaustic_photonmap vs caustic_pathtraced  0.125 "))
        << r.output;
    const RunResult self = run("compare " + f + " " + f + " --json");
    ASSERT_EQ(self.status, 0) << self.output;
    EXPECT_TRUE(contains(self.output, "\"layer\": \"caustic_pathtraced\"")) << self.output;
    // Each of the three layers against itself: exact zeros and ones.
    for (const char* s : {"\"rmse\": 0.0,", "\"relmse\": 0.0,", "\"mae\": 0.0,",
                          "\"mean_ratio\": 1.0,", "\"ssim\": 1.0"}) {
        EXPECT_EQ(occurrences(self.output, s), 3) << s << "\n" << self.output;
    }
}

TEST(CompareCli, MaskEmittersAndDiff) {
    TempDir dir;
    ImageLayer ref = reference_with_emitters({{7, 5}});
    ImageLayer img = ref;
    img.rgb[(size_t(6) * kW + 8) * 3] += 4.0f;  // only inside the mask
    const std::string a = write_image(dir, "a.exr", {img});
    const std::string b = write_image(dir, "b.exr", {ref});
    const std::string png = dir.file("diff.png");
    const RunResult r = run("compare " + a + " " + b + " --mask-emitters 20 --diff " + png);
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "25 pixels left out")) << r.output;
    EXPECT_TRUE(contains(r.output, "\ncombined  0            0 ")) << r.output;
    EXPECT_TRUE(contains(r.output, " 167\n")) << r.output;
    const LayeredImage diagram = read_image(png);
    EXPECT_GT(diagram.width, kW);
    EXPECT_GE(diagram.height, kH);
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
        EXPECT_FALSE(contains(e.path().filename().string(), ".tmp")) << e.path();
    }
}

TEST(CompareCli, HelpListsEveryOption) {
    const RunResult r = run("compare --help");
    EXPECT_EQ(r.status, 0);
    for (const char* s : {"--layer", "--layer-b", "--region", "--json", "--diff", "--mask-emitters",
                          "rmse", "relmse", "mae", "mean_ratio", "ssim"}) {
        EXPECT_TRUE(contains(r.output, s)) << s << "\n" << r.output;
    }
}

struct CompareError {
    const char* args;  // A and B are a.exr and b.exr in the test folder
    const char* expect;
};

class CompareCliRejects : public ::testing::TestWithParam<CompareError> {};

TEST_P(CompareCliRejects, WithStatusTwo) {
    TempDir dir;
    write_image(dir, "a.exr", {offset_layer("", 0.5f), offset_layer("caustic", 0.0f)});
    write_image(dir, "b.exr", {offset_layer("", 0.0f), offset_layer("direct", 0.0f)});
    write_image(dir, "big.exr", {constant_layer(1.0f, kW * 2, kH)}, kW * 2, kH);
    write_image(dir, "foo.exr", {offset_layer("foo", 0.0f)});
    write_image(dir, "bright.exr", {constant_layer(30.0f)});
    dir.write("text.exr", "not an image\n");
    std::string args = GetParam().args;
    for (size_t at; (at = args.find("@/")) != std::string::npos;) {
        args.replace(at, 2, dir.path().string() + "/");
    }
    const RunResult r = run("compare " + args);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.output, GetParam().expect)) << r.output;
}

INSTANTIATE_TEST_SUITE_P(
    Errors, CompareCliRejects,
    ::testing::Values(
        CompareError{"@/a.exr @/missing.exr", "missing.exr: no such file"},
        CompareError{"@/text.exr @/b.exr", "text.exr: cannot read image"},
        CompareError{"@/a.exr @/big.exr", "big.exr: its size 32x12 differs from"},
        CompareError{"@/a.exr @/b.exr --layer caustic",
                     "b.exr: --layer: no layer \"caustic\" (layers in the file: combined, direct)"},
        CompareError{"@/a.exr @/a.exr --layer nope --layer-b caustic",
                     "a.exr: --layer: no layer \"nope\" (layers in the file: combined, caustic)"},
        CompareError{"@/a.exr @/a.exr --layer caustic --layer-b nope",
                     "a.exr: --layer-b: no layer \"nope\""},
        CompareError{"@/a.exr @/b.exr --layer-b direct", "--layer"},
        CompareError{"@/a.exr @/b.exr --layer combined --layer caustic --layer-b direct",
                     "--layer-b: pairs with exactly one --layer, got 2"},
        CompareError{"@/a.exr @/b.exr --region 0,0,17,5",
                     "--region: region 0,0,17,5 reaches outside the 16x12 image"},
        CompareError{"@/a.exr @/b.exr --region 3,3,3,5", "--region: region 3,3,3,5 is empty"},
        CompareError{"@/a.exr @/b.exr --region 1,2,3", "--region: expected x0,y0,x1,y1"},
        CompareError{"@/a.exr @/b.exr --region 1,2,3,4x", "--region: expected x0,y0,x1,y1"},
        // A number beyond an int is refused as given, not wrapped into another region.
        CompareError{"@/a.exr @/b.exr --region 0,0,4294967297,5",
                     "--region: expected x0,y0,x1,y1 (four integers), got \"0,0,4294967297,5\""},
        CompareError{"@/a.exr @/b.exr --region 0,0,99999999999999999999,5", "got \"0,0,99999999999999999999,5\""},
        CompareError{"@/a.exr @/b.exr --region +-1,0,4,4", "got \"+-1,0,4,4\""},
        CompareError{"@/a.exr @/foo.exr", "foo.exr: no layer in common with"},
        CompareError{"@/a.exr @/foo.exr --mask-emitters 20",
                     "foo.exr: --mask-emitters: needs the reference's combined R,G,B layer"},
        CompareError{"@/a.exr @/bright.exr --mask-emitters 20", "is masked out"},
        CompareError{"@/a.exr @/b.exr --mask-emitters -1",
                     "command line: --mask-emitters: expected a luminance >= 0, got -1"},
        CompareError{"@/a.exr @/b.exr --diff @/no/such/folder/d.png", "--diff: folder "}));

}  // namespace
}  // namespace caustica
