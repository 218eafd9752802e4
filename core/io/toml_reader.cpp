#include "core/io/toml_reader.h"

#include <algorithm>
#include <limits>
#include <sstream>

#include "core/io/file_read.h"
#include "core/io/number_text.h"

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

namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Characters that end a bare key. Everything else counts as part of one, a
// superset of TOML's bare-key characters, so that no key toml++ accepts can
// hide from the count below.
bool ends_bare_key(char c) {
    return std::string_view(" \t\r\n.=\"'[]{},#").find(c) != std::string_view::npos;
}

// A lexical pass over a TOML document that measures how deeply its keys nest
// (table-header segments, dotted-key segments and the keys of enclosing
// inline tables) without recursing, before toml++ sees it: toml++ bounds the
// nesting of arrays and inline tables but builds (and later destroys) a
// table per key segment recursively, so a long enough dotted key or header
// overflows the stack. The scan understands strings of every kind, quoted
// keys, comments, arrays and inline tables; on anything else it moves on a
// character, leaving syntax errors to toml++.
class KeyDepthScan {
public:
    KeyDepthScan(std::string_view text, const std::string& source, size_t limit)
        : s_(text), source_(source), limit_(limit) {}

    size_t deepest() const { return deepest_; }

    void run() {
        size_t header_depth = 0;
        while (i_ < s_.size()) {
            if (!stack_.empty()) {
                in_container();
                continue;
            }
            skip_blank();
            if (i_ >= s_.size()) break;
            const char c = s_[i_];
            if (c == '\n') {
                ++line_;
                ++i_;
            } else if (c == '#') {
                skip_comment();
            } else if (c == '[') {
                ++i_;
                if (i_ < s_.size() && s_[i_] == '[') ++i_;
                path_.clear();
                depth_ = 0;
                read_key();
                header_depth = depth_;
            } else {
                path_.resize(std::min(header_depth, path_.size()));
                depth_ = header_depth;
                if (!read_key()) {
                    ++i_;
                    continue;
                }
                skip_blank();
                if (i_ < s_.size() && s_[i_] == '=') {
                    ++i_;
                    value();
                }
            }
        }
    }

private:
    struct Frame {
        bool table;     // an inline table, else an array
        size_t depth;   // key depth of the key holding it
        size_t stored;  // path_.size() then
    };

    // One step inside the innermost array or inline table.
    void in_container() {
        skip_space_and_comments();
        if (i_ >= s_.size()) return;
        const Frame top = stack_.back();
        const char c = s_[i_];
        if (c == ']' || c == '}') {
            ++i_;
            stack_.pop_back();
            return;
        }
        if (c == ',') {
            ++i_;
            return;
        }
        path_.resize(top.stored);
        depth_ = top.depth;
        if (!top.table) {
            value();
            return;
        }
        if (!read_key()) {
            ++i_;
            return;
        }
        skip_blank();
        if (i_ < s_.size() && s_[i_] == '=') {
            ++i_;
            value();
        }
    }

    // One value: a string or scalar is skipped whole, an array or inline
    // table is entered (its elements are scanned by in_container).
    void value() {
        skip_blank();
        if (i_ >= s_.size()) return;
        const char c = s_[i_];
        // No value here (a syntax error): the caller goes on from the
        // delimiter, so closing brackets still pair up.
        if (c == '\n' || c == '#' || c == ',' || c == ']' || c == '}') return;
        if (c == '"' || c == '\'') {
            skip_string();
        } else if (c == '[' || c == '{') {
            ++i_;
            stack_.push_back(Frame{c == '{', depth_, path_.size()});
        } else {
            skip_scalar();
        }
    }

    // Key segments separated by dots; false when there is no key here.
    bool read_key() {
        bool any = false;
        while (true) {
            skip_blank();
            if (i_ >= s_.size()) break;
            const size_t start = i_;
            const char c = s_[i_];
            if (c == '"' || c == '\'') {
                // Quoted keys are single-line strings; a multi-line one is a
                // syntax error toml++ reports.
                skip_single_line_string(c);
            } else if (!ends_bare_key(c)) {
                while (i_ < s_.size() && !ends_bare_key(s_[i_])) ++i_;
            } else {
                break;
            }
            any = true;
            add_segment(s_.substr(start, i_ - start));
            skip_blank();
            if (i_ < s_.size() && s_[i_] == '.') {
                ++i_;
                continue;
            }
            break;
        }
        deepest_ = std::max(deepest_, depth_);
        if (depth_ > limit_) fail();
        return any;
    }

