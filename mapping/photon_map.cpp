// The photon map: compact photon arrays and FLANN's exact single kd-tree.
// FLANN appears in this file only.
//
// Storage per photon: position 12 bytes (float x, y, z, contiguous so that
// flann::Matrix<float> wraps them without a copy), incident direction and
// normal 4 bytes each (octahedral, Cigolle et al. 2014, "A Survey of
// Efficient Representations for Independent Unit Vectors": the photon
// list's codes, 2 x 12-bit and 2 x 10-bit snorm, mapping/photons.h),
// power 4 bytes (the list's three 9-bit mantissas and a 5-bit exponent
// shared by the channels, relative to the least power of two of the list's
// unit above the largest channel), specular bounces 2 bytes
// (shoot.max_depth is at most 1024). The kd-tree is built without FLANN's
// `reorder` (which would copy the positions); instead the photons are stored
// along a Morton curve, so a leaf's photons sit close in memory anyway.
#include "mapping/photon_map.h"

#include "core/rng.h"

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <flann/util/matrix.h>
#include <flann/util/params.h>
#include <flann/util/result_set.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <climits>
#include <cstring>
#include <sstream>

#include "core/error.h"
#include "core/interrupt.h"

namespace caustica {

namespace {
constexpr const char* kPhase = "the photon map's kd-tree build";  // in interrupt messages
}  // namespace

// ------------------------------------------------------------ configuration

void PhotonMapConfig::validate() const {
    const bool ok = k >= 1 && k <= kMaxK && max_radius > 0.0f && std::isfinite(max_radius) &&
                    normal_cos >= -1.0f && normal_cos <= 1.0f && plane_tolerance >= 0.0f &&
                    std::isfinite(plane_tolerance);
    if (!ok) {
        throw InputError("", 0, "photonmap",
                         "invalid photon map configuration: k must be in [1, " +
                             std::to_string(kMaxK) + "], max_radius > 0, normal_cos in [-1, 1], "
                             "plane_tolerance >= 0, each finite");
    }
}

// ----------------------------------------------------------------- encoding

namespace {

// Directions keep the list's octahedral codes (mapping/photons.h).
Vec3 decode_direction(uint32_t code) { return unit_octahedral(code, kPhotonNormalBits); }
Vec3 decode_wi(uint32_t code) { return unit_octahedral(code, kPhotonWiBits); }
Vec3 decode_wi_unnormalised(uint32_t code) { return decode_octahedral(code, kPhotonWiBits); }

// Power relative to the map's largest channel `scale`, in the manner of
// the RGB9E5 shared-exponent format: value = scale m 2^(E - 9), m a 9-bit
// mantissa per channel, E in [-30, 1] the smallest exponent at which the
// largest channel's mantissa fits. The largest channel keeps m >= 256, so
// every channel is within largest / 511 (half a step), down to 2^-31 of
// `scale`; ratios that are powers of two (equal powers in particular) are
// exact.
constexpr int kPowerMantissaBits = 9;
constexpr uint32_t kPowerMantissaMax = (1u << kPowerMantissaBits) - 1;  // 511
constexpr int kPowerExponentMin = -30;

uint32_t encode_power(const Color& phi, float scale) {
    const double c[3] = {std::max(0.0f, phi.r) / static_cast<double>(scale),
                         std::max(0.0f, phi.g) / static_cast<double>(scale),
                         std::max(0.0f, phi.b) / static_cast<double>(scale)};
    const double largest = std::max(c[0], std::max(c[1], c[2]));
    if (!(largest > 0.0)) return 0;
    int exponent = 0;
    std::frexp(largest, &exponent);  // largest < 2^exponent: mantissa < 512
    exponent = std::max(exponent, kPowerExponentMin);
    if (std::floor(std::ldexp(largest, kPowerMantissaBits - exponent) + 0.5) > kPowerMantissaMax) {
        ++exponent;  // rounds up to 512
    }
    uint32_t code = static_cast<uint32_t>(exponent - kPowerExponentMin) << 27;
    for (int i = 0; i < 3; ++i) {
        const double m = std::floor(std::ldexp(c[i], kPowerMantissaBits - exponent) + 0.5);
        code |= static_cast<uint32_t>(std::min<double>(m, kPowerMantissaMax))
                << (kPowerMantissaBits * i);
    }
    return code;
}

// Morton order of the positions (21 bits per axis over the bounding cube).
uint64_t spread_bits(uint32_t v) {
    uint64_t x = v & 0x1fffffu;
    x = (x | x << 32) & 0x1f00000000ffffULL;
    x = (x | x << 16) & 0x1f0000ff0000ffULL;
    x = (x | x << 8) & 0x100f00f00f00f00fULL;
    x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
}

// Photons per task of the map's build.
constexpr size_t kGrain = 16384;

// The photons' order along a Morton curve over their bounds. Each step
// runs on the worker threads; the order is the same for any thread count
// (the keys break ties by index, so the sorted order is unique).
std::vector<uint32_t> morton_order(const PhotonRecords& photons) {
    const size_t n = photons.size();
    using Box = std::pair<Vec3, Vec3>;
    const Box box = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, n, kGrain), Box{Vec3(INFINITY), Vec3(-INFINITY)},
        [&](const tbb::blocked_range<size_t>& r, Box b) {
            for (size_t i = r.begin(); i < r.end(); ++i) {
                b.first = glm::min(b.first, photons.position(i));
                b.second = glm::max(b.second, photons.position(i));
            }
            return b;
        },
        [](const Box& a, const Box& b) { return Box{glm::min(a.first, b.first), glm::max(a.second, b.second)}; });
    const Vec3 lo = box.first, hi = box.second;
    const float extent = std::max(max_component(hi - lo), 1e-30f);
    const float to_cells = 2097151.0f / extent;
    struct Keyed {
        uint64_t code;
        uint32_t index;
    };
    std::vector<Keyed> keys(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kGrain), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            const Vec3 q = (photons.position(i) - lo) * to_cells;
            keys[i] = {spread_bits(static_cast<uint32_t>(q.x)) | spread_bits(static_cast<uint32_t>(q.y)) << 1 |
                           spread_bits(static_cast<uint32_t>(q.z)) << 2,
                       static_cast<uint32_t>(i)};
        }
    });
    tbb::parallel_sort(keys.begin(), keys.end(), [](const Keyed& a, const Keyed& b) {
        return a.code < b.code || (a.code == b.code && a.index < b.index);
    });
    std::vector<uint32_t> order(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kGrain), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) order[i] = keys[i].index;
    });
    return order;
}

}  // namespace

