#include "passes/shooting_pass.h"

#include "core/scattering.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstring>
#include <limits>
#include <sstream>
#include <type_traits>

#include "core/distributed.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/rng.h"
#include "core/sampling.h"

namespace caustica {

namespace {
constexpr const char* kPhase = "the shooting pass";  // in interrupt messages
}  // namespace

// ---------------------------------------------------------------- config

void ShootingConfig::validate() const {
    if (photons < 1 || photons > kMaxPhotons || max_depth < 1 || max_depth > 1024 || rr_depth < 1 ||
        rr_depth > 1024 || time_slices < 1 || time_slices > kMaxTimeSlices) {
        throw InputError("", 0, "shoot",
                         "invalid shooting configuration: photons must be in [1, " +
                             std::to_string(kMaxPhotons) +
                             "], max_depth and rr_depth in [1, 1024], time_slices in [1, " +
                             std::to_string(kMaxTimeSlices) + "]");
    }
}

// ---------------------------------------------------------------- the pass

namespace {

constexpr uint64_t kChunkSize = 4096;               // photon paths per parallel work unit
constexpr uint64_t kShootStream = 0x73686f6f74ULL;  // "shoot": the photon streams' key

}  // namespace

ShootingPass::ShootingPass(const Scene& scene, const ShootingConfig& config, uint64_t seed)
    : ShootingPass(scene, config, seed, scene.light_selection) {}

ShootingPass::ShootingPass(const Scene& scene, const ShootingConfig& config, uint64_t seed,
                           Distribution1D light_selection)
    : scene_(scene),
      config_(config),
      seed_(hash_values(seed, kShootStream)),
      target_tree_(std::make_shared<const TargetTree>(specular_bounding_spheres(scene))),
      disks_(target_tree_),
      light_selection_(std::move(light_selection)),
      motion_(scene.shapes_move()) {
    config_.validate();
    // Motion blur: blocks of a power of two of consecutive paths, at least
    // four per slice in every chunk, so that any whole chunk traced has
    // paths in every slice; an aligned block of 2^m Sobol' indices is a
    // stratified set of points (the slices' photons leave from all over the
    // light, each slice's about as evenly as a shooting pass of its own).
    if (motion_) {
        const uint64_t per_slice = std::min<uint64_t>(config_.photons, kChunkSize) / (4 * config_.time_slices);
        slice_block_ = 1;
        while (slice_block_ * 2 <= per_slice) slice_block_ *= 2;
    }
    CHECK(light_selection_.size() == scene.lights.size());
    // Many targets: each luminaire's cut of their tree, from its centre
    // (an area light's bounding sphere's, a point light's position); none
    // for a light that emits no photon here (the pilot's one-light passes).
    if (target_tree_->size() > TargetCones::kMaxCones) {
        light_cuts_.resize(scene.lights.size());
        for (size_t l = 0; l < scene.lights.size(); ++l) {
            const Light& light = scene.lights[l];
            if (is_infinite(light) || !(light_selection_.func(l) > 0.0f)) continue;
            const auto* area = std::get_if<AreaLight>(&light);
            if (area) {
                light_cuts_[l] = target_tree_->cut(bounding_sphere(scene.shapes[area->shape].geometry).center,
                                                   TargetCones::kMaxCones);
            } else {
                // A point light emits from one point: its cut leaves out what
                // its emission cone (a spot's) cannot reach.
                const LightPositionSample ps = sample_le_position(light, scene.shapes, 0.5f, Vec2(0.5f));
                light_cuts_[l] = target_tree_->cut(ps.p, TargetCones::kMaxCones, emission_cone(light, ps));
            }
        }
    }
    // Spectral paths read the spectra Scene::finalize makes.
    CHECK(!config_.spectral || (scene.material_spectra.size() == scene.materials.size() &&
                                scene.light_spectra.size() == scene.lights.size()));
}

// Dimensions: light choice (1D, its remainder picks the point on an area
// light), position (2D), direction (2D), cone choice (1D); then one 2D sample
// per specular bounce (lobe choice, roulette).
std::optional<EmittedPhoton> ShootingPass::emit(PixelSampler& sampler, TargetCones& cones, uint32_t path) const {
    const float u_light = sampler.get1d();
    const Vec2 u_pos = sampler.get2d();
    const Vec2 u_dir = sampler.get2d();
    const float u_cone = sampler.get1d();
    float pmf = 0.0f, uc = 0.0f;
    const size_t index = light_selection_.sample_discrete(u_light, &pmf, &uc);
    if (!(pmf > 0.0f)) return std::nullopt;
    const Light& light = scene_.lights[index];

    EmittedPhoton e;
    e.light = static_cast<uint32_t>(index);
    if (is_infinite(light)) {
        // A direction first (by the environment's luminance, or in the
        // sun's disc), then a start on the plane facing it: uniform over
        // the world sphere's disk, or on the target spheres' disks.
        const auto ds = sample_infinite_direction(light, u_dir);
        if (!ds || !(ds->pdf > 0.0f) || ds->L.is_black()) return std::nullopt;
        const Vec3 d = -ds->to_light;
        const BoundingSphere world = infinite_light_world(light);
        if (!(world.radius > 0.0f)) return std::nullopt;
        TargetDisks::Origin o;
        if (config_.target_specular) {
            if (disks_.empty()) return std::nullopt;
            o = disks_.sample(world, d, u_cone, u_pos);
        } else {
            const Frame f(d);
            const Vec2 q = sample_uniform_disk_concentric(u_pos) * world.radius;
            o.p = behind_world(world, world.center + f.s * q.x + f.t * q.y, d);
            o.pdf_area = 1.0f / (kPi * world.radius * world.radius);
        }
        if (!(o.pdf_area > 0.0f)) return std::nullopt;
        e.ray = Ray{o.p, d};
        e.weight = ds->L / (pmf * ds->pdf * o.pdf_area);
    } else if (!config_.target_specular) {
        const auto le = sample_le(light, scene_.shapes, uc, u_pos, u_dir);
        if (!le || le->weight.is_black()) return std::nullopt;
        const Vec3 o = is_delta(light)
                           ? le->origin
                           : offset_ray_origin(le->origin, facing(le->normal, le->direction));
        e.ray = Ray{o, le->direction};
        e.weight = le->weight / pmf;
    } else {
        const LightPositionSample ps = sample_le_position(light, scene_.shapes, uc, u_pos);
        cones.build(*target_tree_, light_cuts_.empty() ? std::span<const uint32_t>() : light_cuts_[index], ps.p,
                    emission_cone(light, ps));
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
    // Spectral rendering: three wavelengths per photon path, drawn by the
    // emitter's spectrum (EmitterSpectrum::sampler); the weight's luminance
    // now, the emitter's spectrum when the photon is stored.
    if (config_.spectral) {
        e.wl = PathWavelengths::sample(sampler.get1d(), scene_.light_spectra[index].sampler);
        // An environment's or a textured emitter's RGB varies: the weight stays RGB
        // (its spectrum is made when the photon is stored, rgb_radiance_xyz).
        e.rgb_varying = emits_varying_rgb(light);
        if (!e.rgb_varying) e.weight = Color(e.weight.luminance());
    }
    if (!e.weight.is_finite() || e.weight.is_black()) return std::nullopt;
    // Motion blur: the path's slice of the shutter (slice_of: blocks of
    // consecutive paths, in turn), and its time within the slice
    // (time_sample: stratified, uncorrelated with the path's other
    // dimensions, and taking none of the sampler's).
    if (motion_) {
        e.slice = slice_of(path);
        const float u = time_sample(static_cast<uint32_t>(index_in_slice(path)), hash_combine(seed_, e.slice));
        e.ray.time = std::min((static_cast<float>(e.slice) + u) / static_cast<float>(config_.time_slices),
                              kOneMinusEpsilon);
    }
    return e;
}

Color ShootingPass::receiver_reflectance(const SurfaceInteraction& si, const Material& m,
                                         const MaterialSpectrum& s, const PathWavelengths& w) const {
    if (scene_.textured(scene_.shapes[si.shape].material)) {
        return textured_store_reflectance(scene_.textured_material(si, 0.0f), w);
    }
    return store_reflectance(m, s, w);
}

void ShootingPass::trace(const EmittedPhoton& emitted, PixelSampler& sampler,
                         PhotonRecords& out, PathCounters& counters) const {
    constexpr float kInfinity = std::numeric_limits<float>::infinity();
    Ray ray = emitted.ray;
    Color beta(1.0f);  // throughput of the specular chain
    std::optional<PathWavelengths> wl = emitted.wl;
    Material resolved;  // the hit's material at the path's wavelengths
    for (int bounces = 0;; ++bounces) {
        ++counters.rays;
        if (counters.record) counters.record->push_back({ray.o, ray.d, kInfinity, false, ray.origin_shape, ray.time});
        const auto si = scene_.intersect(ray, kInfinity);
        if (!si) return;
        const Material* hit = &scene_.material_of(*si);
        const MaterialSpectrum* spectrum = nullptr;
        bool dispersive = false;
        // Only a specular hit scatters the photon at its wavelengths; a
        // receiver's reflectance is applied when it is stored.
        const bool resolve = wl && is_specular(*hit);
        if (wl) spectrum = &scene_.material_spectra[scene_.shapes[si->shape].material];
        if (resolve) resolved = at_wavelengths(*hit, *spectrum, *wl, &dispersive);
        const Material& material = resolve ? resolved : *hit;
        const Vec3 ng = si->sp.ng;

        beta *= segment_transmittance(material, ray.d, ng, si->t);
        if (dispersive) wl->drop_secondary(beta);

        if (!is_specular(material)) {
            if (bounces == 0) return;  // direct light: not a caustic
            // Divided by the paths emitted in store(), once their count is known.
            // Spectral: the XYZ of the power reflected by the receiver's
            // reflectance at the photon's wavelengths (store_reflectance),
            // so that a lookup, which applies the lookup material
            // (MaterialSpectrum::lookup_material), needs no wavelength.
            Color power = emitted.weight * beta;
            if (wl && emitted.rgb_varying) {
                // The smooth spectrum of an environment texel can dip below
                // zero at a wavelength where the texel is saturated; a
                // photon's XYZ must not (the map's shared-exponent power).
                power = rgb_radiance_xyz(beta * receiver_reflectance(*si, *hit, *spectrum, *wl), emitted.weight, *wl);
                power = Color(std::max(power.r, 0.0f), std::max(power.g, 0.0f), std::max(power.b, 0.0f));
            } else if (wl) {
                power = emitted_xyz(emitted.weight * beta * receiver_reflectance(*si, *hit, *spectrum, *wl),
                                    scene_.light_spectra[emitted.light], *wl);
            }
            if (!power.is_finite() || power.is_black()) return;
            const Photon photon{si->sp.p, -ray.d, facing(ng, -ray.d), power, si->shape,
                                si->primitive, si->sp.uv, static_cast<uint16_t>(bounces),
                                motion_ ? emitted.slice
                                        : group_of_light_.empty() ? uint16_t{0} : group_of_light_[emitted.light]};
            out.push_back(photon);
            if (counters.exact) counters.exact->push_back(photon);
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

bool ShootingPass::emits() const {
    return !target_tree_->empty() && !scene_.lights.empty() && light_selection_.integral() > 0.0;
}

std::vector<RecordedRay> ShootingPass::record_rays(uint64_t paths) const {
    std::vector<RecordedRay> rays;
    if (emits()) shoot_chunk(0, paths, &rays);
    return rays;
}

std::vector<Photon> ShootingPass::exact_photons(uint64_t paths) const {
    std::vector<Photon> photons;
    if (!emits() || paths == 0) return photons;
    shoot_chunk(0, paths, nullptr, &photons);
    const float inv_paths = static_cast<float>(1.0 / static_cast<double>(paths));
    for (Photon& p : photons) p.power = p.power * inv_paths;
    return photons;
}

ShootingPass::Chunk ShootingPass::shoot_chunk(uint64_t first, uint64_t end, std::vector<RecordedRay>* record,
                                              std::vector<Photon>* exact) const {
    Chunk chunk;
    chunk.counters.record = record;
    chunk.counters.exact = exact;
    TargetCones cones;
    for (uint64_t i = first; i < end; ++i) {
        // Motion blur: each slice of the shutter its own sequence of paths
        // (path_sampler), so that its photons are as evenly spread as a
        // shooting pass's of as many paths.
        PixelSampler sampler = motion_ ? path_sampler(i) : PixelSampler(0, 0, static_cast<uint32_t>(i), seed_);
        if (const auto emitted = emit(sampler, cones, static_cast<uint32_t>(i))) {
            trace(*emitted, sampler, chunk.photons, chunk.counters);
        }
    }
    return chunk;
}

void ShootingPass::append(std::vector<Chunk>& chunks, size_t begin, size_t end, PhotonList& list,
                          ShootStats& stats) {
    for (size_t c = begin; c < end; ++c) {
        list.photons.append(chunks[c].photons);
        chunks[c].photons = PhotonRecords();
        stats.photons_stored += chunks[c].counters.photons_stored;
        stats.paths_specular += chunks[c].counters.paths_specular;
        stats.rays += chunks[c].counters.rays;
    }
}

// Every rank's photons, in rank order, and the counts summed. The list
// grows in place (its room for the whole pass was reserved), this rank's
// photons moved to their place after the lower ranks'.
void ShootingPass::gather_ranks(PhotonList& list, ShootStats& stats) {
    static_assert(std::is_trivially_copyable_v<PhotonRecord>);
    const std::vector<uint64_t> counts = dist::allgather_counts(list.photons.size());
    uint64_t before = 0, total = 0;
    for (size_t r = 0; r < counts.size(); ++r) {
        if (static_cast<int>(r) < dist::rank()) before += counts[r];
        total += counts[r];
    }
    const size_t mine = list.photons.size();
    list.photons.resize(total);
    if (before > 0 && mine > 0) {
        std::memmove(list.photons.data() + before, list.photons.data(), mine * sizeof(PhotonRecord));
    }
    dist::allgather_in_place(list.photons.data(), counts, sizeof(PhotonRecord));
    uint64_t sums[3] = {stats.photons_stored, stats.paths_specular, stats.rays};
    dist::allreduce_sum(sums, 3);
    stats.photons_stored = sums[0];
    stats.paths_specular = sums[1];
    stats.rays = sums[2];
}

void ShootingPass::normalise(PhotonList& list, uint64_t paths_emitted) {
    list.paths_emitted = paths_emitted;
    // The records keep their codes; their unit divides by the paths.
    list.photons.scale_power(1.0 / static_cast<double>(paths_emitted));
    // An underflow to zero carries nothing.
    std::atomic<bool> underflow{false};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, list.photons.size(), 1 << 16),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t i = r.begin(); i < r.end(); ++i) {
                              if (list.photons.power(i).is_black()) underflow.store(true, std::memory_order_relaxed);
                          }
                      });
    if (underflow) list.photons.erase_if([](const Photon& p) { return p.power.is_black(); });
}

PhotonList ShootingPass::run(ShootStats* stats, const std::atomic<bool>* interrupt) const {
    ShootControl control;
    control.interrupt = interrupt;
    return run(stats, control);
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

// The chunks of the next batch: about kBatchSeconds at `per_chunk` seconds
// a chunk, and under a deadline only as many as end before it (0: stop).
size_t next_batch(double per_chunk, size_t chunks_left, const ShootControl& control) {
    constexpr double kBatchSeconds = 0.25;
    per_chunk = std::max(per_chunk, 1e-9);
    size_t batch = static_cast<size_t>(std::clamp(kBatchSeconds / per_chunk, 1.0, 65536.0));
    batch = std::min(batch, chunks_left);
    if (control.deadline) {
        const double left = seconds_between(Clock::now(), *control.deadline);
        const double fit = left > 0.0 ? std::floor(left / per_chunk) : 0.0;
        batch = std::min(batch, static_cast<size_t>(std::min(fit, 65536.0)));
    }
    return batch;
}

}  // namespace

void ShootingPass::trace_batch(std::vector<Chunk>& chunks, size_t begin, size_t end,
                               const ShootControl& control) const {
    const uint64_t n = config_.photons;
    // A chunk takes milliseconds: the remaining ones are skipped soon after
    // the flag is set, and the partial list is never used.
    tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, 1),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t c = r.begin(); c < r.end(); ++c) {
                              if (interrupt_requested(control.interrupt)) return;
                              chunks[c] = shoot_chunk(c * kChunkSize, std::min(n, (c + 1) * kChunkSize));
                          }
                      });
    throw_if_interrupted(control.interrupt, kPhase);
}

