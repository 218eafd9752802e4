// `caustica compare`: error metrics of an image against a reference, layer by
// layer, over a region and optionally without the pixels that show an emitter;
// a table or JSON on stdout and an optional false-colour relative-error PNG.
// The metrics live in apps/image_metrics.h; docs/compare.md has the formulas.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/image_metrics.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/image_io.h"

namespace caustica {

namespace {

constexpr const char* kCommandLine = "command line";
constexpr const char* kSsimWindow = "Gaussian 11x11 (sigma 1.5) on luma of clamp(x,0,1)^(1/2.2)";

struct CompareOptions {
    std::string image;      // A
    std::string reference;  // B
    std::vector<std::string> layers;
    std::string layer_b;
    std::string region;
    bool json = false;
    std::string diff;
    bool mask = false;
    double mask_threshold = 0.0;  // reference luminance above which a pixel is an emitter's
};

std::string display_name(const std::string& layer) { return layer.empty() ? "combined" : layer; }

std::string layer_list(const LayeredImage& image) {
    std::string out;
    for (const ImageLayer& layer : image.layers) {
        out += (out.empty() ? "" : ", ") + display_name(layer.name);
    }
    return out;
}

// The estimator a render's "caustic" layer was made by (its EXR header's
// caustica:caustic_estimator), or "" when the file does not say.
std::string caustic_estimator(const std::string& path) {
    try {
        return read_image_attribute(path, "caustica:caustic_estimator");
    } catch (const std::exception&) {
        return "";
    }
}

// The layer a user's name means: the name itself, else "combined" for "",
// else for caustic_ESTIMATOR the "caustic" layer of a render whose chosen
// estimator was ESTIMATOR.
const ImageLayer& named_layer(const LayeredImage& image, const std::string& path,
                              const std::string& option, const std::string& name) {
    if (const ImageLayer* layer = image.find(name)) return *layer;
    if (name == "combined") {
        if (const ImageLayer* layer = image.find("")) return *layer;
    }
    if (name.starts_with("caustic_")) {
        const ImageLayer* caustic = image.find("caustic");
        if (caustic && caustic_estimator(path) == name.substr(8)) return *caustic;
    }
    throw InputError(path, 0, option,
                     "no layer \"" + name + "\" (layers in the file: " + layer_list(image) + ")");
}

struct LayerPair {
    const ImageLayer* a;
    const ImageLayer* b;
};

std::vector<LayerPair> select_layers(const CompareOptions& o, const LayeredImage& a,
                                     const LayeredImage& b) {
    std::vector<LayerPair> pairs;
    if (!o.layer_b.empty()) {
        if (o.layers.size() != 1) {
            throw InputError(
                kCommandLine, 0, "--layer-b",
                "pairs with exactly one --layer, got " + std::to_string(o.layers.size()));
        }
        pairs.push_back({&named_layer(a, o.image, "--layer", o.layers[0]),
                         &named_layer(b, o.reference, "--layer-b", o.layer_b)});
        return pairs;
    }
    for (const std::string& name : o.layers) {
        pairs.push_back({&named_layer(a, o.image, "--layer", name),
                         &named_layer(b, o.reference, "--layer", name)});
    }
    if (!o.layers.empty()) return pairs;
    // Every layer both files have, but not their noise estimates (reported
    // apart, as each file's own noise; --layer noise compares them).
    for (const ImageLayer& layer : a.layers) {
        if (layer.name == "noise") continue;
        if (const ImageLayer* ref = b.find(layer.name)) pairs.push_back({&layer, ref});
    }
    if (pairs.empty()) {
        throw InputError(o.reference, 0, "",
                         "no layer in common with " + o.image + " (it has: " + layer_list(b) +
                             "; " + o.image + " has: " + layer_list(a) + ")");
    }
    return pairs;
}

PixelRect parse_region(const std::string& text) {
    const std::optional<PixelRect> r = PixelRect::parse(text);
    if (!r) {
        throw InputError(kCommandLine, 0, "--region",
                         "expected x0,y0,x1,y1 (four integers), got \"" + text + "\"");
    }
    return *r;
}

CompareDomain make_domain(const CompareOptions& o, const LayeredImage& a, const LayeredImage& b) {
    if (a.width != b.width || a.height != b.height) {
        throw InputError(o.reference, 0, "",
                         "its size " + std::to_string(b.width) + "x" + std::to_string(b.height) +
                             " differs from " + o.image + "'s " + std::to_string(a.width) + "x" +
                             std::to_string(a.height));
    }
    CompareDomain domain = CompareDomain::whole(a.width, a.height);
    if (!o.region.empty()) {
        domain.region = parse_region(o.region);
        const std::string problem = region_problem(domain.region, a.width, a.height);
        if (!problem.empty()) throw InputError(o.image, 0, "--region", problem);
    }
    if (o.mask) {
        const ImageLayer* combined = b.find("");
        if (!combined) {
            throw InputError(o.reference, 0, "--mask-emitters",
                             "needs the reference's combined R,G,B layer (layers in the file: " +
                                 layer_list(b) + ")");
        }
        domain.excluded =
            emitter_mask(*combined, b.width, b.height, o.mask_threshold, kEmitterMaskGrow);
        if (domain.pixel_count() == 0) {
            throw InputError(o.reference, 0, "--mask-emitters",
                             "every pixel of region " + domain.region.to_string() +
                                 " is masked out (reference luminance above " +
                                 std::to_string(o.mask_threshold) + ", grown by " +
                                 std::to_string(kEmitterMaskGrow) + " pixels)");
        }
    }
    return domain;
}

// Each file's own noise over the domain, from its "noise" layer (renders
// with output.noise_estimate), in relmse's units against the reference's
// combined image: two converged but noisy images differ by about their sum.
struct OwnNoise {
    std::optional<double> image, reference;
};

OwnNoise own_noise(const LayeredImage& a, const LayeredImage& b, const CompareDomain& domain) {
    OwnNoise n;
    const ImageLayer* ref = b.find("");
    if (!ref) return n;
    if (const ImageLayer* l = a.find("noise")) n.image = noise_relmse(*l, *ref, domain);
    if (const ImageLayer* l = b.find("noise")) n.reference = noise_relmse(*l, *ref, domain);
    return n;
}

struct LayerResult {
    std::string a, b;  // display names
    ImageMetrics metrics;