    void add_segment(std::string_view segment) {
        ++depth_;
        // Only the first segments are kept, for the message.
        if (path_.size() < kShownSegments + 1) {
            path_.emplace_back(segment.substr(0, 32));
        }
        if (depth_ == limit_ + 1) key_line_ = line_;
    }

    [[noreturn]] void fail() const {
        std::string prefix;
        for (size_t k = 0; k < path_.size() && k < kShownSegments; ++k) {
            prefix += (k ? "." : "") + path_[k];
        }
        if (depth_ > kShownSegments) prefix += ".…";
        throw InputError(source_, key_line_, prefix,
                         "key nesting is " + std::to_string(depth_) + " deep, at most " +
                             std::to_string(limit_) + " allowed");
    }

    void skip_blank() {
        while (i_ < s_.size() && is_blank(s_[i_])) ++i_;
    }

    void skip_comment() {
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;
    }

    void skip_space_and_comments() {
        while (i_ < s_.size()) {
            const char c = s_[i_];
            if (is_blank(c)) {
                ++i_;
            } else if (c == '\n') {
                ++line_;
                ++i_;
            } else if (c == '#') {
                skip_comment();
            } else {
                break;
            }
        }
    }

    // Up to a delimiter; a local date-time may hold one space
    // ("1979-05-27 07:32:00").
    void skip_scalar() {
        const size_t start = i_;
        while (i_ < s_.size()) {
            const char c = s_[i_];
            if (c == ' ' && i_ - start == 10 && s_[start + 4] == '-' && s_[start + 7] == '-' &&
                i_ + 1 < s_.size() && s_[i_ + 1] >= '0' && s_[i_ + 1] <= '9') {
                ++i_;
                continue;
            }
            if (ends_bare_key(c) && c != '.') break;
            ++i_;
        }
        if (i_ == start) ++i_;  // a stray '=': step over it
    }

    // A basic or literal string, single- or multi-line.
    void skip_string() {
        const char q = s_[i_];
        if (s_.substr(i_, 3) == std::string(3, q)) {
            i_ += 3;
            while (i_ < s_.size()) {
                const char c = s_[i_];
                if (c == '\\' && q == '"') {
                    ++i_;
                    if (i_ < s_.size() && s_[i_] == '\n') ++line_;
                    if (i_ < s_.size()) ++i_;
                } else if (c == q && s_.substr(i_, 3) == std::string(3, q)) {
                    // Up to two more quotes belong to the content.
                    size_t run = 0;
                    while (i_ < s_.size() && s_[i_] == q && run < 5) {
                        ++i_;
                        ++run;
                    }
                    return;
                } else {
                    if (c == '\n') ++line_;
                    ++i_;
                }
            }
            return;
        }
        skip_single_line_string(q);
    }

    // Ends at its closing quote or, unterminated, before the newline.
    void skip_single_line_string(char q) {
        ++i_;
        while (i_ < s_.size() && s_[i_] != '\n') {
            const char c = s_[i_];
            ++i_;
            if (c == q) return;
            if (c == '\\' && q == '"' && i_ < s_.size() && s_[i_] != '\n') ++i_;
        }
    }

    static constexpr size_t kShownSegments = 6;
    std::string_view s_;
    const std::string& source_;
    const size_t limit_;
    size_t deepest_ = 0;
    size_t i_ = 0;
    int line_ = 1;
    int key_line_ = 1;
    size_t depth_ = 0;               // segments of the current key path
    std::vector<std::string> path_;  // its first segments
    std::vector<Frame> stack_;       // open arrays and inline tables
};

}  // namespace

size_t toml_key_nesting(std::string_view text) {
    KeyDepthScan scan(text, "", SIZE_MAX);
    scan.run();
    return scan.deepest();
}

toml::table parse_toml_file(const std::string& path, const std::string& what) {
    return parse_toml_string(read_input_file(path, what, kMaxTomlBytes), path);
}

toml::table parse_toml_string(std::string_view text, const std::string& source_name) {
    KeyDepthScan(text, source_name, kMaxTomlKeyDepth).run();
    try {
        return toml::parse(text, source_name);
    } catch (const toml::parse_error& e) {
        throw InputError(source_name, static_cast<int>(e.source().begin.line), "",
                         "TOML syntax error: " + std::string(e.description()));
    }
}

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

