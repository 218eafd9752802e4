#include "core/toml_reader.h"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <sstream>

namespace caustica {

namespace {

int line_of_node(const toml::node& node) {
    return static_cast<int>(node.source().begin.line);
}

std::string type_name(const toml::node& node) {
    switch (node.type()) {
        case toml::node_type::table: return "a table";
        case toml::node_type::array: return "an array";
        case toml::node_type::string: return "a string";
        case toml::node_type::integer: return "an integer";
        case toml::node_type::floating_point: return "a number";
        case toml::node_type::boolean: return "a boolean";
        default: return "a date or time";
    }
}

std::optional<double> as_number(const toml::node& node) {
    if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
    if (const auto* f = node.as_floating_point()) return f->get();
    return std::nullopt;
}

}  // namespace

toml::table parse_toml_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, 0, "", "cannot open the file");
    std::stringstream buffer;
    buffer << in.rdbuf();
    return parse_toml_string(buffer.str(), path);
}

toml::table parse_toml_string(std::string_view text, const std::string& source_name) {
    try {
        return toml::parse(text, source_name);
    } catch (const toml::parse_error& e) {
        throw InputError(source_name, static_cast<int>(e.source().begin.line), "",
                         "TOML syntax error: " + std::string(e.description()));
    }
}

namespace {

template <typename T>
std::string shortest_toml_float(T v) {
    char buf[40];
    const auto end = std::to_chars(buf, buf + sizeof buf, v).ptr;
    std::string s(buf, end);
    if (s.find_first_of(".en") == std::string::npos) s += ".0";
    return s;
}

}  // namespace

std::string toml_float(float v) { return shortest_toml_float(v); }
std::string toml_double(double v) { return shortest_toml_float(v); }

size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (size_t j = 1; j <= b.size(); ++j) {
            const size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
        }
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

TomlTable::TomlTable(const toml::table& table, std::string path, std::string file)
    : table_(&table), path_(std::move(path)), file_(std::move(file)) {}

std::string TomlTable::key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

int TomlTable::line_of(std::string_view key) const {
    const toml::node* n = table_->get(key);
    return n ? line_of_node(*n) : line_of_node(*table_);
}

std::string TomlTable::file_of(std::string_view key) const {
    const toml::node* n = table_->get(key);
    const auto& src = n ? n->source().path : table_->source().path;
    return src && !src->empty() ? *src : file_;
}

void TomlTable::fail(std::string_view key, const std::string& message) const {
    const std::string file = file_of(key);
    // A value from the command line (--set) has no line worth naming.
    const int line = file.rfind("--set ", 0) == 0 ? 0 : line_of(key);
    throw InputError(file, line, key_path(key), message);
}

const toml::node* TomlTable::get(std::string_view key) const {
    read_.insert(std::string(key));
    return table_->get(key);
}

std::optional<double> TomlTable::number(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    const auto v = as_number(*n);
    if (!v) fail(key, "expected a number, found " + type_name(*n));
    if (!std::isfinite(*v)) fail(key, "must be finite");
    return v;
}

double TomlTable::number(std::string_view key, double fallback) const {
    return number(key).value_or(fallback);
}

double TomlTable::required_number(std::string_view key) const {
    const auto v = number(key);
    if (!v) fail(key, "is required (a number)");
    return *v;
}

std::optional<int64_t> TomlTable::integer(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    if (const auto* i = n->as_integer()) return i->get();
    if (const auto* f = n->as_floating_point()) {
        const double d = f->get();
        if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9.0e15) {
            return static_cast<int64_t>(d);
        }
    }
    fail(key, "expected an integer, found " + type_name(*n));
}

int64_t TomlTable::integer(std::string_view key, int64_t fallback) const {
    return integer(key).value_or(fallback);
}

