// Writes a render's outputs: DIR/NAME.exr (multi-layer), DIR/NAME.<layer>.png
// previews and DIR/NAME.stats.json, as one: every file is written to a
// temporary first and all are renamed into place only when every one was
// written completely, so a failure (a full disk) leaves the earlier set as
// it was.
#pragma once

#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "core/io/image_io.h"

namespace caustica {

struct RenderOutputs {
    std::string exr;
    std::vector<std::string> pngs;
    std::string stats;
};

// PNG previews: whether to write them, the exposure factor of radiance
// layers, and the layers (diagnostics) whose preview maps their own 99th
// percentile to white instead.
struct PreviewOptions {
    bool png = true;
    float exposure = 1.0f;
    std::set<std::string> self_scaled;
    bool all_self_scaled = false;  // output.auto_exposure: every radiance layer scales itself
    std::set<std::string> unscaled;  // layers previewed as they are (exposure 1)
};

RenderOutputs write_render_outputs(const std::string& dir, const std::string& name,
                                   const LayeredImage& image, const nlohmann::json& stats,
                                   const std::map<std::string, std::string>& exr_attributes,
                                   const PreviewOptions& previews = {});

// Prepares DIR for a render's outputs named NAME: creates it, throws
// std::runtime_error naming DIR when it cannot be written (a read-only file
// system, no permission, no space for the lock file), removes the
// temporaries of NAME's outputs a killed render left there (core/io/image_io.h), and
// takes an advisory lock on DIR/.NAME.lock, held until the process exits,
// warning when another process holds it (two renders of one name into one
// folder overwrite each other's files).
void prepare_output_folder(const std::string& dir, const std::string& name);

// A resolved configuration's TOML text (PassConfig::to_toml) as a JSON
// object (for stats.json).
nlohmann::json toml_text_to_json(const std::string& toml_text);

}  // namespace caustica
