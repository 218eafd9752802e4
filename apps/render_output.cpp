#include "apps/render_output.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/toml_reader.h"

namespace caustica {

namespace {

// The exposure that maps a diagnostic layer's 99th-percentile value to 1
// (its values are densities, radii or variances, not radiance).
float self_exposure(const ImageLayer& layer) {
    std::vector<float> v;
    v.reserve(layer.rgb.size());
    for (float x : layer.rgb) {
        if (std::isfinite(x) && x > 0.0f) v.push_back(x);
    }
    if (v.empty()) return 1.0f;
    const size_t k = std::min(v.size() - 1, static_cast<size_t>(0.99 * v.size()));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return 1.0f / v[k];
}

}  // namespace

RenderOutputs write_render_outputs(const std::string& dir, const std::string& name,
                                   const LayeredImage& image, const nlohmann::json& stats,
                                   const std::map<std::string, std::string>& exr_attributes,
                                   const PreviewOptions& previews) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw std::runtime_error("cannot create output folder " + dir + ": " + ec.message());
    RenderOutputs out;
    const fs::path base = fs::path(dir) / name;
    out.exr = base.string() + ".exr";
    write_exr(out.exr, image, exr_attributes);
    for (const ImageLayer& layer : image.layers) {
        if (!previews.png) break;
        const std::string png =
            base.string() + "." + (layer.name.empty() ? std::string("combined") : layer.name) + ".png";
        const bool scales_itself = previews.self_scaled.count(layer.name) > 0;
        write_png_preview(png, image.width, image.height, layer.rgb,
                          scales_itself ? self_exposure(layer) : previews.exposure);
        out.pngs.push_back(png);
    }
    out.stats = base.string() + ".stats.json";
    write_text_file_atomic(out.stats, stats.dump(2) + "\n");
    return out;
}

nlohmann::json toml_text_to_json(const std::string& toml_text) {
    const toml::table t = parse_toml_string(toml_text, "(resolved configuration)");
    std::ostringstream out;
    out << toml::json_formatter{t};
    return nlohmann::json::parse(out.str());
}

}  // namespace caustica