Vec3 PhotonMap::wi(size_t i) const { return decode_wi(wi_[i]); }
Vec3 PhotonMap::normal(size_t i) const { return decode_direction(normal_[i]); }

Color PhotonMap::power(size_t i) const {
    const uint32_t code = power_[i];
    const float unit = power_unit_[code >> 27];
    return {static_cast<float>(code & kPowerMantissaMax) * unit,
            static_cast<float>((code >> kPowerMantissaBits) & kPowerMantissaMax) * unit,
            static_cast<float>((code >> (2 * kPowerMantissaBits)) & kPowerMantissaMax) * unit};
}

// ------------------------------------------------------------------ kd-tree

using FlannTree = flann::KDTreeSingleIndex<flann::L2_Simple<float>>;

// FLANN's tree, with access to the protected members of flann::NNIndex that
// memory_bytes() counts.
struct PhotonMap::Index : FlannTree {
    Index(float* positions, size_t n, int leaf_size)
        : FlannTree(flann::Matrix<float>(positions, n, 3),
                    flann::KDTreeSingleIndexParams(leaf_size, /*reorder=*/false)) {
        buildIndex();
    }

    // FLANN 1.9.2's usedMemory() is the bytes handed out by its node pool
    // (used + wasted tails of full blocks) + size * sizeof(int) for its index
    // permutation `vind_`; it leaves out the pool blocks' headers and the last
    // block's tail, and the dataset's row pointers (`points_`, one float* per
    // point, 8 bytes per photon). The pool hands out nodes (40 bytes, rounded
    // to flann::WORDSIZE = 16: 48) from malloc'd blocks of flann::BLOCKSIZE
    // bytes that each start with a pointer to the previous block, so the
    // number of blocks follows from the pool's count. `ids_` stays empty (no
    // point is ever removed). Fixed parts (the root bounding box, the
    // parameter map, the object itself) are bounded by kFixedBytes. Not
    // counted: malloc's own headers (16 bytes per 8 KiB block, 0.2%).
    size_t heap_bytes() const {
        constexpr size_t kFixedBytes = 1024;
        const int reported = usedMemory();
        CHECK(reported >= 0);  // FLANN counts in int: a pool over 2 GiB would overflow
        using Base = flann::NNIndex<flann::L2_Simple<float>>;
        const size_t vind_bytes = this->Base::size_ * sizeof(int);
        const size_t pool_counted = static_cast<size_t>(reported) - vind_bytes;
        const size_t block_payload = flann::BLOCKSIZE - sizeof(void*);
        const size_t blocks = (pool_counted + block_payload - 1) / block_payload;
        const size_t per_point_bytes = this->Base::points_.capacity() * sizeof(float*) +
                                       this->Base::ids_.capacity() * sizeof(size_t);
        return blocks * flann::BLOCKSIZE + vind_bytes + per_point_bytes + sizeof(*this) +
               kFixedBytes;
    }
};

