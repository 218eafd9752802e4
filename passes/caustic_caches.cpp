#include "passes/caustic_caches.h"

#include <algorithm>

#include "core/distributed.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/log.h"
#include "passes/light_groups.h"

namespace caustica {

bool wants_cache(const PassConfig& config, CausticCache c) {
    switch (c) {
        case CausticCache::PhotonMap:
            return config.caustic.needs(c) || config.output.layers.has(Diagnostic::PhotonDensity);
        case CausticCache::IllumMaps:
            return config.caustic.needs(c) || config.output.layers.has(Diagnostic::IllumTexels);
        case CausticCache::None:
            break;
    }
    return false;
}

int time_slices(const Scene& scene, const PassConfig& config) {
    return scene.shapes_move() ? config.shoot.time_slices : 1;
}

bool wants_photons(const PassConfig& config) {
    return wants_cache(config, CausticCache::PhotonMap) ||
           wants_cache(config, CausticCache::IllumMaps);
}

namespace {

// Empty maps for what was asked: every lookup gives zero.
void empty_maps(CausticCaches& c, const PassConfig& config) {
    if (wants_cache(config, CausticCache::IllumMaps)) {
        c.illum_maps = std::make_unique<IlluminationMaps>();
        c.setup.illum_maps = c.illum_maps.get();
        if (c.setup.group_count > 1) c.setup.illum_by_group.assign(c.setup.group_count, nullptr);
    }
    if (wants_cache(config, CausticCache::PhotonMap)) {
        c.photon_map = std::make_unique<PhotonMap>(PhotonList{});
        c.setup.photon_map = c.photon_map.get();
    }
}

// k-nearest estimates (mapping/photon_map.h) weigh the k-th photon by 0, so
// k - 1 photons carry them: none for k = 1, one for k = 2, whose variance
// is infinite. Said once per render, when the estimate uses k.
void warn_about_small_k(const PassConfig& config) {
    const int k = config.photonmap.k;
    const bool knn = !config.caustic.progressive || config.caustic.initial_radius <= 0.0f;
    if (!config.caustic.needs(CausticCache::PhotonMap) || !knn || k > 2) return;
    if (k == 1) {
        log_warning("photonmap.k = 1: the nearest photon lies on the kernel's edge and weighs "
                    "nothing, so no photon carries the estimate and the photon-map caustic is zero; "
                    "use k >= 3");
    } else {
        log_warning("photonmap.k = 2: a single photon carries each estimate, whose variance is "
                    "infinite; use k >= 3");
    }
}

// By shape, whether its photons go into `cache`, from each shape's
// estimator (estimators_by_shape); nullopt: every photon does
// (photons_read_by).
std::optional<std::vector<bool>> shapes_reading(const std::vector<CausticEstimator>& by_shape,
                                                const PassConfig& config, CausticCache cache) {
    if (by_shape.empty()) return std::nullopt;
    const Diagnostic layer =
        cache == CausticCache::PhotonMap ? Diagnostic::PhotonDensity : Diagnostic::IllumTexels;
    if (config.output.layers.has(layer)) return std::nullopt;
    for (const CausticEstimator e : config.caustic.compare) {
        if (estimator_info(e).cache == cache) return std::nullopt;
    }
    std::vector<bool> reads(by_shape.size());
    for (size_t shape = 0; shape < reads.size(); ++shape) {
        reads[shape] = estimator_info(by_shape[shape]).cache == cache;
    }
    return reads;
}

bool reads(const std::vector<bool>& shapes, uint32_t surface) {
    return surface < shapes.size() && shapes[surface];
}

// The records of `photons` in `parts` lists, record i in list part(i) (none
// for a part >= parts), copied as they are: in the list's unit, each list
// holding the paths emitted of the whole.
template <typename Part>
std::vector<PhotonList> split_photons(const PhotonList& photons, size_t parts, Part part) {
    const PhotonRecords& all = photons.photons;
    std::vector<size_t> count(parts, 0);
    for (size_t i = 0; i < all.size(); ++i) {
        if (const size_t p = part(i); p < parts) ++count[p];
    }
    std::vector<PhotonList> out(parts);
    for (size_t p = 0; p < parts; ++p) {
        out[p].paths_emitted = photons.paths_emitted;
        out[p].photons.scale_power(all.scale());
        out[p].photons.reserve(count[p]);
    }
    for (size_t i = 0; i < all.size(); ++i) {
        if (const size_t p = part(i); p < parts) out[p].photons.push_record(all, i);
    }
    return out;
}

std::optional<PhotonList> photons_read_by(const std::vector<CausticEstimator>& by_shape,
                                          const PassConfig& config, CausticCache cache,
                                          const PhotonList& photons) {
    const auto shapes = shapes_reading(by_shape, config, cache);
    if (!shapes) return std::nullopt;
    return split_photons(photons, 1, [&](size_t i) -> size_t { return reads(*shapes, photons.photons.surface(i)) ? 0 : 1; })
        .front();
}

// One illumination map per light group, each from every photon depositing
// its group's power (PowerMask), and their sum as the whole
// (passes/light_groups.h).
void build_group_maps(CausticCaches& c, const Scene& scene, const PhotonList& photons,
                      const PassConfig& config, const LightGroups& groups,
                      const std::atomic<bool>* interrupt) {
    std::vector<uint64_t> count(groups.count(), 0);
    for (size_t i = 0; i < photons.photons.size(); ++i) {
        if (photons.photons.group(i) < count.size()) ++count[photons.photons.group(i)];
    }
    c.illum_group_maps.resize(groups.count());
    c.setup.illum_by_group.assign(groups.count(), nullptr);
    for (size_t g = 0; g < groups.count(); ++g) {
        if (count[g] == 0) continue;
        const PowerMask mask{true, static_cast<uint16_t>(g)};
        c.illum_group_maps[g] = std::make_unique<IlluminationMaps>(scene, photons, config.illummap, interrupt, mask);
        c.setup.illum_by_group[g] = c.illum_group_maps[g].get();
        if (!c.illum_maps) {
            // Every group's maps have the first's texels: G of them and their
            // sum must fit in memory.
            const double need = double(groups.count() + 1) * double(c.illum_group_maps[g]->memory_bytes());
            // The ranks on this machine each build them (core/distributed.h).
            const double have = double(physical_memory_bytes()) / dist::local_size();
            if (have > 0.0 && need > 0.8 * have) {
                const LightGroupConfig& lg = config.output.light_groups;
                throw InputError(lg.file, lg.line, "output.light_groups",
                                 std::to_string(groups.count()) + " light groups need " +
                                     std::to_string(groups.count() + 1) + " illumination maps of " +
                                     std::to_string(c.illum_group_maps[g]->memory_bytes() >> 20) +
                                     " MiB each, more than the physical memory allows; use fewer groups, or fewer "
                                     "texels (illummap.texels_per_unit, illummap.max_texels)");
            }
            c.illum_maps = std::make_unique<IlluminationMaps>(*c.illum_group_maps[g]);
        } else {
            c.illum_maps->add(*c.illum_group_maps[g]);
        }
    }
    if (!c.illum_maps) c.illum_maps = std::make_unique<IlluminationMaps>();
}

// The caches `config` asks for, from `photons` (build_caustic_caches).
void build_maps(CausticCaches& c, const Scene& scene, const PassConfig& config, PhotonList photons,
                const LightGroups& groups, bool notices, const std::atomic<bool>* interrupt) {
    if (photons.photons.empty()) {
        empty_maps(c, config);
        return;
    }
    // Where receivers have estimators of their own, each cache its shapes'
    // photons (photons_read_by): the photon map's copied first, then the
    // list itself cut down to the texels' in place when nothing else reads
    // it, so that the photons are held about once, not twice.
    const bool index = wants_cache(config, CausticCache::PhotonMap);
    const bool splat = wants_cache(config, CausticCache::IllumMaps);
    std::optional<PhotonList> indexed_own;
    const std::vector<CausticEstimator>& by_shape = c.setup.by_shape;
    if (index) indexed_own = photons_read_by(by_shape, config, CausticCache::PhotonMap, photons);
    std::optional<PhotonList> splatted_own;
    if (splat) {
        if (const auto shapes = shapes_reading(by_shape, config, CausticCache::IllumMaps)) {
            if (!index || indexed_own) {
                photons.photons.erase_if([&](const Photon& p) { return !reads(*shapes, p.surface); });
                photons.photons.shrink_to_fit();
            } else {
                splatted_own = photons_read_by(by_shape, config, CausticCache::IllumMaps, photons);
            }
        }
        const PhotonList& splatted = splatted_own ? *splatted_own : photons;
        // Said before a build that may take seconds, so that it shows.
        if (notices) log_info("illumination maps: splatting " + std::to_string(splatted.photons.size()) + " photons");
        if (groups.count() > 1) {
            build_group_maps(c, scene, splatted, config, groups, interrupt);
        } else {
            c.illum_maps = std::make_unique<IlluminationMaps>(scene, splatted, config.illummap, interrupt);
            if (groups.count() == 1) c.setup.illum_by_group = {c.illum_maps.get()};
        }
        c.setup.illum_maps = c.illum_maps.get();
    }
    if (index) {
        const PhotonList& indexed = indexed_own ? *indexed_own : photons;
        if (notices) log_info("photon map: building the kd-tree over " + std::to_string(indexed.photons.size()) + " photons");
        c.photon_map =
            std::make_unique<PhotonMap>(indexed, PhotonMap::kDefaultLeafSize, interrupt, !groups.empty());
        c.photon_map->build_occupancy(2.0f * config.photonmap.max_radius);
        c.index_seconds = c.photon_map->build_seconds();
        c.setup.photon_map = c.photon_map.get();
    }
}

// The illumination maps are built on each surface as scene.toml places it,
// and place a mesh's or a quad's photons by their position: a moving
// receiver's caustic comes from the photon map (in the world, at each
// slice of the shutter) or the path tracer instead (docs/motion.md).
void refuse_moving_texel_receivers(const Scene& scene, const PassConfig& config, const CausticSetup& setup) {
    if (!scene.shapes_move()) return;
    for (uint32_t i = 0; i < scene.shapes.size(); ++i) {
        const Shape& shape = scene.shapes[i];
        if (!shape.motion || is_specular(scene.materials[shape.material])) continue;
        if (setup.selected(i) != CausticEstimator::IllumMap && !config.caustic.compares(CausticEstimator::IllumMap)) {
            continue;
        }
        // The key that gave it texels: its receivers entry, else the
        // estimator or the compared layers.
        std::string file = config.source, key = config.caustic.compares(CausticEstimator::IllumMap)
                                                    ? "caustic.compare"
                                                    : "caustic.estimator";
        int line = 0;
        std::string by_index = std::to_string(i);
        by_index.insert(by_index.begin(), '#');
        for (const CausticConfig::Receiver& r : config.caustic.receivers) {
            if (r.estimator == CausticEstimator::IllumMap && (r.name == receiver_name(scene, i) || r.name == by_index)) {
                file = r.file, line = r.line, key = "caustic.receivers." + r.name;
            }
        }
        throw InputError(file, line, key,
                         "the moving shape \"" + receiver_name(scene, i) +
                             "\" receives caustics from the illumination maps, which hold a surface still; "
                             "give it the photon map in the pass configuration ([caustic] receivers = { \"" +
                             receiver_name(scene, i) + "\" = \"photonmap\" }) or the path tracer (\"pathtraced\")");
    }
}

}  // namespace

std::optional<PhotonList> photons_read_by(const Scene& scene, const PassConfig& config,
                                          CausticCache cache, const PhotonList& photons) {
    return photons_read_by(estimators_by_shape(scene, config.caustic), config, cache, photons);
}

CausticCaches build_caustic_caches(const Scene& scene, const PassConfig& config, uint64_t seed,
                                   bool notices, const std::atomic<bool>* interrupt) {
    CacheControl control;
    control.interrupt = interrupt;
    return build_caustic_caches(scene, config, seed, notices, control);
}

CausticCaches build_caustic_caches(const Scene& scene, const PassConfig& config, uint64_t seed,
                                   bool notices, const CacheControl& control) {
    const std::atomic<bool>* interrupt = control.interrupt;
    CausticCaches c;
    c.setup.estimator = config.caustic.estimator;
    c.setup.by_shape = estimators_by_shape(scene, config.caustic);
    c.setup.lookup_all = config.caustic.lookup_all;
    c.setup.path_depth_budget = config.caustic.path_depth_budget;
    if (notices && config.caustic.path_depth_budget &&
        config.caustic.compares(CausticEstimator::IllumMap)) {
        log_warning("caustic.depth_budget = \"path\" holds for the photon map only: the "
                    "caustic_illummap layer uses every photon (shoot.max_depth bounces)");
    }
    for (const CausticEstimator e : kCausticEstimators) {
        c.setup.compare[e] = config.caustic.compares(e);
    }
    c.setup.photon_map_config = config.photonmap;
    const LightGroups groups = resolve_light_groups(scene, config.output.light_groups);
    c.setup.group_count = groups.count();
    c.setup.group_of_light = groups.of_light;
    if (notices) {
        for (size_t g = 0; g < groups.count(); ++g) {
            std::string lights;
            for (const std::string& l : groups.lights[g]) lights += (lights.empty() ? "" : ", ") + l;
            log_info("light group " + groups.names[g] + ": " + lights);
        }
    }
    if (notices) warn_about_small_k(config);
    if (!wants_photons(config)) return c;
    refuse_moving_texel_receivers(scene, config, c.setup);
    if (scene.shapes_move() && groups.count() > 0) {
        // The photon's group field holds its slice of the shutter.
        const LightGroupConfig& lg = config.output.light_groups;
        throw InputError(lg.file, lg.line, "output.light_groups",
                         "light groups are not available in a scene whose shapes move (motion blur): "
                         "leave output.light_groups out");
    }
    if (!scene.has_specular_shape()) {
        if (notices) {
            log_info("no specular shape in the scene: skipping the shooting pass (no caustics)");
        }
        empty_maps(c, config);
        return c;
    }
    ShootingPass shoot =
        control.light_weights.empty()
            ? ShootingPass(scene, config.shoot, seed)
            : ShootingPass(scene, config.shoot, seed, Distribution1D(control.light_weights));
    shoot.set_light_groups(groups.of_light);
    ShootControl shoot_control;
    shoot_control.interrupt = interrupt;
    shoot_control.deadline = control.shoot_deadline;
    shoot_control.progress = control.shoot_progress;
    PhotonList photons = shoot.run(&c.shoot, shoot_control);
    if (photons.photons.empty()) {
        if (notices) {
            log_warning("the shooting pass stored no photon: no caustic reaches a diffuse surface");
        }
        empty_maps(c, config);
        return c;
    }
    const int slices = time_slices(scene, config);
    if (slices <= 1) {
        build_maps(c, scene, config, std::move(photons), groups, notices, interrupt);
        return c;
    }
    // Motion blur: the caches of each slice of the shutter, from the
    // photons whose paths' times fall in it (their group, ShootingPass),
    // their power over the slice's own paths (PhotonList::paths_by_slice);
    // c's own maps are the first slice's.
    if (notices) log_info("motion blur: caches for each of " + std::to_string(slices) + " slices of the shutter");
    c.time_slices.resize(static_cast<size_t>(slices));
    std::vector<PhotonList> parts =
        split_photons(photons, static_cast<size_t>(slices), [&](size_t i) -> size_t { return photons.photons.group(i); });
    const uint64_t emitted = photons.paths_emitted;
    const std::vector<uint64_t> by_slice = std::move(photons.paths_by_slice);
    CHECK(by_slice.size() == static_cast<size_t>(slices));  // the shooting pass counts them when shapes move
    if (notices && std::count(by_slice.begin(), by_slice.end(), uint64_t{0}) > 0) {
        log_warning(std::to_string(std::count(by_slice.begin(), by_slice.end(), uint64_t{0})) + " of the " +
                    std::to_string(slices) + " slices of the shutter got no photon path (" + std::to_string(emitted) +
                    " traced): camera samples at their times see no caustic; trace more photon paths or set fewer "
                    "slices (shoot.time_slices)");
    }
    photons = PhotonList();  // held once: in its slices now
    for (int k = 0; k < slices; ++k) {
        PhotonList& part = parts[static_cast<size_t>(k)];
        // Each slice's power over its own paths: the list's unit divides by
        // all the paths emitted.
        const uint64_t in_slice = by_slice[static_cast<size_t>(k)];
        if (in_slice == 0) part.photons = PhotonRecords();  // no path of this slice was traced
        part.photons.scale_power(in_slice > 0 ? static_cast<double>(emitted) / static_cast<double>(in_slice) : 1.0);
        CausticCaches& slice = c.time_slices[static_cast<size_t>(k)];
        slice.setup.by_shape = c.setup.by_shape;
        build_maps(slice, scene, config, std::move(part), groups, notices && k == 0, interrupt);
        if (k == 0 && slice.illum_maps) {
            // Every slice's maps have the first's texels: all of them must
            // fit in memory (each rank on this machine builds them).
            const double need = double(slices) * double(slice.illum_maps->memory_bytes());
            const double have = double(physical_memory_bytes()) / dist::local_size();
            if (have > 0.0 && need > 0.8 * have) {
                throw InputError(config.source, 0, "shoot.time_slices",
                                 std::to_string(slices) + " slices of the shutter need " + std::to_string(slices) +
                                     " illumination maps of " + std::to_string(slice.illum_maps->memory_bytes() >> 20) +
                                     " MiB each, more than the physical memory allows; use fewer slices, fewer texels "
                                     "(illummap.texels_per_unit, illummap.max_texels) or the photon map");
            }
        }
        c.index_seconds += slice.index_seconds;
        c.setup.photon_by_time.push_back(slice.photon_map.get());
        c.setup.illum_by_time.push_back(slice.illum_maps.get());
    }
    c.setup.photon_map = c.setup.photon_by_time.front();
    c.setup.illum_maps = c.setup.illum_by_time.front();
    return c;
}

}  // namespace caustica
