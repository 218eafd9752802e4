// The pass configuration (passes.toml), parsed in one place: one section per
// pass, every key checked, unknown keys rejected with a suggestion, and
// `--set section.key=value` overrides applied with the same checks.
// Formats and defaults: scenes/README.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "passes/gathering_pass.h"

namespace caustica {

// [caustic]: which estimator provides L S+ D paths.
//
// | key       | default      | meaning                                           |
// |-----------|--------------|---------------------------------------------------|
// | estimator | "pathtraced" | "pathtraced": the gathering pass finds caustics by |
// |           |              | brute force (the only estimator so far)           |
struct CausticConfig {
    std::string estimator = "pathtraced";
    void parse(const TomlTable& t);
    std::string to_toml() const;
};

struct PassConfig {
    GatherConfig gather;
    CausticConfig caustic;
    std::string source;  // the passes.toml read, or "(defaults)"

    // Reads `file` (if any), applies the overrides ("section.key=value") in
    // order, and validates everything.
    static PassConfig load(const std::optional<std::string>& file,
                           const std::vector<std::string>& overrides);
    // The fully resolved configuration as TOML, loadable as a passes.toml.
    std::string to_toml() const;
};

// Applies one "section.key=value" override to a parsed TOML document. The
// value is TOML ("16", "0.5", "\"x\"", "[1, 2]"); a bare word is a string,
// and a bracketed list of bare words is a list of strings.
void apply_override(toml::table& root, const std::string& assignment);

}  // namespace caustica
