#include "passes/pass_config.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

namespace caustica {

namespace {

CausticEstimator parse_estimator(const TomlTable& t, std::string_view key, const std::string& v) {
    std::string expected;
    for (const CausticEstimator e : kCausticEstimators) {
        if (v == estimator_name(e)) return e;
        expected += (expected.empty() ? "\"" : ", \"") + std::string(estimator_name(e)) + "\"";
    }
    t.fail(key, "unknown value \"" + v + "\"; expected one of " + expected);
}

}  // namespace

void CausticConfig::parse(const TomlTable& t) {
    if (const auto e = t.string("estimator")) estimator = parse_estimator(t, "estimator", *e);
    if (const auto list = t.string_list("compare")) {
        compare.clear();
        for (const std::string& name : *list) {
            const CausticEstimator e = parse_estimator(t, "compare", name);
            if (std::find(compare.begin(), compare.end(), e) != compare.end()) {
                t.fail("compare", "\"" + name + "\" is listed twice");
            }
            compare.push_back(e);
        }
    }
    lookup_all = t.choice("lookup_depth", lookup_all ? "all" : "first", {"first", "all"}) == "all";
    const std::string budget = path_depth_budget ? "path" : "photon";
    path_depth_budget = t.choice("depth_budget", budget, {"photon", "path"}) == "path";
    progressive = t.boolean("progressive", progressive);
    alpha = t.number_in("alpha", alpha, 0.0, 1.0, TomlTable::Bound::Open);
    if (alpha >= 1.0) t.fail("alpha", "must be in (0, 1): at 1 the radius would not shrink");
    iterations = static_cast<int>(t.integer_in("iterations", iterations, 1, 1 << 24));
    iteration_spp = static_cast<int>(t.integer_in("iteration_spp", iteration_spp, 1, 1 << 16));
    initial_radius =
        static_cast<float>(t.number_in("initial_radius", initial_radius, 0.0, 1e30));
    t.finish();
    if (progressive && estimator == CausticEstimator::PathTraced && !needs_photons()) {
        t.fail("progressive", "needs a map estimator (photonmap or illummap), not pathtraced");
    }
}

std::string CausticConfig::to_toml() const {
    std::string list;
    for (const CausticEstimator e : compare) {
        list += (list.empty() ? "\"" : ", \"") + std::string(estimator_name(e)) + "\"";
    }
    std::ostringstream out;
    out << "[caustic]\n"
        << "estimator = \"" << estimator_name(estimator) << "\"\n"
        << "compare = [" << list << "]\n"
        << "lookup_depth = \"" << (lookup_all ? "all" : "first") << "\"\n"
        << "depth_budget = \"" << (path_depth_budget ? "path" : "photon") << "\"\n"
        << "progressive = " << (progressive ? "true" : "false") << "\n"
        << "alpha = " << toml_double(alpha) << "\n"
        << "iterations = " << iterations << "\n"
        << "iteration_spp = " << iteration_spp << "\n"
        << "initial_radius = " << toml_float(initial_radius) << "\n";
    return out.str();
}

void OutputConfig::parse(const TomlTable& t) {
    if (const auto list = t.string_list("layers")) {
        layers = {};
        for (const std::string& name : *list) {
            bool known = false;
            std::string expected;
            for (const Diagnostic d : kDiagnostics) {
                known = known || name == diagnostic_name(d);
                if (name == diagnostic_name(d)) layers.add(d);
                expected += (expected.empty() ? "\"" : ", \"") + std::string(diagnostic_name(d)) + "\"";
            }
            if (!known) {
                t.fail("layers", "unknown layer \"" + name + "\"; expected some of " + expected);
            }
        }
    }
    png = t.boolean("png", png);
    exposure = static_cast<float>(t.number_in("exposure", exposure, -20.0, 20.0));
    noise_estimate = t.boolean("noise_estimate", noise_estimate);
    t.finish();
}

std::string OutputConfig::to_toml() const {
    std::string list;
    for (const Diagnostic d : kDiagnostics) {
        if (layers.has(d)) list += (list.empty() ? "\"" : ", \"") + std::string(diagnostic_name(d)) + "\"";
    }
    std::ostringstream out;
    out << "[output]\n"
        << "layers = [" << list << "]\n"
        << "png = " << (png ? "true" : "false") << "\n"
        << "exposure = " << toml_float(exposure) << "\n"
        << "noise_estimate = " << (noise_estimate ? "true" : "false") << "\n";
    return out.str();
}

bool CausticConfig::compares(CausticEstimator e) const {
    return std::find(compare.begin(), compare.end(), e) != compare.end();
}

bool CausticConfig::needs(CausticCache c) const {
    if (estimator_info(estimator).cache == c) return true;
    for (const CausticEstimator e : compare) {
        if (estimator_info(e).cache == c) return true;
    }
    return false;
}

namespace {

bool is_bare_word(const std::string& s) {
    if (s.empty()) return false;
    for (char c : s) {
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) {
            return false;
        }
    }
    return !(std::isdigit(static_cast<unsigned char>(s[0])) || s[0] == '-' || s[0] == '.');
}

std::string trim(const std::string& s) {
    const size_t a = s.find_first_not_of(" \t");
    const size_t b = s.find_last_not_of(" \t");
    return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// Quotes bare words so that `photonmap` and `[photonmap, pathtraced]` are
// accepted as strings.
std::string normalise_value(const std::string& value) {
    const std::string v = trim(value);
    if (v == "true" || v == "false" || v == "inf" || v == "nan") return v;
    if (is_bare_word(v)) return "\"" + v + "\"";
    if (v.size() >= 2 && v.front() == '[' && v.back() == ']') {
        std::string out = "[";
        std::stringstream items(v.substr(1, v.size() - 2));
        std::string item;
        bool first = true;
        while (std::getline(items, item, ',')) {
            const std::string t = trim(item);
            if (t.empty()) continue;
            out += (first ? "" : ", ") + (is_bare_word(t) ? "\"" + t + "\"" : t);
            first = false;
        }
        return out + "]";
    }
    return v;
}

}  // namespace

void apply_override(toml::table& root, const std::string& assignment) {
    const std::string source = "--set " + assignment;
    const size_t eq = assignment.find('=');
    if (eq == std::string::npos) {
        throw InputError("--set", 0, assignment, "expected section.key=value");
    }
    const std::string key = trim(assignment.substr(0, eq));
    const size_t dot = key.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == key.size()) {
        throw InputError("--set", 0, key, "expected section.key=value (e.g. gather.spp=16)");
    }
    const std::string section = key.substr(0, dot), name = key.substr(dot + 1);
    toml::table doc =
        parse_toml_string("value = " + normalise_value(assignment.substr(eq + 1)), source);
    if (!root.contains(section)) root.insert(section, toml::table{});
    toml::table* t = root[section].as_table();
    if (!t) throw InputError("--set", 0, section, "is not a section");
    // Moved, not copied: toml++ keeps a node's source (here the --set text,
    // for error messages) only when it is moved.
    t->insert_or_assign(name, std::move(*doc.get("value")));
}