// Moving the vectors keeps their buffers, so the tree's row pointers into
// positions_ stay valid.
PhotonMap::~PhotonMap() = default;
PhotonMap::PhotonMap(PhotonMap&&) noexcept = default;
PhotonMap& PhotonMap::operator=(PhotonMap&&) noexcept = default;

PhotonMap::PhotonMap(const PhotonList& list, int leaf_size, const std::atomic<bool>* interrupt,
                     bool keep_groups)
    : grouped_(keep_groups) {
    throw_if_interrupted(interrupt, kPhase);
    const auto start = std::chrono::steady_clock::now();
    const PhotonRecords& photons = list.photons;
    const size_t n = photons.size();
    CHECK(n <= static_cast<size_t>(INT_MAX));  // FLANN indexes with int
    CHECK(leaf_size >= 1);

    // The scale: the least power of two times the list's own unit at or
    // above the largest channel, so that the list's 9-bit mantissas carry
    // over exactly (mapping/photons.h).
    const float largest = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, n, kGrain), 0.0f,
        [&](const tbb::blocked_range<size_t>& r, float m) {
            for (size_t i = r.begin(); i < r.end(); ++i) {
                CHECK(is_finite(photons.position(i)));
                m = std::max(m, std::max(photons.power(i).max_component(), 0.0f));
            }
            return m;
        },
        [](float a, float b) { return std::max(a, b); });
    float scale = 0.0f;
    // A list exponent E is this map's E - shift (-1: not a power of two of
    // the list's unit; each power then encoded anew).
    int shift = -1;
    if (largest > 0.0f) {
        const double unit = photons.scale();
        int e = 0;
        std::frexp(static_cast<double>(largest) / unit, &e);  // largest < unit 2^e
        scale = static_cast<float>(std::ldexp(unit, e));
        // value = unit m 2^(E - 136) = scale m 2^(E_map - 9), E_map = E - 127 - e
        // and the code's exponent E_map - kPowerExponentMin.
        shift = 127 + e + kPowerExponentMin;
        if (!(scale >= largest) || !std::isfinite(scale)) {
            scale = largest;  // denormal or huge units
            shift = -1;
        }
        for (int k = 0; k < 32; ++k) {
            power_unit_[k] = static_cast<float>(
                std::ldexp(static_cast<double>(scale), k + kPowerExponentMin - kPowerMantissaBits));
        }
    }

    const std::vector<uint32_t> order = morton_order(photons);
    throw_if_interrupted(interrupt, kPhase);
    positions_.resize(3 * n);
    wi_.resize(n);
    normal_.resize(n);
    power_.resize(n);
    bounces_.resize(n);
    if (grouped_) group_.resize(n);
    constexpr size_t kPrefetchAhead = 16;  // the gather in Morton order misses the cache
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kGrain), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i < range.end(); ++i) {
            if (i + kPrefetchAhead < n) __builtin_prefetch(&photons.data()[order[i + kPrefetchAhead]]);
            const size_t j = order[i];
            const Vec3 x = photons.position(j);
            positions_[3 * i] = x.x;
            positions_[3 * i + 1] = x.y;
            positions_[3 * i + 2] = x.z;
            const PhotonRecords::Codes k = photons.codes(j);
            wi_[i] = k.wi;
            normal_[i] = k.normal;
            const int code_exponent = static_cast<int>(k.power_exponent) - shift;
            if (shift >= 0 && k.power_exponent != 0 && code_exponent >= 0 && code_exponent < 32) {
                power_[i] = static_cast<uint32_t>(code_exponent) << 27 | k.power_mantissas;
            } else {
                power_[i] = encode_power(photons.power(j), scale);  // none, or below the map's floor
            }
            bounces_[i] = k.bounces;
            if (grouped_) group_[i] = k.group;
        }
    });
    throw_if_interrupted(interrupt, kPhase);
    if (n > 0) index_ = std::make_unique<Index>(positions_.data(), n, leaf_size);
    throw_if_interrupted(interrupt, kPhase);
    build_seconds_ =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

