// Per-pixel accumulation of the partial solutions, one layer per path class
// (DESIGN.md, "Light transport, split between the passes"). Sums are double
// and each pixel keeps its own sample count, so an interrupted pass still
// averages correctly.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/color.h"
#include "core/image_io.h"

namespace caustica {

enum class PathClass : uint8_t {
    Emission,  // L E, L S+ E
    Direct,    // L D S* E
    Indirect,  // L D (S|D)* D ... E
    Caustic,   // L S+ D (S|D)* E, from the selected estimator
    // The caustic of each estimator computed for comparison on the same
    // camera paths (caustic.compare); not part of the combined image.
    CausticPhotonMap,
    CausticIllumMap,
    CausticPathTraced,
};
inline constexpr int kPathClassCount = 7;
inline constexpr int kCombinedClassCount = 4;  // the classes that add up to the image
const char* path_class_name(PathClass c);

// One camera sample's radiance, split by path class.
struct PathContributions {
    std::array<Color, kPathClassCount> L{};
    void add(PathClass c, const Color& v) { L[static_cast<int>(c)] += v; }
    Color total() const { return L[0] + L[1] + L[2] + L[3]; }
};

class Film {
public:
    Film(int width, int height);
    int width() const { return width_; }
    int height() const { return height_; }
    // Adds one sample to pixel (x, y). Not thread-safe per pixel: each pixel
    // belongs to one tile, each tile to one task.
    void add_sample(int x, int y, const PathContributions& c);
    uint32_t samples(int x, int y) const { return samples_[y * width_ + x]; }
    uint64_t total_samples() const;
    // Mean of layer `c` at (x, y).
    Color mean(PathClass c, int x, int y) const;
    // The combined image ("") and one layer per combined path class, plus
    // the comparison layers listed, as pixel means.
    LayeredImage to_image(const std::vector<PathClass>& extra_layers = {}) const;

private:
    int width_, height_;
    std::array<std::vector<double>, kPathClassCount> sums_;  // RGB per pixel
    std::vector<uint32_t> samples_;
};

}  // namespace caustica
