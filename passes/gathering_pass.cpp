#include "passes/gathering_pass.h"

#include <tbb/blocked_range2d.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <sstream>

#include "core/error.h"
#include "core/sampler.h"
#include "core/scattering.h"

namespace caustica {

void GatherConfig::validate() const {
    if (spp < 1 || max_depth < 1 || rr_depth < 1 || tile_size < 4) {
        throw InputError("", 0, "gather",
                         "invalid gathering configuration: spp, max_depth and rr_depth must be "
                         ">= 1, tile_size >= 4");
    }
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

void GatherStats::accumulate(const GatherStats& later) {
    seconds += later.seconds;
    passes += later.passes;
    samples += later.samples;
    rays += later.rays;
    shadow_rays += later.shadow_rays;
    nonfinite_samples += later.nonfinite_samples;
    interrupted = interrupted || later.interrupted;
}

GatheringPass::GatheringPass(const Scene& scene, const GatherConfig& config,
                             const CausticSetup& caustics, uint64_t seed,
                             DiagnosticSet diagnostics)
    : scene_(scene), config_(config), caustics_(caustics), seed_(seed), diagnostics_(diagnostics) {
    config_.validate();
    CHECK(!caustics_.uses_photon_map() || caustics_.photon_map != nullptr);
    CHECK(!caustics_.uses_illum_maps() || caustics_.illum_maps != nullptr);
}

namespace {

}  // namespace

// Both ends of a shadow ray are offset off their surfaces (the light's toward
// the shaded point), so neither the receiver nor the emitter blocks it.
bool GatheringPass::shadow_ray_blocked(const SurfaceInteraction& si, const LightLiSample& ls,
                                       RayCounters& counters) const {
    const Ray from = scene_.spawn_ray(si, ls.wi);
    const Vec3 o = from.o;
    const Vec3 target =
        ls.delta ? ls.p_light : offset_ray_origin(ls.p_light, facing(ls.n_light, o - ls.p_light));
    const Vec3 d = target - o;
    const float dist = glm::length(d);
    if (dist == 0.0f) return false;
    counters.count(o, d / dist, dist, true, from.origin_shape);
    return scene_.occluded(o, d / dist, dist, from.origin_shape);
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

GatheringPass::MapLookup GatheringPass::add_map_caustics(const LookupVertex& v, const Color& beta,
                                                         GatherScratch& scratch,
                                                         PathContributions& out) const {
    const bool lookup = caustics_.lookup_all || v.diffuse_vertices == 1;
    const MapLookup used{lookup && caustics_.uses_photon_map(), lookup && caustics_.uses_illum_maps()};
    if (!lookup || material_albedo(v.material).is_black()) return used;
    // Photon paths have at least one bounce: a budget below 1 leaves none.
    PhotonSelection select;
    if (caustics_.path_depth_budget) select.max_bounces = config_.max_depth - v.events;
    if (used.photon_map && select.max_bounces >= 1) {
        const bool first = v.diffuse_vertices == 1;
        select.fixed_radius = first ? (caustics_.pixel_radius ? (*caustics_.pixel_radius)[v.pixel]
                                                              : 0.0f)
                                    : caustics_.deep_radius;
        float radius = 0.0f;
        const Color L = beta * caustics_.photon_map->estimate_radiance(
                                   v.si.sp.p, v.ng, v.frame, v.wo, v.material,
                                   caustics_.photon_map_config, scratch.photon_query, &radius,
                                   select);
        if (first) out.diag.radius = radius;
        if (caustics_.estimator == CausticEstimator::PhotonMap) out.add(PathClass::Caustic, L);
        if (caustics_.compare_photon_map) out.add(PathClass::CausticPhotonMap, L);
    }
    if (used.illum_map) {
        const SurfaceSide side = side_of(v.ng, v.frame.to_world(v.wo));
        const Color E =
            caustics_.illum_maps->irradiance(v.si.shape, v.si.primitive, v.si.sp.uv, side);
        const Color L = beta * diffuse_reflectance(v.material) * E * kInvPi;
        if (caustics_.estimator == CausticEstimator::IllumMap) out.add(PathClass::Caustic, L);
        if (caustics_.compare_illum_map) out.add(PathClass::CausticIllumMap, L);
    }
    return used;
}

void GatheringPass::record_diagnostics(const LookupVertex& v, GatherScratch& scratch,
                                       SampleDiagnostics& diag) const {
    if (diagnostics_.has(Diagnostic::Albedo)) diag.albedo = material_albedo(v.material);
    const SurfaceSide side = side_of(v.ng, v.frame.to_world(v.wo));
    if (diagnostics_.has(Diagnostic::IllumTexels) && caustics_.illum_maps) {
        const auto t =
            caustics_.illum_maps->texel_view(v.si.shape, v.si.primitive, v.si.sp.uv, side);
        diag.texels = t.E * (t.odd ? 0.75f : 1.0f);
    }
    if (diagnostics_.has(Diagnostic::PhotonDensity) && caustics_.photon_map) {
        const PhotonMapConfig& c = caustics_.photon_map_config;
        const Vec3 n = facing(v.ng, v.frame.to_world(v.wo));
        float r = 0.0f;
        caustics_.photon_map->estimate_irradiance(v.si.sp.p, n, c, scratch.photon_query, &r);
        const size_t count = PhotonMap::last_count(scratch.photon_query);
        // (k - 1) / (pi r^2) when the k-th photon set the radius (photon_map.h).
        const size_t carried = count >= static_cast<size_t>(c.k) ? count - 1 : count;
        if (r > 0.0f) diag.photon_density = static_cast<float>(carried) / (kPi * r * r);
    }
}

float GatheringPass::nee_selection_pmf(size_t light) const {
    return scene_.lights.size() <= kEveryLightLimit
               ? 1.0f
               : scene_.light_selection.discrete_pmf(light);
}

// One light sample, weighted by the power heuristic against BSDF sampling
// (which finds the same light with bsdf_pdf); `select_pmf` is the
// probability that this light was the one sampled.
Color GatheringPass::light_sample(const LookupVertex& v, const Vec3& wo_world, const Light& light,
                                  float select_pmf, float uc, Vec2 u, RayCounters& counters) const {
    const auto ls = sample_li(light, scene_, v.si.sp.p, uc, u);
    if (!ls || !(ls->pdf > 0.0f) || ls->Li.is_black()) return Color(0.0f);
    if (glm::dot(ls->wi, v.ng) * glm::dot(wo_world, v.ng) <= 0.0f) return Color(0.0f);
    const Vec3 wi = v.frame.to_local(ls->wi);
    const Color f = bsdf_f(v.material, v.wo, wi, TransportMode::Radiance) * abs_cos_theta(wi);
    if (f.is_black()) return Color(0.0f);
    if (shadow_ray_blocked(v.si, *ls, counters)) return Color(0.0f);
    const float light_pdf = select_pmf * ls->pdf;
    const float w = ls->delta ? 1.0f : power_heuristic(light_pdf, bsdf_pdf(v.material, v.wo, wi));
    return f * ls->Li * (w / light_pdf);
}

Color GatheringPass::estimate_direct(const LookupVertex& v, const Vec3& wo_world, float u_select,
                                     Vec2 u_light, PixelSampler& sampler,
                                     RayCounters& counters) const {
    const size_t n = scene_.lights.size();
    if (n == 0) return Color(0.0f);
    if (n > kEveryLightLimit) {
        float pmf = 0.0f, uc = 0.0f;
        const size_t li = scene_.light_selection.sample_discrete(u_select, &pmf, &uc);
        return light_sample(v, wo_world, scene_.lights[li], pmf, uc, u_light, counters);
    }
    Color L = light_sample(v, wo_world, scene_.lights[0], 1.0f, u_select, u_light, counters);
    for (size_t i = 1; i < n; ++i) {
        const float uc = sampler.get1d();
        const Vec2 u = sampler.get2d();
        L += light_sample(v, wo_world, scene_.lights[i], 1.0f, uc, u, counters);
    }
    return L;
}

PathContributions GatheringPass::sample_pixel(int px, int py, uint32_t index,
                                              GatherScratch& scratch) const {
    const size_t pixel = static_cast<size_t>(py) * scene_.camera.width + px;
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
        counters.count(ray.o, ray.d, kInfinity, false, ray.origin_shape);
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
                        nee_selection_pmf(static_cast<size_t>(shape.light)) *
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
            const LookupVertex v{*si, ng, frame, wo, material, diffuse_vertices, depth + 1, pixel};
            lookup = add_map_caustics(v, beta, scratch, out);
            if (diffuse_vertices == 1 && !diagnostics_.empty()) {
                record_diagnostics(v, scratch, out.diag);
            }
            const PathClass cls = diffuse_vertices == 1 ? PathClass::Direct : PathClass::Indirect;
            out.add(cls, beta * estimate_direct(v, -ray.d, u_light_select, u_light, sampler,
                                                counters));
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
        ray = scene_.spawn_ray(*si, wi);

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
    const bool timed = control.time_limit_seconds > 0.0 && control.pass_count == 0;
    const int planned =
        control.pass_count > 0 ? control.pass_count : (timed ? (1 << 24) : config_.spp);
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
                                PathContributions c = sample_pixel(
                                    x, y, static_cast<uint32_t>(control.first_pass + pass), local);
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
