#include "passes/light_groups.h"

#include <algorithm>
#include <map>
#include <optional>

#include "core/error.h"

namespace caustica {

namespace {

std::string layer_safe(const std::string& name) {
    std::string out = name;
    for (char& ch : out) {
        const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                        ch == '_' || ch == '-';
        if (!ok) ch = '_';
    }
    if (out.size() > 48) out.resize(48);
    return out.empty() ? std::string("light") : out;
}

// Light N of "#N" (digits only), else nullopt.
std::optional<size_t> light_index(const std::string& name) {
    if (name.size() < 2 || name[0] != '#' || name.size() > 12) return std::nullopt;
    if (!std::all_of(name.begin() + 1, name.end(), [](char ch) { return ch >= '0' && ch <= '9'; })) {
        return std::nullopt;
    }
    return static_cast<size_t>(std::stoull(name.substr(1)));
}

std::string known_lights(const Scene& scene) {
    std::string list;
    const size_t n = std::min<size_t>(scene.lights.size(), 12);
    for (size_t l = 0; l < n; ++l) list += (list.empty() ? "\"" : ", \"") + light_name(scene, l) + "\"";
    if (scene.lights.size() > n) list += ", ...";
    return list.empty() ? std::string("none") : list;
}

void check_count(const LightGroups& g, const std::string& file, int line) {
    if (g.count() > kMaxLightGroups) {
        throw InputError(file, line, "output.light_groups",
                         std::to_string(g.count()) + " groups, more than the " + std::to_string(kMaxLightGroups) +
                             " a render can hold: name groups of lights instead of \"each\"");
    }
}

}  // namespace

std::string group_layer(const std::string& group) { return "group_" + group; }
std::string group_caustic_layer(const std::string& group) { return "caustic_group_" + group; }

LightGroups resolve_light_groups(const Scene& scene, const LightGroupConfig& config) {
    LightGroups out;
    if (!config.any()) return out;
    const size_t n = scene.lights.size();
    if (config.each) {
        std::map<std::string, int> uses;
        for (size_t l = 0; l < n; ++l) ++uses[layer_safe(light_name(scene, l))];
        std::map<std::string, bool> taken;
        for (size_t l = 0; l < n; ++l) {
            const std::string base = layer_safe(light_name(scene, l));
            std::string name = uses[base] > 1 ? base + "_" + std::to_string(l) : base;
            while (taken[name]) name.append(1, '_').append(std::to_string(l));  // "a_1" named so by hand
            taken[name] = true;
            out.names.push_back(name);
            out.lights.push_back({light_name(scene, l)});
            out.of_light.push_back(static_cast<uint16_t>(std::min<size_t>(l, 0xffff)));
        }
        check_count(out, config.file, config.line);
        return out;
    }
    std::map<std::string, std::vector<size_t>> named;
    for (size_t l = 0; l < n; ++l) named[light_name(scene, l)].push_back(l);
    std::vector<int> group_of(n, -1);
    for (const LightGroupConfig::Group& g : config.groups) {
        const std::string key = "output.light_groups." + g.name;
        const int index = static_cast<int>(out.names.size());
        out.names.push_back(g.name);
        out.lights.emplace_back();
        for (const std::string& name : g.lights) {
            std::vector<size_t> lights;
            if (const auto it = named.find(name); it != named.end()) {
                lights = it->second;
            } else if (const auto i = light_index(name)) {
                if (*i >= n) {
                    throw InputError(g.file, g.line, key,
                                     "\"" + name + "\": the scene has " + std::to_string(n) + " lights" +
                                         (n > 0 ? " (#0 to #" + std::to_string(n - 1) + ")" : std::string()));
                }
                lights = {*i};
            } else {
                throw InputError(g.file, g.line, key,
                                 "no light is named \"" + name + "\"; the scene's lights: " + known_lights(scene) +
                                     " (a light's `name`, an emitting shape's name, or \"#N\" for light N)");
            }
            for (const size_t l : lights) {
                if (group_of[l] >= 0 && group_of[l] != index) {
                    throw InputError(g.file, g.line, key,
                                     "light \"" + light_name(scene, l) + "\" is already in group \"" +
                                         out.names[group_of[l]] + "\": a light belongs to one group, so that "
                                         "the groups sum to the image");
                }
                if (group_of[l] < 0) out.lights.back().push_back(light_name(scene, l));
                group_of[l] = index;
            }
        }
    }
    if (std::find(group_of.begin(), group_of.end(), -1) != group_of.end()) {
        const int index = static_cast<int>(out.names.size());
        out.names.emplace_back(kUngroupedLights);
        out.lights.emplace_back();
        for (size_t l = 0; l < n; ++l) {
            if (group_of[l] >= 0) continue;
            group_of[l] = index;
            out.lights.back().push_back(light_name(scene, l));
        }
    }
    check_count(out, config.file, config.line);
    for (const int g : group_of) out.of_light.push_back(static_cast<uint16_t>(g));
    return out;
}

}  // namespace caustica