size_t PhotonMap::memory_bytes() const {
    return sizeof(*this) + positions_.capacity() * sizeof(float) +
           (wi_.capacity() + normal_.capacity() + power_.capacity()) * sizeof(uint32_t) +
           (bounces_.capacity() + group_.capacity()) * sizeof(uint16_t) +
           occupancy_.capacity() * sizeof(uint64_t) + (index_ ? index_->heap_bytes() : 0);
}

// ---------------------------------------------------------------- occupancy

namespace {

constexpr int kOccupancyBitsLog2 = 24;  // 2 MiB of bits: few collisions below ~10^6 cells

uint64_t occupancy_slot(int64_t x, int64_t y, int64_t z) {
    const uint64_t h = hash_values(static_cast<uint64_t>(x), static_cast<uint64_t>(y),
                                   static_cast<uint64_t>(z));
    return h >> (64 - kOccupancyBitsLog2);
}

}  // namespace

void PhotonMap::build_occupancy(float cell_size) {
    CHECK(cell_size > 0.0f);
    occupancy_cell_ = cell_size;
    occupancy_.assign((size_t{1} << kOccupancyBitsLog2) / 64, 0);
    const float inv = 1.0f / cell_size;
    for (size_t i = 0; i < size(); ++i) {
        const uint64_t slot = occupancy_slot(
            static_cast<int64_t>(std::floor(positions_[3 * i] * inv)),
            static_cast<int64_t>(std::floor(positions_[3 * i + 1] * inv)),
            static_cast<int64_t>(std::floor(positions_[3 * i + 2] * inv)));
        occupancy_[slot >> 6] |= uint64_t{1} << (slot & 63);
    }
}

