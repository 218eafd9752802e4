// Helpers shared by the tests: temporary folders, scenes from strings, and
// per-pixel statistics of the gathering pass.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/scene_loader.h"
#include "passes/gathering_pass.h"

namespace caustica::testing {

// A fresh folder under the system temp dir, removed at destruction.
class TempDir {
public:
    TempDir();
    ~TempDir();
    const std::filesystem::path& path() const { return path_; }
    std::string file(const std::string& name) const { return (path_ / name).string(); }
    std::string write(const std::string& name, const std::string& text) const;

private:
    std::filesystem::path path_;
};

Scene scene_from_string(const std::string& toml, const std::string& base_dir = ".");

// Mean and standard error of a set of samples (Welford).
struct RunningStats {
    double mean = 0.0, m2 = 0.0;
    uint64_t n = 0;
    void add(double x) {
        ++n;
        const double d = x - mean;
        mean += d / static_cast<double>(n);
        m2 += d * (x - mean);
    }
    double variance() const { return n > 1 ? m2 / static_cast<double>(n - 1) : 0.0; }
    double standard_error() const { return std::sqrt(variance() / static_cast<double>(n)); }
};

// Per-class statistics of the luminance over all pixels of a region and
// `spp` samples each; every sample is independent, so the standard error of
// the region mean follows from the sample variance.
struct RegionEstimate {
    RunningStats total;
    RunningStats per_class[kPathClassCount];
};
RegionEstimate estimate_region(const Scene& scene, const GatherConfig& config, int x0, int y0,
                               int x1, int y1, int spp, uint64_t seed = 7,
                               int channel = -1 /* -1: luminance */);

// Where the shared validation data lives, or "" when it is absent.
std::string shared_dir();

}  // namespace caustica::testing
