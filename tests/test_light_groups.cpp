// Light groups (passes/light_groups.h): output.light_groups is read and
// checked; the groups' layers sum to the combined image and to the caustic,
// pixel by pixel, with each of the estimators; each group's layers estimate
// the render with only its lights (means over independent renders, the
// tolerance from their spread); a photon-map estimate's shares sum to it; an
// illumination map built under a group's mask has the whole's footprints
// and deposits its group's power exactly; the command line writes the
// layers and stats.json lists the groups.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <tuple>

#include "core/io/image_io.h"
#include "core/rng.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/light_groups.h"
#include "passes/render_job.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::RunningStats;
using testing::run_caustica;
using testing::scene_from_string;
using testing::TempDir;

// A glass sphere over a floor, lit by a point light on the left and a small
// sphere light on the right (whose caustics fall on either side of the
// sphere's shadow), and a dim quad emitter above, unnamed.
std::string two_light_scene(bool left = true, bool right = true, bool top = true) {
    std::string s = R"(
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
    )";
    if (left) {
        s += R"(
        [[lights]]
        type = "point"
        name = "left"
        position = [-0.5, 1.8, 0]
        power = 20
        )";
    }
    if (right) {
        s += R"(
        [[lights]]
        type = "sphere"
        name = "right"
        center = [0.6, 1.9, 0.1]
        radius = 0.08
        power = 20
        )";
    }
    if (top) {
        s += R"(
        [[lights]]
        type = "quad"
        vertices = [[-0.3, 2.5, -0.3], [0.3, 2.5, -0.3], [0.3, 2.5, 0.3], [-0.3, 2.5, 0.3]]
        radiance = 0.5
        )";
    }
    return s;
}

// A sun and a sky, named.
const char* const kDaylight = R"(
        [[lights]]
        type = "sun"
        name = "sun"
        elevation = 60
        azimuth = 30
        angular_diameter = 2
        irradiance = 3
        [[lights]]
        type = "environment"
        name = "sky"
        radiance = [0.2, 0.3, 0.5]
)";

// ------------------------------------------------------------ configuration

TEST(LightGroupsConfig, ReadsEachOrATableAndPrintsItBack) {
    const PassConfig each = PassConfig::load(std::nullopt, {"output.light_groups=\"each\""});
    EXPECT_TRUE(each.output.light_groups.each);
    EXPECT_NE(each.to_toml().find("light_groups = \"each\""), std::string::npos) << each.to_toml();

    TempDir dir;
    const std::string file = dir.write("passes.toml", "[output]\nlight_groups = { lamps = [\"left\", \"#2\"], "
                                                      "\"sky-1\" = [\"right\"] }\n");
    const PassConfig c = PassConfig::load(file, {});
    ASSERT_EQ(c.output.light_groups.groups.size(), 2u);
    EXPECT_EQ(c.output.light_groups.groups[0].name, "lamps");
    EXPECT_EQ(c.output.light_groups.groups[0].lights, (std::vector<std::string>{"left", "#2"}));
    EXPECT_EQ(c.output.light_groups.groups[1].name, "sky-1");
    // Printed, then read again: the same groups.
    const std::string printed = dir.write("printed.toml", c.to_toml());
    EXPECT_EQ(PassConfig::load(printed, {}).output.light_groups, c.output.light_groups) << c.to_toml();
    EXPECT_EQ(PassConfig::load(std::nullopt, {}).output.light_groups.any(), false);
}

