#include "apps/render_output.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <vector>

#include "core/log.h"
#include "passes/pass_config.h"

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
    // The EXR and the previews compressed side by side (a 3840 x 3840
    // render's six files took 18 s one after another on 2 cores).
    std::vector<std::function<void(StagedFiles&)>> jobs;
    jobs.push_back([&](StagedFiles& f) { f.add_exr(out.exr, image, exr_attributes); });
    for (const ImageLayer& layer : image.layers) {
        if (!previews.png) break;
        const std::string png =
            base.string() + "." + (layer.name.empty() ? std::string("combined") : layer.name) + ".png";
        // A self-scaled layer's exposure copies the layer: computed here,
        // one at a time, not in the jobs side by side (a 3840 x 3840
        // layer's copy is 177 MB; the memory check counts one).
        const float exposure =
            previews.unscaled.count(layer.name) > 0 ? 1.0f
            : previews.all_self_scaled || previews.self_scaled.count(layer.name) > 0 ? self_exposure(layer)
                                                                                      : previews.exposure;
        jobs.push_back([&image, &layer, png, exposure](StagedFiles& f) {
            f.add_png_preview(png, image.width, image.height, layer.rgb, exposure);
        });
        out.pngs.push_back(png);
    }
    files.add_side_by_side(jobs);
    out.stats = base.string() + ".stats.json";
    files.add_text(out.stats, stats.dump(2) + "\n");
    files.commit();
    return out;
}

namespace {

// The file names write_render_outputs() gives NAME's outputs: NAME.exr,
// NAME.stats.json, NAME.<layer>.png (layer names have no dot, so another
// scene "NAME.v2" is not taken for NAME).
bool is_output_of(const std::string& file, const std::string& name) {
    if (file.size() <= name.size() + 1 || file.compare(0, name.size() + 1, name + ".") != 0) {
        return false;
    }
    const std::string rest = file.substr(name.size() + 1);
    if (rest == "exr" || rest == "stats.json") return true;
    const size_t dot = rest.find('.');
    return dot != std::string::npos && dot > 0 && rest.substr(dot) == ".png";
}

// Errors that mean nothing can be written into the folder: found now rather
// than after the whole render.
bool cannot_write_here(int error) {
    return error == EROFS || error == EACCES || error == EPERM || error == ENOSPC ||
           error == EDQUOT;
}

[[noreturn]] void unwritable_folder(const std::string& dir, int error, const std::string& doing) {
    throw std::runtime_error("cannot write to output folder " + dir + ": " + std::strerror(error) +
                             " (" + doing + ")");
}

}  // namespace

void prepare_output_folder(const std::string& dir, const std::string& name) {
    create_folder(dir);
    // A folder that cannot be written (a read-only file system, no
    // permission) fails the render before any pass, not after it.
    if (::access(dir.c_str(), W_OK | X_OK) != 0 && cannot_write_here(errno)) {
        unwritable_folder(dir, errno, "checking it is writable");
    }
    const auto ours = [&name](const std::string& file) { return is_output_of(file, name); };
    for (const std::string& stale : remove_stale_temporaries(dir, ours)) {
        log_info("removed " + stale + ", left by a render that was killed while writing");
    }
    // The descriptor stays open (and the lock held) until the process ends;
    // the kernel releases it then, however the process ends.
    const std::string lock = (std::filesystem::path(dir) / ("." + name + ".lock")).string();
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0666);
    if (fd < 0) {
        const int error = errno;
        if (cannot_write_here(error)) unwritable_folder(dir, error, "creating " + lock);
        log_warning("cannot create the lock file " + lock + " (" + std::strerror(error) +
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
    return nlohmann::json::parse(config_toml_to_json(toml_text));
}

}  // namespace caustica
