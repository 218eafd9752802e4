// `caustica converge`: renders a scene with several methods at increasing
// wall-time budgets, measures each result against a reference, writes
// DIR/convergence.csv and draws log-log charts of error against time with
// apps/plot_convergence.py.
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/config_options.h"
#include "apps/image_metrics.h"
#include "apps/interrupt_signals.h"
#include "apps/render_stats.h"
#include "apps/presets.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/image_io.h"
#include "core/io/scene_loader.h"
#include "core/log.h"
#include "passes/render_job.h"

namespace caustica {

namespace {

constexpr const char* kCommandLine = "command line";

struct ConvergeOptions {
    ConfigOptions config;
    std::string reference;
    std::vector<std::string> method_args;  // as given: comma-separated, repeatable
    std::vector<std::string> time_args;
    std::vector<std::string> methods;      // their items, checked by check_options
    std::vector<double> times;
    int repeats = 1;
    std::string region;
    std::string caustic_layer;
    double mask_emitters = 0.0;
    std::string out_dir = "converge";
    std::string baseline;
    int threads = 0;
    uint64_t seed = 1;
    bool seed_given = false;  // --seed on the command line
    bool keep = false;
    bool no_chart = false;
    bool rounds = false;  // also a point per balanced round
    std::string from;  // a --keep folder to measure again instead of rendering
};

// A method: a preset laid over the scene's passes.toml ("default": none).
struct Method {
    std::string name;
    std::optional<PassConfig::ConfigLayer> preset;
};

Method resolve_method(const std::string& name) {
    if (name == "default") return {name, std::nullopt};
    const PassConfig::ConfigLayer layer = resolve_preset(name);
    const bool builtin = layer.source.starts_with("preset ");
    return {builtin ? name : std::filesystem::path(name).stem().string(), layer};
}

struct Domains {
    CompareDomain whole;
    std::optional<CompareDomain> caustic;
};

// The whole image (without the emitters' pixels with --mask-emitters) and
// the caustic alone: the --region rectangle, or the pixels where the
// reference's --caustic-layer is brighter than 5 % of its 99th percentile.
Domains make_domains(const ConvergeOptions& o, const LayeredImage& ref) {
    Domains d{CompareDomain::whole(ref.width, ref.height), std::nullopt};
    if (o.mask_emitters > 0.0) {
        d.whole.excluded = emitter_mask(*ref.find(""), ref.width, ref.height, o.mask_emitters);
    }
    if (!o.region.empty()) {
        const std::optional<PixelRect> r = PixelRect::parse(o.region);
        if (!r) throw InputError(kCommandLine, 0, "--region", "expected x0,y0,x1,y1 (four integers)");
        const std::string problem = region_problem(*r, ref.width, ref.height);
        if (!problem.empty()) throw InputError(o.reference, 0, "--region", problem);
        d.caustic = d.whole;
        d.caustic->region = *r;
    } else if (!o.caustic_layer.empty()) {
        const ImageLayer* layer = ref.find(o.caustic_layer);
        if (!layer) {
            throw InputError(o.reference, 0, "--caustic-layer",
                             "no layer \"" + o.caustic_layer + "\" in the reference");
        }
        std::vector<double> lum(static_cast<size_t>(ref.width) * ref.height);
        for (size_t i = 0; i < lum.size(); ++i) lum[i] = luminance(&layer->rgb[3 * i]);
        std::vector<double> sorted = lum;
        const size_t k = static_cast<size_t>(0.99 * (sorted.size() - 1));
        std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
        const double threshold = 0.05 * sorted[k];
        d.caustic = d.whole;
        d.caustic->excluded.assign(lum.size(), 0);
        for (size_t i = 0; i < lum.size(); ++i) {
            const bool masked = !d.whole.excluded.empty() && d.whole.excluded[i];
            d.caustic->excluded[i] = masked || !(lum[i] > threshold);
        }
    }
    if (d.caustic && d.caustic->pixel_count() == 0) {
        throw InputError(o.reference, 0, o.region.empty() ? "--caustic-layer" : "--region",
                         "selects no pixel of the reference");
    }
    return d;
}

// The reference's own noise over each domain, from its "noise" layer (render
// with output.noise_estimate): its relative MSE against the converged image
// (noise_relmse). Measured errors near it are the reference's.
struct ReferenceNoise {
    double whole = 0.0;
    std::optional<double> caustic;
};

std::optional<ReferenceNoise> reference_noise(const LayeredImage& ref, const Domains& d) {
    const ImageLayer* noise = ref.find("noise");
    const ImageLayer& combined = *ref.find("");
    if (!noise) return std::nullopt;
    ReferenceNoise n;
    n.whole = noise_relmse(*noise, combined, d.whole);
    if (d.caustic) n.caustic = noise_relmse(*noise, combined, *d.caustic);
    return n;
}

struct Row {
    std::string method;
    double requested = 0.0, seconds = 0.0;
    int spp = 0, iterations = 0, repeat = 0;
    uint64_t photons = 0, seed = 0;
    ImageMetrics whole;
    std::optional<ImageMetrics> caustic;
};

std::string metrics_csv(const std::optional<ImageMetrics>& m) {
    if (!m) return ",,,,";
    char buf[160];
    std::snprintf(buf, sizeof buf, "%.6g,%.6g,%.6g,%.6g,%.6g", m->rmse, m->relmse, m->mae,
                  m->mean_ratio, m->ssim);
    return buf;
}

std::string optional_number(std::optional<double> v) {
    if (!v) return "";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", *v);
    return buf;
}

std::string csv_text(const std::vector<Row>& rows, const std::optional<ReferenceNoise>& noise) {
    const std::string noise_cells =
        "," + optional_number(noise ? std::optional<double>(noise->whole) : std::nullopt) + "," +
        optional_number(noise ? noise->caustic : std::nullopt);
    std::ostringstream out;
    out << "method,requested_seconds,seconds,spp,photons,iterations,seed,repeat,"
           "rmse,relmse,mae,mean_ratio,ssim,"
           "caustic_rmse,caustic_relmse,caustic_mae,caustic_mean_ratio,caustic_ssim,"
           "reference_relmse,reference_caustic_relmse\n";
    for (const Row& r : rows) {
        char head[256];
        std::snprintf(head, sizeof head, "%s,%g,%.3f,%d,%llu,%d,%llu,%d,", r.method.c_str(),
                      r.requested, r.seconds, r.spp, static_cast<unsigned long long>(r.photons),
                      r.iterations, static_cast<unsigned long long>(r.seed), r.repeat);
        out << head << metrics_csv(r.whole) << "," << metrics_csv(r.caustic) << noise_cells << "\n";
    }
    return out.str();
}

// Where --keep writes a row's render: DIR/METHOD-Ts-REPEAT.exr.
std::string kept_path(const std::string& dir, const Row& row) {
    char name[256];
    std::snprintf(name, sizeof name, "%s-%gs-%d.exr", row.method.c_str(), row.requested, row.repeat);
    return (std::filesystem::path(dir) / name).string();
}

// Its statistics: METHOD-Ts-REPEAT.stats.json beside it.
std::string kept_stats_path(const std::string& exr) {
    return std::filesystem::path(exr).replace_extension(".stats.json").string();
}

// The cells of one CSV line (no quoting: none of the files read here
// needs it), or an InputError naming the file and line.
std::vector<std::string> csv_cells(const std::string& line, const std::string& path, int number) {
    if (line.find('"') != std::string::npos) {
        throw InputError(path, number, "", "quoted cells are not supported");
    }
    std::vector<std::string> cells;
    size_t start = 0;
    while (true) {
        const size_t comma = line.find(',', start);
        cells.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return cells;
}

// The lines of a text file read whole, without their line ends ("\n" or
// "\r\n").
std::vector<std::string> text_lines(const std::string& text) {
    std::vector<std::string> lines;
    std::stringstream in(text);
    for (std::string line; std::getline(in, line);) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        lines.push_back(line);
    }
    return lines;
}

// A number cell of a CSV: finite and at least `lo` (above it with
// `lo_open`), else an InputError naming the file, line and column.
double csv_number(const std::string& cell, const std::string& path, int line,
                  const std::string& column, double lo, bool lo_open = false) {
    const std::optional<double> v = cli::parse_number(cell);
    if (!v || !std::isfinite(*v) || *v < lo || (lo_open && *v == lo)) {
        throw InputError(path, line, column,
                         "expected a finite number " + std::string(lo_open ? "> " : ">= ") +
                             cli::number_text(lo) + ", got " + cli::quote_text(cell));
    }
    return *v;
}

int64_t csv_integer(const std::string& cell, const std::string& path, int line,
                    const std::string& column, int64_t lo, int64_t hi) {
    const std::optional<int64_t> v = cli::parse_integer(cell);
    if (!v || *v < lo || *v > hi) {
        throw InputError(path, line, column,
                         "expected an integer in [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "], got " + cli::quote_text(cell));
    }
    return *v;
}

constexpr const char* kRowColumns[] = {"method", "requested_seconds", "seconds", "spp",
                                       "photons", "iterations", "seed",    "repeat"};

// The rows of a convergence.csv (their first eight columns; the metrics are
// measured again). Throws InputError naming the file and line.
std::vector<Row> read_rows(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
        throw InputError(path, 0, "", "cannot read (is --from a converge --keep folder?)");
    }
    const std::vector<std::string> lines = text_lines(read_input_file(path, "convergence CSV"));
    std::vector<Row> rows;
    size_t columns = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
        const int number = static_cast<int>(std::min<size_t>(i + 1, INT32_MAX));
        if (lines[i].empty()) continue;
        const std::vector<std::string> cells = csv_cells(lines[i], path, number);
        if (columns == 0) {
            for (size_t c = 0; c < std::size(kRowColumns); ++c) {
                if (c >= cells.size() || cells[c] != kRowColumns[c]) {
                    throw InputError(path, number, "",
                                     "expected the header of a converge CSV (method,"
                                     "requested_seconds,seconds,spp,photons,iterations,seed,"
                                     "repeat,...)");
                }
            }
            columns = cells.size();
            continue;
        }
        if (cells.size() != columns) {
            throw InputError(path, number, "",
                             "has " + std::to_string(cells.size()) + " cells, the header " +
                                 std::to_string(columns));
        }
        Row r;
        r.method = cells[0];
        if (r.method.empty()) throw InputError(path, number, "method", "is empty");
        r.requested = csv_number(cells[1], path, number, "requested_seconds", 0.0, true);
        if (!(r.requested <= cli::kMaxSeconds)) {
            throw InputError(path, number, "requested_seconds",
                             "expected a time in (0, " + cli::number_text(cli::kMaxSeconds) +
                                 "] seconds, got " + cli::quote_text(cells[1]));
        }
        r.seconds = csv_number(cells[2], path, number, "seconds", 0.0);
        r.spp = static_cast<int>(csv_integer(cells[3], path, number, "spp", 0, INT32_MAX));
        r.photons = static_cast<uint64_t>(
            csv_integer(cells[4], path, number, "photons", 0, INT64_MAX));
        r.iterations =
            static_cast<int>(csv_integer(cells[5], path, number, "iterations", 0, INT32_MAX));
        r.seed = static_cast<uint64_t>(
            csv_integer(cells[6], path, number, "seed", 0, static_cast<int64_t>(cli::kMaxSeed)));
        r.repeat = static_cast<int>(csv_integer(cells[7], path, number, "repeat", 0, INT32_MAX));
        rows.push_back(r);
    }
    if (rows.empty()) throw InputError(path, 0, "", "holds no render");
    return rows;
}

