#include "passes/film.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/distributed.h"
#include "core/error.h"
#include "passes/light_groups.h"

namespace caustica {

const char* path_class_name(PathClass c) {
    switch (c) {
        case PathClass::Emission: return "emission";
        case PathClass::Direct: return "direct";
        case PathClass::Indirect: return "indirect";
        case PathClass::Caustic: return "caustic";
    }
    const int e = static_cast<int>(c) - kCombinedClassCount;
    if (e >= 0 && e < int{kCausticEstimatorCount}) return kCausticEstimatorTable[e].layer;
    return "?";
}

const char* diagnostic_name(Diagnostic d) {
    switch (d) {
        case Diagnostic::IllumTexels: return "illummap_texels";
        case Diagnostic::PhotonDensity: return "photon_density";
        case Diagnostic::Radius: return "radius";
        case Diagnostic::Albedo: return "albedo";
        case Diagnostic::Variance: return "variance";
        case Diagnostic::Normal: return "normal";
        case Diagnostic::Depth: return "depth";
    }
    return "?";
}

Film::Film(int width, int height, DiagnosticSet diagnostics, EstimatorSet compared,
           std::vector<std::string> light_groups)
    : width_(width), height_(height), diagnostics_(diagnostics), compared_(compared),
      groups_(std::move(light_groups)) {
    const size_t n = static_cast<size_t>(width) * height;
    // resize on empty buffers: zero pages, no writes (PixelBuffer).
    samples_.resize(n);
    for (auto& s : sums_) s.resize(3 * n);
    if (diagnostics.has(Diagnostic::Albedo)) albedo_.resize(3 * n);
    if (diagnostics.has(Diagnostic::IllumTexels)) texels_.resize(3 * n);
    if (diagnostics.has(Diagnostic::Variance)) squares_.resize(3 * n);
    if (diagnostics.has(Diagnostic::PhotonDensity)) density_.resize(n);
    if (diagnostics.has(Diagnostic::Normal)) normal_.resize(3 * n);
    if (diagnostics.has(Diagnostic::Depth)) depth_.resize(n);
    hits_.resize(n);
    group_sums_.resize(6 * groups_.size() * n);
    radius_sum_.resize(n);
    radius_count_.resize(n);
}

namespace {

void add_rgb(PixelBuffer<double>& sums, size_t i, const Color& v) {
    if (sums.empty()) return;
    sums[3 * i] += v.r;
    sums[3 * i + 1] += v.g;
    sums[3 * i + 2] += v.b;
}

template <class T>
void add_all(PixelBuffer<T>& into, const PixelBuffer<T>& from) {
    for (size_t i = 0; i < into.size(); ++i) into[i] += from[i];
}

}  // namespace

void Film::add_sample(int x, int y, const PathContributions& c) {
    const size_t i = static_cast<size_t>(y) * width_ + x;
    for (int k = 0; k < kPathClassCount; ++k) add_rgb(sums_[k], i, c.L[k]);
    if (!groups_.empty() && !c.groups.empty()) {
        CHECK(c.groups.size() == 2 * groups_.size());
        double* g = group_sums_.data() + 6 * groups_.size() * i;
        for (const Color& v : c.groups) {
            g[0] += v.r;
            g[1] += v.g;
            g[2] += v.b;
            g += 3;
        }
    }
    ++samples_[i];
    add_rgb(albedo_, i, c.diag.albedo);
    add_rgb(texels_, i, c.diag.texels);
    if (c.diag.hit) {
        ++hits_[i];
        add_rgb(normal_, i, Color(c.diag.normal.x, c.diag.normal.y, c.diag.normal.z));
        if (!depth_.empty()) depth_[i] += c.diag.depth;
    }
    if (!squares_.empty()) {
        const Color L = c.total();
        add_rgb(squares_, i, L * L);
    }
    if (!rest_max_.empty()) {
        const Color P = c.L[static_cast<int>(PathClass::Emission)] + c.L[static_cast<int>(PathClass::Direct)] +
                        c.L[static_cast<int>(PathClass::Indirect)];
        for (int k = 0; k < 3; ++k) rest_max_[3 * i + k] = std::max(rest_max_[3 * i + k], P[k]);
    }
    if (!caustic_sq_.empty()) {
        const Color C = c.L[static_cast<int>(PathClass::Caustic)];
        add_rgb(caustic_sq_, i, C * C);
    }
    if (!density_.empty()) density_[i] += c.diag.photon_density;
    if (c.diag.radius > 0.0f) {
        radius_sum_[i] += c.diag.radius;
        ++radius_count_[i];
    }
}

void Film::track_remainder_max() {
    CHECK(total_samples() == 0);
    rest_max_.assign(3 * samples_.size(), -std::numeric_limits<float>::infinity());
}

void Film::track_caustic_squares() {
    CHECK(total_samples() == 0);
    caustic_sq_.resize(3 * samples_.size());
}

float Film::mean_radius(int x, int y) const {
    const size_t i = static_cast<size_t>(y) * width_ + x;
    return radius_count_[i] ? static_cast<float>(radius_sum_[i] / radius_count_[i]) : 0.0f;
}

void Film::merge(const Film& other) {
    CHECK(other.width_ == width_ && other.height_ == height_ &&
          other.diagnostics_.bits == diagnostics_.bits &&
          other.compared_.values == compared_.values && other.groups_ == groups_);
    add_all(group_sums_, other.group_sums_);
    for (int k = 0; k < kPathClassCount; ++k) add_all(sums_[k], other.sums_[k]);
    for (size_t i = 0; i < samples_.size(); ++i) {
        samples_[i] += other.samples_[i];
        radius_count_[i] += other.radius_count_[i];
        hits_[i] += other.hits_[i];
    }
    add_all(albedo_, other.albedo_);
    add_all(normal_, other.normal_);
    add_all(depth_, other.depth_);
    add_all(texels_, other.texels_);
    add_all(squares_, other.squares_);
    // Tracked by both, or by neither from now on.
    if (other.rest_max_.size() == rest_max_.size()) {
        for (size_t k = 0; k < rest_max_.size(); ++k) rest_max_[k] = std::max(rest_max_[k], other.rest_max_[k]);
    } else {
        rest_max_ = {};  // released, not kept: a PixelBuffer only grows from empty
    }
    if (other.caustic_sq_.size() == caustic_sq_.size()) {
        add_all(caustic_sq_, other.caustic_sq_);
    } else {
        caustic_sq_ = {};
    }
    add_all(density_, other.density_);
    add_all(radius_sum_, other.radius_sum_);
}

void Film::sum_across_ranks() {
    if (!dist::active()) return;
    const auto sum = [](auto& buffer) { dist::allreduce_sum(buffer.data(), buffer.size()); };
    sum(group_sums_);
    for (auto& layer : sums_) sum(layer);
    sum(samples_);
    sum(radius_count_);
    sum(hits_);
    sum(albedo_);
    sum(normal_);
    sum(depth_);
    sum(texels_);
    sum(squares_);
    dist::allreduce_max(rest_max_.data(), rest_max_.size());
    sum(caustic_sq_);
    sum(density_);
    sum(radius_sum_);
}

uint64_t Film::total_samples() const {
    return std::accumulate(samples_.begin(), samples_.end(), uint64_t{0});
}

Color Film::mean(PathClass c, int x, int y) const {
    const size_t i = static_cast<size_t>(y) * width_ + x;
    if (samples_[i] == 0) return Color(0.0f);
    const double inv = 1.0 / samples_[i];
    const auto& s = sums_[static_cast<int>(c)];
    return Color(static_cast<float>(s[3 * i] * inv), static_cast<float>(s[3 * i + 1] * inv),
                 static_cast<float>(s[3 * i + 2] * inv));
}

LayeredImage Film::to_image() const {
    LayeredImage image;
    image.width = width_;
    image.height = height_;
    const size_t n = static_cast<size_t>(width_) * height_;
    auto layer_of = [&](int k) {
        ImageLayer layer{path_class_name(static_cast<PathClass>(k)), std::vector<float>(3 * n)};
        for (size_t i = 0; i < n; ++i) {
            const double inv = samples_[i] ? 1.0 / samples_[i] : 0.0;
            for (int ch = 0; ch < 3; ++ch) {
                layer.rgb[3 * i + ch] = static_cast<float>(sums_[k][3 * i + ch] * inv);
            }
        }
        return layer;
    };
    image.layers.push_back(combined_layer());
    for (int k = 0; k < kCombinedClassCount; ++k) image.layers.push_back(layer_of(k));
    for (const CausticEstimator e : kCausticEstimators) {
        if (compared_[e]) image.layers.push_back(layer_of(static_cast<int>(caustic_layer(e))));
    }
    add_group_layers(image);
    add_diagnostic_layers(image);
    image.alpha.resize(n);
    for (size_t i = 0; i < n; ++i) {
        image.alpha[i] = samples_[i] ? static_cast<float>(double(hits_[i]) / samples_[i]) : 0.0f;
    }
    return image;
}

// The sum of the combined classes' layers as stored (float pixel means),
// so that the written layers add up to it exactly (up to float rounding of
// the sum).
ImageLayer Film::combined_layer() const {
    const size_t n = static_cast<size_t>(width_) * height_;
    ImageLayer combined{"", std::vector<float>(3 * n, 0.0f)};
    for (size_t i = 0; i < 3 * n; ++i) {
        const double inv = samples_[i / 3] ? 1.0 / samples_[i / 3] : 0.0;
        double sum = 0.0;
        for (int k = 0; k < kCombinedClassCount; ++k) sum += static_cast<float>(sums_[k][i] * inv);
        combined.rgb[i] = static_cast<float>(sum);
    }
    return combined;
}

void Film::add_group_layers(LayeredImage& image) const {
    const size_t n = static_cast<size_t>(width_) * height_, G = groups_.size();
    for (size_t g = 0; g < G; ++g) {
        for (int part = 0; part < 2; ++part) {
            ImageLayer layer{part == 0 ? group_layer(groups_[g]) : group_caustic_layer(groups_[g]),
                             std::vector<float>(3 * n)};
            for (size_t i = 0; i < n; ++i) {
                const double inv = samples_[i] ? 1.0 / samples_[i] : 0.0;
                const double* sum = group_sums_.data() + 6 * G * i + 6 * g + 3 * part;
                for (int ch = 0; ch < 3; ++ch) layer.rgb[3 * i + ch] = static_cast<float>(sum[ch] * inv);
            }
            image.layers.push_back(std::move(layer));
        }
    }
}

void Film::add_diagnostic_layers(LayeredImage& image) const {
    const size_t n = static_cast<size_t>(width_) * height_;
    auto mean_rgb = [&](Diagnostic d, const PixelBuffer<double>& sums) {
        ImageLayer layer{diagnostic_name(d), std::vector<float>(3 * n)};
        for (size_t i = 0; i < 3 * n; ++i) {
            const uint32_t m = samples_[i / 3];
            layer.rgb[i] = m ? static_cast<float>(sums[i] / m) : 0.0f;
        }
        return layer;
    };
    auto grey = [&](Diagnostic d, auto value_at) {
        ImageLayer layer{diagnostic_name(d), std::vector<float>(3 * n), true};
        for (size_t i = 0; i < n; ++i) {
            const float v = static_cast<float>(value_at(i));
            layer.rgb[3 * i] = layer.rgb[3 * i + 1] = layer.rgb[3 * i + 2] = v;
        }
        return layer;
    };
    for (const Diagnostic d : kDiagnostics) {
        if (!diagnostics_.has(d)) continue;
        switch (d) {
            case Diagnostic::IllumTexels: image.layers.push_back(mean_rgb(d, texels_)); break;
            case Diagnostic::Albedo: image.layers.push_back(mean_rgb(d, albedo_)); break;
            case Diagnostic::PhotonDensity:
                image.layers.push_back(grey(d, [&](size_t i) {
                    return samples_[i] ? density_[i] / samples_[i] : 0.0;
                }));
                break;
            case Diagnostic::Radius:
                image.layers.push_back(grey(d, [&](size_t i) {
                    return radius_count_[i] ? radius_sum_[i] / radius_count_[i] : 0.0;
                }));
                break;
            case Diagnostic::Variance: image.layers.push_back(variance_layer()); break;
            case Diagnostic::Normal: {
                // The mean of the samples that hit, renormalised.
                ImageLayer layer{diagnostic_name(d), std::vector<float>(3 * n, 0.0f)};
                for (size_t i = 0; i < n; ++i) {
                    const double x = normal_[3 * i], y = normal_[3 * i + 1], z = normal_[3 * i + 2];
                    const double len = std::sqrt(x * x + y * y + z * z);
                    if (!(len > 0.0)) continue;
                    layer.rgb[3 * i] = static_cast<float>(x / len);
                    layer.rgb[3 * i + 1] = static_cast<float>(y / len);
                    layer.rgb[3 * i + 2] = static_cast<float>(z / len);
                }
                image.layers.push_back(std::move(layer));
                break;
            }
            case Diagnostic::Depth:
                image.layers.push_back(grey(d, [&](size_t i) { return hits_[i] ? depth_[i] / hits_[i] : 0.0; }));
                break;
        }
    }
}

// Unbiased sample variance per channel: (sum x^2 - (sum x)^2 / n) / (n - 1),
// with x the combined radiance (the sum of the combined classes).
ImageLayer Film::variance_layer() const {
    const size_t n = static_cast<size_t>(width_) * height_;
    ImageLayer layer{diagnostic_name(Diagnostic::Variance), std::vector<float>(3 * n, 0.0f)};
    for (size_t i = 0; i < 3 * n; ++i) {
        const uint32_t m = samples_[i / 3];
        if (m < 2) continue;
        double sum = 0.0;
        for (int k = 0; k < kCombinedClassCount; ++k) sum += sums_[k][i];
        const double var = (squares_[i] - sum * sum / m) / (m - 1);
        layer.rgb[i] = static_cast<float>(std::max(0.0, var));
    }
    return layer;
}

}  // namespace caustica
