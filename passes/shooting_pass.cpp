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

// ---------------------------------------------------------------- targets

namespace {

// A sphere around the centre c that holds every point in `points`.
template <typename Points>
BoundingSphere sphere_around(const Vec3& c, const Points& points) {
    float r2 = 0.0f;
    for (const Vec3& p : points) r2 = std::max(r2, glm::dot(p - c, p - c));
    return {c, std::sqrt(r2)};
}

BoundingSphere bounding_sphere(const ShapeGeometry& g) {
    return std::visit(
        [&](const auto& s) -> BoundingSphere {
            using T = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<T, SphereGeometry>) {
                return {s.center, s.radius};
            } else if constexpr (std::is_same_v<T, QuadGeometry>) {
                return sphere_around(0.25f * (s.v[0] + s.v[1] + s.v[2] + s.v[3]), s.v);
            } else if constexpr (std::is_same_v<T, DiskGeometry>) {
                return {s.center, s.radius};
            } else if constexpr (std::is_same_v<T, CylinderGeometry>) {
                return {s.base + (0.5f * s.height) * s.axis,
                        std::sqrt(s.radius * s.radius + 0.25f * s.height * s.height)};
            } else {
                return sphere_around(shape_bounds(g).center(), s.positions);
            }
        },
        g);
}

// Uniform direction in a cone around +z with 1 - cos(theta_max) = one_minus_cos_max,
// in the form that keeps narrow cones exact (pbrt-v4, "Sampling Spheres").
Vec3 sample_cone_local(Vec2 u, float one_minus_cos_max) {
    const float one_minus_cos = u.x * one_minus_cos_max;
    const float cos_theta = 1.0f - one_minus_cos;
    const float sin_theta = safe_sqrt(one_minus_cos * (2.0f - one_minus_cos));
    return spherical_direction(sin_theta, cos_theta, 2.0f * kPi * u.y);
}

// sin of the cone angle from its cosine.
float sin_from_cos(float c) { return safe_sqrt(1.0f - c * c); }

}  // namespace

std::vector<BoundingSphere> specular_bounding_spheres(const Scene& scene) {
    std::vector<BoundingSphere> spheres;
    for (const Shape& shape : scene.shapes) {
        if (!is_specular(scene.materials[shape.material])) continue;
        BoundingSphere b = bounding_sphere(shape.geometry);
        // A little slack, so that float round-off in the cone test never
        // excludes a ray that grazes the shape.
        b.radius = b.radius * 1.0001f + 1e-6f * max_component(glm::abs(b.center));
        spheres.push_back(b);
    }
    return spheres;
}

void TargetCones::build(std::span<const BoundingSphere> spheres, const Vec3& p,
                        const DirectionCone& emission) {
    cones_.clear();
    total_solid_angle_ = 0.0f;
    const bool emission_bounded = emission.cos_max > -1.0f;
    const float emission_sin = sin_from_cos(emission.cos_max);
    const float emission_omc = 1.0f - emission.cos_max;
    for (const BoundingSphere& s : spheres) {
        const Vec3 to_center = s.center - p;
        const float d2 = glm::dot(to_center, to_center);
        const float r2 = s.radius * s.radius;
        Cone cone{Vec3(0.0f, 0.0f, 1.0f), -1.0f, 2.0f};  // p inside: every direction
        if (d2 > r2) {
            const float sin2_max = r2 / d2;
            const float cos_max = safe_sqrt(1.0f - sin2_max);
            cone = Cone{to_center / std::sqrt(d2), cos_max, sin2_max / (1.0f + cos_max)};
        }
        if (emission_bounded) {
            if (cone.cos_max > -1.0f) {
                // The cones are disjoint when the angle between their axes
                // exceeds the sum a + b of their half-angles, which needs
                // a + b < pi, i.e. cos a + cos b > 0:
                //   cos(axes) < cos(a + b) = cos a cos b - sin a sin b.
                const float cos_sum =
                    cone.cos_max * emission.cos_max - sin_from_cos(cone.cos_max) * emission_sin;
                if (cone.cos_max + emission.cos_max > 0.0f &&
                    glm::dot(cone.axis, emission.axis) < cos_sum - 1e-6f) {
                    continue;
                }
            }
            if (emission_omc < cone.one_minus_cos) {
                cone = Cone{emission.axis, emission.cos_max, emission_omc};
            }
        }
        cones_.push_back(cone);
        total_solid_angle_ += 2.0f * kPi * cone.one_minus_cos;
    }
    if (!(total_solid_angle_ > 0.0f)) cones_.clear();
}

Vec3 TargetCones::sample(float uc, Vec2 u, float* pdf) const {
    DCHECK(!cones_.empty());
    // Cone k with probability Omega_k / sum Omega.
    float target = uc * total_solid_angle_;
    size_t k = 0;
    for (; k + 1 < cones_.size(); ++k) {
        const float omega = 2.0f * kPi * cones_[k].one_minus_cos;
        if (target < omega) break;
        target -= omega;
    }
    const Cone& chosen = cones_[k];
    const Vec3 w = Frame(chosen.axis).to_world(sample_cone_local(u, chosen.one_minus_cos));
    // The chosen cone always counts, whatever round-off says about w.
    int inside = 1;
    for (size_t j = 0; j < cones_.size(); ++j) {
        if (j != k && glm::dot(w, cones_[j].axis) >= cones_[j].cos_max) ++inside;
    }
    *pdf = static_cast<float>(inside) / total_solid_angle_;
    return w;
}

float TargetCones::pdf(const Vec3& w) const {
    if (cones_.empty()) return 0.0f;
    int inside = 0;
    for (const Cone& c : cones_) inside += glm::dot(w, c.axis) >= c.cos_max;
    return static_cast<float>(inside) / total_solid_angle_;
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
        const auto le = sample_le(light, scene_, uc, u_pos, u_dir);
        if (!le || le->weight.is_black()) return std::nullopt;
        const Vec3 o = is_delta(light)
                           ? le->origin
                           : offset_ray_origin(le->origin, facing(le->normal, le->direction));
        e.ray = Ray{o, le->direction};
        e.weight = le->weight / pmf;
    } else {
        const LightPositionSample ps = sample_le_position(light, scene_, uc, u_pos);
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
