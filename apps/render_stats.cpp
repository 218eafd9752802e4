#include "apps/render_stats.h"

#include "apps/render_output.h"
#include "core/distributed.h"
#include "passes/caustic_caches.h"
#include "passes/caustic_estimators.h"
#include "passes/light_groups.h"

namespace caustica {

namespace {

// Each balanced round's record, with its error against --reference when
// one was given (`measured`, one entry per round), and the last round's
// estimate as "error_estimate".
nlohmann::json rounds_json(const std::vector<RoundRecord>& rounds,
                           const std::vector<std::pair<double, double>>& measured) {
    nlohmann::json list = nlohmann::json::array();
    for (size_t i = 0; i < rounds.size(); ++i) {
        const RoundRecord& r = rounds[i];
        nlohmann::json j = {{"round", r.round},
                            {"continued", r.continued},
                            {"seconds", r.seconds},
                            {"photon_paths", r.photon_paths},
                            {"adaptive_k", r.adaptive_k},
                            {"photon_seconds", r.photon_seconds},
                            {"total_photon_paths", r.total_photon_paths},
                            {"passes", r.passes},
                            {"photon_share", r.photon_share}};
        if (r.estimated) {
            j["estimated_relmse"] = r.estimated_relmse;
            j["estimated_caustic"] = r.estimated_caustic;
            j["estimated_caustic_bias"] = r.estimated_bias;
            j["estimated_caustic_camera"] = r.estimated_camera;
            j["estimated_remainder"] = r.estimated_remainder;
            j["estimated_caustic_layer_relmse"] = r.estimated_caustic_layer;
        }
        if (i < measured.size()) {
            j["relmse"] = measured[i].first;
            if (measured[i].second >= 0.0) j["caustic_layer_relmse"] = measured[i].second;
        }
        list.push_back(j);
    }
    return list;
}

}  // namespace

bool last_pass_partial(const RenderResult& r, const Camera& camera) {
    if (r.gather.cut) return true;
    const uint64_t pixels = static_cast<uint64_t>(camera.width) * static_cast<uint64_t>(camera.height);
    return r.interrupted && r.gather.samples > static_cast<uint64_t>(r.gather.passes) * pixels;
}

nlohmann::json render_stats(const RenderIdentity& o, const Scene& scene, const PassConfig& config,
                            const RenderResult& r, const std::vector<std::pair<double, double>>& measured) {
    const GatherStats& gs = r.gather;
    nlohmann::json stats;
    stats["scene"] = o.scene;
    stats["name"] = scene.name;
    stats["resolution"] = {scene.camera.width, scene.camera.height};
    stats["seed"] = o.seed;
    stats["threads"] = o.threads;
    stats["seeds"] = r.seeds;
    stats["time_limit_seconds"] = o.time_limit;
    stats["interrupted"] = r.interrupted;
    if (r.interrupted) stats["interrupted_during"] = r.interrupted_during;
    stats["passes"]["load"]["seconds"] = o.load_seconds;
    stats["passes"]["gather"]["seconds"] = gs.seconds;
    stats["passes"]["shoot"]["seconds"] = r.shoot.seconds;
    stats["passes"]["build_index"]["seconds"] = r.index_seconds;
    stats["photons"]["emitted"] = r.shoot.paths_emitted;
    stats["photons"]["stored"] = r.shoot.photons_stored;
    // Motion blur (docs/motion.md): the shutter, what moves, and the slices
    // of the shutter the caches were built for.
    if (scene.camera.has_shutter()) {
        size_t moving = 0;
        for (const Shape& s : scene.shapes) moving += s.motion != nullptr;
        stats["motion"]["shutter"] = {scene.camera.shutter_open, scene.camera.shutter_close};
        stats["motion"]["moving_shapes"] = moving;
        stats["motion"]["camera_moves"] = scene.camera.moves();
        stats["motion"]["time_slices"] = time_slices(scene, config);
    }
    // Across ranks (core/distributed.h): how many, and what rank 0's
    // collectives moved and took.
    stats["mpi"]["ranks"] = dist::size();
    stats["mpi"]["bytes_moved"] = dist::bytes_moved();
    stats["mpi"]["seconds"] = dist::seconds_in_collectives();
    // The scene's geometry: the ray engine's structures and the meshes' arrays.
    const SceneMemory sm = scene_memory(scene);
    stats["memory"]["ray_engine_bytes"] = sm.ray_engine_bytes;
    stats["memory"]["ray_engine_peak_bytes"] = sm.ray_engine_peak_bytes;
    stats["memory"]["mesh_bytes"] = sm.mesh_bytes;
    stats["memory"]["triangles"] = sm.triangles;
    stats["memory"]["bytes_per_triangle"] = sm.bytes_per_triangle();
    stats["memory"]["instances"] = sm.instances;
    stats["memory"]["scene_triangles"] = sm.scene_triangles;
    stats["memory"]["bytes_per_scene_triangle"] = sm.bytes_per_scene_triangle();
    stats["memory"]["photon_map_bytes"] = r.photon_map_bytes;
    stats["memory"]["illumination_map_bytes"] = r.illum_map_bytes;
    if (r.illum_stats) {
        stats["illummap"]["surfaces"] = r.illum_stats->surfaces;
        stats["illummap"]["charts"] = r.illum_stats->charts;
        stats["illummap"]["texels"] = r.illum_stats->texels;
        stats["passes"]["illummap"]["seconds"] = r.illummap_seconds;
    }
    stats["caustic"]["estimator"] = estimator_name(config.caustic.estimator);
    // Receivers with an estimator of their own (by hand or planned), the last entry of a name.
    for (const CausticConfig::Receiver& rc : config.caustic.receivers) {
        stats["caustic"]["receivers"][rc.name] = estimator_name(rc.estimator);
    }
    // Light groups: each group's lights, by the names they go by.
    const LightGroups groups = resolve_light_groups(scene, config.output.light_groups);
    for (size_t g = 0; g < groups.count(); ++g) stats["light_groups"][groups.names[g]] = groups.lights[g];
    stats["caustic"]["progressive"] = config.caustic.progressive;
    stats["caustic"]["iterations"] = r.iterations;
    if (config.caustic.progressive) stats["caustic"]["final_radius_scale"] = r.final_radius_scale;
    stats["gather"]["spp"] = gs.passes;
    stats["gather"]["samples"] = gs.samples;
    stats["gather"]["nonfinite_samples"] = gs.nonfinite_samples;
    // The deadline cut the last pass (of either half, with the noise
    // estimate): the pixels it reached hold a sample more than gather.spp.
    stats["gather"]["last_pass_partial"] = last_pass_partial(r, scene.camera);
    stats["rays"]["traced"] = gs.rays;
    stats["rays"]["shadow"] = gs.shadow_rays;
    stats["rays"]["per_second"] = gs.seconds > 0.0 ? gs.rays / gs.seconds : 0.0;
    if (r.noise) {
        stats["noise"]["halves_relmse"] = r.noise->halves_relmse;
        stats["noise"]["estimated_relmse"] = r.noise->estimated_relmse;
        stats["noise"]["half_samples"] = {r.noise->half_samples[0], r.noise->half_samples[1]};
    } else if (config.output.noise_estimate) {
        stats["noise"]["available"] = false;
        stats["noise"]["reason"] = "interrupted before the second half (seed " +
                                   std::to_string(o.seed + 1) + ") took a sample";
    }
    if (!r.rounds.empty() && r.rounds.back().estimated) {
        const RoundRecord& last = r.rounds.back();
        stats["error_estimate"] = {{"relmse", last.estimated_relmse},
                                   {"caustic", last.estimated_caustic},
                                   {"caustic_bias", last.estimated_bias},
                                   {"caustic_camera", last.estimated_camera},
                                   {"remainder", last.estimated_remainder},
                                   {"caustic_layer_relmse", last.estimated_caustic_layer}};
    }
    const std::string config_toml = config.to_toml();
    stats["config"] = toml_text_to_json(config_toml);
    stats["config_toml"] = config_toml;
    stats["config_source"] = config.source;
    if (!r.rounds.empty()) stats["rounds"] = rounds_json(r.rounds, measured);
    if (!r.stopped_because.empty()) stats["stopped_because"] = r.stopped_because;
    if (r.plan) {
        nlohmann::json rows = nlohmann::json::array();
        for (const PlanRow& row : r.plan->rows) {
            rows.push_back({{"subject", row.subject}, {"choice", row.choice}, {"reason", row.reason}});
        }
        stats["plan"]["rows"] = rows;
        stats["plan"]["pilot_seconds"] = r.plan->pilot_seconds;
    }
    return stats;
}

}  // namespace caustica