// A --baseline CSV: the header method,seconds,relmse,caustic_relmse, then a
// point per line (either error may be empty, not both). The chart script
// reads it; it is checked here first, so that a bad file is an error naming
// its line instead of points missing from the charts.
void check_baseline(const std::string& path) {
    const std::vector<std::string> lines = text_lines(read_input_file(path, "baseline CSV"));
    const std::vector<std::string> header = {"method", "seconds", "relmse", "caustic_relmse"};
    bool seen_header = false;
    int points = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
        const int number = static_cast<int>(std::min<size_t>(i + 1, INT32_MAX));
        if (lines[i].empty()) continue;
        const std::vector<std::string> cells = csv_cells(lines[i], path, number);
        if (!seen_header) {
            if (cells != header) {
                throw InputError(path, number, "",
                                 "expected the header method,seconds,relmse,caustic_relmse, got " +
                                     cli::quote_text(lines[i]));
            }
            seen_header = true;
            continue;
        }
        if (cells.size() != header.size()) {
            throw InputError(path, number, "",
                             "has " + std::to_string(cells.size()) +
                                 " cells, expected 4 (method,seconds,relmse,caustic_relmse)");
        }
        if (cells[0].empty()) throw InputError(path, number, "method", "is empty");
        csv_number(cells[1], path, number, "seconds", 0.0, true);
        if (cells[2].empty() && cells[3].empty()) {
            throw InputError(path, number, "", "gives neither relmse nor caustic_relmse");
        }
        for (size_t c = 2; c < 4; ++c) {
            if (!cells[c].empty()) csv_number(cells[c], path, number, header[c], 0.0);
        }
        ++points;
    }
    if (points == 0) throw InputError(path, 0, "", "holds no point");
}

