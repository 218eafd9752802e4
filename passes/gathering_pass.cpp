#include "passes/gathering_pass.h"

#include <tbb/blocked_range2d.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <sstream>

#include "core/sampler.h"
#include "core/scattering.h"

namespace caustica {

void GatherConfig::parse(const TomlTable& t) {
    // Range checks before narrowing, so that no value wraps into range.
    auto read = [&t](std::string_view key, int current, int64_t lo, int64_t hi) {
        const int64_t v = t.integer(key, current);
        if (v < lo || v > hi) {
            t.fail(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        }
        return static_cast<int>(v);
    };
    spp = read("spp", spp, 1, 1 << 24);
    max_depth = read("max_depth", max_depth, 1, 1024);
    rr_depth = read("rr_depth", rr_depth, 1, 1 << 20);
    tile_size = read("tile_size", tile_size, 4, 256);
    t.finish();
}

void GatherConfig::validate() const {
    if (spp < 1 || max_depth < 1 || rr_depth < 1 || tile_size < 4) {
        throw InputError("", 0, "gather", "invalid gathering configuration: " + to_toml());
    }
}

std::string GatherConfig::to_toml() const {
    std::ostringstream out;
    out << "[gather]\n"
        << "spp = " << spp << "\n"
        << "max_depth = " << max_depth << "\n"
        << "rr_depth = " << rr_depth << "\n"
        << "tile_size = " << tile_size << "\n";
    return out.str();
}

const char* estimator_name(CausticEstimator e) {
    switch (e) {
        case CausticEstimator::PathTraced: return "pathtraced";
        case CausticEstimator::PhotonMap: return "photonmap";
        case CausticEstimator::IllumMap: return "illummap";
    }
    return "?";
}

std::vector<PathClass> CausticSetup::extra_layers() const {
    std::vector<PathClass> out;
    if (compare_photon_map) out.push_back(PathClass::CausticPhotonMap);
    if (compare_illum_map) out.push_back(PathClass::CausticIllumMap);
    if (compare_path_traced) out.push_back(PathClass::CausticPathTraced);
    return out;
}

GatheringPass::GatheringPass(const Scene& scene, const GatherConfig& config,
                             const CausticSetup& caustics, uint64_t seed)
    : scene_(scene), config_(config), caustics_(caustics), seed_(seed) {
    config_.validate();
    CHECK(!caustics_.uses_photon_map() || caustics_.photon_map != nullptr);
    CHECK(!caustics_.uses_illum_maps() || caustics_.illum_maps != nullptr);
}

namespace {

}  // namespace

// Both ends of a shadow ray are offset off their surfaces (the light's toward
// the shaded point), so neither the receiver nor the emitter blocks it.
bool GatheringPass::shadow_ray_blocked(const Vec3& p, const Vec3& n_out, const LightLiSample& ls,
                                       RayCounters& counters) const {
    const Vec3 o = offset_ray_origin(p, n_out);
    const Vec3 target =
        ls.delta ? ls.p_light : offset_ray_origin(ls.p_light, facing(ls.n_light, o - ls.p_light));
    const Vec3 d = target - o;
    const float dist = glm::length(d);
    if (dist == 0.0f) return false;
    counters.count(o, d / dist, dist, true);
    return scene_.occluded(o, d / dist, dist);
}

namespace {

// The Lambertian part of a material, which is what an illumination map's
// irradiance reflects (radiance = rho / pi E).
Color diffuse_reflectance(const Material& m) {
    if (const auto* d = std::get_if<DiffuseBsdf>(&m)) return d->albedo;
    if (const auto* p = std::get_if<PhongBsdf>(&m)) return p->kd;
    return Color(0.0f);
}

}  // namespace

// The share of the path tracer's own caustic estimate (emission reached
// through specular vertices after the BSDF sample bs at a diffuse vertex) that
// a map does not cover: none for the photon map (it uses the full BSDF), the
// glossy lobe's share f_glossy / f of the sampled direction for the
// illumination maps (they hold the Lambertian part only), all without a map.
Color GatheringPass::path_traced_share(const MapLookup& lookup, CausticEstimator e,
                                       const Material& material, const BsdfSample& bs) const {
    if (e == CausticEstimator::PhotonMap && lookup.photon_map) return Color(0.0f);
    if (e == CausticEstimator::IllumMap && lookup.illum_map) {
        if (!std::holds_alternative<PhongBsdf>(material) || bs.f.is_black()) return Color(0.0f);
        const Color share = Color(1.0f) - diffuse_reflectance(material) * kInvPi / bs.f;
        return Color(std::clamp(share.r, 0.0f, 1.0f), std::clamp(share.g, 0.0f, 1.0f),
                     std::clamp(share.b, 0.0f, 1.0f));
    }
    return Color(1.0f);
}

GatheringPass::MapLookup GatheringPass::add_map_caustics(const SurfaceInteraction& si,
                                                         const Vec3& ng, const Frame& frame,
                                                         const Vec3& wo, const Material& material,
                                                         int diffuse_vertices, int events,
                                                         const Color& beta, GatherScratch& scratch,
                                                         PathContributions& out) const {
    const bool lookup = caustics_.lookup_all || diffuse_vertices == 1;
    const MapLookup used{lookup && caustics_.uses_photon_map(), lookup && caustics_.uses_illum_maps()};
    if (!lookup || material_albedo(material).is_black()) return used;
    // Photon paths have at least one bounce: a budget below 1 leaves none.
    const int max_bounces =
        caustics_.path_depth_budget ? config_.max_depth - events : PhotonMap::kAnyBounces;
    if (used.photon_map && max_bounces >= 1) {
        const Color L = beta * caustics_.photon_map->estimate_radiance(
                                   si.sp.p, ng, frame, wo, material, caustics_.photon_map_config,
                                   scratch.photon_query, nullptr, max_bounces);
        if (caustics_.estimator == CausticEstimator::PhotonMap) out.add(PathClass::Caustic, L);
        if (caustics_.compare_photon_map) out.add(PathClass::CausticPhotonMap, L);
    }
    if (used.illum_map) {
        const SurfaceSide side = side_of(ng, frame.to_world(wo));
        const Color E = caustics_.illum_maps->irradiance(si.shape, si.primitive, si.sp.uv, side);
        const Color L = beta * diffuse_reflectance(material) * E * kInvPi;
        if (caustics_.estimator == CausticEstimator::IllumMap) out.add(PathClass::Caustic, L);
        if (caustics_.compare_illum_map) out.add(PathClass::CausticIllumMap, L);
    }
    return used;
}

PathContributions GatheringPass::sample_pixel(int px, int py, uint32_t index,
                                              GatherScratch& scratch) const {
    RayCounters& counters = scratch.counters;
    PixelSampler sampler(static_cast<uint32_t>(px), static_cast<uint32_t>(py), index, seed_);
    PathContributions out;
    const Vec2 film = Vec2(px, py) + sampler.get2d();
    const Vec2 lens = sampler.get2d();
    Ray ray = scene_.camera.generate_ray(film, lens);

    Color beta(1.0f);
    float eta_scale = 1.0f;
    int diffuse_vertices = 0;          // D vertices so far on the camera path
    bool specular_since_diffuse = false;
    bool prev_specular = true;         // the camera counts as a delta "vertex"
    // Share of the path tracer's caustic kept at the last D vertex, for the
    // selected estimator and each compared map (path_traced_share).
    Color keep_selected(1.0f), keep_photon_map(1.0f), keep_illum_map(1.0f);
    MapLookup lookup;
    float prev_bsdf_pdf = 0.0f;
    Vec3 prev_p(0.0f);

    for (int depth = 0;; ++depth) {
        constexpr float kInfinity = std::numeric_limits<float>::infinity();
        counters.count(ray.o, ray.d, kInfinity, false);
        const auto si = scene_.intersect(ray, kInfinity);
        if (!si) break;
        const Shape& shape = scene_.shapes[si->shape];
        const Material& material = scene_.materials[shape.material];
        const Vec3 ng = si->sp.ng;

        beta *= segment_transmittance(material, ray.d, ng, si->t);

        // Emission found by the path (camera ray or BSDF sample).
        if (shape.light >= 0) {
            const auto& light = std::get<AreaLight>(scene_.lights[shape.light]);
            const Color Le = area_light_L(light, ng, -ray.d);
            if (!Le.is_black()) {
                float w = 1.0f;
                if (!prev_specular) {
                    const float light_pdf =
                        scene_.light_selection.discrete_pmf(shape.light) *
                        pdf_li(scene_.lights[shape.light], scene_, prev_p, si->sp.p, ng);
                    w = power_heuristic(prev_bsdf_pdf, light_pdf);
                }
                const Color L = beta * Le * w;
                if (diffuse_vertices == 0) {
                    out.add(PathClass::Emission, L);
                } else if (!specular_since_diffuse) {
                    out.add(diffuse_vertices == 1 ? PathClass::Direct : PathClass::Indirect, L);
                } else {
                    // L S+ D ...: the path tracer's own caustic estimate, kept
                    // for the part no map covered at that diffuse vertex.
                    out.add(PathClass::Caustic, L * keep_selected);
                    if (caustics_.compare_path_traced) out.add(PathClass::CausticPathTraced, L);
                    if (caustics_.compare_photon_map) {
                        out.add(PathClass::CausticPhotonMap, L * keep_photon_map);
                    }
                    if (caustics_.compare_illum_map) {
                        out.add(PathClass::CausticIllumMap, L * keep_illum_map);
                    }
                }
            }
        }
        if (depth >= config_.max_depth) break;

        const Frame frame(si->sp.ns);
        const Vec3 wo = frame.to_local(-ray.d);
        const float u_light_select = sampler.get1d();
        const Vec2 u_light = sampler.get2d();
        const float u_bsdf_lobe = sampler.get1d();
        const Vec2 u_bsdf = sampler.get2d();
        const float u_rr = sampler.get1d();

        const bool diffuse_vertex = !is_specular(material);
        if (diffuse_vertex) {
            ++diffuse_vertices;
            specular_since_diffuse = false;
            lookup = add_map_caustics(*si, ng, frame, wo, material, diffuse_vertices, depth + 1,
                                      beta, scratch, out);
            // Next-event estimation.
            float select_pmf = 0.0f, u_light_c = 0.0f;
            if (!scene_.lights.empty()) {
                const size_t li =
                    scene_.light_selection.sample_discrete(u_light_select, &select_pmf, &u_light_c);
                const Light& light = scene_.lights[li];
                const auto ls = sample_li(light, scene_, si->sp.p, u_light_c, u_light);
                if (ls && ls->pdf > 0.0f && !ls->Li.is_black() &&
                    glm::dot(ls->wi, ng) * glm::dot(-ray.d, ng) > 0.0f) {
                    const Vec3 wi = frame.to_local(ls->wi);
                    const Color f = bsdf_f(material, wo, wi, TransportMode::Radiance) *
                                    abs_cos_theta(wi);
                    if (!f.is_black()) {
                        if (!shadow_ray_blocked(si->sp.p, facing(ng, ls->wi), *ls, counters)) {
                            const float light_pdf = select_pmf * ls->pdf;
                            const float w =
                                ls->delta ? 1.0f
                                          : power_heuristic(light_pdf, bsdf_pdf(material, wo, wi));
                            const PathClass cls =
                                diffuse_vertices == 1 ? PathClass::Direct : PathClass::Indirect;
                            out.add(cls, beta * f * ls->Li * (w / light_pdf));
                        }
                    }
                }
            }
        }

        // Continue the path by sampling the BSDF.
        const auto bs = bsdf_sample(material, wo, u_bsdf_lobe, u_bsdf, TransportMode::Radiance);
        if (!bs || bs->pdf <= 0.0f || bs->f.is_black()) break;
        const Vec3 wi = frame.to_world(bs->wi);
        if (!leaves_on_its_side(-ray.d, wi, ng, bs->is_transmission())) break;
        if (diffuse_vertex) {
            keep_selected = path_traced_share(lookup, caustics_.estimator, material, *bs);
            keep_photon_map = path_traced_share(lookup, CausticEstimator::PhotonMap, material, *bs);
            keep_illum_map = path_traced_share(lookup, CausticEstimator::IllumMap, material, *bs);
        }
        beta *= bs->f * (abs_cos_theta(bs->wi) / bs->pdf);
        if (bs->is_specular()) {
            specular_since_diffuse = true;
        }
        if (bs->is_transmission()) eta_scale *= sqr(bs->eta);
        prev_specular = bs->is_specular();
        prev_bsdf_pdf = bs->pdf;
        prev_p = si->sp.p;
        ray = Ray{offset_ray_origin(si->sp.p, facing(ng, wi)), wi};

        // Russian roulette on the throughput (with the radiance scaling by
        // eta^2 removed, as pbrt-v4 does).
        if (depth + 1 >= config_.rr_depth && !survive_roulette(beta * eta_scale, u_rr, &beta)) break;
        if (!beta.is_finite()) break;
    }
    return out;
}

GatherStats GatheringPass::render(Film& film, const RenderControl& control) const {
    using clock = std::chrono::steady_clock;
    const auto start = clock::now();
    const int w = film.width(), h = film.height(), ts = config_.tile_size;
    const bool timed = control.time_limit_seconds > 0.0;
    const int planned = timed ? (1 << 24) : config_.spp;
    tbb::enumerable_thread_specific<GatherScratch> scratch;
    GatherStats stats;
    double last_pass_seconds = 0.0;
    for (int pass = 0; pass < planned; ++pass) {
        const auto pass_start = clock::now();
        tbb::parallel_for(
            tbb::blocked_range2d<int>(0, (h + ts - 1) / ts, 1, 0, (w + ts - 1) / ts, 1),
            [&](const tbb::blocked_range2d<int>& r) {
                GatherScratch& local = scratch.local();
                for (int ty = r.rows().begin(); ty < r.rows().end(); ++ty) {
                    for (int tx = r.cols().begin(); tx < r.cols().end(); ++tx) {
                        if (control.interrupt && control.interrupt->load()) return;
                        for (int y = ty * ts; y < std::min(h, (ty + 1) * ts); ++y) {
                            for (int x = tx * ts; x < std::min(w, (tx + 1) * ts); ++x) {
                                PathContributions c =
                                    sample_pixel(x, y, static_cast<uint32_t>(pass), local);
                                bool finite = true;
                                for (const Color& v : c.L) finite = finite && v.is_finite();
                                if (!finite) {
                                    // Counted and reported; never written to the image.
                                    c = PathContributions{};
                                    ++local.nonfinite;
                                }
                                film.add_sample(x, y, c);
                            }
                        }
                    }
                }
            });
        const double elapsed = std::chrono::duration<double>(clock::now() - start).count();
        last_pass_seconds = std::chrono::duration<double>(clock::now() - pass_start).count();
        if (control.interrupt && control.interrupt->load()) {
            stats.interrupted = true;
            break;
        }
        stats.passes = pass + 1;
        if (control.progress) {
            const double frac = timed ? std::min(1.0, elapsed / control.time_limit_seconds)
                                      : static_cast<double>(pass + 1) / planned;
            control.progress(pass + 1, timed ? 0 : planned, elapsed, frac);
        }
        // Stop when one more pass would, on average, end farther past the
        // limit than stopping now ends before it.
        if (timed && elapsed + 0.5 * last_pass_seconds >= control.time_limit_seconds) break;
    }
    for (const GatherScratch& c : scratch) {
        stats.rays += c.counters.rays;
        stats.shadow_rays += c.counters.shadow_rays;
        stats.nonfinite_samples += c.nonfinite;
    }
    stats.samples = film.total_samples();
    stats.seconds = std::chrono::duration<double>(clock::now() - start).count();
    return stats;
}

}  // namespace caustica
