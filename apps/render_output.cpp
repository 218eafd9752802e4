#include "apps/render_output.h"

#include <filesystem>
#include <sstream>

#include "core/toml_reader.h"

namespace caustica {

RenderOutputs write_render_outputs(const std::string& dir, const std::string& name,
                                   const LayeredImage& image, const nlohmann::json& stats,
                                   const std::map<std::string, std::string>& exr_attributes) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw std::runtime_error("cannot create output folder " + dir + ": " + ec.message());
    RenderOutputs out;
    const fs::path base = fs::path(dir) / name;
    out.exr = base.string() + ".exr";
    write_exr(out.exr, image, exr_attributes);
    for (const ImageLayer& layer : image.layers) {
        const std::string png =
            base.string() + "." + (layer.name.empty() ? std::string("combined") : layer.name) + ".png";
        write_png_preview(png, image.width, image.height, layer.rgb);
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
