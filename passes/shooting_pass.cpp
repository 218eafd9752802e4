#include "passes/shooting_pass.h"

#include "core/scattering.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/rng.h"

namespace caustica {

namespace {
constexpr const char* kPhase = "the shooting pass";  // in interrupt messages
}  // namespace

// ---------------------------------------------------------------- config

void ShootingConfig::validate() const {
    if (photons < 1 || photons > kMaxPhotons || max_depth < 1 || max_depth > 1024 || rr_depth < 1 ||
        rr_depth > 1024) {
        throw InputError("", 0, "shoot",
                         "invalid shooting configuration: photons must be in [1, " +
                             std::to_string(kMaxPhotons) +
                             "], max_depth and rr_depth in [1, 1024]");
    }
}

// ---------------------------------------------------------------- the pass

namespace {

constexpr uint64_t kChunkSize = 4096;               // photon paths per parallel work unit
constexpr uint64_t kShootStream = 0x73686f6f74ULL;  // "shoot": the photon streams' key

}  // namespace

ShootingPass::ShootingPass(const Scene& scene, const ShootingConfig& config, uint64_t seed)
    : scene_(scene),
      config_(config),
      seed_(hash_values(seed, kShootStream)),
      targets_(specular_bounding_spheres(scene)) {
    config_.validate();
    inv_paths_ = static_cast<float>(1.0 / static_cast<double>(config_.photons));
}

// Dimensions: light choice (1D, its remainder picks the point on an area
// light), position (2D), direction (2D), cone choice (1D); then one 2D sample
// per specular bounce (lobe choice, roulette).
std::optional<EmittedPhoton> ShootingPass::emit(PixelSampler& sampler, TargetCones& cones) const {
    const float u_light = sampler.get1d();
    const Vec2 u_pos = sampler.get2d();
    const Vec2 u_dir = sampler.get2d();
    const float u_cone = sampler.get1d();
    float pmf = 0.0f, uc = 0.0f;
    const size_t index = scene_.light_selection.sample_discrete(u_light, &pmf, &uc);
    if (!(pmf > 0.0f)) return std::nullopt;
    const Light& light = scene_.lights[index];

    EmittedPhoton e;
    if (!config_.target_specular) {
        const auto le = sample_le(light, scene_.shapes, uc, u_pos, u_dir);
        if (!le || le->weight.is_black()) return std::nullopt;
        const Vec3 o = is_delta(light)
                           ? le->origin
                           : offset_ray_origin(le->origin, facing(le->normal, le->direction));
        e.ray = Ray{o, le->direction};
        e.weight = le->weight / pmf;
    } else {
        const LightPositionSample ps = sample_le_position(light, scene_.shapes, uc, u_pos);
        cones.build(targets_, ps.p, emission_cone(light, ps));
        if (cones.empty()) return std::nullopt;
        float pdf_dir = 0.0f;
        const Vec3 w = cones.sample(u_cone, u_dir, &pdf_dir);
        const Color Le = emitted_radiance_or_intensity(light, ps, w);
        if (Le.is_black()) return std::nullopt;
        if (ps.delta) {
            e.ray = Ray{ps.p, w};
            e.weight = Le / (pmf * pdf_dir);
        } else {
            const float cos_emit = std::abs(glm::dot(ps.n, w));
            e.ray = Ray{offset_ray_origin(ps.p, facing(ps.n, w)), w};
            e.weight = Le * (cos_emit / (pmf * ps.pdf_area * pdf_dir));
        }
    }
    if (!e.weight.is_finite() || e.weight.is_black()) return std::nullopt;
    return e;
}

void ShootingPass::trace(const EmittedPhoton& emitted, PixelSampler& sampler,
                         std::vector<Photon>& out, PathCounters& counters) const {
    constexpr float kInfinity = std::numeric_limits<float>::infinity();
    Ray ray = emitted.ray;
    Color beta(1.0f);  // throughput of the specular chain
    for (int bounces = 0;; ++bounces) {
        ++counters.rays;
        const auto si = scene_.intersect(ray, kInfinity);
        if (!si) return;
        const Material& material = scene_.material_of(*si);
        const Vec3 ng = si->sp.ng;

        beta *= segment_transmittance(material, ray.d, ng, si->t);

        if (!is_specular(material)) {
            if (bounces == 0) return;  // direct light: not a caustic
            const Color power = emitted.weight * beta * inv_paths_;
            if (!power.is_finite() || power.is_black()) return;
            out.push_back(Photon{si->sp.p, -ray.d, facing(ng, -ray.d), power, si->shape,
                                 si->primitive, si->sp.uv, static_cast<uint32_t>(bounces)});
            ++counters.photons_stored;
            return;
        }
        if (bounces == 0) ++counters.paths_specular;
        if (bounces >= config_.max_depth) return;

        const Vec2 u = sampler.get2d();  // lobe choice, roulette
        const Frame frame(si->sp.ns);
        const Vec3 wo = frame.to_local(-ray.d);
        // Only delta lobes are sampled here, and they ignore the 2D sample.
        const auto bs = bsdf_sample(material, wo, u.x, Vec2(0.5f), TransportMode::Importance);
        if (!bs || !(bs->pdf > 0.0f) || bs->f.is_black()) return;
        const Vec3 wi = frame.to_world(bs->wi);
        if (!leaves_on_its_side(-ray.d, wi, ng, bs->is_transmission())) return;
        const float cos_in_g = glm::dot(-ray.d, ng), cos_out_g = glm::dot(wi, ng);
        beta *= bs->f * (abs_cos_theta(bs->wi) / bs->pdf);
        // Adjoint BSDF with shading normals (Veach 1997, sec. 5.3.2): importance
        // scattered from wo to wi picks up |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|).
        if (si->sp.ns != ng) {
            const float denom = std::abs(cos_in_g) * abs_cos_theta(bs->wi);
            if (!(denom > 0.0f)) return;
            beta *= abs_cos_theta(wo) * std::abs(cos_out_g) / denom;
        }
        ray = scene_.spawn_ray(*si, wi);

        // Russian roulette on the throughput.
        if (bounces + 1 >= config_.rr_depth && !survive_roulette(beta, u.y, &beta)) return;
        if (!beta.is_finite()) return;
    }
}

ShootingPass::Chunk ShootingPass::shoot_chunk(uint64_t first, uint64_t end) const {
    Chunk chunk;
    TargetCones cones;
    for (uint64_t i = first; i < end; ++i) {
        PixelSampler sampler(0, 0, static_cast<uint32_t>(i), seed_);
        if (const auto emitted = emit(sampler, cones)) {
            trace(*emitted, sampler, chunk.photons, chunk.counters);
        }
    }
    return chunk;
}

PhotonList ShootingPass::store(std::vector<Chunk>& chunks, uint64_t paths_emitted,
                               ShootStats* stats) {
    PhotonList list;
    list.paths_emitted = paths_emitted;
    size_t total = 0;
    for (const Chunk& c : chunks) total += c.photons.size();
    list.photons.reserve(total);
    for (Chunk& c : chunks) {
        list.photons.insert(list.photons.end(), c.photons.begin(), c.photons.end());
        std::vector<Photon>().swap(c.photons);
        if (stats) {
            stats->photons_stored += c.counters.photons_stored;
            stats->paths_specular += c.counters.paths_specular;
            stats->rays += c.counters.rays;
        }
    }
    return list;
}

PhotonList ShootingPass::run(ShootStats* stats, const std::atomic<bool>* interrupt) const {
    const auto start = std::chrono::steady_clock::now();
    ShootStats local;
    PhotonList list;
    if (!targets_.empty() && !scene_.lights.empty() && scene_.light_selection.integral() > 0.0) {
        const uint64_t n = config_.photons;
        std::vector<Chunk> chunks((n + kChunkSize - 1) / kChunkSize);
        // A chunk takes milliseconds: the remaining ones are skipped soon
        // after the flag is set, and the partial list is never used.
        tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks.size(), 1),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t c = r.begin(); c < r.end(); ++c) {
                                  if (interrupt_requested(interrupt)) return;
                                  chunks[c] = shoot_chunk(c * kChunkSize,
                                                          std::min(n, (c + 1) * kChunkSize));
                              }
                          });
        throw_if_interrupted(interrupt, kPhase);
        list = store(chunks, n, &local);
        local.paths_emitted = n;
    }
    local.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (stats) *stats = local;
    return list;
}

}  // namespace caustica
