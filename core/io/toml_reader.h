// Reading TOML with checks: every getter names the file, line and key in its
// error; finish() rejects every key nobody read, suggesting the nearest valid
// one. toml++ appears in this pair of files and in the two readers built on
// them, the scene loader (core/io/scene_loader.cpp) and the pass configuration
// (passes/pass_config.cpp).
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "core/color.h"
#include "core/error.h"
#include "core/math.h"

namespace caustica {

// Keys may nest this deep: table-header segments, dotted-key segments and
// the keys of enclosing inline tables together ([a.b] c.d = {e = 1} is 5).
// Arrays and inline tables nest at most 256 deep (toml++'s own limit).
inline constexpr size_t kMaxTomlKeyDepth = 64;
// A scene or pass file is a few kilobytes. toml++ needs tens of bytes of
// memory per byte of input: 8 MiB of one array of numbers takes 430 MB and
// 4 s to parse, the 64 MiB allowed other text inputs would take gigabytes.
inline constexpr uint64_t kMaxTomlBytes = uint64_t(8) << 20;

// Parses a file (a regular file, at most kMaxTomlBytes; `what` names it in
// messages, "scene file"); a syntax error becomes an InputError with its
// line, and so does a key nested deeper than kMaxTomlKeyDepth.
toml::table parse_toml_file(const std::string& path, const std::string& what = "TOML file");
toml::table parse_toml_string(std::string_view text, const std::string& source_name);
// The deepest key nesting of a document as parse_toml_string measures it
// (for tests: it must never be less than that of the table toml++ builds).
size_t toml_key_nesting(std::string_view text);

// Levenshtein distance, for "did you mean" suggestions.
size_t edit_distance(std::string_view a, std::string_view b);

class TomlTable {
public:
    // `path` is the dotted name of this table in messages ("camera",
    // "shapes[2]", "" for the root); `file` names the document for nodes
    // without a source (inserted by overrides).
    TomlTable(const toml::table& table, std::string path, std::string file);

    bool has(std::string_view key) const { return table_->contains(key); }
    // The table's keys, in key order (a table of names, such as
    // [illummap] receivers, read key by key).
    std::vector<std::string> keys() const;
    const std::string& path() const { return path_; }
    const std::string& file() const { return file_; }
    std::string key_path(std::string_view key) const;

    std::optional<double> number(std::string_view key) const;
    double number(std::string_view key, double fallback) const;
    double required_number(std::string_view key) const;
    std::optional<int64_t> integer(std::string_view key) const;
    int64_t integer(std::string_view key, int64_t fallback) const;
    // Range-checked getters: a value outside [lo, hi] (or (lo, hi] with
    // Bound::Open) fails naming the range. Checked before any narrowing,
    // so no value wraps into range.
    enum class Bound { Closed, Open };
    int64_t integer_in(std::string_view key, int64_t fallback, int64_t lo, int64_t hi) const;
    double number_in(std::string_view key, double fallback, double lo, double hi,
                     Bound lo_bound = Bound::Closed) const;
    bool boolean(std::string_view key, bool fallback) const;
    std::optional<std::string> string(std::string_view key) const;
    // True when the key holds the string `word` (e.g. "auto"), which reads it;
    // any other value is left to the key's own getter.
    bool holds_word(std::string_view key, std::string_view word) const;
    bool holds_string(std::string_view key) const;
    bool holds_table(std::string_view key) const;
    std::string string(std::string_view key, const std::string& fallback) const;
    std::string required_string(std::string_view key) const;
    // Vectors, colours and point lists hold floats: an element beyond the
    // float range (|x| > 3.4e38) fails rather than becoming infinite.
    std::optional<Vec3> vec3(std::string_view key) const;
    Vec3 required_vec3(std::string_view key) const;
    std::optional<Vec2> vec2(std::string_view key) const;
    // A colour: an array of three numbers, or one number for grey.
    std::optional<Color> color(std::string_view key) const;
    std::vector<Vec3> vec3_list(std::string_view key) const;
    std::vector<double> number_list(std::string_view key) const;
    std::optional<std::vector<std::string>> string_list(std::string_view key) const;
    std::optional<TomlTable> table(std::string_view key) const;
    std::vector<TomlTable> table_array(std::string_view key) const;
    // The value must be one of `choices`; with a fallback that is not one
    // of them, the key is required.
    std::string choice(std::string_view key, const std::string& fallback,
                       const std::vector<std::string>& choices) const;

    // Marks a key as read without reading it (keys handled elsewhere).
    void accept(std::string_view key) const { read_.insert(std::string(key)); }
    // Throws an InputError for `key` with `message`. When the table lacks
    // `key` (a required key, one of several, a table the scene needs), a key
    // of this table that no getter has read and that is close to it is most
    // likely it misspelt, and is reported instead as unknown with the
    // suggestion ("radiuss" for "radius", "[camra]" for "[camera]").
    [[noreturn]] void fail(std::string_view key, const std::string& message) const;
    // Throws for the first key that no getter read.
    void finish() const;

    // Source line of a key (0 if unknown), and of the table itself.
    int line_of(std::string_view key) const;
    std::string file_of(std::string_view key) const;

private:
    const toml::node* get(std::string_view key) const;
    const toml::table* table_;
    std::string path_;
    std::string file_;
    mutable std::set<std::string> read_;
};

// Finite-number check for user values: throws naming the key.
void require_finite(const TomlTable& t, std::string_view key, const Vec3& v);

}  // namespace caustica
