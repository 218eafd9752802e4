#include "passes/pass_config.h"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string_view>
#include <variant>

#include "core/io/file_read.h"
#include "core/io/number_text.h"
#include "core/io/toml_reader.h"
#include "passes/light_groups.h"

namespace caustica {

// ------------------------------------------------------------ field tables
//
// Each section of passes.toml is one table of fields, in the order
// `caustica config` prints them. A field reads its key (a wrong type or an
// unknown name fails at once), checks the range of the value as read, before
// it is narrowed to the member's type (so that no value wraps into range),
// stores it and prints it back. The same tables list the keys
// (pass_config_sections) for the check that scenes/README.md documents them.

namespace {

// A key's value as read, before narrowing.
using Value = std::variant<int64_t, double, bool, std::string, std::vector<std::string>,
                           std::vector<IllumMapConfig::Receiver>, std::vector<CausticConfig::Receiver>,
                           LightGroupConfig>;

// What is wrong with a value ("must be in [1, 1024]"), empty when nothing is.
template <typename T>
using Check = std::function<std::string(T)>;

template <typename C>
struct Field {
    std::string key;
    // The key's value, or the member's when the key is absent.
    std::function<Value(const TomlTable&, const C&)> read;
    Check<const Value&> check;
    std::function<void(const Value&, C&)> store;
    std::function<std::string(const C&)> print;
};

// When a section's ranges are checked: as each key is read (a bad value is
// reported before an unknown key after it), or once the unknown keys have
// been (the sections read by their passes' own code before: shoot and the
// maps).
enum class Ranges { AsRead, AfterUnknownKeys };

template <typename C>
struct Section {
    std::string name;
    Ranges ranges;
    std::vector<Field<C>> fields;
    // Checks between keys of the section, on the stored values.
    std::function<void(const TomlTable&, const C&)> check = nullptr;
};

// The ranges of the tables: [lo, hi] (or (lo, hi] for open_lo), stated as
// "must be in [lo, hi]" unless `says` states it otherwise.
struct IntRange {
    int64_t lo, hi;
    std::string says = "";
    std::string operator()(int64_t v) const {
        if (v >= lo && v <= hi) return "";
        return !says.empty() ? says
                             : "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    }
};

struct Range {
    double lo, hi;
    bool open_lo = false;
    std::string says = "";
    std::string operator()(double v) const {
        if ((open_lo ? v > lo : v >= lo) && v <= hi) return "";
        if (!says.empty()) return says;
        std::ostringstream range;
        range << "must be in " << (open_lo ? "(" : "[") << lo << ", " << hi << "]";
        return range.str();
    }
};

std::string quoted_list(const std::vector<std::string>& names) {
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "\"" : ", \"") + n + "\"";
    return list;
}

std::string print_number(float v) { return toml_float(v); }
std::string print_number(double v) { return toml_double(v); }

template <typename C, typename M>
Field<C> integer_field(std::string key, M C::*member, Check<int64_t> check) {
    return {key,
            [key, member](const TomlTable& t, const C& c) -> Value {
                return t.integer(key, static_cast<int64_t>(c.*member));
            },
            [check](const Value& v) { return check(std::get<int64_t>(v)); },
            [member](const Value& v, C& c) { c.*member = static_cast<M>(std::get<int64_t>(v)); },
            [member](const C& c) { return std::to_string(c.*member); }};
}

template <typename C, typename M>
Field<C> number_field(std::string key, M C::*member, Check<double> check) {
    return {key,
            [key, member](const TomlTable& t, const C& c) -> Value {
                return t.number(key, static_cast<double>(c.*member));
            },
            [check](const Value& v) { return check(std::get<double>(v)); },
            [member](const Value& v, C& c) { c.*member = static_cast<M>(std::get<double>(v)); },
            [member](const C& c) { return print_number(c.*member); }};
}

template <typename C>
Field<C> boolean_field(std::string key, bool C::*member) {
    return {key,
            [key, member](const TomlTable& t, const C& c) -> Value {
                return t.boolean(key, c.*member);
            },
            [](const Value&) { return std::string(); },
            [member](const Value& v, C& c) { c.*member = std::get<bool>(v); },
            [member](const C& c) { return std::string(c.*member ? "true" : "false"); }};
}

// A value named by one of `names`, in the order the error message lists them.
template <typename C, typename M>
Field<C> choice_field(std::string key, M C::*member, std::vector<std::pair<std::string, M>> names) {
    const auto name_of = [names](M m) {
        for (const auto& [n, v] : names) {
            if (v == m) return n;
        }
        return std::string("?");
    };
    std::vector<std::string> choices;
    for (const auto& n : names) choices.push_back(n.first);
    return {key,
            [key, member, name_of, choices](const TomlTable& t, const C& c) -> Value {
                return t.choice(key, name_of(c.*member), choices);
            },
            [](const Value&) { return std::string(); },
            [member, names](const Value& v, C& c) {
                for (const auto& [n, m] : names) {
                    if (n == std::get<std::string>(v)) c.*member = m;
                }
            },
            [member, name_of](const C& c) { return "\"" + name_of(c.*member) + "\""; }};
}

// A list of names, each one of `names` (else the error says `unknown` "x";
// `expected` and the names); a name listed twice fails when `distinct`, else
// counts once. The member holds them in any form: `get` and `set` convert.
template <typename C>
Field<C> name_list_field(std::string key, std::vector<std::string> names, const char* unknown,
                         const char* expected, bool distinct,
                         std::function<std::vector<std::string>(const C&)> get,
                         std::function<void(const std::vector<std::string>&, C&)> set) {
    return {key,
            [=](const TomlTable& t, const C& c) -> Value {
                const auto list = t.string_list(key);
                if (!list) return get(c);
                std::vector<std::string> seen;
                for (const std::string& name : *list) {
                    if (std::find(names.begin(), names.end(), name) == names.end()) {
                        t.fail(key, std::string(unknown) + " \"" + name + "\"; " + expected + " " +
                                        quoted_list(names));
                    }
                    if (distinct && std::find(seen.begin(), seen.end(), name) != seen.end()) {
                        t.fail(key, "\"" + name + "\" is listed twice");
                    }
                    seen.push_back(name);
                }
                return seen;
            },
            [](const Value&) { return std::string(); },
            [set](const Value& v, C& c) { set(std::get<std::vector<std::string>>(v), c); },
            [get](const C& c) { return "[" + quoted_list(get(c)) + "]"; }};
}

// `inner`, or the string "auto": the planner decides the value
// (passes/render_plan.h); `planned` is set while it does. `what` names the
// inner value for the error about another string.
template <typename C>
Field<C> auto_field(Field<C> inner, bool C::*planned, const char* what = nullptr) {
    const std::string key = inner.key;
    const auto is_auto = [](const Value& v) {
        const auto* s = std::get_if<std::string>(&v);
        return s && *s == "auto";
    };
    return {key,
            [key, inner, planned, what](const TomlTable& t, const C& c) -> Value {
                if (t.holds_word(key, "auto")) return std::string("auto");
                if (!t.has(key) && c.*planned) return std::string("auto");
                if (what && t.holds_string(key)) {
                    t.fail(key, std::string("expected \"auto\" or ") + what + ", found \"" +
                                    t.string(key, "") + "\"");
                }
                return inner.read(t, c);
            },
            [inner, is_auto](const Value& v) { return is_auto(v) ? std::string() : inner.check(v); },
            [inner, planned, is_auto](const Value& v, C& c) {
                c.*planned = is_auto(v);
                if (!(c.*planned)) inner.store(v, c);
            },
            [inner, planned](const C& c) { return c.*planned ? std::string("\"auto\"") : inner.print(c); }};
}

template <typename C>
void parse_section(const Section<C>& s, const TomlTable& t, C& c) {
    std::vector<Value> values;
    const auto check = [&](size_t i) {
        const std::string wrong = s.fields[i].check(values[i]);
        if (!wrong.empty()) t.fail(s.fields[i].key, wrong);
    };
    for (const Field<C>& f : s.fields) {
        values.push_back(f.read(t, c));
        if (s.ranges == Ranges::AsRead) check(values.size() - 1);
    }
    t.finish();
    if (s.ranges == Ranges::AfterUnknownKeys) {
        for (size_t i = 0; i < values.size(); ++i) check(i);
    }
    for (size_t i = 0; i < values.size(); ++i) s.fields[i].store(values[i], c);
    if (s.check) s.check(t, c);
}

template <typename C>
std::string print_section(const Section<C>& s, const C& c) {
    std::string out = "[" + s.name + "]\n";
    for (const Field<C>& f : s.fields) out += f.key + " = " + f.print(c) + "\n";
    return out;
}

// ------------------------------------------------------------------ sections

std::vector<std::pair<std::string, KernelType>> kernel_choices() {
    std::vector<std::pair<std::string, KernelType>> out;
    for (const std::string& name : kernel_names()) {
        KernelType k{};
        parse_kernel(name, &k);
        out.emplace_back(name, k);
    }
    return out;
}

std::vector<std::string> estimator_names() {
    std::vector<std::string> out;
    for (const CausticEstimator e : kCausticEstimators) out.emplace_back(estimator_name(e));
    return out;
}

CausticEstimator estimator_named(const std::string& name) {
    for (const CausticEstimator e : kCausticEstimators) {
        if (name == estimator_name(e)) return e;
    }
    return CausticEstimator::PhotonMap;  // never: the names were checked on reading
}

// The shooting pass's photons: the message says what the count would store.
std::string photons_range(int64_t n) {
    constexpr uint64_t kMax = ShootingConfig::kMaxPhotons;
    if (n >= 1 && static_cast<uint64_t>(n) <= kMax) return "";
    std::ostringstream msg;
    msg << "must be in [1, " << kMax << "]";
    if (n > 0) {
        msg << ": " << n << " photon paths may store up to "
            << static_cast<double>(n) * sizeof(PhotonRecord) / double(uint64_t{1} << 30)
            << " GiB of photons, above the cap of " << (ShootingConfig::kMaxPhotonBytes >> 30)
            << " GiB";
    }
    return msg.str();
}

const Section<ShootingConfig>& shoot_section() {
    using C = ShootingConfig;
    static const Section<C> s{"shoot", Ranges::AfterUnknownKeys,
                              {auto_field(integer_field("photons", &C::photons, photons_range), &C::photons_auto,
                                          "a number of photon paths"),
                               boolean_field("target_specular", &C::target_specular),
                               integer_field("max_depth", &C::max_depth, IntRange{1, 1024}),
                               integer_field("rr_depth", &C::rr_depth, IntRange{1, 1024}),
                               integer_field("time_slices", &C::time_slices,
                                             IntRange{1, ShootingConfig::kMaxTimeSlices})}};
    return s;
}

const Section<GatherConfig>& gather_section() {
    using C = GatherConfig;
    static const Section<C> s{"gather", Ranges::AsRead,
                              {integer_field("spp", &C::spp, IntRange{1, 1 << 24}),
                               integer_field("max_depth", &C::max_depth, IntRange{1, 1024}),
                               integer_field("rr_depth", &C::rr_depth, IntRange{1, 1 << 20}),
                               integer_field("tile_size", &C::tile_size, IntRange{4, 256})}};
    return s;
}

// alpha = 1 is inside the range as first stated, and then refused with why.
std::string alpha_range(double alpha) {
    const std::string wrong = Range{0.0, 1.0, true}(alpha);
    if (!wrong.empty()) return wrong;
    return alpha >= 1.0 ? "must be in (0, 1): at 1 the radius would not shrink" : "";
}

// A receivers table ([caustic] and [illummap] receivers): shape names,
// each with a value that `parse` reads from the table (naming the key on
// failure); the member's entries when the key is absent. In key order.
template <typename R, typename Parse>
std::vector<R> read_receivers(const TomlTable& t, const std::string& key, const std::vector<R>& current,
                              Parse parse) {
    const auto table = t.table(key);
    if (!table) return current;
    std::vector<R> out;
    for (const std::string& name : table->keys()) {
        if (name.empty()) t.fail(key, "a receiver needs the name of a shape, not \"\"");
        out.push_back({name, parse(*table, name), table->file_of(name), table->line_of(name)});
    }
    return out;
}

// A receivers table as printed: one entry per name, the last (which
// holds), in key order, each "NAME = VALUE" with NAME quoted (in double
// quotes) where TOML needs it and VALUE the text given.
std::string print_receivers(const std::map<std::string, std::string>& last) {
    std::string out;
    for (const auto& [name, value] : last) {
        toml::table entry;
        entry.insert(name, 0);
        std::ostringstream k;
        k << toml::toml_formatter{entry, toml::toml_formatter::default_flags &
                                             ~toml::format_flags::allow_literal_strings};
        const std::string text = k.str();
        out += (out.empty() ? "{ " : ", ") + text.substr(0, text.rfind(" = ")) + " = " + value;
    }
    return out.empty() ? std::string("{}") : out + " }";
}

// [caustic] receivers: a table of shape names, each with its estimator.
// The names are matched against the scene where it is known
// (estimators_by_shape).
Field<CausticConfig> caustic_receivers_field() {
    using C = CausticConfig;
    const std::string key = "receivers";
    return {key,
            [key](const TomlTable& t, const C& c) -> Value {
                return read_receivers(t, key, c.receivers, [](const TomlTable& table, const std::string& name) {
                    return estimator_named(table.choice(name, "", estimator_names()));
                });
            },
            [](const Value&) { return std::string(); },
            [](const Value& v, C& c) { c.receivers = std::get<std::vector<C::Receiver>>(v); },
            [](const C& c) {
                std::map<std::string, std::string> last;
                for (const C::Receiver& r : c.receivers) {
                    std::string& value = last[r.name];
                    value.assign(1, '"').append(estimator_name(r.estimator)).push_back('"');
                }
                return print_receivers(last);
            }};
}

void check_caustic(const TomlTable& t, const CausticConfig& c) {
    if (c.progressive && c.estimator == CausticEstimator::PathTraced && !c.needs_photons()) {
        t.fail("progressive", "needs a map estimator (photonmap or illummap), not pathtraced");
    }
}

const Section<CausticConfig>& caustic_section() {
    using C = CausticConfig;
    std::vector<std::pair<std::string, CausticEstimator>> estimators;
    for (const CausticEstimator e : kCausticEstimators) estimators.emplace_back(estimator_name(e), e);
    const auto compared = [](const C& c) {
        std::vector<std::string> names;
        for (const CausticEstimator e : c.compare) names.emplace_back(estimator_name(e));
        return names;
    };
    const auto set_compared = [](const std::vector<std::string>& names, C& c) {
        c.compare.clear();
        for (const std::string& n : names) c.compare.push_back(estimator_named(n));
    };
    static const Section<C> s{
        "caustic",
        Ranges::AsRead,
        {auto_field(choice_field("estimator", &C::estimator, estimators), &C::estimator_auto),
         caustic_receivers_field(),
         name_list_field<C>("compare", estimator_names(), "unknown value", "expected one of",
                            true, compared, set_compared),
         choice_field<C, bool>("lookup_depth", &C::lookup_all, {{"first", false}, {"all", true}}),
         choice_field<C, bool>("depth_budget", &C::path_depth_budget,
                               {{"photon", false}, {"path", true}}),
         boolean_field("progressive", &C::progressive),
         number_field("alpha", &C::alpha, alpha_range),
         integer_field("iterations", &C::iterations, IntRange{1, 1 << 24}),
         integer_field("iteration_spp", &C::iteration_spp, IntRange{1, 1 << 16}),
         number_field("initial_radius", &C::initial_radius, Range{0.0, 1e30})},
        check_caustic};
    return s;
}

const Section<PhotonMapConfig>& photonmap_section() {
    using C = PhotonMapConfig;
    static const Section<C> s{
        "photonmap",
        Ranges::AfterUnknownKeys,
        {integer_field("k", &C::k, IntRange{1, C::kMaxK}),
         number_field("max_radius", &C::max_radius, Range{0.0, 1e30, true, "must be > 0"}),
         choice_field("kernel", &C::kernel, kernel_choices()),
         number_field("normal_cos", &C::normal_cos, Range{-1.0, 1.0}),
         number_field("plane_tolerance", &C::plane_tolerance,
                      Range{0.0, 1e30, false, "must be >= 0"})}};
    return s;
}

// [illummap] receivers: a table of shape names, each with its texel
// density. The names are matched against the scene where it is known
// (texels_by_shape, mapping/illumination_map.h).
Field<IllumMapConfig> receivers_field() {
    using C = IllumMapConfig;
    const std::string key = "receivers";
    return {key,
            [key](const TomlTable& t, const C& c) -> Value {
                return read_receivers(t, key, c.receivers, [](const TomlTable& table, const std::string& name) {
                    const double tpu = table.number_in(name, 0.0, 0.0, C::kMaxTexelsPerUnit,
                                                       TomlTable::Bound::Open);
                    // Checked as the float it is kept in, too (1e-50 is 0).
                    if (!(static_cast<float>(tpu) > 0.0f)) table.fail(name, "must be in (0, 1e+06]");
                    return static_cast<float>(tpu);
                });
            },
            [](const Value&) { return std::string(); },
            [](const Value& v, C& c) { c.receivers = std::get<std::vector<C::Receiver>>(v); },
            [](const C& c) {
                // Values as every number is printed.
                std::map<std::string, std::string> last;
                for (const C::Receiver& r : c.receivers) last[r.name] = print_number(r.texels_per_unit);
                return print_receivers(last);
            }};
}

const Section<IllumMapConfig>& illummap_section() {
    using C = IllumMapConfig;
    static const Section<C> s{
        "illummap",
        Ranges::AfterUnknownKeys,
        {auto_field(number_field("texels_per_unit", &C::texels_per_unit,
                                 Range{0.0, C::kMaxTexelsPerUnit, true, "must be in (0, 1000000]"}),
                    &C::texels_per_unit_auto, "a number"),
         receivers_field(),
         integer_field("max_texels", &C::max_texels, IntRange{1, C::kMaxTexels}),
         number_field("splat_radius", &C::splat_radius,
                      Range{0.0, C::kMaxSplatRadius, false, "must be >= 0 (0: adaptive) and finite"}),
         integer_field("adaptive_k", &C::adaptive_k, IntRange{1, C::kMaxAdaptiveK}),
         choice_field("kernel", &C::kernel, kernel_choices())}};
    return s;
}

// A string as TOML writes it (quoted, escaped).
std::string toml_quoted(const std::string& text) {
    std::ostringstream out;
    out << toml::toml_formatter{toml::value<std::string>(text),
                                toml::toml_formatter::default_flags & ~toml::format_flags::allow_literal_strings};
    return out.str();
}

// A light group's name becomes a layer name (group_NAME) and a file name
// (NAME.group_NAME.png): letters, digits, '_' and '-'.
bool valid_group_name(const std::string& name) {
    if (name.empty() || name.size() > 64) return false;
    return std::all_of(name.begin(), name.end(), [](char ch) {
        return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
               ch == '_' || ch == '-';
    });
}

// [output] light_groups: "each", or a table of group names, each a list of
// light names. The names are matched against the scene where it is known
// (resolve_light_groups).
Field<OutputConfig> light_groups_field() {
    using C = OutputConfig;
    const std::string key = "light_groups";
    return {key,
            [key](const TomlTable& t, const C& c) -> Value {
                if (!t.has(key)) return c.light_groups;
                LightGroupConfig out;
                out.file = t.file_of(key);
                out.line = t.line_of(key);
                if (t.holds_string(key)) {
                    if (!t.holds_word(key, "each")) {
                        t.fail(key, "must be \"each\" (one group per light) or a table of group names, "
                                    "each a list of light names");
                    }
                    out.each = true;
                    return out;
                }
                if (!t.holds_table(key)) {
                    t.fail(key, "must be \"each\" or a table of group names, each a list of light names");
                }
                const TomlTable table = *t.table(key);
                for (const std::string& name : table.keys()) {
                    if (!valid_group_name(name)) {
                        table.fail(name, "a group's name becomes a layer and file name: 1 to 64 letters, "
                                         "digits, '_' or '-'");
                    }
                    if (name == kUngroupedLights) {
                        table.fail(name, "\"" + std::string(kUngroupedLights) +
                                             "\" is the group of the lights no group lists; choose another name");
                    }
                    const auto lights = table.string_list(name);
                    if (!lights || lights->empty()) table.fail(name, "must be a list of one or more light names");
                    for (const std::string& l : *lights) {
                        if (l.empty()) table.fail(name, "a light's name must not be empty");
                    }
                    out.groups.push_back({name, *lights, table.file_of(name), table.line_of(name)});
                }
                if (out.groups.size() > kMaxLightGroups) {
                    t.fail(key, "at most " + std::to_string(kMaxLightGroups) + " groups");
                }
                return out;
            },
            [](const Value&) { return std::string(); },
            [](const Value& v, C& c) { c.light_groups = std::get<LightGroupConfig>(v); },
            [](const C& c) -> std::string {
                if (c.light_groups.each) return "\"each\"";
                std::string out;
                for (const LightGroupConfig::Group& g : c.light_groups.groups) {
                    std::string list;
                    for (const std::string& l : g.lights) list += (list.empty() ? "" : ", ") + toml_quoted(l);
                    out += (out.empty() ? "{ " : ", ") + g.name + " = [" + list + "]";
                }
                return out.empty() ? std::string("{}") : out + " }";
            }};
}

const Section<OutputConfig>& output_section() {
    using C = OutputConfig;
    std::vector<std::string> names;
    for (const Diagnostic d : kDiagnostics) names.emplace_back(diagnostic_name(d));
    const auto layers = [](const C& c) {
        std::vector<std::string> out;
        for (const Diagnostic d : kDiagnostics) {
            if (c.layers.has(d)) out.emplace_back(diagnostic_name(d));
        }
        return out;
    };
    const auto set_layers = [](const std::vector<std::string>& list, C& c) {
        c.layers = {};
        for (const Diagnostic d : kDiagnostics) {
            if (std::find(list.begin(), list.end(), diagnostic_name(d)) != list.end()) {
                c.layers.add(d);
            }
        }
    };
    static const Section<C> s{
        "output",
        Ranges::AsRead,
        {name_list_field<C>("layers", names, "unknown layer", "expected some of", false,
                            layers, set_layers),
         light_groups_field(),
         boolean_field("png", &C::png),
         number_field("exposure", &C::exposure, Range{-20.0, 20.0}),
         boolean_field("auto_exposure", &C::auto_exposure),
         boolean_field("noise_estimate", &C::noise_estimate)}};
    return s;
}

const Section<RenderConfig>& render_section() {
    using C = RenderConfig;
    static const Section<C> s{
        "render",
        Ranges::AsRead,
        {auto_field(boolean_field("spectral", &C::spectral), &C::spectral_auto, "true or false")}};
    return s;
}

// Calls f(section, member) for every section of PassConfig, in order.
template <typename F>
void for_each_section(F&& f) {
    f(shoot_section(), &PassConfig::shoot);
    f(gather_section(), &PassConfig::gather);
    f(caustic_section(), &PassConfig::caustic);
    f(photonmap_section(), &PassConfig::photonmap);
    f(illummap_section(), &PassConfig::illummap);
    f(output_section(), &PassConfig::output);
    f(render_section(), &PassConfig::render);
}

}  // namespace

std::string to_toml(const ShootingConfig& c) { return print_section(shoot_section(), c); }
std::string to_toml(const GatherConfig& c) { return print_section(gather_section(), c); }
std::string to_toml(const CausticConfig& c) { return print_section(caustic_section(), c); }
std::string to_toml(const PhotonMapConfig& c) { return print_section(photonmap_section(), c); }
std::string to_toml(const IllumMapConfig& c) { return print_section(illummap_section(), c); }
std::string to_toml(const OutputConfig& c) { return print_section(output_section(), c); }
std::string to_toml(const RenderConfig& c) { return print_section(render_section(), c); }

std::vector<PassConfigSection> pass_config_sections() {
    std::vector<PassConfigSection> out;
    for_each_section([&](const auto& section, auto) {
        PassConfigSection s{section.name, {}};
        for (const auto& f : section.fields) s.keys.push_back(f.key);
        out.push_back(s);
    });
    return out;
}

bool CausticConfig::compares(CausticEstimator e) const {
    return std::find(compare.begin(), compare.end(), e) != compare.end();
}

bool CausticConfig::selects(CausticEstimator e) const {
    if (estimator == e) return true;
    for (const Receiver& r : receivers) {
        if (r.estimator == e) return true;
    }
    return false;
}

bool CausticConfig::needs(CausticCache c) const {
    for (const CausticEstimator e : kCausticEstimators) {
        if (estimator_info(e).cache == c && (selects(e) || compares(e))) return true;
    }
    return false;
}

void check_receivers(const Scene& scene, const PassConfig& config) {
    texels_by_shape(scene, config.illummap);
    estimators_by_shape(scene, config.caustic);
    resolve_light_groups(scene, config.output.light_groups);
}

std::vector<CausticEstimator> estimators_by_shape(const Scene& scene, const CausticConfig& config) {
    if (config.receivers.empty()) return {};
    std::vector<CausticEstimator> out(scene.shapes.size(), config.estimator);
    ShapeNames(scene).each(config.receivers, "caustic.receivers",
                           [&](uint32_t shape, const CausticConfig::Receiver& r) { out[shape] = r.estimator; });
    return out;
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

// Applies one "section.key=value" override to a parsed TOML document. The
// value is TOML ("16", "0.5", "\"x\"", "[1, 2]"); a bare word is a string,
// and a bracketed list of bare words is a list of strings.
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
    // What a file leaves out the planner decides (docs/planner.md).
    config.shoot.photons_auto = true;
    config.caustic.estimator_auto = true;
    config.illummap.texels_per_unit_auto = true;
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
    // Every section of `t` parsed into `into`, and no key left unread.
    const auto parse_tables = [](const TomlTable& t, PassConfig& into) {
        for_each_section([&](const auto& section, auto member) {
            if (const auto table = t.table(section.name)) parse_section(section, *table, into.*member);
        });
        t.finish();
    };
    if (!overrides.empty()) {
        // Each value of the files is checked as written, before --set
        // replaces any: a bad value in a file is the file's mistake (named
        // by its line) even where --set overrides the key.
        PassConfig unused = config;
        parse_tables(TomlTable(root, "", config.source), unused);
        config.source += " + --set";
    }
    for (const std::string& o : overrides) apply_override(root, o);
    const TomlTable t(root, "", config.source);
    parse_tables(t, config);
    if (config.caustic.path_depth_budget) {
        // Only from a [caustic] table that says depth_budget = "path".
        const TomlTable c = *t.table("caustic");
        if (config.caustic.selects(CausticEstimator::IllumMap)) {
            c.fail("depth_budget",
                   "\"path\" needs estimator = \"photonmap\" and no receiver set to \"illummap\": "
                   "the illumination maps sum "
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

PassConfig::ConfigLayer PassConfig::ConfigLayer::from_file(const std::string& path,
                                                            const std::string& what) {
    return {path, read_input_file(path, what, kMaxTomlBytes)};
}

std::string PassConfig::to_toml() const {
    std::string out;
    for_each_section([&](const auto& section, auto member) {
        out += (out.empty() ? "" : "\n") + print_section(section, this->*member);
    });
    return out;
}

std::string config_toml_to_json(const std::string& config_toml) {
    const toml::table t = parse_toml_string(config_toml, "(resolved configuration)");
    std::ostringstream out;
    out << toml::json_formatter{t};
    return out.str();
}

}  // namespace caustica