bool PhotonMap::may_have_photons_near(const Vec3& p, float r) const {
    if (occupancy_.empty() || r > occupancy_cell_) return size() > 0;
    // The cube [p - r, p + r] meets at most two cells along each axis.
    const float inv = 1.0f / occupancy_cell_;
    int64_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = static_cast<int64_t>(std::floor((p[a] - r) * inv));
        hi[a] = static_cast<int64_t>(std::floor((p[a] + r) * inv));
    }
    for (int64_t x = lo[0]; x <= hi[0]; ++x) {
        for (int64_t y = lo[1]; y <= hi[1]; ++y) {
            for (int64_t z = lo[2]; z <= hi[2]; ++z) {
                const uint64_t slot = occupancy_slot(x, y, z);
                if (occupancy_[slot >> 6] & (uint64_t{1} << (slot & 63))) return true;
            }
        }
    }
    return false;
}

// -------------------------------------------------------------- result sets

namespace {

// The k nearest so far as a max-heap on d2 in caller-provided storage;
// worstDist() is the search radius^2 until k are held.
class KnnResult : public flann::ResultSet<float> {
public:
    KnnResult(PhotonNeighbor* heap, int k, float radius2) : heap_(heap), k_(k), radius2_(radius2) {}
    bool full() const override { return count_ == k_; }
    float worstDist() const override { return count_ == k_ ? heap_[0].d2 : radius2_; }
    void addPoint(float d2, size_t index) override {
        if (d2 < worstDist()) insert(d2, static_cast<uint32_t>(index));
    }
    int count() const { return count_; }

protected:
    void insert(float d2, uint32_t index) {
        if (count_ < k_) {
            int i = count_++;  // sift up
            while (i > 0 && heap_[(i - 1) / 2].d2 < d2) {
                heap_[i] = heap_[(i - 1) / 2];
                i = (i - 1) / 2;
            }
            heap_[i] = {index, d2};
            return;
        }
        int i = 0;  // replace the top and sift down
        for (;;) {
            const int l = 2 * i + 1;
            if (l >= k_) break;
            const int c = (l + 1 < k_ && heap_[l + 1].d2 > heap_[l].d2) ? l + 1 : l;
            if (heap_[c].d2 <= d2) break;
            heap_[i] = heap_[c];
            i = c;
        }
        heap_[i] = {index, d2};
    }

private:
    PhotonNeighbor* heap_;
    int k_;
    float radius2_;
    int count_ = 0;
};

// Every point within the radius, appended to a growing buffer.
class RadiusResult final : public flann::ResultSet<float> {
public:
    RadiusResult(std::vector<PhotonNeighbor>& buffer, float radius2)
        : buffer_(buffer), radius2_(radius2) {}
    bool full() const override { return true; }
    float worstDist() const override { return radius2_; }
    void addPoint(float d2, size_t index) override {
        if (!(d2 < radius2_)) return;
        if (count_ == buffer_.size()) buffer_.resize(std::max<size_t>(64, 2 * count_));
        buffer_[count_++] = {static_cast<uint32_t>(index), d2};
    }
    size_t count() const { return count_; }

private:
    std::vector<PhotonNeighbor>& buffer_;
    float radius2_;
    size_t count_ = 0;
};

// What decides whether a photon may enter an estimate at a query point.
struct Acceptance {
    const float* positions;
    const uint32_t* normals;
    const uint32_t* wis;
    const uint16_t* bounces;
    Vec3 p, n;         // query point and unit normal on the query's side
    float normal_cos;  // minimum n_i . n
    float tolerance2;  // plane_tolerance^2
    int max_bounces;   // most specular bounces of an accepted photon's path

