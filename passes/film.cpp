#include "passes/film.h"

#include <numeric>

namespace caustica {

const char* path_class_name(PathClass c) {
    switch (c) {
        case PathClass::Emission: return "emission";
        case PathClass::Direct: return "direct";
        case PathClass::Indirect: return "indirect";
        case PathClass::Caustic: return "caustic";
        case PathClass::CausticPhotonMap: return "caustic_photonmap";
        case PathClass::CausticIllumMap: return "caustic_illummap";
        case PathClass::CausticPathTraced: return "caustic_pathtraced";
    }
    return "?";
}

Film::Film(int width, int height)
    : width_(width), height_(height), samples_(static_cast<size_t>(width) * height, 0) {
    for (auto& s : sums_) s.assign(static_cast<size_t>(width) * height * 3, 0.0);
}

void Film::add_sample(int x, int y, const PathContributions& c) {
    const size_t i = static_cast<size_t>(y) * width_ + x;
    for (int k = 0; k < kPathClassCount; ++k) {
        sums_[k][3 * i] += c.L[k].r;
        sums_[k][3 * i + 1] += c.L[k].g;
        sums_[k][3 * i + 2] += c.L[k].b;
    }
    ++samples_[i];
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

LayeredImage Film::to_image(const std::vector<PathClass>& extra_layers) const {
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
    std::vector<ImageLayer> layers;
    for (int k = 0; k < kCombinedClassCount; ++k) layers.push_back(layer_of(k));
    // The combined image is the sum of the layers as stored, so that the
    // written layers add up to it exactly (up to float rounding of the sum).
    ImageLayer combined{"", std::vector<float>(3 * n, 0.0f)};
    for (size_t i = 0; i < 3 * n; ++i) {
        double sum = 0.0;
        for (int k = 0; k < kCombinedClassCount; ++k) sum += layers[k].rgb[i];
        combined.rgb[i] = static_cast<float>(sum);
    }
    image.layers.push_back(std::move(combined));
    for (auto& l : layers) image.layers.push_back(std::move(l));
    for (PathClass c : extra_layers) image.layers.push_back(layer_of(static_cast<int>(c)));
    return image;
}

}  // namespace caustica