// Splits and checks --methods and --times (no empty or repeated item, every
// time a positive finite number of seconds up to kMaxSeconds), and the rest
// that needs no file.
void check_options(ConvergeOptions& o) {
    o.methods = cli::list_items(o.method_args, "--methods");
    o.times.clear();
    for (const std::string& item : cli::list_items(o.time_args, "--times")) {
        const std::optional<double> t = cli::parse_number(item);
        if (!t || !(*t > 0.0) || !(*t <= cli::kMaxSeconds)) {
            throw InputError(kCommandLine, 0, "--times",
                             "every time must be a positive number of seconds up to " +
                                 cli::number_text(cli::kMaxSeconds) + ", got " + cli::quote_text(item));
        }
        // list_items refuses "1,1" but not "1,1.0": compare the numbers too.
        if (std::find(o.times.begin(), o.times.end(), *t) != o.times.end()) {
            throw InputError(kCommandLine, 0, "--times", "the time " + cli::quote_text(item) + " repeats");
        }
        o.times.push_back(*t);
    }
    if (!o.from.empty()) {
        if (!o.methods.empty() || !o.times.empty()) {
            throw InputError(kCommandLine, 0, "--from",
                             "measures the renders kept in " + o.from + ": give no --methods or --times");
        }
    } else {
        if (o.methods.empty()) throw InputError(kCommandLine, 0, "--methods", "name at least one method");
        if (o.times.empty()) throw InputError(kCommandLine, 0, "--times", "name at least one time");
    }
    if (!o.region.empty() && !o.caustic_layer.empty()) {
        throw InputError(kCommandLine, 0, "--caustic-layer", "give --region or --caustic-layer, not both");
    }
}