    // Plane test against the search radius^2 r2.
    bool near_plane(uint32_t i, float r2) const {
        const Vec3 x(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
        return sqr(glm::dot(x - p, n)) <= tolerance2 * r2;
    }
    bool operator()(uint32_t i, float r2) const {
        return bounces[i] <= max_bounces &&
               glm::dot(decode_direction(normals[i]), n) >= normal_cos && near_plane(i, r2) &&
               glm::dot(decode_wi_unnormalised(wis[i]), n) > 0.0f;
    }
};

// k nearest accepted photons. The plane test uses the current search radius,
// which only shrinks, so every photon that passes it for the final radius
// has passed it here; PhotonMap::gather re-applies it for the final one.
class AcceptedKnnResult final : public KnnResult {
public:
    AcceptedKnnResult(PhotonNeighbor* heap, int k, float radius2, const Acceptance& accept)
        : KnnResult(heap, k, radius2), accept_(accept) {}
    void addPoint(float d2, size_t index) override {
        const float worst = worstDist();
        if (d2 < worst && accept_(static_cast<uint32_t>(index), worst)) {
            insert(d2, static_cast<uint32_t>(index));
        }
    }

private:
    const Acceptance& accept_;
};

const flann::SearchParams& exact_search() {
    static const flann::SearchParams params(-1, 0.0f, false);
    return params;
}

constexpr auto nearer = [](const PhotonNeighbor& a, const PhotonNeighbor& b) {
    return a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index);
};

}  // namespace

PhotonQuery::PhotonQuery(int k_capacity) : found_(static_cast<size_t>(std::max(k_capacity, 1))) {}

// FLANN 1.9.2's KDTreeSingleIndex::findNeighbors allocates one small vector
// (the per-axis distances, 12 bytes) per call itself; that is the only
// allocation of a query once the scratch has grown.
std::span<const PhotonNeighbor> PhotonMap::knn(const Vec3& p, int k, float max_radius,
                                               PhotonQuery& scratch) const {
    if (!index_ || k < 1 || !(max_radius > 0.0f)) return {};
    if (scratch.found_.size() < static_cast<size_t>(k)) scratch.found_.resize(k);
    KnnResult result(scratch.found_.data(), k, sqr(max_radius));
    index_->findNeighbors(result, &p.x, exact_search());
    const auto found = scratch.found_.begin();
    std::sort(found, found + result.count(), nearer);
    return {scratch.found_.data(), static_cast<size_t>(result.count())};
}

std::span<const PhotonNeighbor> PhotonMap::within_radius(const Vec3& p, float r,
                                                         PhotonQuery& scratch) const {
    if (!index_ || !(r > 0.0f)) return {};
    RadiusResult result(scratch.found_, sqr(r));
    index_->findNeighbors(result, &p.x, exact_search());
    const auto found = scratch.found_.begin();
    std::sort(found, found + static_cast<ptrdiff_t>(result.count()), nearer);
    return {scratch.found_.data(), result.count()};
}

// ------------------------------------------------------- density estimation

float PhotonMap::gather(const Vec3& p, const Vec3& n, const PhotonMapConfig& c,
                        const PhotonSelection& select, PhotonQuery& scratch) const {
    DCHECK(c.k >= 1 && c.max_radius > 0.0f);
    scratch.count_ = 0;
    if (select.fixed_radius > 0.0f) return gather_within(p, n, c, select, scratch);
    if (!index_ || !may_have_photons_near(p, c.max_radius)) return c.max_radius;
    if (scratch.found_.size() < static_cast<size_t>(c.k)) scratch.found_.resize(c.k);
    const Acceptance accept{positions_.data(), normal_.data(), wi_.data(), bounces_.data(), p,
                            n, c.normal_cos, sqr(c.plane_tolerance), select.max_bounces};
    AcceptedKnnResult result(scratch.found_.data(), c.k, sqr(c.max_radius), accept);
    index_->findNeighbors(result, &p.x, exact_search());
    const float r2 = result.worstDist();  // the k-th distance^2, or max_radius^2
    int kept = 0;
    for (int i = 0; i < result.count(); ++i) {
        const PhotonNeighbor& q = scratch.found_[i];
        if (accept.near_plane(q.index, r2)) scratch.found_[kept++] = q;
    }
    scratch.count_ = static_cast<size_t>(kept);
    return result.full() ? std::sqrt(r2) : c.max_radius;
}