    std::string label() const { return a == b ? a : a + " vs " + b; }
};

nlohmann::ordered_json to_json(const CompareOptions& o, const CompareDomain& domain,
                               const std::vector<LayerResult>& results, const OwnNoise& noise) {
    nlohmann::ordered_json j;
    j["image"] = o.image;
    j["reference"] = o.reference;
    j["width"] = domain.width;
    j["height"] = domain.height;
    j["region"] = {domain.region.x0, domain.region.y0, domain.region.x1, domain.region.y1};
    j["mask_emitters"] = nullptr;
    if (o.mask) {
        j["mask_emitters"] = {{"threshold", o.mask_threshold},
                              {"grow", kEmitterMaskGrow},
                              {"excluded_pixels", domain.excluded_count()}};
    }
    j["ssim_window"] = kSsimWindow;
    // What made each file's "caustic" layer (null where its header does not say).
    const auto made_by = [](const std::string& path) {
        const std::string e = caustic_estimator(path);
        return e.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(e);
    };
    j["caustic_estimator"] = {{"image", made_by(o.image)}, {"reference", made_by(o.reference)}};
    j["layers"] = nlohmann::ordered_json::array();
    for (const LayerResult& r : results) {
        const ImageMetrics& m = r.metrics;
        j["layers"].push_back({{"layer", r.a},
                               {"layer_b", r.b},
                               {"rmse", m.rmse},
                               {"relmse", m.relmse},
                               {"mae", m.mae},
                               {"mean_ratio", m.mean_ratio},
                               {"ssim", m.ssim},
                               {"pixels", m.pixels}});
    }
    j["image_noise_relmse"] = noise.image ? nlohmann::ordered_json(*noise.image) : nullptr;
    j["reference_noise_relmse"] =
        noise.reference ? nlohmann::ordered_json(*noise.reference) : nullptr;
    if (!o.diff.empty()) j["diff"] = o.diff;
    return j;
}

// %.6g, with NaN as "nan" whatever its sign bit.
std::string number(double v) {
    if (std::isnan(v)) return "nan";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

void print_table(const CompareOptions& o, const CompareDomain& domain,
                 const std::vector<LayerResult>& results, const OwnNoise& noise) {
    std::printf("image      %s\n", o.image.c_str());
    std::printf("reference  %s\n", o.reference.c_str());
    std::printf("region     %s of %dx%d\n", domain.region.to_string().c_str(), domain.width,
                domain.height);
    if (o.mask) {
        std::printf("mask       reference luminance > %g grown by %d px: %llu pixels left out\n",
                    o.mask_threshold, kEmitterMaskGrow,
                    static_cast<unsigned long long>(domain.excluded_count()));
    } else {
        std::printf("mask       none\n");
    }
    std::printf("ssim       %s\n", kSsimWindow);
    const std::string ea = caustic_estimator(o.image), eb = caustic_estimator(o.reference);
    if (!ea.empty() || !eb.empty()) {
        std::printf("caustic    made by %s (image), %s (reference)\n", ea.empty() ? "unknown" : ea.c_str(),
                    eb.empty() ? "unknown" : eb.c_str());
    }
    if (noise.image || noise.reference) {
        std::printf("noise      own relmse from the noise layers (two halves): image %s, reference %s\n",
                    noise.image ? number(*noise.image).c_str() : "unknown",
                    noise.reference ? number(*noise.reference).c_str() : "unknown");
    }
    if (!o.diff.empty()) {
        std::printf("diff       %s (relative error of %s, log scale)\n", o.diff.c_str(),
                    results.front().label().c_str());
    }
    int name_width = 5;
    for (const LayerResult& r : results) {
        name_width = std::max(name_width, static_cast<int>(r.label().size()));
    }
    std::printf("\n%-*s  %-12s %-12s %-12s %-12s %-12s %s\n", name_width, "layer", "rmse", "relmse",
                "mae", "mean_ratio", "ssim", "pixels");
    for (const LayerResult& r : results) {
        const ImageMetrics& m = r.metrics;
        std::printf("%-*s  %-12s %-12s %-12s %-12s %-12s %llu\n", name_width, r.label().c_str(),
                    number(m.rmse).c_str(), number(m.relmse).c_str(), number(m.mae).c_str(),
                    number(m.mean_ratio).c_str(), number(m.ssim).c_str(),
                    static_cast<unsigned long long>(m.pixels));
    }
}

// Command-line values that need no file to be checked.
void check_options(const CompareOptions& o) {
    if (o.mask && !(o.mask_threshold >= 0.0 && std::isfinite(o.mask_threshold))) {
        throw InputError(kCommandLine, 0, "--mask-emitters",
                         "expected a luminance >= 0, got " + number(o.mask_threshold));
    }
    if (!o.diff.empty()) {
        const std::filesystem::path folder = std::filesystem::path(o.diff).parent_path();
        std::error_code ec;
        if (!folder.empty() && !std::filesystem::is_directory(folder, ec)) {
            throw InputError(kCommandLine, 0, "--diff",
                             "folder " + folder.string() + " does not exist");
        }
    }
}

void run_compare(const CompareOptions& o) {
    check_options(o);
    const LayeredImage a = cli::load_image(o.image);
    const LayeredImage b = cli::load_image(o.reference);
    const CompareDomain domain = make_domain(o, a, b);
    const std::vector<LayerPair> pairs = select_layers(o, a, b);

    // Every layer a number comes from must be finite, or the number is nan.
    for (const LayerPair& p : pairs) {
        cli::require_finite_layer(o.image, a, *p.a);
        cli::require_finite_layer(o.reference, b, *p.b);
    }
    // The reference's combined layer also scales the noise estimates and
    // decides --mask-emitters.
    const ImageLayer* noise_a = a.find("noise");
    const ImageLayer* noise_b = b.find("noise");
    if (const ImageLayer* combined = b.find(""); combined && (o.mask || noise_a || noise_b)) {
        cli::require_finite_layer(o.reference, b, *combined);
    }
    if (noise_a) cli::require_finite_layer(o.image, a, *noise_a);
    if (noise_b) cli::require_finite_layer(o.reference, b, *noise_b);
    const OwnNoise noise = own_noise(a, b, domain);
    std::vector<LayerResult> results;
    for (const LayerPair& p : pairs) {
        results.push_back(
            {display_name(p.a->name), display_name(p.b->name), compare_layers(*p.a, *p.b, domain)});
    }
    if (!o.diff.empty()) {
        const LayerPair& first = pairs.front();
        const Rgb8Image diagram = render_error_diagram(
            relative_error_map(*first.a, *first.b, domain.width, domain.height), domain);
        write_png_rgb8(o.diff, diagram.width, diagram.height, diagram.rgb);
    }
    if (o.json) {
        std::printf("%s\n", to_json(o, domain, results, noise).dump(2).c_str());
    } else {
        print_table(o, domain, results, noise);
    }
}

}  // namespace

void add_compare_command(CLI::App& app) {
    auto o = std::make_shared<CompareOptions>();
    CLI::App* cmd = app.add_subcommand(
        "compare",
        "Compare image A with reference B (EXR, or anything OpenImageIO reads), layer by layer:\n"
        "rmse, relmse = mean (A-B)^2 / (B^2 + 0.01), mae, mean_ratio = mean A / mean B, ssim\n"
        "(" +
            std::string(kSsimWindow) +
            ") and the number of pixels\n"
            "compared. Without --layer every layer both files have is compared (the plain R,G,B\n"
            "layer is called \"combined\"). A table on stdout, or JSON with --json. See\n"
            "docs/compare.md for the exact formulas.");
    cmd->add_option("A", o->image, "image to assess (EXR)")->required();
    cmd->add_option("B", o->reference, "reference image (EXR); may be A itself with --layer-b")
        ->required();
    CLI::Option* layer =
        cmd->add_option("--layer", o->layers,
                        "compare only layer L of A with layer L of B (repeatable; \"combined\" is "
                        "the plain R,G,B layer)")
            ->type_name("L")
            ->allow_extra_args(false);
    cmd->add_option("--layer-b", o->layer_b,
                    "compare the one --layer of A with layer L2 of B instead, e.g. two layers "
                    "of one file: A.exr A.exr --layer caustic_photonmap --layer-b "
                    "caustic_pathtraced")
        ->type_name("L2")
        ->needs(layer);
    cmd->add_option("--region", o->region,
                    "only pixels x0 <= x < x1, y0 <= y < y1, rows counted from the top")
        ->type_name("x0,y0,x1,y1");
    CLI::Option* mask =
        cmd->add_option(
               "--mask-emitters", o->mask_threshold,
               "leave out pixels whose reference luminance (0.2126 R + 0.7152 G + 0.0722 B "
               "of B's combined layer) is above T, grown by " + std::to_string(kEmitterMaskGrow) +
                   " pixels in each direction")
            ->type_name("T");
    cmd->add_flag("--json", o->json, "print a JSON object instead of the table");
    cmd->add_option("--diff", o->diff,
                    "write a false-colour PNG of the per-pixel relative error "
                    "mean_c |A-B|/(|B|+0.01) of the first compared layer, log scale 0.001..10, "
                    "with a colour bar; left-out pixels darkened")
        ->type_name("OUT.png");
    cmd->callback([o, mask] {
        o->mask = mask->count() > 0;
        run_compare(*o);
    });
}

}  // namespace caustica
