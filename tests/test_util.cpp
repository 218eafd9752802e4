#include "tests/test_util.h"

#include <cstdlib>
#include <random>

namespace caustica::testing {

TempDir::TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("caustica-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& text) const {
    const std::string p = file(name);
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
}

Scene scene_from_string(const std::string& toml, const std::string& base_dir) {
    return load_scene_from_string(toml, "test.toml", base_dir);
}

RegionEstimate estimate_region(const Scene& scene, const GatherConfig& config, int x0, int y0,
                               int x1, int y1, int spp, uint64_t seed, int channel) {
    const GatheringPass pass(scene, config, CausticSetup{}, seed);
    RegionEstimate est;
    GatherScratch scratch;
    auto value = [&](const Color& c) { return channel < 0 ? c.luminance() : c[channel]; };
    for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
            for (int s = 0; s < spp; ++s) {
                const PathContributions c =
                    pass.sample_pixel(x, y, static_cast<uint32_t>(s), scratch);
                est.total.add(value(c.total()));
                for (int k = 0; k < kPathClassCount; ++k) est.per_class[k].add(value(c.L[k]));
            }
        }
    }
    return est;
}

std::string shared_dir() {
    if (const char* env = std::getenv("CAUSTICA_SHARED_DIR")) {
        return std::filesystem::is_directory(env) ? env : "";
    }
#ifdef CAUSTICA_SOURCE_DIR
    const auto p = std::filesystem::path(CAUSTICA_SOURCE_DIR) / ".." / "shared";
    if (std::filesystem::is_directory(p)) return p.string();
#endif
    return "";
}

}  // namespace caustica::testing
