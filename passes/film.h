// Per-pixel accumulation of the partial solutions, one layer per path class
// (docs/design.md, "The transport split"). Sums are double
// and each pixel keeps its own sample count, so an interrupted pass still
// averages correctly.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/color.h"
#include "core/math.h"
#include "core/io/image_io.h"
#include "mapping/zeroed_allocator.h"
#include "passes/caustic_estimators.h"

namespace caustica {

enum class PathClass : uint8_t {
    Emission,  // L E, L S+ E
    Direct,    // L D S* E
    Indirect,  // L D (S|D)* D ... E
    Caustic,   // L S+ D (S|D)* E, from the selected estimator
    // Then one class per caustic estimator (caustic_layer): its caustic
    // computed for comparison on the same camera paths (caustic.compare);
    // not part of the combined image.
};
// A per-pixel array: fresh zero pages the kernel maps on first touch (in
// huge pages for large images), so that a 4K film or error tracker of
// gigabytes costs no serial memset before the first pass; its pages are
// touched first by the tiles that fill them. Sized once (resize on an
// empty buffer), never shrunk and grown again.
template <class T>
using PixelBuffer = std::vector<T, ZeroedAllocator<T>>;

inline constexpr int kCombinedClassCount = 4;  // the classes that add up to the image
inline constexpr int kPathClassCount = kCombinedClassCount + int{kCausticEstimatorCount};
// The comparison layer of estimator e.
constexpr PathClass caustic_layer(CausticEstimator e) {
    return static_cast<PathClass>(kCombinedClassCount + static_cast<int>(e));
}
const char* path_class_name(PathClass c);

// Diagnostic layers (output.layers in passes.toml), written beside the
// partial solutions and never part of the combined image:
//
// | layer             | per pixel                                                     |
// |-------------------|---------------------------------------------------------------|
// | `illummap_texels` | the illumination map's texel at the first diffuse vertex,     |
// |                   | unfiltered, every other texel darkened to 3/4: the grid shows |
// | `photon_density`  | caustic photons per unit area (1/m^2) at the first diffuse    |
// |                   | vertex, (k - 1) / (pi r^2) from its k-NN query                |
// | `radius`          | the density-estimation radius used at the first photon-map    |
// |                   | lookup (k-NN or progressive), scene units; 0 where none       |
// | `albedo`          | albedo of the first diffuse vertex (seen through glass too)   |
// | `variance`        | sample variance of the combined radiance over the pixel's     |
// |                   | samples (divide by spp for the variance of the pixel value)   |
// | `normal`          | world-space shading normal at the camera ray's first hit,     |
// |                   | turned toward the camera (x, y, z as R, G, B); 0 on a miss    |
// | `depth`           | distance along the camera's view axis to the first hit, mean  |
// |                   | over the samples that hit; 0 where none did                   |
// photon_density, radius and depth are scalar layers (one channel in the
// EXR). Every image also carries an alpha: the fraction of the pixel's
// camera rays that hit the scene.
enum class Diagnostic : uint8_t { IllumTexels, PhotonDensity, Radius, Albedo, Variance, Normal, Depth };
inline constexpr Diagnostic kDiagnostics[] = {Diagnostic::IllumTexels, Diagnostic::PhotonDensity,
                                              Diagnostic::Radius, Diagnostic::Albedo,
                                              Diagnostic::Variance, Diagnostic::Normal,
                                              Diagnostic::Depth};
const char* diagnostic_name(Diagnostic d);

// A set of diagnostic layers.
struct DiagnosticSet {
    uint8_t bits = 0;
    bool has(Diagnostic d) const { return (bits >> static_cast<int>(d)) & 1; }
    void add(Diagnostic d) { bits |= static_cast<uint8_t>(1u << static_cast<int>(d)); }
    bool empty() const { return bits == 0; }
};

// What one camera sample reports for the diagnostic layers.
struct SampleDiagnostics {
    Color albedo;
    Color texels;
    Vec3 normal{0.0f};            // at the first hit, toward the camera
    float depth = 0.0f;           // along the view axis to the first hit
    bool hit = false;             // the camera ray hit the scene
    float photon_density = 0.0f;  // 1/m^2
    float radius = 0.0f;          // 0: no photon-map lookup on this sample
};

// One camera sample's radiance, split by path class.
struct PathContributions {
    std::array<Color, kPathClassCount> L{};
    SampleDiagnostics diag;
    // Light groups (passes/light_groups.h): two entries per group, its share
    // of the combined classes and of the caustic; empty without groups
    // (it points into the task's scratch).
    std::span<Color> groups;
    void add(PathClass c, const Color& v) { L[static_cast<int>(c)] += v; }
    // Group g's share v of class c (a combined class; L is not changed).
    void add_group(PathClass c, size_t g, const Color& v) {
        groups[2 * g] += v;
        if (c == PathClass::Caustic) groups[2 * g + 1] += v;
    }
    Color total() const { return L[0] + L[1] + L[2] + L[3]; }
};

class Film {
public:
    // `diagnostics`: the diagnostic layers to accumulate. The lookup radius
    // is always accumulated (progressive rendering reads it). `compared`:
    // the estimators whose comparison layers (caustic_layer) the image has.
    // `light_groups`: the names of the light groups (passes/light_groups.h),
    // each with a share of the image and of its caustic.
    Film(int width, int height, DiagnosticSet diagnostics = {}, EstimatorSet compared = {},
         std::vector<std::string> light_groups = {});
    int width() const { return width_; }
    int height() const { return height_; }
    // Adds one sample to pixel (x, y). Not thread-safe per pixel: each pixel
    // belongs to one tile, each tile to one task.
    void add_sample(int x, int y, const PathContributions& c);
    uint32_t samples(int x, int y) const { return samples_[y * width_ + x]; }
    uint64_t total_samples() const;
    // Every pixel's samples, and the sums (RGB per pixel, row by row) of
    // layer `c` (passes/round_error.h reads a round's share from them).
    const PixelBuffer<uint32_t>& sample_counts() const { return samples_; }
    const PixelBuffer<double>& sums(PathClass c) const { return sums_[static_cast<int>(c)]; }
    // Per pixel and channel, the largest sample of the path-traced
    // remainder (emission + direct + indirect), once asked for: the error
    // estimate of balanced rounds reads it (passes/round_error.h). Empty
    // before. Call before the first sample.
    void track_remainder_max();
    const PixelBuffer<float>& remainder_max() const { return rest_max_; }
    // Per pixel and channel, the sum of the caustic's squared samples, once
    // asked for (the error estimate of balanced rounds reads a round's
    // camera noise from it: within a round the caches are fixed). Empty
    // before. Call before the first sample.
    void track_caustic_squares();
    const PixelBuffer<double>& caustic_squares() const { return caustic_sq_; }
    // Mean of layer `c` at (x, y).
    Color mean(PathClass c, int x, int y) const;
    // Mean density-estimation radius over the samples of (x, y) that looked
    // the photon map up; 0 when none did.
    float mean_radius(int x, int y) const;
    // Adds another film's samples (same size and layers): two independent
    // renders become one.
    void merge(const Film& other);
    // Across ranks (core/distributed.h): every rank's film, each pixel
    // sampled by one rank and zero in the others, summed into each (the
    // whole image, exactly: x + 0 = x). Nothing with one rank.
    void sum_across_ranks();
    DiagnosticSet diagnostics() const { return diagnostics_; }
    const std::vector<std::string>& light_groups() const { return groups_; }
    const EstimatorSet& compared() const { return compared_; }
    // The combined image ("") and one layer per combined path class, the
    // comparison layers, each light group's two (group_NAME, its share of
    // the combined image, and caustic_group_NAME, of the caustic) and the
    // diagnostic layers, as pixel means.
    LayeredImage to_image() const;
    // Its combined image ("") alone.
    ImageLayer combined_layer() const;

private:
    void add_diagnostic_layers(LayeredImage& image) const;
    void add_group_layers(LayeredImage& image) const;
    ImageLayer variance_layer() const;

    int width_, height_;
    DiagnosticSet diagnostics_;
    EstimatorSet compared_;
    std::vector<std::string> groups_;
    std::array<PixelBuffer<double>, kPathClassCount> sums_;  // RGB per pixel
    PixelBuffer<double> group_sums_;  // per pixel, per group: RGB of its share, RGB of its caustic
    PixelBuffer<uint32_t> samples_;
    PixelBuffer<double> albedo_, texels_, squares_, normal_;  // RGB per pixel, when asked for
    PixelBuffer<double> depth_;                      // per pixel, when asked for
    PixelBuffer<uint32_t> hits_;                     // per pixel: samples whose camera ray hit
    PixelBuffer<float> rest_max_;                    // RGB per pixel, when asked for
    PixelBuffer<double> caustic_sq_;                 // RGB per pixel, when asked for
    PixelBuffer<double> density_;                    // per pixel, when asked for
    PixelBuffer<double> radius_sum_;                 // per pixel
    PixelBuffer<uint32_t> radius_count_;             // per pixel
};

}  // namespace caustica
