#include "apps/render_output.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "core/log.h"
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

void create_folder(const std::string& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw std::runtime_error("cannot create output folder " + dir + ": " + ec.message());
}

}  // namespace

RenderOutputs write_render_outputs(const std::string& dir, const std::string& name,
                                   const LayeredImage& image, const nlohmann::json& stats,
                                   const std::map<std::string, std::string>& exr_attributes,
                                   const PreviewOptions& previews) {
    create_folder(dir);
    RenderOutputs out;
    const std::filesystem::path base = std::filesystem::path(dir) / name;
    StagedFiles files;
    out.exr = base.string() + ".exr";
    files.add_exr(out.exr, image, exr_attributes);
    for (const ImageLayer& layer : image.layers) {
        if (!previews.png) break;
        const std::string png =
            base.string() + "." + (layer.name.empty() ? std::string("combined") : layer.name) + ".png";
        const bool scales_itself = previews.self_scaled.count(layer.name) > 0;
        files.add_png_preview(png, image.width, image.height, layer.rgb,
                              scales_itself ? self_exposure(layer) : previews.exposure);
        out.pngs.push_back(png);
    }
    out.stats = base.string() + ".stats.json";
    files.add_text(out.stats, stats.dump(2) + "\n");
    files.commit();
    return out;
}

void prepare_output_folder(const std::string& dir, const std::string& name) {
    create_folder(dir);
    for (const std::string& stale : remove_stale_temporaries(dir)) {
        log_info("removed " + stale + ", left by a render that was killed while writing");
    }
    // The descriptor stays open (and the lock held) until the process ends;
    // the kernel releases it then, however the process ends.
    const std::string lock = (std::filesystem::path(dir) / ("." + name + ".lock")).string();
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0666);
    if (fd < 0) {
        log_warning("cannot create the lock file " + lock + " (" + std::strerror(errno) +
                    "): not checking for another render into the same files");
        return;
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (errno == EWOULDBLOCK) {
            log_warning("another caustica process is rendering " + name + " into " + dir +
                        " (it holds " + lock + "): the render that finishes last overwrites the "
                        "other's files");
        }
        ::close(fd);
    }
}

nlohmann::json toml_text_to_json(const std::string& toml_text) {
    const toml::table t = parse_toml_string(toml_text, "(resolved configuration)");
    std::ostringstream out;
    out << toml::json_formatter{t};
    return nlohmann::json::parse(out.str());
}

}  // namespace caustica
