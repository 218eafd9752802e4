// Helpers shared by the tests: temporary folders, scenes from strings, and
// per-pixel statistics of the gathering pass.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "core/io/image_io.h"
#include "core/io/scene_loader.h"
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
    // Combines two sets (Chan, Golub and LeVeque 1979).
    void merge(const RunningStats& o) {
        if (o.n == 0) return;
        const double total = static_cast<double>(n + o.n);
        const double d = o.mean - mean;
        m2 += o.m2 + d * d * static_cast<double>(n) * static_cast<double>(o.n) / total;
        mean += d * static_cast<double>(o.n) / total;
        n += o.n;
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
    // Per sample: the selected caustic minus each compared one.
    RunningStats caustic_minus_photon_map, caustic_minus_path_traced;
    const RunningStats& of(PathClass c) const { return per_class[static_cast<int>(c)]; }
    void merge(const RegionEstimate& o);
};
RegionEstimate estimate_region(const Scene& scene, const GatherConfig& config, int x0, int y0,
                               int x1, int y1, int spp, uint64_t seed = 7,
                               int channel = -1 /* -1: luminance */,
                               const CausticSetup& caustics = CausticSetup{});

// Writes a w x h linear EXR of f(x, y) (y = 0 the top row) as dir/name;
// returns its path.
template <typename F>
std::string write_exr_image(const TempDir& dir, const std::string& name, int w, int h, F f) {
    LayeredImage image;
    image.width = w;
    image.height = h;
    ImageLayer layer{"", std::vector<float>(size_t(w) * h * 3)};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const Color c = f(x, y);
            for (int k = 0; k < 3; ++k) layer.rgb[(size_t(y) * w + x) * 3 + k] = c[k];
        }
    }
    image.layers.push_back(std::move(layer));
    const std::string path = dir.file(name);
    write_exr(path, image);
    return path;
}

// Runs the caustica binary with `args`; its exit status and what it printed
// (stdout and stderr).
struct RunResult {
    int status;
    std::string output;
};
RunResult run_caustica(const std::string& args);
// Any shell command, its status and output (stdout and stderr).
RunResult run_command(const std::string& command);

// A GoogleTest-safe name ([A-Za-z0-9_]) from a description, for the names of
// parameterised cases.
std::string test_name(const std::string& description);

// The mirrored point light, an analytic caustic: a point light of intensity
// 10 at (0.5, 1, 0) beside a plane mirror of reflectance 0.9 in x = 1
// (z in [-2, 2], y in [0, 2]) above a diffuse floor y = 0 in [-3, 3]^2. The
// mirror's image of the light sits at (1.5, 1, 0), so a floor point whose
// segment to the image crosses the mirror (every x < 1 within the floor's
// middle) receives the caustic irradiance E = R I cos(theta') / d'^2 with
// cos(theta') = 1 / d', d' the distance to the image. `camera` is the
// [camera] table's body, `floor_albedo` a TOML value.
std::string mirrored_light_scene(const std::string& camera, const std::string& floor_albedo);
double mirrored_irradiance(double x, double z);

// The mean of f over a pixel's footprint on the plane y = plane_y, at n x n
// film positions of pixel (x, y) (the camera must look down at the plane).
template <typename F>
double pixel_average_on_plane(const Camera& camera, int x, int y, int n, float plane_y, F&& f) {
    double sum = 0.0;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const Ray ray =
                camera.generate_ray(Vec2(x + (i + 0.5f) / n, y + (j + 0.5f) / n), Vec2(0.5f));
            const Vec3 p = ray.o + ((plane_y - ray.o.y) / ray.d.y) * ray.d;
            sum += f(p);
        }
    }
    return sum / (n * n);
}

// Closed forms shared by the tests of glass.
// Unpolarised Fresnel reflectance for incidence cos_i from the outside of an
// interface with relative index eta (Born and Wolf, sec. 1.5.2), in double;
// 1 under total internal reflection.
double fresnel(double cos_i, double eta);
// Transmittance of a slab of thickness d, index eta and absorption sigma at
// incidence cos_i, summed over all internal reflections (the renderer's
// model: unpolarised Fresnel at each interface):
//   T = (1 - R)^2 a / (1 - R^2 a^2),  a = exp(-sigma d / cos_t);
// for a clear slab (sigma = 0) (1 - R)^2 / (1 - R^2).
double slab_transmittance(double cos_i, double eta, double sigma = 0.0, double d = 0.0);
double smoothstep_d(double a, double b, double x);
// Simpson's rule with n (even) intervals.
template <typename F>
double simpson(F f, double a, double b, int n) {
    const double h = (b - a) / n;
    double s = f(a) + f(b);
    for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
    return s * h / 3.0;
}

// TOML text of scene pieces: a point "[x, y, z]" (exact to float), a quad
// shape of `material` with corners a, b, c, d, and a closed axis-aligned box
// of six such quads with normals outward ((v1 - v0) x (v3 - v0)).
std::string vec(const Vec3& v);
std::string quad(const std::string& material, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);
std::string box(const std::string& material, const Vec3& lo, const Vec3& hi);

// A file's whole contents ("" when it cannot be read).
std::string read_text(const std::string& path);
// A path inside the source tree.
std::string source_path(const std::string& relative);
// A small scene: a diffuse quad floor under a point light, 16 x 12 pixels,
// no specular shape.
extern const char* const kPointLitRoom;

// Where the shared validation data lives, or "" when it is absent.
std::string shared_dir();

}  // namespace caustica::testing
