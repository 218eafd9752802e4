#include "passes/gathering_pass.h"

#include <tbb/blocked_range2d.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <sstream>

#include "core/distributed.h"
#include "core/error.h"
#include "core/sampler.h"
#include "core/rng.h"
#include "core/scattering.h"
#include "passes/render_schedule.h"

namespace caustica {

namespace {
// The key of the camera samples' times (time_sample).
constexpr uint64_t kTimeStream = 0x74696d65ULL;  // "time"
}  // namespace

void GatherConfig::validate() const {
    if (spp < 1 || max_depth < 1 || rr_depth < 1 || tile_size < 4) {
        throw InputError("", 0, "gather",
                         "invalid gathering configuration: spp, max_depth and rr_depth must be "
                         ">= 1, tile_size >= 4");
    }
}

bool CausticSetup::uses(CausticEstimator e) const {
    return estimator == e || compare[e] || std::find(by_shape.begin(), by_shape.end(), e) != by_shape.end();
}

bool CausticSetup::uses(CausticCache c) const {
    for (const CausticEstimator e : kCausticEstimators) {
        if (uses(e) && estimator_info(e).cache == c) return true;
    }
    return false;
}

void GatherStats::accumulate(const GatherStats& later) {
    seconds += later.seconds;
    passes += later.passes;
    samples += later.samples;
    rays += later.rays;
    shadow_rays += later.shadow_rays;
    nonfinite_samples += later.nonfinite_samples;
    interrupted = interrupted || later.interrupted;
    cut = cut || later.cut;
}

GatheringPass::GatheringPass(const Scene& scene, const GatherConfig& config,
                             const CausticSetup& caustics, uint64_t seed,
                             DiagnosticSet diagnostics)
    : scene_(scene), config_(config), caustics_(caustics), seed_(seed), diagnostics_(diagnostics),
      motion_(scene.has_motion()) {
    config_.validate();
    for (size_t l = 0; l < scene.lights.size(); ++l) {
        if (is_infinite(scene.lights[l])) infinite_lights_.push_back(static_cast<uint32_t>(l));
    }
    pixel_angle_ = 2.0f * scene.camera.tan_half_fov / static_cast<float>(std::max(1, scene.camera.height));
    CHECK(!caustics_.uses(CausticCache::PhotonMap) || caustics_.photon_map != nullptr);
    CHECK(!caustics_.uses(CausticCache::IllumMaps) || caustics_.illum_maps != nullptr);
    CHECK(caustics_.group_count == 0 || caustics_.group_of_light.size() == scene.lights.size());
    CHECK(caustics_.illum_by_group.empty() || caustics_.illum_by_group.size() == caustics_.group_count);
    // Spectral paths read the spectra Scene::finalize makes.
    CHECK(!config_.spectral || (scene.material_spectra.size() == scene.materials.size() &&
                                scene.light_spectra.size() == scene.lights.size()));
}

// Both ends of a shadow ray are offset off their surfaces (the light's toward
// the shaded point), so neither the receiver nor the emitter blocks it.
bool GatheringPass::shadow_ray_blocked(const SurfaceInteraction& si, const LightLiSample& ls,
                                       RayCounters& counters) const {
    const Ray from = scene_.spawn_ray(si, ls.wi);
    const Vec3 o = from.o;
    if (ls.infinite) {
        constexpr float kInfinity = std::numeric_limits<float>::infinity();
        counters.count(o, ls.wi, kInfinity, true, from.origin_shape, si.time);
        return scene_.occluded(o, ls.wi, kInfinity, from.origin_shape, si.time);
    }
    const Vec3 target =
        ls.delta ? ls.p_light : offset_ray_origin(ls.p_light, facing(ls.n_light, o - ls.p_light));
    const Vec3 d = target - o;
    const float dist = glm::length(d);
    if (dist == 0.0f) return false;
    counters.count(o, d / dist, dist, true, from.origin_shape, si.time);
    return scene_.occluded(o, d / dist, dist, from.origin_shape, si.time);
}

// The share of the path tracer's own caustic estimate (emission reached
// through specular vertices after the BSDF sample bs at a diffuse vertex) that
// the estimator's lookup there did not cover: none for the photon map (it uses
// the full BSDF), the glossy lobe's share f_glossy / f of the sampled
// direction for the illumination maps (they hold the Lambertian part only),
// all without a lookup.
Color GatheringPass::path_traced_share(const EstimatorSet& looked_up, CausticEstimator e,
                                       const Material& material, const BsdfSample& bs) const {
    if (!looked_up[e]) return Color(1.0f);
    switch (estimator_info(e).covers) {
        case LookupCovers::FullBsdf: return Color(0.0f);
        case LookupCovers::DiffusePart: {
            if (!std::holds_alternative<PhongBsdf>(material) || bs.f.is_black()) return Color(0.0f);
            const Color share = Color(1.0f) - diffuse_reflectance(material) * kInvPi / bs.f;
            return Color(std::clamp(share.r, 0.0f, 1.0f), std::clamp(share.g, 0.0f, 1.0f),
                         std::clamp(share.b, 0.0f, 1.0f));
        }
        case LookupCovers::Nothing: break;
    }
    return Color(1.0f);
}

std::optional<Color> GatheringPass::photon_map_caustic(const LookupVertex& v, const Color& beta,
                                                       GatherScratch& scratch, SampleDiagnostics& diag,
                                                       std::span<Color> parts) const {
    // Photon paths have at least one bounce: a budget below 1 leaves none.
    PhotonSelection select;
    if (caustics_.path_depth_budget) select.max_bounces = config_.max_depth - v.events;
    if (select.max_bounces < 1) return std::nullopt;
    const bool first = v.diffuse_vertices == 1;
    select.fixed_radius = first ? (caustics_.pixel_radius ? (*caustics_.pixel_radius)[v.pixel]
                                                          : 0.0f)
                                : caustics_.deep_radius;
    float radius = 0.0f;
    const Color L = beta * photon_map_at(v.si.time)->estimate_radiance(
                               v.si.sp.p, v.ng, v.frame, v.wo, v.lookup_material,
                               caustics_.photon_map_config, scratch.photon_query, &radius, select,
                               parts);
    for (Color& part : parts) part = beta * part;
    if (first) diag.radius = radius;
    return L;
}

Color GatheringPass::illum_map_caustic(const LookupVertex& v, const Color& beta,
                                       std::span<Color> parts) const {
    const SurfaceSide side = side_of(v.ng, v.frame.to_world(v.wo));
    const Color E = illum_maps_at(v.si.time)->irradiance(v.si.shape, v.si.primitive, v.si.sp.uv, side);
    const Color rho = diffuse_reflectance(v.lookup_material);
    if (!parts.empty() && !caustics_.illum_by_group.empty()) {
        for (size_t g = 0; g < parts.size(); ++g) {
            const IlluminationMaps* m = caustics_.illum_by_group[g];
            if (m) parts[g] = beta * rho * m->irradiance(v.si.shape, v.si.primitive, v.si.sp.uv, side) * kInvPi;
        }
    }
    return beta * rho * E * kInvPi;
}

std::optional<Color> GatheringPass::map_caustic(CausticCache cache, const LookupVertex& v,
                                                const Color& beta, GatherScratch& scratch,
                                                SampleDiagnostics& diag, std::span<Color> parts) const {
    switch (cache) {
        case CausticCache::PhotonMap: return photon_map_caustic(v, beta, scratch, diag, parts);
        case CausticCache::IllumMaps: return illum_map_caustic(v, beta, parts);
        case CausticCache::None: break;
    }
    return std::nullopt;
}

EstimatorSet GatheringPass::add_map_caustics(const LookupVertex& v, CausticEstimator selected,
                                             const Color& beta, GatherScratch& scratch,
                                             PathContributions& out) const {
    const bool lookup = caustics_.lookup_all || v.diffuse_vertices == 1;
    EstimatorSet used;
    for (const CausticEstimator e : kCausticEstimators) {
        used[e] = lookup && estimator_info(e).cache != CausticCache::None &&
                  (selected == e || caustics_.compare[e]);
    }
    if (!lookup || material_albedo(v.material).is_black()) return used;
    for (const CausticEstimator e : kCausticEstimators) {
        if (!used[e]) continue;
        // The selected estimator's shares by light group, when there are groups.
        const std::span<Color> parts =
            selected == e && !out.groups.empty() ? scratch.zeroed_parts(caustics_.group_count) : std::span<Color>();
        auto L = map_caustic(estimator_info(e).cache, v, v.wl ? Color(1.0f) : beta, scratch, out.diag, parts);
        if (!L) continue;
        if (v.wl) L = cache_to_film(beta, *v.wl, *L);
        if (selected == e) out.add(PathClass::Caustic, *L);
        if (caustics_.compare[e]) out.add(caustic_layer(e), *L);
        for (size_t g = 0; g < parts.size(); ++g) {
            if (parts[g].is_black()) continue;
            out.add_group(PathClass::Caustic, g, v.wl ? cache_to_film(beta, *v.wl, parts[g]) : parts[g]);
        }
    }
    return used;
}

void GatheringPass::record_diagnostics(const LookupVertex& v, GatherScratch& scratch,
                                       SampleDiagnostics& diag) const {
    if (diagnostics_.has(Diagnostic::Albedo)) {
        diag.albedo = material_albedo(scene_.textured(scene_.shapes[v.si.shape].material)
                                          ? scene_.textured_material(v.si, 0.0f)
                                          : scene_.material_of(v.si));
    }
    const SurfaceSide side = side_of(v.ng, v.frame.to_world(v.wo));
    if (diagnostics_.has(Diagnostic::IllumTexels) && caustics_.illum_maps) {
        const auto t =
            illum_maps_at(v.si.time)->texel_view(v.si.shape, v.si.primitive, v.si.sp.uv, side);
        diag.texels = t.E * (t.odd ? 0.75f : 1.0f);
    }
    if (diagnostics_.has(Diagnostic::PhotonDensity) && caustics_.photon_map) {
        const PhotonMapConfig& c = caustics_.photon_map_config;
        const Vec3 n = facing(v.ng, v.frame.to_world(v.wo));
        float r = 0.0f;
        photon_map_at(v.si.time)->estimate_irradiance(v.si.sp.p, n, c, scratch.photon_query, &r);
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
Color GatheringPass::light_sample(const LookupVertex& v, const Vec3& wo_world, size_t light,
                                  float select_pmf, float uc, Vec2 u, RayCounters& counters) const {
    const auto ls = sample_li(scene_.lights[light], scene_.shapes, v.si.sp.p, uc, u);
    if (!ls || !(ls->pdf > 0.0f) || ls->Li.is_black()) return Color(0.0f);
    if (glm::dot(ls->wi, v.ng) * glm::dot(wo_world, v.ng) <= 0.0f) return Color(0.0f);
    const Vec3 wi = v.frame.to_local(ls->wi);
    const Color f = bsdf_f(v.material, v.wo, wi, TransportMode::Radiance) * abs_cos_theta(wi);
    if (f.is_black()) return Color(0.0f);
    if (shadow_ray_blocked(v.si, *ls, counters)) return Color(0.0f);
    const float light_pdf = select_pmf * ls->pdf;
    const float w = ls->delta ? 1.0f : power_heuristic(light_pdf, bsdf_pdf(v.material, v.wo, wi));
    if (v.wl) {
        // An environment's or a textured emitter's radiance is RGB that
        // varies: a smooth spectrum of its XYZ (rgb_radiance_rgb); the
        // other lights' spectra are their own.
        if (emits_varying_rgb(scene_.lights[light])) {
            return rgb_radiance_rgb(v.beta * f * (w / light_pdf), ls->Li, *v.wl);
        }
        return emitted_rgb(v.beta * f * (ls->Li.luminance() * (w / light_pdf)), scene_.light_spectra[light],
                           *v.wl);
    }
    return f * ls->Li * (w / light_pdf);
}

Color GatheringPass::estimate_direct(const LookupVertex& v, const Vec3& wo_world, float u_select,
                                     Vec2 u_light, PixelSampler& sampler, RayCounters& counters,
                                     std::span<Color> by_group) const {
    const size_t n = scene_.lights.size();
    if (n == 0) return Color(0.0f);
    const auto share = [&](size_t light, const Color& L) {
        if (!by_group.empty()) by_group[group_of(light)] += L;
        return L;
    };
    if (n > kEveryLightLimit) {
        float pmf = 0.0f, uc = 0.0f;
        const size_t li = scene_.light_selection.sample_discrete(u_select, &pmf, &uc);
        return share(li, light_sample(v, wo_world, li, pmf, uc, u_light, counters));
    }
    Color L = share(0, light_sample(v, wo_world, 0, 1.0f, u_select, u_light, counters));
    for (size_t i = 1; i < n; ++i) {
        const float uc = sampler.get1d();
        const Vec2 u = sampler.get2d();
        L += share(i, light_sample(v, wo_world, i, 1.0f, uc, u, counters));
    }
    return L;
}

Color GatheringPass::cache_to_film(const Color& beta, const PathWavelengths& wl, const Color& estimate) {
    if (wl.flat(beta)) return xyz_to_rgb(estimate) * beta.r;
    return xyz_to_rgb(wl.to_xyz(beta * xyz_metamer(estimate, wl)));
}

struct GatheringPass::PathState {
    PathState(const Ray& r, size_t px) : ray(r), pixel(px) { keep.values.fill(Color(1.0f)); }
    Ray ray;
    size_t pixel;  // y * width + x
    Color beta{1.0f};
    float eta_scale = 1.0f;
    int diffuse_vertices = 0;  // D vertices so far on the camera path
    bool specular_since_diffuse = false;
    bool prev_specular = true;  // the camera counts as a delta "vertex"
    // Share of the path tracer's caustic kept at the last D vertex, for each
    // estimator (path_traced_share), and the estimators looked up there.
    PerEstimator<Color> keep;
    EstimatorSet looked_up;
    CausticEstimator selected = CausticEstimator::PathTraced;  // at the last D vertex
    float prev_bsdf_pdf = 0.0f;
    Vec3 prev_p{0.0f};
    float path_length = 0.0f;  // from the camera, for the texture footprint
    PathWavelengths wl;  // spectral rendering only
    const PathWavelengths* spectral = nullptr;  // &wl when spectral
};

struct GatheringPass::VertexSamples {
    float light_select;
    Vec2 light;
    float bsdf_lobe;
    Vec2 bsdf;
    float rr;
};

void GatheringPass::add_emission(const PathState& s, const SurfaceInteraction& si,
                                 PathContributions& out) const {
    const Shape& shape = scene_.shapes[si.shape];
    if (shape.light < 0) return;
    const Vec3& ng = si.sp.ng;
    const auto& light = std::get<AreaLight>(scene_.lights[shape.light]);
    const Color Le = area_light_L(light, ng, -s.ray.d, si.sp.uv);
    if (Le.is_black()) return;
    float w = 1.0f;
    if (!s.prev_specular) {
        const float light_pdf = nee_selection_pmf(static_cast<size_t>(shape.light)) *
                                pdf_li(scene_.lights[shape.light], scene_.shapes, s.prev_p,
                                       si.sp.p, ng);
        w = power_heuristic(s.prev_bsdf_pdf, light_pdf);
    }
    add_emitted(s, static_cast<size_t>(shape.light), Le, w, out);
}

void GatheringPass::add_escaped(const PathState& s, PathContributions& out) const {
    for (const uint32_t l : infinite_lights_) {
        const Color Le = infinite_radiance(scene_.lights[l], s.ray.d);
        if (Le.is_black()) continue;
        float w = 1.0f;
        if (!s.prev_specular) {
            const float light_pdf = nee_selection_pmf(l) * pdf_li_infinite(scene_.lights[l], s.ray.d);
            w = power_heuristic(s.prev_bsdf_pdf, light_pdf);
        }
        add_emitted(s, l, Le, w, out);
    }
}

void GatheringPass::add_emitted(const PathState& s, size_t light, const Color& Le, float w,
                                PathContributions& out) const {
    // Spectral: the throughput times the luminance; the emitter's spectrum
    // is applied as the film's value is made (emitted_rgb). An
    // environment's RGB varies with direction: the throughput alone, and
    // the film's value through a smooth spectrum of Le (rgb_radiance_rgb).
    const bool rgb_varying = s.spectral && emits_varying_rgb(scene_.lights[light]);
    const Color L = !s.spectral ? s.beta * Le * w : rgb_varying ? s.beta * w : s.beta * (Le.luminance() * w);
    const auto film = [&](const Color& v) {
        if (!s.spectral) return v;
        return rgb_varying ? rgb_radiance_rgb(v, Le, *s.spectral)
                           : emitted_rgb(v, scene_.light_spectra[light], *s.spectral);
    };
    // With light groups, each term is also its light's group's.
    const auto add = [&](PathClass c, const Color& v) {
        out.add(c, v);
        if (!out.groups.empty()) out.add_group(c, group_of(light), v);
    };
    if (s.diffuse_vertices == 0) {
        add(PathClass::Emission, film(L));
    } else if (!s.specular_since_diffuse) {
        add(s.diffuse_vertices == 1 ? PathClass::Direct : PathClass::Indirect, film(L));
    } else {
        // L S+ D ...: the path tracer's own caustic estimate, kept for the
        // part no lookup covered at that diffuse vertex.
        add(PathClass::Caustic, film(L * s.keep[s.selected]));
        for (const CausticEstimator e : kCausticEstimators) {
            if (caustics_.compare[e]) out.add(caustic_layer(e), film(L * s.keep[e]));
        }
    }
}

void GatheringPass::shade_diffuse_vertex(PathState& s, const LookupVertex& v,
                                         const VertexSamples& u, PixelSampler& sampler,
                                         GatherScratch& scratch, PathContributions& out) const {
    s.selected = caustics_.selected(v.si.shape);
    s.looked_up = add_map_caustics(v, s.selected, s.beta, scratch, out);
    if (v.diffuse_vertices == 1 && !diagnostics_.empty()) record_diagnostics(v, scratch, out.diag);
    const PathClass cls = v.diffuse_vertices == 1 ? PathClass::Direct : PathClass::Indirect;
    const std::span<Color> parts = out.groups.empty() ? std::span<Color>() : scratch.zeroed_parts(caustics_.group_count);
    const Color direct =
        estimate_direct(v, -s.ray.d, u.light_select, u.light, sampler, scratch.counters, parts);
    out.add(cls, s.spectral ? direct : s.beta * direct);
    for (size_t g = 0; g < parts.size(); ++g) {
        if (!parts[g].is_black()) out.add_group(cls, g, s.spectral ? parts[g] : s.beta * parts[g]);
    }
}

bool GatheringPass::continue_path(PathState& s, const LookupVertex& v, const VertexSamples& u,
                                  bool diffuse_vertex) const {
    const auto bs = bsdf_sample(v.material, v.wo, u.bsdf_lobe, u.bsdf, TransportMode::Radiance);
    if (!bs || bs->pdf <= 0.0f || bs->f.is_black()) return false;
    const Vec3 wi = v.frame.to_world(bs->wi);
    if (!leaves_on_its_side(-s.ray.d, wi, v.ng, bs->is_transmission())) return false;
    if (diffuse_vertex) {
        for (const CausticEstimator e : kCausticEstimators) {
            s.keep[e] = path_traced_share(s.looked_up, e, v.material, *bs);
        }
    }
    s.beta *= bs->f * (abs_cos_theta(bs->wi) / bs->pdf);
    if (bs->is_specular()) s.specular_since_diffuse = true;
    if (bs->is_transmission()) s.eta_scale *= sqr(bs->eta);
    s.prev_specular = bs->is_specular();
    s.prev_bsdf_pdf = bs->pdf;
    s.prev_p = v.si.sp.p;
    s.ray = scene_.spawn_ray(v.si, wi);
    // Russian roulette on the throughput (with the radiance scaling by
    // eta^2 removed, as pbrt-v4 does), after rr_depth scattering events.
    if (v.events >= config_.rr_depth && !survive_roulette(s.beta * s.eta_scale, u.rr, &s.beta)) {
        return false;
    }
    return s.beta.is_finite();
}

bool GatheringPass::extend_path(PathState& s, const SurfaceInteraction& si, const Material& material,
                                int depth, PixelSampler& sampler, GatherScratch& scratch,
                                PathContributions& out) const {
    const Frame frame(si.sp.ns);
    const Vec3 wo = frame.to_local(-s.ray.d);
    VertexSamples u;
    u.light_select = sampler.get1d();
    u.light = sampler.get2d();
    u.bsdf_lobe = sampler.get1d();
    u.bsdf = sampler.get2d();
    u.rr = sampler.get1d();
    const bool diffuse_vertex = !is_specular(material);
    if (diffuse_vertex) {
        ++s.diffuse_vertices;
        s.specular_since_diffuse = false;
    }
    const Material& lookup_material =
        s.spectral ? scene_.material_spectra[scene_.shapes[si.shape].material].lookup_material
                   : material;
    const LookupVertex v{si, si.sp.ng, frame, wo, material, lookup_material, s.spectral, s.beta,
                         s.diffuse_vertices, depth + 1, s.pixel};
    if (diffuse_vertex) shade_diffuse_vertex(s, v, u, sampler, scratch, out);
    return continue_path(s, v, u, diffuse_vertex);
}

PathContributions GatheringPass::sample_pixel(int px, int py, uint32_t index,
                                              GatherScratch& scratch) const {
    PixelSampler sampler(static_cast<uint32_t>(px), static_cast<uint32_t>(py), index, seed_);
    PathContributions out;
    if (caustics_.group_count > 0) {
        scratch.group_sums.assign(2 * caustics_.group_count, Color(0.0f));
        scratch.group_parts.resize(caustics_.group_count);
        out.groups = scratch.group_sums;
    }
    const Vec2 film = Vec2(px, py) + sampler.get2d();
    const Vec2 lens = sampler.get2d();
    const float u_wavelength = config_.spectral ? sampler.get1d() : 0.0f;
    // Motion blur: the sample's time over the shutter, stratified over the
    // pixel's samples and uncorrelated with their other dimensions
    // (time_sample); it takes no dimension of the sampler, so the rest of
    // the path draws what it would in a still scene.
    const float time = motion_ ? time_sample(index, hash_values(seed_, kTimeStream, px, py)) : 0.0f;
    PathState s(scene_.camera.generate_ray(film, lens, time), static_cast<size_t>(py) * scene_.camera.width + px);
    if (config_.spectral) {
        s.wl = PathWavelengths::sample(u_wavelength);
        s.spectral = &s.wl;
    }
    Material resolved;      // the hit's material at the path's wavelengths
    Material textured_rgb;  // the hit's material with its textures looked up
    for (int depth = 0;; ++depth) {
        constexpr float kInfinity = std::numeric_limits<float>::infinity();
        scratch.counters.count(s.ray.o, s.ray.d, kInfinity, false, s.ray.origin_shape, s.ray.time);
        const auto si = scene_.intersect(s.ray, kInfinity);
        if (!si) {
            if (!infinite_lights_.empty()) add_escaped(s, out);
            break;
        }
        if (depth == 0) {
            // Compositing: coverage (every image's alpha), and the shading
            // normal toward the camera and the depth where asked for.
            out.diag.hit = true;
            if (diagnostics_.has(Diagnostic::Normal)) {
                out.diag.normal = glm::dot(si->sp.ns, s.ray.d) > 0.0f ? -si->sp.ns : si->sp.ns;
            }
            if (diagnostics_.has(Diagnostic::Depth)) {
                out.diag.depth = glm::dot(si->sp.p - scene_.camera.position, scene_.camera.forward);
            }
        }
        const Material* material = &scene_.material_of(*si);
        const uint32_t material_index = scene_.shapes[si->shape].material;
        s.path_length += si->t;
        const bool textured = scene_.textured(material_index);
        if (textured) {
            // Filtered over the ray cone's width at the hit (the path's
            // length times a pixel's angle).
            textured_rgb = scene_.textured_material(*si, s.path_length * pixel_angle_);
        }
        bool dispersive = false;
        if (s.spectral) {
            resolved = at_wavelengths(*material, scene_.material_spectra[material_index], s.wl, &dispersive);
            if (textured) resolved = textured_at_wavelengths(textured_rgb, resolved, s.wl);
            material = &resolved;
        } else if (textured) {
            material = &textured_rgb;
        }
        s.beta *= segment_transmittance(*material, s.ray.d, si->sp.ng, si->t);
        if (dispersive) s.wl.drop_secondary(s.beta);
        add_emission(s, *si, out);
        if (depth >= config_.max_depth) break;
        if (!extend_path(s, *si, *material, depth, sampler, scratch, out)) break;
    }
    return out;
}

GatherStats GatheringPass::render_pass(Film& film, int index, const std::atomic<bool>* interrupt,
                                       std::optional<PassCut> cut_at) const {
    const auto start = std::chrono::steady_clock::now();
    const int w = film.width(), h = film.height(), ts = config_.tile_size;
    tbb::enumerable_thread_specific<GatherScratch> scratch;
    std::atomic<bool> cut{false};
    const auto stop = [&] {
        if (interrupt && interrupt->load()) return true;
        if (!cut_at) return false;
        if (cut.load(std::memory_order_relaxed) || std::chrono::steady_clock::now() >= cut_at->at) {
            cut.store(true, std::memory_order_relaxed);
            return true;
        }
        return false;
    };
    // One sweep over the tiles (sweep -1: every pixel), or, where the
    // deadline may well cut the pass, kPassSweeps sweeps each over a
    // dither set of their pixels (PassCut): the samples of a cut pass are
    // then spread evenly over every tile (a 3840 x 3840 image's second
    // pass cut at 80 % by whole tiles left rectangles of 1 and 2 samples
    // per pixel, their clipped previews of visibly different brightness).
    // Each pixel is sampled once per pass either way: a whole pass's image
    // is the same.
    const bool spread = cut_at && cut_at->spread;
    // Across ranks (core/distributed.h), tile t is rank t mod N's.
    const int tiles_x = (w + ts - 1) / ts, ranks = dist::size(), rank = dist::rank();
    for (int sweep = spread ? 0 : -1; sweep < (spread ? kPassSweeps : 0) && !stop(); ++sweep) {
        tbb::parallel_for(
            tbb::blocked_range2d<int>(0, (h + ts - 1) / ts, 1, 0, tiles_x, 1),
            [&](const tbb::blocked_range2d<int>& r) {
                GatherScratch& local = scratch.local();
                for (int ty = r.rows().begin(); ty < r.rows().end(); ++ty) {
                    for (int tx = r.cols().begin(); tx < r.cols().end(); ++tx) {
                        if (ranks > 1 && (ty * tiles_x + tx) % ranks != rank) continue;
                        if (stop()) return;
                        render_tile(film, tx * ts, ty * ts, static_cast<uint32_t>(index), sweep, local);
                    }
                }
            });
    }
    GatherStats stats;
    stats.cut = cut.load();
    for (const GatherScratch& c : scratch) {
        stats.samples += c.samples;
        stats.rays += c.counters.rays;
        stats.shadow_rays += c.counters.shadow_rays;
        stats.nonfinite_samples += c.nonfinite;
    }
    stats.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return stats;
}

int pass_sweep_of(int x, int y) {
    // The 4 x 4 ordered-dither (Bayer) matrix: the first k sweeps' pixels
    // are spread evenly over every 4 x 4 block.
    static constexpr int kBayer[4][4] = {{0, 8, 2, 10}, {12, 4, 14, 6}, {3, 11, 1, 9}, {15, 7, 13, 5}};
    return kBayer[y & 3][x & 3];
}

void GatheringPass::render_tile(Film& film, int x0, int y0, uint32_t index, int sweep,
                                GatherScratch& scratch) const {
    const int ts = config_.tile_size;
    for (int y = y0; y < std::min(film.height(), y0 + ts); ++y) {
        for (int x = x0; x < std::min(film.width(), x0 + ts); ++x) {
            if (sweep >= 0 && pass_sweep_of(x, y) != sweep) continue;
            PathContributions c = sample_pixel(x, y, index, scratch);
            bool finite = true;
            for (const Color& v : c.L) finite = finite && v.is_finite();
            for (const Color& v : c.groups) finite = finite && v.is_finite();
            if (!finite) {
                // Counted and reported; never written to the image.
                const std::span<Color> groups = c.groups;
                std::fill(groups.begin(), groups.end(), Color(0.0f));
                c = PathContributions{};
                c.groups = groups;
                ++scratch.nonfinite;
            }
            film.add_sample(x, y, c);
            ++scratch.samples;
        }
    }
}

GatherStats GatheringPass::render(Film& film, const RenderControl& control) const {
    const bool timed = control.time_limit_seconds > 0.0;
    Schedule schedule;
    schedule.next = repeated_rounds(1, timed ? RoundPlan::kUntilDeadline : config_.spp);
    schedule.planned = config_.spp;
    RoundWork work;
    work.sample_pass = [&](int index, std::optional<PassCut> cut_at) {
        return render_pass(film, index, control.interrupt, cut_at);
    };
    return run_schedule(schedule, work, control).gather;
}

}  // namespace caustica