namespace {

// The nearest of `candidates` to `key` within two edits (longer keys are
// rarely a typo of each other), or "".
template <typename Range>
std::string nearest_key(std::string_view key, const Range& candidates) {
    std::string best;
    size_t best_distance = 3;
    for (const auto& c : candidates) {
        const std::string_view candidate(c);
        if (candidate == key) continue;
        const size_t d = edit_distance(key, candidate);
        if (d < best_distance) {
            best_distance = d;
            best = std::string(candidate);
        }
    }
    return best;
}

std::string unknown_key_message(const std::string& suggestion) {
    return suggestion.empty() ? "unknown key" : "unknown key; did you mean \"" + suggestion + "\"?";
}

}  // namespace

void TomlTable::fail(std::string_view key, const std::string& message) const {
    // An error about a key the table lacks (required, one of several, a
    // table the scene needs) is most often a misspelt key: report an unread
    // key close to it as unknown first, at its own line.
    if (!table_->contains(key)) {
        std::vector<std::string> unread;
        for (const auto& [k, node] : *table_) {
            if (!read_.count(std::string(k.str()))) unread.emplace_back(k.str());
        }
        const std::string typo = nearest_key(key, unread);
        if (!typo.empty()) {
            throw InputError(file_of(typo), line_of(typo), key_path(typo),
                             unknown_key_message(std::string(key)));
        }
    }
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
        // A whole number too large for an integer: the range is the mistake.
        if (std::isfinite(d) && d == std::floor(d)) {
            fail(key, "expected an integer, found a whole number too large for one (" + toml_double(d) + ")");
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

bool TomlTable::holds_word(std::string_view key, std::string_view word) const {
    const toml::node* n = get(key);
    const auto* s = n ? n->as_string() : nullptr;
    return s && s->get() == word;
}

bool TomlTable::holds_table(std::string_view key) const {
    const toml::node* n = get(key);
    return n && n->as_table();
}

bool TomlTable::holds_string(std::string_view key) const {
    const toml::node* n = get(key);
    return n && n->as_string();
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

namespace {

// Vectors and colours are stored as floats: a finite double beyond their
// range would become infinite.
bool fits_float(double x) { return std::abs(x) <= std::numeric_limits<float>::max(); }

constexpr const char* kFloatRange = "every element must be at most 3.4e38 in magnitude (a float)";

}  // namespace

std::optional<Vec3> TomlTable::vec3(std::string_view key) const {
    if (!has(key)) {
        accept(key);
        return std::nullopt;
    }
    const auto v = number_list(key);
    if (v.size() != 3) fail(key, "expected 3 numbers, found " + std::to_string(v.size()));
    for (double x : v) {
        if (!fits_float(x)) fail(key, kFloatRange);
    }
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
    for (double x : v) {
        if (!fits_float(x)) fail(key, kFloatRange);
    }
    return Vec2(static_cast<float>(v[0]), static_cast<float>(v[1]));
}

std::optional<Color> TomlTable::color(std::string_view key) const {
    const toml::node* n = table_->get(key);
    if (n && as_number(*n)) {
        const double grey = *number(key);
        if (!fits_float(grey)) fail(key, "must be at most 3.4e38 in magnitude (a float)");
        return Color(static_cast<float>(grey));
    }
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
            if (!fits_float(*x)) {
                fail(key, "coordinates must be at most 3.4e38 in magnitude (a float)");
            }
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
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "\"" : ", \"") + c + "\"";
    const bool required = std::find(choices.begin(), choices.end(), fallback) == choices.end();
    if (required && !has(key)) {
        accept(key);
        fail(key, "is required (one of " + list + ")");
    }
    const std::string v = string(key, fallback);
    if (std::find(choices.begin(), choices.end(), v) == choices.end()) {
        fail(key, "unknown value \"" + v + "\"; expected one of " + list);
    }
    return v;
}

std::vector<std::string> TomlTable::keys() const {
    std::vector<std::string> out;
    for (const auto& [k, node] : *table_) out.emplace_back(k.str());
    return out;
}

void TomlTable::finish() const {
    for (const auto& [k, node] : *table_) {
        const std::string key(k.str());
        if (read_.count(key)) continue;
        throw InputError(file_of(key), line_of_node(node), key_path(key),
                         unknown_key_message(nearest_key(key, read_)));
    }
}

void require_finite(const TomlTable& t, std::string_view key, const Vec3& v) {
    if (!is_finite(v)) t.fail(key, "must be finite");
}

}  // namespace caustica