// The chart script: beside the binary (the build copies it there), in
// ../share/caustica (cmake --install, the .deb), else in the source tree.
std::string chart_script() {
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        for (const auto& p : {exe.parent_path() / "plot_convergence.py",
                              exe.parent_path().parent_path() / "share" / "caustica" / "plot_convergence.py"}) {
            if (std::filesystem::exists(p, ec)) return p.string();
        }
    }
    return CAUSTICA_CHART_SCRIPT;
}

// `text` as one word for /bin/sh, whatever quotes it holds.
std::string shell_word(const std::string& text) {
    std::string out = "'";
    for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

void draw_charts(const ConvergeOptions& o, const std::string& csv, const std::string& title) {
    std::string cmd = shell_word(CAUSTICA_PYTHON) + " " + shell_word(chart_script()) + " " +
                      shell_word(csv) + " --out " + shell_word(o.out_dir) + " --title " +
                      shell_word(title);
    if (!o.baseline.empty()) cmd += " --baseline " + shell_word(o.baseline);
    log_info("charts: " + cmd);
    if (std::system(cmd.c_str()) != 0) {
        throw std::runtime_error("the chart script failed (it needs python3-matplotlib); the CSV " +
                                 csv + " is written; rerun: " + cmd);
    }
}

// The seeds the reference was rendered with (its header's caustica:seeds,
// written by render: the seed, and seed + 1 for a two-halves render).
std::vector<uint64_t> reference_seeds(const std::string& path) {
    std::vector<uint64_t> seeds;
    std::stringstream in(read_image_attribute(path, "caustica:seeds"));
    for (std::string cell; std::getline(in, cell, ',');) {
        try {
            seeds.push_back(std::stoull(cell));
        } catch (const std::exception&) {
            return {};  // not ours: nothing known
        }
    }
    return seeds;
}

// The first repeat's seed. A render with one of the reference's seeds
// shares its random numbers (the same sample sequences per pixel, the same
// photons), so its error against the reference would look smaller than it
// is: without --seed the repeats start above the reference's seeds; an
// explicit --seed that overlaps them is refused.
uint64_t first_seed(const ConvergeOptions& o) {
    const std::vector<uint64_t> taken = reference_seeds(o.reference);
    const uint64_t last = o.seed + static_cast<uint64_t>(o.repeats) - 1;
    uint64_t highest = 0;
    bool overlaps = false;
    for (uint64_t s : taken) {
        highest = std::max(highest, s);
        overlaps |= s >= o.seed && s <= last;
    }
    if (!overlaps) return o.seed;
    if (highest >= cli::kMaxSeed) {
        throw InputError(o.reference, 0, "caustica:seeds",
                         "the reference's seed " + std::to_string(highest) +
                             " leaves no seed above it (seeds are 0 to " +
                             std::to_string(cli::kMaxSeed) + ")");
    }
    if (o.seed_given) {
        throw InputError(kCommandLine, 0, "--seed",
                         "the repeats' seeds " + std::to_string(o.seed) + ".." + std::to_string(last) +
                             " include a seed of the reference (" + read_image_attribute(o.reference, "caustica:seeds") +
                             "), whose random numbers they would share; use --seed " +
                             std::to_string(highest + 1) + " or above");
    }
    log_info("seeds from " + std::to_string(highest + 1) + ": the reference was rendered with seeds " +
             read_image_attribute(o.reference, "caustica:seeds"));
    return highest + 1;
}

// The renders a converge --keep run left in o.from, measured against
// o.reference: the same CSV and charts without rendering again.
void measure_kept(const ConvergeOptions& o, const LayeredImage& ref, const Domains& domains,
                  const std::optional<ReferenceNoise>& noise, const std::string& title) {
    std::vector<Row> rows = read_rows((std::filesystem::path(o.from) / "convergence.csv").string());
    for (Row& row : rows) {
        const std::string path = kept_path(o.from, row);
        if (!std::filesystem::exists(path)) {
            throw InputError(path, 0, "", "no such file: the run did not keep its renders (--keep)");
        }
        require_regular_file(path, "kept render");
        const LayeredImage image = read_image(path);
        if (image.width != ref.width || image.height != ref.height || !image.find("")) {
            throw InputError(path, 0, "", "is not a render of the reference's size");
        }
        cli::require_finite_layer(path, image, *image.find(""));
        row.whole = compare_layers(*image.find(""), *ref.find(""), domains.whole);
        if (domains.caustic) row.caustic = compare_layers(*image.find(""), *ref.find(""), *domains.caustic);
    }
    std::filesystem::create_directories(o.out_dir);
    const std::string csv = (std::filesystem::path(o.out_dir) / "convergence.csv").string();
    write_text_file_atomic(csv, csv_text(rows, noise));
    log_info("measured the " + std::to_string(rows.size()) + " renders of " + o.from + "; wrote " + csv);
    if (!o.no_chart) draw_charts(o, csv, title);
}

// Each method's pass configuration: the scene's passes.toml, the method's
// preset, then --set.
std::vector<PassConfig> method_configs(const ConvergeOptions& o, const std::vector<Method>& methods) {
    std::vector<PassConfig> configs;
    for (const Method& m : methods) {
        std::vector<PassConfig::ConfigLayer> layers;
        if (m.preset) layers.push_back(*m.preset);
        PassConfig c = PassConfig::load(o.config.passes_file(), layers, o.config.overrides);
        c.output = OutputConfig{};  // plain renders: no halves, no diagnostics
        configs.push_back(c);
    }
    return configs;
}

// The reference image, checked: a regular file with a finite combined
// layer (NaN or infinite pixels would make every measurement nan), and
// finite caustic and noise layers where it has them.
LayeredImage read_reference(const ConvergeOptions& o) {
    std::error_code ec;
    if (!std::filesystem::exists(o.reference, ec)) throw InputError(o.reference, 0, "", "no such file");
    require_regular_file(o.reference, "reference image");
    LayeredImage ref = read_image(o.reference);
    if (!ref.find("")) throw InputError(o.reference, 0, "", "has no combined R,G,B layer");
    cli::require_finite_layer(o.reference, ref, *ref.find(""));
    for (const std::string& name : {o.caustic_layer, std::string("noise")}) {
        const ImageLayer* layer = name.empty() ? nullptr : ref.find(name);
        if (layer) cli::require_finite_layer(o.reference, ref, *layer);
    }
    return ref;
}

void check_reference_size(const ConvergeOptions& o, const LayeredImage& ref, const Scene& scene) {
    if (scene.camera.width == ref.width && scene.camera.height == ref.height) return;
    throw InputError(o.reference, 0, "",
                     "is " + std::to_string(ref.width) + "x" + std::to_string(ref.height) +
                         ", the scene renders " + std::to_string(scene.camera.width) + "x" +
                         std::to_string(scene.camera.height));
}

void log_reference_noise(const std::optional<ReferenceNoise>& noise) {
    if (noise) {
        log_info("the reference's own noise (its \"noise\" layer): relMSE " +
                 optional_number(noise->whole) +
                 (noise->caustic ? ", caustic " + optional_number(noise->caustic) : std::string()));
    } else {
        log_info("the reference has no \"noise\" layer (render it with output.noise_estimate = "
                 "true): its own noise is not known");
    }
}

// Bounded: methods and times are lists of arguments, repeats at most 1000,
// each time at most kMaxSeconds; the total stays a double.
void log_plan(const ConvergeOptions& o, size_t methods, size_t runs) {
    double planned = 0.0;
    for (double t : o.times) planned += t * static_cast<double>(methods) * o.repeats;
    char planned_text[64];
    if (planned < 3600.0) {
        std::snprintf(planned_text, sizeof planned_text, "%.1f s", planned);
    } else {
        std::snprintf(planned_text, sizeof planned_text, "%.0f s (%.1f h)", planned, planned / 3600.0);
    }
    log_info(std::to_string(runs) + " renders, about " + planned_text + " in all");
}

// What every render of a run is measured against and where it goes.
struct ConvergeRun {
    const ConvergeOptions& o;
    const Scene& scene;
    const LayeredImage& ref;
    const Domains& domains;
    const std::optional<ReferenceNoise>& noise;
    double load_seconds = 0.0;  // the scene's
    std::string csv;
    size_t runs = 0;
    std::vector<Row> rows;
    size_t done = 0;  // renders measured (rows holds their rounds too)
};

// The film measured against the run's reference, whole and caustic.
void measure_into(const ConvergeRun& run, const ImageLayer& combined, Row& row) {
    row.whole = compare_layers(combined, *run.ref.find(""), run.domains.whole);
    if (run.domains.caustic) row.caustic = compare_layers(combined, *run.ref.find(""), *run.domains.caustic);
}

// With --rounds: each balanced round of a render, measured when it ends,
// as a row of method "METHOD/rounds" at the round's time.
std::function<void(const RoundRecord&, const Film&)> round_rows(const ConvergeRun& run,
                                                                const Method& method, uint64_t seed,
                                                                int rep, std::vector<Row>& rows) {
    return [&run, &rows, name = method.name + "/rounds", seed, rep](const RoundRecord& rec, const Film& film) {
        Row row;
        row.method = name;
        row.requested = std::round(rec.seconds * 1000.0) / 1000.0;
        row.seconds = rec.seconds;
        row.spp = rec.passes;
        row.iterations = rec.round;
        row.photons = rec.total_photon_paths;
        row.seed = seed;
        row.repeat = rep;
        measure_into(run, film.combined_layer(), row);
        rows.push_back(row);
    };
}

// One render of method m at t seconds with `seed`, measured (and kept with
// --keep); nullopt when an interrupt cut it short (it did not get its time).
// With --rounds, `rounds` gets a row per balanced round.
std::optional<Row> render_row(const ConvergeRun& run, const Method& method, const PassConfig& config,
                              double t, uint64_t seed, int rep, const std::atomic<bool>* interrupt,
                              std::vector<Row>& rounds) {
    RenderControl control;
    control.time_limit_seconds = t;
    control.interrupt = interrupt;
    if (run.o.rounds) control.round_done = round_rows(run, method, seed, rep, rounds);
    const auto start = std::chrono::steady_clock::now();
    const RenderResult r = render_scene(run.scene, config, seed, control);
    if (r.interrupted) return std::nullopt;
    Row row;
    row.method = method.name;
    row.requested = t;
    row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    row.spp = r.gather.passes;
    row.iterations = r.iterations;
    row.photons = r.shoot.paths_emitted;
    row.seed = seed;
    row.repeat = rep;
    const LayeredImage image = r.film.to_image();
    measure_into(run, *image.find(""), row);
    if (run.o.keep) {
        // With its statistics beside it, as a render's (`caustica view`
        // shows them and the configuration keys that differ).
        const std::string path = kept_path(run.o.out_dir, row);
        const int threads = static_cast<int>(
            tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
        nlohmann::json stats =
            render_stats({run.o.config.scene, seed, t, run.load_seconds, threads}, run.scene, r.config, r, {});
        stats["total_seconds"] = row.seconds;
        write_exr(path, image, {{"caustica:config", r.config.to_toml()}, {"caustica:seeds", std::to_string(seed)}});
        write_text_file_atomic(kept_stats_path(path), stats.dump(2) + "\n");
    }
    return row;
}

// Adds a measured render to the CSV (rewritten after each, so that an
// interrupted run keeps what it measured) and says so.
void add_row(ConvergeRun& run, const Row& row) {
    run.rows.push_back(row);
    write_text_file_atomic(run.csv, csv_text(run.rows, run.noise));
    std::fprintf(stderr, "caustica: [%zu/%zu] %s, %g s (took %.1f s, %d spp): relMSE %.5f%s\n",
                 ++run.done, run.runs, row.method.c_str(), row.requested, row.seconds, row.spp,
                 row.whole.relmse,
                 row.caustic ? (", caustic " + std::to_string(row.caustic->relmse)).c_str() : "");
}

// Every method at every time, `repeats` times each, until an interrupt.
void render_all(ConvergeRun& run, const std::vector<Method>& methods,
                const std::vector<PassConfig>& configs, uint64_t seed0,
                const std::atomic<bool>* interrupt) {
    for (size_t m = 0; m < methods.size() && !interrupt->load(); ++m) {
        for (const double t : run.o.times) {
            for (int rep = 0; rep < run.o.repeats && !interrupt->load(); ++rep) {
                const uint64_t seed = seed0 + static_cast<uint64_t>(rep);
                std::vector<Row> rounds;
                const std::optional<Row> row =
                    render_row(run, methods[m], configs[m], t, seed, rep, interrupt, rounds);
                if (!row) break;
                run.rows.insert(run.rows.end(), rounds.begin(), rounds.end());
                add_row(run, *row);
            }
        }
    }
}

// Renders and measures every method at every time and draws the charts.
// SIGINT or SIGTERM ends the run after the renders done (a second one at
// once); the one cut short is left out of the CSV.
void render_and_measure(ConvergeRun& run, const std::vector<Method>& methods,
                        const std::vector<PassConfig>& configs) {
    const ConvergeOptions& o = run.o;
    const uint64_t seed0 = first_seed(o);
    std::filesystem::create_directories(o.out_dir);
    std::optional<tbb::global_control> threads;
    if (o.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
    run.runs = methods.size() * o.times.size() * static_cast<size_t>(o.repeats);
    log_plan(o, methods.size(), run.runs);
    run.csv = (std::filesystem::path(o.out_dir) / "convergence.csv").string();
    std::optional<InterruptSignals> signals(std::in_place);
    const LogLevel level = log_level();
    set_log_level(LogLevel::Warning);  // one line per render instead of each pass's
    render_all(run, methods, configs, seed0, signals->flag());
    const bool interrupted = signals->interrupted();
    set_log_level(level);
    if (!run.rows.empty()) log_info("wrote " + run.csv);
    if (interrupted) {
        log_warning("interrupted: the CSV holds the " + std::to_string(run.rows.size()) +
                    " renders done" + (run.rows.empty() ? " (none: nothing written)" : ""));
    }
    if (!o.no_chart && !run.rows.empty()) draw_charts(o, run.csv, run.scene.name);
    if (interrupted) throw ExitStatus{InterruptSignals::kExitStatus};
}

void run_converge(ConvergeOptions& o) {
    check_options(o);
    if (!o.baseline.empty()) check_baseline(o.baseline);
    std::vector<Method> methods;
    for (const std::string& m : o.methods) {
        methods.push_back(resolve_method(m));
        // Two files of one stem (a/fast.toml, b/fast.toml; default.toml and
        // "default") would share their rows, chart line and kept renders.
        for (size_t i = 0; i + 1 < methods.size(); ++i) {
            if (methods[i].name == methods.back().name) {
                throw InputError(kCommandLine, 0, "--methods",
                                 cli::quote_text(o.methods[i]) + " and " + cli::quote_text(m) +
                                     " are both called " + cli::quote_text(methods.back().name) +
                                     " in the results: rename one");
            }
        }
    }
    const std::vector<PassConfig> configs = method_configs(o, methods);
    if (!o.from.empty() && std::filesystem::absolute(o.from) == std::filesystem::absolute(o.out_dir)) {
        throw InputError(kCommandLine, 0, "--out", "must differ from --from (its CSV is read)");
    }
    const LayeredImage ref = read_reference(o);
    const auto load_start = std::chrono::steady_clock::now();
    const Scene scene = load_scene(o.config.scene);
    const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count();
    check_reference_size(o, ref, scene);
    const Domains domains = make_domains(o, ref);
    const std::optional<ReferenceNoise> noise = reference_noise(ref, domains);
    log_reference_noise(noise);
    if (!o.from.empty()) return measure_kept(o, ref, domains, noise, scene.name);
    ConvergeRun run{o, scene, ref, domains, noise, load_seconds, {}, 0, {}, 0};
    render_and_measure(run, methods, configs);
}

}  // namespace

void add_converge_command(CLI::App& app) {
    auto o = std::make_shared<ConvergeOptions>();
    CLI::App* cmd = app.add_subcommand(
        "converge",
        "Render SCENE with each method at each wall-time budget (--time-limit), measure every\n"
        "result against REF.exr, write OUT/convergence.csv and the log-log charts\n"
        "OUT/convergence.png (whole image) and OUT/convergence_caustic.png (--region or\n"
        "--caustic-layer) of relative MSE against time, one curve per method, error bars over\n"
        "--repeats. Methods: default (the scene's passes.toml), " + builtin_preset_names() +
            ", or a TOML file laid over passes.toml like a preset.");
    cmd->add_option("scene", o->config.scene, "scene file (scene.toml, .pbrt, .gltf or .glb)")
        ->required()
        ->check(cli::regular_file("scene file"));
    cmd->add_option("--reference", o->reference,
                    "reference image (EXR) of the same size; its \"noise\" layer (renders with\n"
                    "output.noise_estimate, e.g. --preset reference) gives its own noise")
        ->required();
    cmd->add_option("--methods", o->method_args,
                    "comma-separated methods, none empty or repeated (required unless --from)");
    cmd->add_option("--times", o->time_args,
                    "comma-separated wall-time budgets in seconds, each in (0, 1e6], none empty or\n"
                    "repeated (required unless --from)");
    cmd->add_option("--repeats", o->repeats,
                    "renders per method and time, seeds SEED, SEED+1, ...; 1 to 1000")
        ->transform(cli::integer_in(1, 1000))
        ->capture_default_str();
    cmd->add_option("--region", o->region, "the caustic's rectangle x0,y0,x1,y1 (rows from the top)");
    cmd->add_option("--caustic-layer", o->caustic_layer,
                    "the caustic: pixels where this reference layer is above 5 % of its 99th "
                    "percentile");
    cmd->add_option("--mask-emitters", o->mask_emitters,
                    "leave out pixels whose reference luminance is above T (a finite T >= 0), "
                    "grown by " + std::to_string(kEmitterMaskGrow) + " pixels")
        ->check(cli::number_in(0.0, std::numeric_limits<double>::max()))
        ->type_name("T");
    cmd->add_option("--passes", o->config.passes, "pass configuration (default: passes.toml beside the scene)")
        ->check(cli::regular_file("pass configuration file"));
    cmd->add_option("--set", o->config.overrides, "override a pass configuration key for every method")
        ->type_name("SECTION.KEY=VALUE")
        ->check(cli::config_override());
    cmd->add_option("--out", o->out_dir, "output folder")->capture_default_str();
    cmd->add_option("--baseline", o->baseline,
                    "CSV of other renderers' points drawn on the charts: the header\n"
                    "method,seconds,relmse,caustic_relmse, then one point per line")
        ->check(cli::regular_file("baseline CSV"));
    cmd->add_option("--threads", o->threads, cli::kThreadsHelp)->transform(cli::thread_count());
    CLI::Option* seed = cmd->add_option(
        "--seed", o->seed,
        "seed of the first repeat, 0 to 2^63-1 (default: 1, or above the reference's own\n"
        "seeds, which renders must not share)")
        ->transform(cli::seed_value());
    cmd->add_flag("--keep", o->keep, "also write every render as OUT/METHOD-Ts-REPEAT.exr, its statistics as\n"
                                  "OUT/METHOD-Ts-REPEAT.stats.json");
    cmd->add_flag("--no-chart", o->no_chart, "write the CSV only");
    cmd->add_flag("--rounds", o->rounds,
                  "also measure every balanced round of each render (shoot.photons = \"auto\",\n"
                  "docs/planner.md) when it ends: one render draws a whole curve, method\n"
                  "METHOD/rounds in the CSV and the charts");
    cmd->add_option("--from", o->from,
                    "render nothing: measure the renders a --keep run left in this folder against\n"
                    "--reference (e.g. a better reference) and write OUT's CSV and charts")
        ->check(CLI::ExistingDirectory);
    cmd->callback([o, seed] {
        o->seed_given = seed->count() > 0;
        run_converge(*o);
    });
}

}  // namespace caustica