// Room for what the whole pass would store at the first batch's rate
// (address space only, until written), so that the list does not grow by
// copies; under a deadline, only for what fits before it at that rate.
void ShootingPass::reserve(PhotonList& list, const std::vector<Chunk>& chunks, size_t first, size_t first_batch,
                           double first_seconds, const ShootControl& control) {
    size_t stored = 0;
    for (size_t c = first; c < first + first_batch; ++c) stored += chunks[c].photons.size();
    const double per_chunk_stored = static_cast<double>(stored) / static_cast<double>(first_batch);
    double expected_chunks = static_cast<double>(chunks.size());
    if (control.deadline) {
        const double left = std::max(0.0, seconds_between(Clock::now(), *control.deadline));
        expected_chunks = std::min(expected_chunks,
                                   first_batch * (1.0 + left / std::max(first_seconds, 1e-9)));
    }
    // Across ranks the list will hold every rank's photons, estimated from
    // this rank's first batch alone: a wider margin, so that gathering
    // them does not copy the list.
    const double margin = dist::active() ? 1.25 : 1.05;
    list.photons.reserve(static_cast<size_t>(margin * per_chunk_stored * expected_chunks) + 4096);
}

// The paths are traced in batches of whole chunks, sized from the rate so
// far to take about a quarter of a second, so that a deadline, an interrupt
// and the progress report are looked at a few times a second; chunks inside
// a batch run in parallel. A batch never straddles the deadline unless it
// is the first: the next batch starts only when, at the measured rate, it
// ends before the deadline. Each batch's photons are appended to the list
// right after it, so that the copy is timed with the batch it belongs to
// and the deadline accounts for it. Without a deadline the batches change
// nothing but when the progress is reported.
PhotonList ShootingPass::run(ShootStats* stats, const ShootControl& control) const {
    const auto start = Clock::now();
    ShootStats local;
    local.paths_planned = config_.photons;
    PhotonList list;
    if (emits()) {
        const uint64_t n = config_.photons;
        std::vector<Chunk> chunks(static_cast<size_t>((n + kChunkSize - 1) / kChunkSize));
        // Across ranks (core/distributed.h): this rank's contiguous range of
        // chunks, its photons then gathered in rank order, which is chunk
        // order. The ranks trace batches in step: each batch's size is the
        // least any rank with chunks left proposes (at the slowest rank's
        // rate, under the deadline of each), so that a deadline stops every
        // rank after the same batch. Without a deadline every rank traces
        // its whole range, and the list is the single process's.
        const bool distributed = dist::active();
        const size_t first = chunks.size() * static_cast<size_t>(dist::rank()) / static_cast<size_t>(dist::size());
        const size_t last = chunks.size() * static_cast<size_t>(dist::rank() + 1) / static_cast<size_t>(dist::size());
        // The agreed batch: of the proposals of the ranks with chunks left.
        const auto agreed = [distributed](size_t proposed, size_t left) -> size_t {
            if (!distributed) return proposed;
            uint64_t b = left > 0 ? proposed : std::numeric_limits<uint64_t>::max();
            dist::allreduce_min(&b, 1);
            return b == std::numeric_limits<uint64_t>::max() ? 0 : static_cast<size_t>(b);
        };
        size_t done = first;  // chunks traced: [first, done)
        // The first batch, whatever the deadline.
        size_t batch = agreed(std::min<size_t>(4, last - first), last - first);
        while (batch > 0) {
            const size_t mine = std::min(batch, last - done);
            const auto batch_start = Clock::now();
            if (mine > 0) trace_batch(chunks, done, done + mine, control);
            if (done == first && mine > 0) {
                reserve(list, chunks, first, mine, seconds_between(batch_start, Clock::now()), control);
            }
            append(chunks, done, done + mine, list, local);
            done += mine;
            if (control.progress) {
                const uint64_t traced = std::min<uint64_t>(n, (done - first) * kChunkSize);
                const uint64_t planned = std::min<uint64_t>(n, (last - first) * kChunkSize);
                control.progress(traced, planned, seconds_between(start, Clock::now()));
            }
            double per_chunk = seconds_between(batch_start, Clock::now()) / std::max<size_t>(mine, 1);
            if (distributed) per_chunk = dist::slowest(per_chunk);
            batch = agreed(next_batch(per_chunk, last - done, control), last - done);
        }
        // The paths traced: on every rank a prefix of its range.
        uint64_t emitted = std::min<uint64_t>(n, done * kChunkSize) - std::min<uint64_t>(n, first * kChunkSize);
        if (distributed) dist::allreduce_sum(&emitted, 1);
        normalise(list, emitted);
        local.paths_emitted = emitted;
        if (motion_) {
            // The paths traced in each slice of the shutter, over the ranks.
            list.paths_by_slice.assign(static_cast<size_t>(config_.time_slices), 0);
            const uint64_t a = std::min<uint64_t>(n, first * kChunkSize), b = std::min<uint64_t>(n, done * kChunkSize);
            for (uint64_t block = a / slice_block_; block * slice_block_ < b; ++block) {
                const uint64_t lo = std::max(a, block * slice_block_), hi = std::min(b, (block + 1) * slice_block_);
                list.paths_by_slice[slice_of(block * slice_block_)] += hi - lo;
            }
            if (distributed) dist::allreduce_sum(list.paths_by_slice.data(), list.paths_by_slice.size());
        }
        if (distributed) gather_ranks(list, local);
    }
    local.seconds = seconds_between(start, Clock::now());
    if (stats) *stats = local;
    return list;
}

}  // namespace caustica
