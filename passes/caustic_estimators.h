// The estimators of the caustic paths L S+ D, listed once: the name that
// passes.toml (caustic.estimator, caustic.compare) and stats.json use, the
// layer its comparison goes into, the cache it looks up at a diffuse vertex
// (passes/caustic_caches.h) and the part of the BSDF that lookup covers.
// Everything that depends on the estimator (the configuration's checks, the
// caches built, the gathering pass's lookups and comparison layers) reads
// this table, and per-estimator values are arrays indexed by estimator
// (PerEstimator), so that an estimator is one enumerator and one row.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iterator>

namespace caustica {

// In table order (kCausticEstimatorTable).
enum class CausticEstimator : uint8_t { PhotonMap, IllumMap, PathTraced };

// The light cache an estimator looks up.
enum class CausticCache : uint8_t { None, PhotonMap, IllumMaps };

// The part of the BSDF at a diffuse vertex that an estimator's lookup there
// covers; the path tracer's own caustic through that vertex is kept for the
// rest (GatheringPass::path_traced_share).
enum class LookupCovers : uint8_t {
    Nothing,      // no lookup: the path tracer finds every caustic itself
    FullBsdf,     // photon map: photons reflected by the full BSDF
    DiffusePart,  // illumination maps: irradiance, reflected by the Lambertian part
};

struct CausticEstimatorInfo {
    CausticEstimator id;
    const char* name;   // in passes.toml and stats.json
    const char* layer;  // the comparison layer (caustic_layer in passes/film.h)
    CausticCache cache;
    LookupCovers covers;
};

inline constexpr CausticEstimatorInfo kCausticEstimatorTable[] = {
    {CausticEstimator::PhotonMap, "photonmap", "caustic_photonmap", CausticCache::PhotonMap,
     LookupCovers::FullBsdf},
    {CausticEstimator::IllumMap, "illummap", "caustic_illummap", CausticCache::IllumMaps,
     LookupCovers::DiffusePart},
    {CausticEstimator::PathTraced, "pathtraced", "caustic_pathtraced", CausticCache::None,
     LookupCovers::Nothing},
};
inline constexpr size_t kCausticEstimatorCount = std::size(kCausticEstimatorTable);

constexpr bool caustic_estimator_table_in_order() {
    for (size_t i = 0; i < kCausticEstimatorCount; ++i) {
        if (static_cast<size_t>(kCausticEstimatorTable[i].id) != i) return false;
    }
    return true;
}
static_assert(caustic_estimator_table_in_order(), "row i of the table is estimator i");

constexpr const CausticEstimatorInfo& estimator_info(CausticEstimator e) {
    return kCausticEstimatorTable[static_cast<size_t>(e)];
}
inline const char* estimator_name(CausticEstimator e) { return estimator_info(e).name; }

// Every estimator, in table order.
inline constexpr std::array<CausticEstimator, kCausticEstimatorCount> kCausticEstimators = [] {
    std::array<CausticEstimator, kCausticEstimatorCount> all{};
    for (size_t i = 0; i < kCausticEstimatorCount; ++i) all[i] = kCausticEstimatorTable[i].id;
    return all;
}();

// One value per estimator.
template <typename T>
struct PerEstimator {
    std::array<T, kCausticEstimatorCount> values{};
    T& operator[](CausticEstimator e) { return values[static_cast<size_t>(e)]; }
    const T& operator[](CausticEstimator e) const { return values[static_cast<size_t>(e)]; }
};
using EstimatorSet = PerEstimator<bool>;

}  // namespace caustica