std::string load_error(const std::string& text) {
    TempDir dir;
    try {
        PassConfig::load(dir.write("passes.toml", text), {});
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(LightGroupsConfig, RefusesBadValuesNamingTheKeyAndLine) {
    const std::string none = load_error("[output]\n\nlight_groups = \"every\"\n");
    EXPECT_NE(none.find("passes.toml:3"), std::string::npos) << none;
    EXPECT_NE(none.find("\"each\""), std::string::npos) << none;
    const std::string dotted = load_error("[output]\nlight_groups = { \"a.b\" = [\"left\"] }\n");
    EXPECT_NE(dotted.find("passes.toml:2: output.light_groups.a.b:"), std::string::npos) << dotted;
    EXPECT_NE(dotted.find("letters, digits"), std::string::npos) << dotted;
    const std::string reserved = load_error("[output]\nlight_groups = { ungrouped = [\"left\"] }\n");
    EXPECT_NE(reserved.find("choose another name"), std::string::npos) << reserved;
    const std::string empty = load_error("[output]\nlight_groups = { a = [] }\n");
    EXPECT_NE(empty.find("one or more light names"), std::string::npos) << empty;
    const std::string number = load_error("[output]\nlight_groups = 3\n");
    EXPECT_NE(number.find("light_groups"), std::string::npos) << number;
}

// ------------------------------------------------------------- resolution

TEST(LightGroups, ResolvesNamesIndicesAndTheUngrouped) {
    const Scene scene = scene_from_string(two_light_scene());
    ASSERT_EQ(scene.lights.size(), 3u);
    EXPECT_EQ(light_name(scene, 0), "left");
    EXPECT_EQ(light_name(scene, 1), "right");  // a sphere light: its shape's name
    EXPECT_EQ(light_name(scene, 2), "light2");

    LightGroupConfig each;
    each.each = true;
    const LightGroups e = resolve_light_groups(scene, each);
    EXPECT_EQ(e.names, (std::vector<std::string>{"left", "right", "light2"}));
    EXPECT_EQ(e.of_light, (std::vector<uint16_t>{0, 1, 2}));

    LightGroupConfig named;
    named.groups = {{"warm", {"#2", "left"}, "passes.toml", 4}};
    const LightGroups n = resolve_light_groups(scene, named);
    EXPECT_EQ(n.names, (std::vector<std::string>{"warm", "ungrouped"}));
    EXPECT_EQ(n.of_light, (std::vector<uint16_t>{0, 1, 0}));
    EXPECT_EQ(n.lights[0], (std::vector<std::string>{"light2", "left"}));
    EXPECT_EQ(n.lights[1], (std::vector<std::string>{"right"}));

    // Every light listed: no "ungrouped".
    named.groups.push_back({"cool", {"right"}, "passes.toml", 5});
    EXPECT_EQ(resolve_light_groups(scene, named).names, (std::vector<std::string>{"warm", "cool"}));
}

std::string resolve_error(const Scene& scene, const LightGroupConfig& c) {
    try {
        resolve_light_groups(scene, c);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(LightGroups, RefusesUnknownLightsAndALightInTwoGroups) {
    const Scene scene = scene_from_string(two_light_scene());
    LightGroupConfig c;
    c.groups = {{"a", {"lfet"}, "passes.toml", 7}};
    const std::string unknown = resolve_error(scene, c);
    EXPECT_NE(unknown.find("passes.toml:7"), std::string::npos) << unknown;
    EXPECT_NE(unknown.find("output.light_groups.a"), std::string::npos) << unknown;
    EXPECT_NE(unknown.find("\"left\", \"right\", \"light2\""), std::string::npos) << unknown;
    c.groups = {{"a", {"#3"}, "passes.toml", 7}};
    EXPECT_NE(resolve_error(scene, c).find("#0 to #2"), std::string::npos);
    c.groups = {{"a", {"left"}, "passes.toml", 7}, {"b", {"#0"}, "passes.toml", 8}};
    const std::string twice = resolve_error(scene, c);
    EXPECT_NE(twice.find("passes.toml:8"), std::string::npos) << twice;
    EXPECT_NE(twice.find("already in group \"a\""), std::string::npos) << twice;
    // A scene without lights: a group's light is still looked for.
    c.groups = {{"a", {"left"}, "passes.toml", 7}};
    EXPECT_NE(resolve_error(scene_from_string(two_light_scene(false, false, false)), c).find("no light is named"),
              std::string::npos);
    // "each" over more lights than a render holds groups.
    std::string many = two_light_scene(false, false, false);
    for (int i = 0; i < 70; ++i) many += "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\npower = 1\n";
    LightGroupConfig each;
    each.each = true;
    each.file = "passes.toml";
    each.line = 9;
    const std::string too_many = resolve_error(scene_from_string(many), each);
    EXPECT_NE(too_many.find("passes.toml:9: output.light_groups: 70 groups, more than the 64"), std::string::npos)
        << too_many;
    // A light's empty name is refused where the scene gives it.
    EXPECT_THROW(scene_from_string(two_light_scene(false, false, false) +
                                   "[[lights]]\ntype = \"point\"\nname = \"\"\nposition = [0, 1, 0]\npower = 1\n"),
                 InputError);
}

// ------------------------------------------------------------ the caches

// Photons on the floor quad's front in three light groups (group i % 3), in
// a spot about its centre.
PhotonList grouped_photons(const Scene& scene, size_t n, uint64_t seed) {
    Rng rng(seed);
    PhotonList list;
    for (size_t i = 0; i < n; ++i) {
        // A tent-shaped spot: the mean of two uniforms per axis, over the
        // middle third of the quad.
        const Vec2 uv = Vec2(1.0f / 3.0f) + (rng.uniform2() + rng.uniform2()) * (0.5f / 3.0f);
        const SurfacePoint sp = surface_point(scene.shapes[0].geometry, 0, uv, Vec3(0.0f));
        Photon p;
        p.position = sp.p;
        p.normal = sp.ng;
        p.wi = glm::normalize(sp.ng + Vec3(0.2f, 0.0f, 0.1f));
        p.group = static_cast<uint16_t>(i % 3);
        p.power = Color(1e-4f * float(1 + p.group), 2e-4f, 1.5e-4f);
        p.surface = 0;
        p.uv = uv;
        p.bounces = static_cast<uint16_t>(1 + i % 2);
        list.photons.push_back(p);
    }
    list.paths_emitted = n;
    return list;
}

TEST(LightGroups, PhotonMapSharesSumToTheEstimate) {
    const Scene scene = scene_from_string(two_light_scene());
    const PhotonList list = grouped_photons(scene, 20000, 5);
    const PhotonMap map(list, PhotonMap::kDefaultLeafSize, nullptr, true);
    const PhotonMap plain(list);
    ASSERT_TRUE(map.has_groups());
    PhotonMapConfig c;
    c.k = 50;
    c.max_radius = 0.3f;
    PhotonQuery q;
    Rng rng(3);
    const Material lambert = DiffuseBsdf{Color(0.6f)};
    const Material glossy = PhongBsdf{Color(0.3f), Color(0.4f), 20.0f};
    const Vec3 n = list.photons[0].normal;
    for (const Material* m : {&lambert, &glossy}) {
        for (int i = 0; i < 200; ++i) {
            const Vec2 u = rng.uniform2();
            const Vec3 p(-0.8f + 1.6f * u.x, 0.0f, -0.8f + 1.6f * u.y);
            const Frame frame(n);
            const Vec3 wo = frame.to_local(glm::normalize(n + Vec3(0.3f, 0.0f, -0.2f)));
            Color parts[3];
            const Color L = map.estimate_radiance(p, n, frame, wo, *m, c, q, nullptr, {}, parts);
            // The map without groups gives the same estimate.
            EXPECT_EQ(L, plain.estimate_radiance(p, n, frame, wo, *m, c, q));
            const Color sum = parts[0] + parts[1] + parts[2];
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(sum[ch], L[ch], 1e-5f * L[ch] + 1e-12f);
            // Every group is present near the spot's centre.
            if (glm::length(p) < 0.3f) {
                for (const Color& part : parts) EXPECT_GT(part.g, 0.0f);
            }
        }
    }
}

TEST(LightGroups, MaskedIllumMapsHaveTheWholesFootprintsAndTheirGroupsPower) {
    const Scene scene = scene_from_string(two_light_scene());
    PhotonList list = grouped_photons(scene, 30000, 9);
    list.photons.update([](Photon& p) { p.group = p.group == 0 ? 0 : 1; });  // two groups, of a third and two thirds
    IllumMapConfig config;
    config.texels_per_unit = 128;  // adaptive footprints over coarse lattices
    const IlluminationMaps whole(scene, list, config);
    IlluminationMaps sum(scene, list, config, nullptr, PowerMask{true, 0});
    const IlluminationMaps second(scene, list, config, nullptr, PowerMask{true, 1});
    for (int g = 0; g < 2; ++g) {
        const IlluminationMaps& m = g == 0 ? sum : second;
        // The footprints are the whole's: every photon visits the same texels.
        EXPECT_EQ(m.stats().texel_visits, whole.stats().texel_visits);
        EXPECT_EQ(m.texel_count(0, SurfaceSide::Front), whole.texel_count(0, SurfaceSide::Front));
        // Each deposits its own group's power, no more.
        double power[3] = {0, 0, 0};
        for (const Photon& p : list.photons) {
            if (p.group != g) continue;
            for (int ch = 0; ch < 3; ++ch) power[ch] += p.power[ch];
        }
        const Color got = m.integrated_power(0, SurfaceSide::Front);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(got[ch], power[ch], 2e-4 * power[ch]) << "group " << g;
    }
    // Their sum, texel by texel, is a map of every photon's power; looked
    // up anywhere it is the two lookups' sum.
    const IlluminationMaps first(scene, list, config, nullptr, PowerMask{true, 0});
    sum.add(second);
    Rng rng(4);
    double d2 = 0.0, w2 = 0.0;
    for (int i = 0; i < 2000; ++i) {
        const Vec2 uv = 0.25f + 0.5f * rng.uniform2();
        const Color a = first.irradiance(0, 0, uv, SurfaceSide::Front);
        const Color b = second.irradiance(0, 0, uv, SurfaceSide::Front);
        const Color s = sum.irradiance(0, 0, uv, SurfaceSide::Front);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(s[ch], a[ch] + b[ch], 1e-5f * s[ch] + 1e-9f);
        const Color w = whole.irradiance(0, 0, uv, SurfaceSide::Front);
        d2 += sqr(double(s.g) - w.g);
        w2 += sqr(double(w.g));
    }
    // Against the map built without groups: the same photons and footprints,
    // differing only by rounding and where the coarse lattices'
    // power-keeping scale and border clamp act on each group's texels
    // (measured: 8e-8).
    std::printf("relative L2 difference of the summed groups' map from the whole's: %.3g\n", std::sqrt(d2 / w2));
    EXPECT_LT(std::sqrt(d2 / w2), 1e-5);
}

// ------------------------------------------------------------- rendering

// The groups' layers of `image` summed: group_NAME (part 0) or
// caustic_group_NAME (part 1).
std::vector<double> summed_groups(const LayeredImage& image, const std::vector<std::string>& names, int part) {
    std::vector<double> sum(3 * size_t(image.width) * image.height, 0.0);
    for (const std::string& g : names) {
        const ImageLayer* layer = image.find(part == 0 ? group_layer(g) : group_caustic_layer(g));
        EXPECT_TRUE(layer) << g;
        if (!layer) continue;
        for (size_t i = 0; i < sum.size(); ++i) sum[i] += layer->rgb[i];
    }
    return sum;
}

void expect_groups_sum_to_the_whole(const LayeredImage& image, const std::vector<std::string>& names) {
    const std::vector<double> whole = summed_groups(image, names, 0);
    const std::vector<double> caustic = summed_groups(image, names, 1);
    const ImageLayer* combined = image.find("");
    const ImageLayer* c = image.find("caustic");
    ASSERT_TRUE(combined && c);
    double combined_total = 0.0, caustic_total = 0.0;
    for (size_t i = 0; i < whole.size(); ++i) {
        EXPECT_NEAR(whole[i], combined->rgb[i], 1e-5 * combined->rgb[i] + 1e-7) << "at " << i / 3;
        EXPECT_NEAR(caustic[i], c->rgb[i], 1e-5 * c->rgb[i] + 1e-7) << "at " << i / 3;
        combined_total += combined->rgb[i];
        caustic_total += c->rgb[i];
    }
    EXPECT_GT(caustic_total, 1e-3 * combined_total);  // a caustic to split
}

TEST(LightGroups, LayersSumToTheImageAndCausticWithEveryEstimator) {
    const Scene scene = scene_from_string(two_light_scene());
    for (const char* estimator : {"photonmap", "illummap", "pathtraced"}) {
        for (const char* groups : {"\"each\"", "{ lamps = [\"left\", \"#2\"] }"}) {
            SCOPED_TRACE(std::string(estimator) + " " + groups);
            const PassConfig config = PassConfig::load(
                std::nullopt, {std::string("caustic.estimator=") + estimator, "shoot.photons=40000", "gather.spp=4",
                               std::string("output.light_groups=") + groups});
            const RenderResult r = render_scene(scene, config, 7, RenderControl{});
            const LayeredImage image = r.film.to_image();
            const auto names = r.film.light_groups();
            EXPECT_EQ(names.size(), groups[0] == '"' ? 3u : 2u);
            expect_groups_sum_to_the_whole(image, names);
        }
    }
    // Infinite lights: the sun's photons start on its disks, and paths that
    // leave the scene find the sun and the sky.
    const Scene outdoor = scene_from_string(two_light_scene(true, false, false) + kDaylight);
    for (const char* estimator : {"photonmap", "illummap", "pathtraced"}) {
        SCOPED_TRACE(std::string("outdoor ") + estimator);
        const PassConfig config = PassConfig::load(
            std::nullopt, {std::string("caustic.estimator=") + estimator, "shoot.photons=40000", "gather.spp=4",
                           "output.light_groups={ daylight = [\"sun\", \"sky\"] }"});
        const RenderResult r = render_scene(outdoor, config, 9, RenderControl{});
        EXPECT_EQ(r.film.light_groups(), (std::vector<std::string>{"daylight", "ungrouped"}));
        expect_groups_sum_to_the_whole(r.film.to_image(), r.film.light_groups());
    }
    // Spectral transport: the caches hold XYZ, each group's share continued
    // along the path as the whole is.
    for (const char* estimator : {"photonmap", "illummap"}) {
        SCOPED_TRACE(std::string("spectral ") + estimator);
        const PassConfig config = PassConfig::load(
            std::nullopt, {std::string("caustic.estimator=") + estimator, "shoot.photons=40000", "gather.spp=4",
                           "render.spectral=true", "output.light_groups=\"each\""});
        const RenderResult r = render_scene(scene, config, 8, RenderControl{});
        expect_groups_sum_to_the_whole(r.film.to_image(), r.film.light_groups());
    }
    // Progressive rounds (fresh maps each round) and the noise estimate's
    // two halves keep the groups too.
    const PassConfig progressive = PassConfig::load(
        std::nullopt, {"caustic.estimator=photonmap", "caustic.progressive=true", "caustic.iterations=3",
                       "caustic.iteration_spp=2", "shoot.photons=20000", "output.noise_estimate=true",
                       "output.light_groups=\"each\""});
    const RenderResult r = render_scene(scene, progressive, 3, RenderControl{});
    expect_groups_sum_to_the_whole(r.film.to_image(), r.film.light_groups());
}

// The mean over the image of a layer's luminance.
double layer_mean(const LayeredImage& image, const std::string& name) {
    const ImageLayer* layer = image.find(name);
    EXPECT_TRUE(layer) << name;
    if (!layer) return 0.0;
    double sum = 0.0;
    for (size_t i = 0; i < layer->rgb.size(); i += 3) {
        sum += Color(layer->rgb[i], layer->rgb[i + 1], layer->rgb[i + 2]).luminance();
    }
    return sum / (layer->rgb.size() / 3);
}

// Group "left" of the three-light scene against the scene with the left
// light alone, and the other group against the other two: image means of
// the share and of its caustic over 6 seeds each, within 4.5 standard errors
// of their difference. The photon-map estimate's bias differs between the
// two (the k nearest photons of every light set the radius), but the image
// mean is the kernel's integral, which the bias leaves alone away from
// borders.
TEST(LightGroups, EachGroupEstimatesTheRenderWithOnlyItsLights) {
    const Scene all = scene_from_string(two_light_scene());
    const Scene left = scene_from_string(two_light_scene(true, false, false));
    const Scene rest = scene_from_string(two_light_scene(false, true, true));
    const std::vector<std::string> common = {"caustic.estimator=photonmap", "shoot.photons=60000", "gather.spp=8",
                                             "photonmap.k=32", "photonmap.max_radius=0.2"};
    std::vector<std::string> grouped = common;
    grouped.push_back("output.light_groups={ key = [\"left\"] }");
    const PassConfig with_groups = PassConfig::load(std::nullopt, grouped);
    const PassConfig without = PassConfig::load(std::nullopt, common);
    struct Pair {
        RunningStats group, alone;
    };
    Pair share[2], caustic[2];  // [0]: "key" vs the left light alone; [1]: "ungrouped" vs the rest
    for (uint64_t seed = 1; seed <= 6; ++seed) {
        const LayeredImage g = render_scene(all, with_groups, seed, RenderControl{}).film.to_image();
        const LayeredImage a = render_scene(left, without, 100 + seed, RenderControl{}).film.to_image();
        const LayeredImage b = render_scene(rest, without, 200 + seed, RenderControl{}).film.to_image();
        share[0].group.add(layer_mean(g, "group_key"));
        share[0].alone.add(layer_mean(a, ""));
        caustic[0].group.add(layer_mean(g, "caustic_group_key"));
        caustic[0].alone.add(layer_mean(a, "caustic"));
        share[1].group.add(layer_mean(g, "group_ungrouped"));
        share[1].alone.add(layer_mean(b, ""));
        caustic[1].group.add(layer_mean(g, "caustic_group_ungrouped"));
        caustic[1].alone.add(layer_mean(b, "caustic"));
    }
    for (int k = 0; k < 2; ++k) {
        for (const Pair* p : {&share[k], &caustic[k]}) {
            const double se = std::hypot(p->group.standard_error(), p->alone.standard_error());
            std::printf("%s %s: group %.5g, alone %.5g, difference %.2f standard errors\n",
                        k == 0 ? "key" : "ungrouped", p == &share[k] ? "share" : "caustic", p->group.mean,
                        p->alone.mean, (p->group.mean - p->alone.mean) / se);
            EXPECT_GT(p->alone.mean, 0.0);
            EXPECT_LT(std::abs(p->group.mean - p->alone.mean), 4.5 * se);
        }
    }
}

// The same for the sun and the sky (photons started on the sun's disks,
// paths leaving the scene) against a scene lit by them alone.
TEST(LightGroups, DaylightGroupEstimatesTheSunAndSkyAlone) {
    const Scene all = scene_from_string(two_light_scene(true, false, false) + kDaylight);
    const Scene alone = scene_from_string(two_light_scene(false, false, false) + kDaylight);
    const std::vector<std::string> common = {"caustic.estimator=photonmap", "shoot.photons=60000", "gather.spp=8",
                                             "photonmap.k=32", "photonmap.max_radius=0.2"};
    std::vector<std::string> grouped = common;
    grouped.push_back("output.light_groups={ day = [\"sun\", \"sky\"] }");
    const PassConfig with_groups = PassConfig::load(std::nullopt, grouped);
    const PassConfig without = PassConfig::load(std::nullopt, common);
    RunningStats share_g, share_a, caustic_g, caustic_a;
    for (uint64_t seed = 1; seed <= 6; ++seed) {
        const LayeredImage g = render_scene(all, with_groups, seed, RenderControl{}).film.to_image();
        const LayeredImage a = render_scene(alone, without, 100 + seed, RenderControl{}).film.to_image();
        share_g.add(layer_mean(g, "group_day"));
        share_a.add(layer_mean(a, ""));
        caustic_g.add(layer_mean(g, "caustic_group_day"));
        caustic_a.add(layer_mean(a, "caustic"));
    }
    for (const auto& [group, single, what] : {std::tuple{&share_g, &share_a, "share"},
                                              std::tuple{&caustic_g, &caustic_a, "caustic"}}) {
        const double se = std::hypot(group->standard_error(), single->standard_error());
        std::printf("day %s: group %.5g, alone %.5g, difference %.2f standard errors\n", what, group->mean,
                    single->mean, (group->mean - single->mean) / se);
        EXPECT_GT(single->mean, 0.0);
        EXPECT_LT(std::abs(group->mean - single->mean), 4.5 * se);
    }
}

// ------------------------------------------------------------ command line

TEST(LightGroups, CommandLineWritesTheLayersAndListsTheGroups) {
    TempDir dir;
    const std::string scene = dir.write("scene.toml", two_light_scene());
    const std::string passes =
        dir.write("passes.toml", "[gather]\nspp = 2\n[shoot]\nphotons = 20000\n[output]\n"
                                 "light_groups = { key = [\"left\"], fill = [\"right\", \"#2\"] }\n");
    const auto r = run_caustica("render " + scene + " --passes " + passes + " --out " + dir.file("out") + " --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string name = dir.path().filename().string();
    const LayeredImage image = read_image(dir.file("out/" + name + ".exr"));
    expect_groups_sum_to_the_whole(image, {"key", "fill"});
    EXPECT_FALSE(image.find("group_ungrouped"));
    for (const char* png : {"group_key", "caustic_group_key", "group_fill", "caustic_group_fill"}) {
        EXPECT_TRUE(std::filesystem::exists(dir.file("out/" + name + "." + png + ".png"))) << png;
    }
    const nlohmann::json stats = nlohmann::json::parse(testing::read_text(dir.file("out/" + name + ".stats.json")));
    EXPECT_EQ(stats["light_groups"]["key"], nlohmann::json::array({"left"}));
    EXPECT_EQ(stats["light_groups"]["fill"], nlohmann::json::array({"right", "light2"}));

    // A light the scene lacks: the passes file's line, before any output.
    const std::string bad = dir.write("bad.toml", "[output]\n\nlight_groups = { key = [\"lft\"] }\n");
    const auto e = run_caustica("render " + scene + " --passes " + bad + " --out " + dir.file("bad") + " --quiet");
    EXPECT_EQ(e.status, 2) << e.output;
    EXPECT_NE(e.output.find("bad.toml:3"), std::string::npos) << e.output;
    EXPECT_NE(e.output.find("no light is named \"lft\""), std::string::npos) << e.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("bad")));
}

}  // namespace
}  // namespace caustica