int64_t TomlTable::integer_in(std::string_view key, int64_t fallback, int64_t lo,
                              int64_t hi) const {
    const int64_t v = integer(key, fallback);
    if (v < lo || v > hi) {
        fail(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return v;
}

double TomlTable::number_in(std::string_view key, double fallback, double lo, double hi,
                            Bound lo_bound) const {
    const double v = number(key, fallback);
    const bool above = lo_bound == Bound::Open ? v > lo : v >= lo;
    if (!(above && v <= hi)) {
        std::ostringstream range;
        range << (lo_bound == Bound::Open ? "(" : "[") << lo << ", " << hi << "]";
        fail(key, "must be in " + range.str());
    }
    return v;
}

bool TomlTable::boolean(std::string_view key, bool fallback) const {
    const toml::node* n = get(key);
    if (!n) return fallback;
    if (const auto* b = n->as_boolean()) return b->get();
    fail(key, "expected true or false, found " + type_name(*n));
}

std::optional<std::string> TomlTable::string(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    if (const auto* s = n->as_string()) return s->get();
    fail(key, "expected a string, found " + type_name(*n));
}

std::string TomlTable::string(std::string_view key, const std::string& fallback) const {
    return string(key).value_or(fallback);
}

std::string TomlTable::required_string(std::string_view key) const {
    const auto v = string(key);
    if (!v) fail(key, "is required (a string)");
    return *v;
}

std::vector<double> TomlTable::number_list(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return {};
    const auto* arr = n->as_array();
    if (!arr) fail(key, "expected an array of numbers, found " + type_name(*n));
    std::vector<double> out;
    for (const toml::node& e : *arr) {
        const auto v = as_number(e);
        if (!v) fail(key, "expected an array of numbers, found an element that is " + type_name(e));
        if (!std::isfinite(*v)) fail(key, "every element must be finite (found nan or inf)");
        out.push_back(*v);
    }
    return out;
}

std::optional<Vec3> TomlTable::vec3(std::string_view key) const {
    if (!has(key)) {
        accept(key);
        return std::nullopt;
    }
    const auto v = number_list(key);
    if (v.size() != 3) fail(key, "expected 3 numbers, found " + std::to_string(v.size()));
    return Vec3(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
}

Vec3 TomlTable::required_vec3(std::string_view key) const {
    const auto v = vec3(key);
    if (!v) fail(key, "is required (an array of 3 numbers)");
    return *v;
}

std::optional<Vec2> TomlTable::vec2(std::string_view key) const {
    if (!has(key)) {
        accept(key);
        return std::nullopt;
    }
    const auto v = number_list(key);
    if (v.size() != 2) fail(key, "expected 2 numbers, found " + std::to_string(v.size()));
    return Vec2(static_cast<float>(v[0]), static_cast<float>(v[1]));
}

std::optional<Color> TomlTable::color(std::string_view key) const {
    const toml::node* n = table_->get(key);
    if (n && as_number(*n)) return Color(static_cast<float>(*number(key)));
    const auto v = vec3(key);
    if (!v) return std::nullopt;
    return Color(v->x, v->y, v->z);
}

std::vector<Vec3> TomlTable::vec3_list(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return {};
    const auto* arr = n->as_array();
    if (!arr) fail(key, "expected an array of [x, y, z] points, found " + type_name(*n));
    std::vector<Vec3> out;
    for (const toml::node& e : *arr) {
        const auto* p = e.as_array();
        if (!p || p->size() != 3) fail(key, "every element must be an array of 3 numbers");
        Vec3 v;
        for (int i = 0; i < 3; ++i) {
            const auto x = as_number(*p->get(i));
            if (!x) fail(key, "every element must be an array of 3 numbers");
            if (!std::isfinite(*x)) fail(key, "coordinates must be finite (found nan or inf)");
            v[i] = static_cast<float>(*x);
        }
        out.push_back(v);
    }
    return out;
}

std::optional<std::vector<std::string>> TomlTable::string_list(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    const auto* arr = n->as_array();
    if (!arr) fail(key, "expected an array of strings, found " + type_name(*n));
    std::vector<std::string> out;
    for (const toml::node& e : *arr) {
        const auto* s = e.as_string();
        if (!s) fail(key, "expected an array of strings, found an element that is " + type_name(e));
        out.push_back(s->get());
    }
    return out;
}

std::optional<TomlTable> TomlTable::table(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    const auto* t = n->as_table();
    if (!t) fail(key, "expected a table, found " + type_name(*n));
    return TomlTable(*t, key_path(key), file_);
}

std::vector<TomlTable> TomlTable::table_array(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return {};
    const auto* arr = n->as_array();
    if (!arr) fail(key, "expected an array of tables ([[" + std::string(key) + "]])");
    std::vector<TomlTable> out;
    for (size_t i = 0; i < arr->size(); ++i) {
        const auto* t = arr->get(i)->as_table();
        if (!t) fail(key, "element " + std::to_string(i) + " is not a table");
        out.emplace_back(*t, key_path(key) + "[" + std::to_string(i) + "]", file_);
    }
    return out;
}

std::string TomlTable::choice(std::string_view key, const std::string& fallback,
                              const std::vector<std::string>& choices) const {
    const std::string v = string(key, fallback);
    if (std::find(choices.begin(), choices.end(), v) == choices.end()) {
        std::string list;
        for (const auto& c : choices) list += (list.empty() ? "\"" : ", \"") + c + "\"";
        fail(key, "unknown value \"" + v + "\"; expected one of " + list);
    }
    return v;
}

void TomlTable::finish() const {
    for (const auto& [k, node] : *table_) {
        const std::string key(k.str());
        if (read_.count(key)) continue;
        std::string best;
        size_t best_distance = 3;
        for (const auto& r : read_) {
            const size_t d = edit_distance(key, r);
            if (d < best_distance) {
                best_distance = d;
                best = r;
            }
        }
        std::string message = "unknown key";
        if (!best.empty()) message += "; did you mean \"" + best + "\"?";
        throw InputError(file_of(key), line_of_node(node), key_path(key), message);
    }
}

void require_finite(const TomlTable& t, std::string_view key, const Vec3& v) {
    if (!is_finite(v)) t.fail(key, "must be finite");
}

}  // namespace caustica