namespace {

// Moves every key of `layer`'s sections into `root`, replacing keys of the
// same name (toml++ keeps each node's source, so errors still name the
// layer's file and line).
void merge_layer(toml::table& root, toml::table&& layer, const std::string& source) {
    for (auto&& [key, node] : layer) {
        toml::table* section = node.as_table();
        if (!section) {
            throw InputError(source, node.source().begin.line, std::string(key.str()),
                             "expected a section such as [gather]");
        }
        if (!root.contains(key.str())) root.insert(key.str(), toml::table{});
        toml::table* into = root[key.str()].as_table();
        if (!into) throw InputError(source, 0, std::string(key.str()), "is not a section");
        for (auto&& [name, value] : *section) into->insert_or_assign(name.str(), std::move(value));
    }
}

}  // namespace

PassConfig PassConfig::load(const std::optional<std::string>& file,
                            const std::vector<std::string>& overrides) {
    return load(file, {}, overrides);
}

PassConfig PassConfig::load(const std::optional<std::string>& file,
                            const std::vector<ConfigLayer>& presets,
                            const std::vector<std::string>& overrides) {
    PassConfig config;
    toml::table root;
    if (file) {
        if (!std::filesystem::exists(*file)) throw InputError(*file, 0, "", "passes file not found");
        root = parse_toml_file(*file, "pass configuration file");
        config.source = *file;
    } else {
        config.source = "(defaults)";
    }
    for (const ConfigLayer& preset : presets) {
        merge_layer(root, parse_toml_string(preset.text, preset.source), preset.source);
        config.source += " + " + preset.source;
    }
    if (!overrides.empty()) config.source += " + --set";
    for (const std::string& o : overrides) apply_override(root, o);
    const TomlTable t(root, "", config.source);
    if (const auto s = t.table("shoot")) config.shoot.parse(*s);
    if (const auto g = t.table("gather")) config.gather.parse(*g);
    if (const auto c = t.table("caustic")) config.caustic.parse(*c);
    if (const auto p = t.table("photonmap")) config.photonmap.parse(*p);
    if (const auto i = t.table("illummap")) config.illummap.parse(*i);
    if (const auto u = t.table("output")) config.output.parse(*u);
    t.finish();
    if (config.caustic.path_depth_budget) {
        // Only from a [caustic] table that says depth_budget = "path".
        const TomlTable c = *t.table("caustic");
        if (config.caustic.estimator == CausticEstimator::IllumMap) {
            c.fail("depth_budget",
                   "\"path\" needs estimator = \"photonmap\": the illumination maps sum "
                   "photons of every depth in their texels");
        }
        if (config.shoot.max_depth < config.gather.max_depth - 1) {
            c.fail("depth_budget", "\"path\" needs shoot.max_depth >= gather.max_depth - 1 = " +
                                       std::to_string(config.gather.max_depth - 1) +
                                       " (photon paths stop at shoot.max_depth bounces)");
        }
    }
    return config;
}

std::string PassConfig::to_toml() const {
    return shoot.to_toml() + "\n" + gather.to_toml() + "\n" +
           caustic.to_toml() + "\n" + photonmap.to_toml() + "\n" + illummap.to_toml() + "\n" +
           output.to_toml();
}

}  // namespace caustica
