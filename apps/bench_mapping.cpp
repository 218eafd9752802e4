// bench_mapping: speed of the photon map (mapping/photon_map.h) on synthetic
// caustic maps, photons uniform on four planes of a 2 m room (floor, two
// walls, a tilted panel): kd-tree build time, k-nearest queries, and whole
// radiance estimates, each single-threaded. Memory per photon and the search
// radius are reported as counters.
//
//   bench_mapping --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <memory>
#include <vector>

#include "core/io/scene_loader.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "mapping/illumination_footprint.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"

namespace caustica {
namespace {

struct Plane {
    Vec3 origin, u, v, n;
};

const Plane kPlanes[] = {
    {{-1, 0, -1}, {2, 0, 0}, {0, 0, 2}, {0, 1, 0}},                                     // floor
    {{-1, 0, -1}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}},                                     // back wall
    {{-1, 0, -1}, {0, 0, 2}, {0, 2, 0}, {1, 0, 0}},                                     // side wall
    {{-0.5f, 0.3f, 0}, {1, 0.5f, 0}, {0, 0, 0.8f}, glm::normalize(Vec3(-0.5f, 1, 0))},  // panel
};

Vec3 point_on(const Plane& plane, Vec2 u) { return plane.origin + plane.u * u.x + plane.v * u.y; }

PhotonList make_photons(size_t n, uint64_t seed) {
    PhotonList list;
    list.photons.reserve(n);
    list.paths_emitted = 4 * n;
    Rng rng(seed);
    for (size_t i = 0; i < n; ++i) {
        const Plane& plane = kPlanes[rng.next_u32() % 4];
        Photon p;
        p.position = point_on(plane, rng.uniform2());
        p.normal = plane.n;
        p.wi = Frame(plane.n).to_world(sample_cosine_hemisphere(rng.uniform2()));
        p.power = Color(1.0f, 0.8f, 0.6f) * (1.0f / static_cast<float>(n));
        list.photons.push_back(p);
    }
    return list;
}

// Maps are built once per (size, leaf size) and kept for the whole run.
const PhotonMap& shared_map(size_t n, int leaf_size = PhotonMap::kDefaultLeafSize) {
    static std::map<std::pair<size_t, int>, std::unique_ptr<PhotonMap>> maps;
    auto& map = maps[{n, leaf_size}];
    if (!map) map = std::make_unique<PhotonMap>(make_photons(n, 7), leaf_size);
    return *map;
}

struct QueryPoint {
    Vec3 p, n;
};

std::vector<QueryPoint> make_queries(size_t count) {
    std::vector<QueryPoint> queries(count);
    Rng rng(99);
    for (QueryPoint& q : queries) {
        const Plane& plane = kPlanes[rng.next_u32() % 4];
        q.p = point_on(plane, rng.uniform2());
        q.n = plane.n;
    }
    return queries;
}

void report_map(benchmark::State& state, const PhotonMap& map) {
    state.counters["bytes_per_photon"] =
        static_cast<double>(map.memory_bytes()) / static_cast<double>(map.size());
}

// Build time (Morton ordering, encoding and the FLANN tree), one map per
// iteration.
void BM_Build(benchmark::State& state) {
    const PhotonList list = make_photons(static_cast<size_t>(state.range(0)), 1);
    double bytes_per_photon = 0.0;
    for (auto _ : state) {
        const PhotonMap map(list);
        bytes_per_photon =
            static_cast<double>(map.memory_bytes()) / static_cast<double>(map.size());
        benchmark::DoNotOptimize(map.size());
    }
    state.counters["bytes_per_photon"] = bytes_per_photon;
    state.counters["photons_per_second"] = benchmark::Counter(
        static_cast<double>(state.iterations() * state.range(0)), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Build)->Arg(100000)->Arg(1000000)->Arg(10000000)->Unit(benchmark::kMillisecond);

// k nearest on a 10^6-photon map, radius unbounded in effect.
void BM_Knn(benchmark::State& state) {
    const PhotonMap& map = shared_map(1000000);
    const std::vector<QueryPoint> queries = make_queries(1 << 14);
    const int k = static_cast<int>(state.range(0));
    PhotonQuery scratch(k);
    size_t i = 0;
    double r2 = 0.0;
    for (auto _ : state) {
        const auto found = map.knn(queries[i++ & (queries.size() - 1)].p, k, 1.0f, scratch);
        r2 += found.back().d2;
        benchmark::DoNotOptimize(found.data());
    }
    state.SetItemsProcessed(state.iterations());
    state.counters["mean_r"] = std::sqrt(r2 / static_cast<double>(state.iterations()));
    report_map(state, map);
}
BENCHMARK(BM_Knn)->Arg(16)->Arg(64)->Arg(256);

// The leaf size of the kd-tree against query speed and memory.
void BM_KnnLeafSize(benchmark::State& state) {
    const PhotonMap& map = shared_map(1000000, static_cast<int>(state.range(0)));
    const std::vector<QueryPoint> queries = make_queries(1 << 14);
    const int k = static_cast<int>(state.range(1));
    PhotonQuery scratch(k);
    size_t i = 0;
    for (auto _ : state) {
        const auto found = map.knn(queries[i++ & (queries.size() - 1)].p, k, 1.0f, scratch);
        benchmark::DoNotOptimize(found.data());
    }
    state.SetItemsProcessed(state.iterations());
    report_map(state, map);
}
BENCHMARK(BM_KnnLeafSize)
    ->ArgNames({"leaf", "k"})
    ->ArgsProduct({{8, 12, 16, 24, 32, 48, 64, 96, 128}, {16, 64, 256}});

// Whole estimate_radiance calls with the default [photonmap] configuration
// (k = 64, Epanechnikov, normal and plane tests) on a diffuse and on a Phong
// surface, on maps of 10^6 and 10^7 photons.
void BM_EstimateRadiance(benchmark::State& state) {
    const PhotonMap& map = shared_map(static_cast<size_t>(state.range(0)));
    const Material material = state.range(1) == 0
                                  ? Material(DiffuseBsdf{Color(0.75f)})
                                  : Material(PhongBsdf{Color(0.4f), Color(0.4f), 30.0f});
    const std::vector<QueryPoint> queries = make_queries(1 << 14);
    const PhotonMapConfig config;
    PhotonQuery scratch(config.k);
    const Vec3 wo_local = glm::normalize(Vec3(0.3f, 0.2f, 1.0f));
    size_t i = 0;
    double radius_sum = 0.0;
    for (auto _ : state) {
        const QueryPoint& q = queries[i++ & (queries.size() - 1)];
        float r = 0.0f;
        const Color L =
            map.estimate_radiance(q.p, q.n, Frame(q.n), wo_local, material, config, scratch, &r);
        radius_sum += r;
        benchmark::DoNotOptimize(L);
    }
    state.SetItemsProcessed(state.iterations());
    state.counters["mean_r"] = radius_sum / static_cast<double>(state.iterations());
}
BENCHMARK(BM_EstimateRadiance)
    ->ArgNames({"photons", "phong"})
    ->Args({1000000, 0})
    ->Args({1000000, 1})
    ->Args({10000000, 0});

// Illumination-map lookups: one diffuse 4 x 4 quad with 10^6 photons, random
// (u, v) fetches. Arg: texels per unit.
void BM_IllumMapLookup(benchmark::State& state) {
    const Scene scene = load_scene_from_string(R"(
        [camera]
        position = [0, 3, 3]
        look_at = [0, 0, 0]
        fov_y = 40
        resolution = [8, 8]
        [materials.floor]
        type = "diffuse"
        [[shapes]]
        type = "quad"
        material = "floor"
        vertices = [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]
    )", "bench.toml", ".");
    Rng rng(3);
    PhotonList list;
    for (int i = 0; i < 1000000; ++i) {
        Photon p;
        const Vec2 u = rng.uniform2();
        p.position = Vec3(4.0f * u.y - 2.0f, 0.0f, 4.0f * u.x - 2.0f);
        p.uv = u;
        p.normal = Vec3(0, 1, 0);
        p.wi = Vec3(0, 1, 0);
        p.power = Color(1e-6f);
        list.photons.push_back(p);
    }
    list.paths_emitted = list.photons.size();
    IllumMapConfig config;
    config.texels_per_unit = static_cast<float>(state.range(0));
    const IlluminationMaps maps(scene, list, config);
    std::vector<Vec2> queries(1 << 16);
    for (Vec2& q : queries) q = rng.uniform2();
    size_t i = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(maps.irradiance(0, 0, queries[i++ & 0xffff], SurfaceSide::Front));
    }
    state.SetItemsProcessed(state.iterations());
    state.counters["bytes_per_texel"] =
        static_cast<double>(maps.memory_bytes()) / static_cast<double>(maps.stats().texels);
}
BENCHMARK(BM_IllumMapLookup)->Arg(64)->Arg(256)->Arg(1024);

// One illumination-map footprint's weights and deposit on a parallelogram
// (a 2 x 2 floor at 256 texels per unit), as the build splats a band:
// footprints at random points just above the floor, visited in the order
// of their texel rows. Arg: the radius in texel spacings x 10.
void BM_FootprintSplat(benchmark::State& state) {
    using namespace illum_detail;
    BuildChart c = analytic_chart(QuadGeometry::make({-1, 0, -1}, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}));
    set_resolution(c, resolution_for(c, 256.0));
    const float r = static_cast<float>(state.range(0)) / 10.0f / 256.0f;
    Rng rng(5);
    std::vector<Vec3> points(1 << 14);
    for (Vec3& x : points) {
        const Vec2 u = rng.uniform2();
        x = Vec3(2.0f * u.x - 1.0f, 1e-4f * u.y, 0.25f * rng.uniform2().x);  // a band of rows
    }
    std::sort(points.begin(), points.end(), [](const Vec3& a, const Vec3& b) { return a.z < b.z; });
    std::vector<Color> texels(c.texels());
    FootprintWeights w;
    uint64_t visits = 0;
    size_t i = 0;
    for (auto _ : state) {
        const Vec3& x = points[i++ & 0x3fff];
        footprint_weights(c, x, r, KernelType::Epanechnikov, RowRange{0, kAllRows}, w);
        visits += w.count;
        if (w.mass > 0.0) deposit_weights(texels.data(), w, Color(1e-3f / float(w.mass)));
    }
    benchmark::DoNotOptimize(texels.data());
    state.SetItemsProcessed(state.iterations());
    state.counters["texels_per_footprint"] =
        static_cast<double>(visits) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_FootprintSplat)->Arg(17)->Arg(26)->Arg(45)->Arg(60)->Arg(90)->Arg(120);

}  // namespace
}  // namespace caustica

BENCHMARK_MAIN();