// Every accepted photon within the fixed radius r; with the normalised
// kernel over that disc this is the fixed-radius density estimate
// (E[estimate] = the kernel-weighted mean density, no k - 1 correction).
float PhotonMap::gather_within(const Vec3& p, const Vec3& n, const PhotonMapConfig& c,
                               const PhotonSelection& select, PhotonQuery& scratch) const {
    const float r = select.fixed_radius;
    if (!index_ || !may_have_photons_near(p, r)) return r;
    const Acceptance accept{positions_.data(), normal_.data(), wi_.data(), bounces_.data(), p,
                            n, c.normal_cos, sqr(c.plane_tolerance), select.max_bounces};
    const float r2 = sqr(r);
    RadiusResult result(scratch.found_, r2);
    index_->findNeighbors(result, &p.x, exact_search());
    size_t kept = 0;
    for (size_t i = 0; i < result.count(); ++i) {
        const PhotonNeighbor& q = scratch.found_[i];
        if (accept(q.index, r2)) scratch.found_[kept++] = q;
    }
    scratch.count_ = kept;
    return r;
}

Color PhotonMap::estimate_irradiance(const Vec3& p, const Vec3& n, const PhotonMapConfig& c,
                                     PhotonQuery& scratch, float* radius_used,
                                     const PhotonSelection& select) const {
    const float r = gather(p, n, c, select, scratch);
    if (radius_used) *radius_used = r;
    Color E;
    if (!(r > 0.0f)) return E;  // k photons at one point: no density
    for (size_t i = 0; i < scratch.count_; ++i) {
        const PhotonNeighbor& q = scratch.found_[i];
        E += power(q.index) * kernel_weight(c.kernel, std::sqrt(q.d2), r);
    }
    return E;
}

Color PhotonMap::estimate_radiance(const Vec3& p, const Vec3& n_geometric, const Frame& shading,
                                   const Vec3& wo_local, const Material& m,
                                   const PhotonMapConfig& c, PhotonQuery& scratch,
                                   float* radius_used, const PhotonSelection& select,
                                   std::span<Color> by_group) const {
    const Vec3 wo = shading.to_world(wo_local);
    const Vec3 n = facing(n_geometric, wo);
    const bool split = grouped_ && !by_group.empty();
    if (split) std::fill(by_group.begin(), by_group.end(), Color(0.0f));
    const float r = gather(p, n, c, select, scratch);
    if (radius_used) *radius_used = r;
    Color L;
    if (!(r > 0.0f)) return L;
    // A Lambertian surface without shading normals reflects every accepted
    // photon (they all arrived on wo's side) by albedo / pi.
    if (is_lambertian(m) && std::abs(glm::dot(shading.n, n)) > 1.0f - 1e-6f) {
        Color E;
        for (size_t i = 0; i < scratch.count_; ++i) {
            const PhotonNeighbor& q = scratch.found_[i];
            const Color e = power(q.index) * kernel_weight(c.kernel, std::sqrt(q.d2), r);
            E += e;
            if (split) {
                DCHECK(group_[q.index] < by_group.size());
                by_group[group_[q.index]] += e;
            }
        }
        if (split) {
            for (Color& part : by_group) part = part * diffuse_reflectance(m) * kInvPi;
        }
        return E * diffuse_reflectance(m) * kInvPi;
    }
    for (size_t i = 0; i < scratch.count_; ++i) {
        const PhotonNeighbor& q = scratch.found_[i];
        const float w = kernel_weight(c.kernel, std::sqrt(q.d2), r);
        if (w == 0.0f) continue;
        const Vec3 wi_local = shading.to_local(wi(q.index));
        const Color l = bsdf_f(m, wo_local, wi_local, TransportMode::Radiance) * power(q.index) * w;
        L += l;
        if (split) {
            DCHECK(group_[q.index] < by_group.size());
            by_group[group_[q.index]] += l;
        }
    }
    return L;
}

}  // namespace caustica
