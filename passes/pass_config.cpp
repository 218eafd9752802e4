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
    t.finish();
}

std::string CausticConfig::to_toml() const {
    std::string list;
    for (const CausticEstimator e : compare) {
        list += (list.empty() ? "\"" : ", \"") + std::string(estimator_name(e)) + "\"";
    }
    return "[caustic]\nestimator = \"" + std::string(estimator_name(estimator)) +
           "\"\ncompare = [" + list + "]\nlookup_depth = \"" + (lookup_all ? "all" : "first") +
           "\"\ndepth_budget = \"" + (path_depth_budget ? "path" : "photon") + "\"\n";
}

bool CausticConfig::compares(CausticEstimator e) const {
    return std::find(compare.begin(), compare.end(), e) != compare.end();
}

bool CausticConfig::needs_illum_maps() const {
    return estimator == CausticEstimator::IllumMap || compares(CausticEstimator::IllumMap);
}

bool CausticConfig::needs_photon_map() const {
    return estimator == CausticEstimator::PhotonMap || compares(CausticEstimator::PhotonMap);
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

PassConfig PassConfig::load(const std::optional<std::string>& file,
                            const std::vector<std::string>& overrides) {
    PassConfig config;
    toml::table root;
    if (file) {
        if (!std::filesystem::exists(*file)) throw InputError(*file, 0, "", "passes file not found");
        root = parse_toml_file(*file);
        config.source = *file;
    } else {
        config.source = "(defaults)";
    }
    for (const std::string& o : overrides) apply_override(root, o);
    const TomlTable t(root, "", config.source);
    if (const auto s = t.table("shoot")) config.shoot.parse(*s);
    if (const auto g = t.table("gather")) config.gather.parse(*g);
    if (const auto c = t.table("caustic")) config.caustic.parse(*c);
    if (const auto p = t.table("photonmap")) config.photonmap.parse(*p);
    if (const auto i = t.table("illummap")) config.illummap.parse(*i);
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
    return "# resolved from " + source + "\n" + shoot.to_toml() + "\n" + gather.to_toml() + "\n" +
           caustic.to_toml() + "\n" + photonmap.to_toml() + "\n" + illummap.to_toml();
}

}  // namespace caustica
