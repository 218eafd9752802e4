#include "tests/stability/stability_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "core/io/scene_loader.h"
#include "tests/test_util.h"

namespace caustica::stability {

std::string test_scene_path(const std::string& file) {
    return testing::source_path("scenes/tests/" + file);
}

Scene load_test_scene(const std::string& name,
                      const std::vector<std::pair<std::string, std::string>>& replace) {
    const std::string path = test_scene_path(name + ".toml");
    std::string text = testing::read_text(path);
    EXPECT_FALSE(text.empty()) << "cannot read " << path;
    for (const auto& [from, to] : replace) {
        const size_t at = text.find(from);
        EXPECT_NE(at, std::string::npos) << from << " not in " << path;
        EXPECT_EQ(text.find(from, at + 1), std::string::npos) << from << " twice in " << path;
        if (at != std::string::npos) text.replace(at, from.size(), to);
    }
    return load_scene_from_string(text, path, test_scene_path(""));
}

PassConfig pass_config(const std::vector<std::string>& overrides) {
    return PassConfig::load(std::nullopt, overrides);
}

Flux stored_flux(const PhotonList& list, int surface) {
    Flux f;
    const double n = static_cast<double>(list.paths_emitted);
    double sum2 = 0.0;
    for (const Photon& p : list.photons) {
        if (surface >= 0 && p.surface != static_cast<uint32_t>(surface)) continue;
        const double phi = p.power.luminance();
        f.phi += phi;
        sum2 += phi * phi;
    }
    f.se = n > 1 ? std::sqrt(std::max(0.0, (n * sum2 - f.phi * f.phi) / (n - 1))) : 0.0;
    return f;
}

int count_lines(const std::string& text, const std::string& what) {
    std::istringstream in(text);
    int n = 0;
    for (std::string line; std::getline(in, line);) n += line.find(what) != std::string::npos;
    return n;
}

bool film_is_finite(const Film& film) {
    for (int y = 0; y < film.height(); ++y) {
        for (int x = 0; x < film.width(); ++x) {
            for (int c = 0; c < kPathClassCount; ++c) {
                if (!film.mean(static_cast<PathClass>(c), x, y).is_finite()) return false;
            }
        }
    }
    return true;
}

}  // namespace caustica::stability
