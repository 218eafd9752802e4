#include "mapping/photons.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <memory>

#include "core/error.h"
#include "core/rng.h"

namespace caustica {

namespace {

// Bit fields of PhotonRecord::bits, offsets in bits from bits[0]'s lowest.
constexpr int kSurfaceAt = 0, kSurfaceBits = 30;
constexpr int kWiAt = 30, kWiBits = kPhotonWiBits;
constexpr int kNormalAt = kWiAt + 2 * kWiBits, kNormalBits = kPhotonNormalBits;
constexpr int kExponentAt = kNormalAt + 2 * kNormalBits, kExponentBits = 8;
constexpr int kMantissaAt = 82, kMantissaBits = 9;  // per channel
constexpr int kBouncesAt = 109, kBouncesBits = 11;
constexpr int kGroupAt = 120, kGroupBits = 7;
constexpr int kUvSlotAt = 127;  // set: `slot` holds the uv (primitive 0)
static_assert(kExponentAt == 74 && kGroupAt + kGroupBits == kUvSlotAt);

constexpr uint32_t kMantissaMax = (1u << kMantissaBits) - 1;  // 511
// value = scale m 2^(E - kBias - kMantissaBits), E in [1, 254]; E = 0: no
// power, E = 255: not finite.
constexpr int kBias = 127;
constexpr uint32_t kExponentNaN = 255;

struct Bits128 {
    uint64_t lo = 0, hi = 0;

    explicit Bits128(const uint32_t w[4])
        : lo(uint64_t(w[0]) | uint64_t(w[1]) << 32), hi(uint64_t(w[2]) | uint64_t(w[3]) << 32) {}
    Bits128() = default;
    void store(uint32_t w[4]) const {
        w[0] = static_cast<uint32_t>(lo);
        w[1] = static_cast<uint32_t>(lo >> 32);
        w[2] = static_cast<uint32_t>(hi);
        w[3] = static_cast<uint32_t>(hi >> 32);
    }
    uint32_t get(int at, int n) const {
        const uint64_t mask = (uint64_t{1} << n) - 1;
        if (at >= 64) return static_cast<uint32_t>((hi >> (at - 64)) & mask);
        if (at + n <= 64) return static_cast<uint32_t>((lo >> at) & mask);
        return static_cast<uint32_t>(((lo >> at) | (hi << (64 - at))) & mask);
    }
    void put(int at, int n, uint32_t v) {  // v < 2^n, the field zero before
        const uint64_t x = v;
        if (at >= 64) {
            hi |= x << (at - 64);
        } else {
            lo |= x << at;
            if (at + n > 64) hi |= x >> (64 - at);
        }
    }
};

// The slot's two readings (PhotonRecord::slot).
uint32_t primitive_of(const PhotonRecord& r) { return Bits128(r.bits).get(kUvSlotAt, 1) ? 0 : r.slot; }

Vec2 uv_of(const PhotonRecord& r) {
    if (!Bits128(r.bits).get(kUvSlotAt, 1)) return Vec2(0.0f);
    return Vec2(static_cast<float>(r.slot & 0xffffu), static_cast<float>(r.slot >> 16)) * (1.0f / 65535.0f);
}

uint32_t encode_unorm16(float f) {
    if (!(f > 0.0f)) return 0;  // NaN too
    return static_cast<uint32_t>(std::lround(std::min(f, 1.0f) * 65535.0f));
}

}  // namespace

uint32_t encode_octahedral(const Vec3& v, int bits) {
    const float l1 = std::abs(v.x) + std::abs(v.y) + std::abs(v.z);
    if (!(l1 > 0.0f) || !std::isfinite(l1)) return 0;  // decodes as +z
    float x = v.x / l1, y = v.y / l1;
    if (v.z < 0.0f) {
        const float fx = (1.0f - std::abs(y)) * (x >= 0.0f ? 1.0f : -1.0f);
        const float fy = (1.0f - std::abs(x)) * (y >= 0.0f ? 1.0f : -1.0f);
        x = fx;
        y = fy;
    }
    const float top = static_cast<float>((1 << (bits - 1)) - 1);
    const uint32_t mask = (1u << bits) - 1;
    const auto q = [&](float f) {
        const auto s = static_cast<int32_t>(std::lround(std::clamp(f, -1.0f, 1.0f) * top));
        return static_cast<uint32_t>(s) & mask;
    };
    return q(x) | (q(y) << bits);
}

Vec3 decode_octahedral(uint32_t code, int bits) {
    const float inv_top = 1.0f / static_cast<float>((1 << (bits - 1)) - 1);
    const int shift = 32 - bits;
    const auto s = [&](uint32_t c) {
        return static_cast<float>(static_cast<int32_t>(c << shift) >> shift) * inv_top;
    };
    const float x = s(code & ((1u << bits) - 1)), y = s(code >> bits);
    Vec3 v(x, y, 1.0f - std::abs(x) - std::abs(y));
    const float t = std::max(-v.z, 0.0f);
    v.x += v.x >= 0.0f ? -t : t;
    v.y += v.y >= 0.0f ? -t : t;
    return v;
}

PhotonRecords::PhotonRecords(std::initializer_list<Photon> photons) {
    set_scale(1.0);
    records_.reserve(photons.size());
    for (const Photon& p : photons) push_back(p);
}

namespace {

std::shared_ptr<const std::array<float, 256>> unit_table(double s) {
    auto t = std::make_shared<std::array<float, 256>>();
    (*t)[0] = 0.0f;
    for (uint32_t e = 1; e < kExponentNaN; ++e) {
        (*t)[e] = static_cast<float>(std::ldexp(s, static_cast<int>(e) - kBias - kMantissaBits));
    }
    (*t)[kExponentNaN] = std::numeric_limits<float>::quiet_NaN();
    return t;
}

}  // namespace

void PhotonRecords::set_scale(double s) {
    CHECK(s > 0.0 && std::isfinite(s));
    static const std::shared_ptr<const UnitTable> kUnitOne = unit_table(1.0);
    scale_ = s;
    unit_ = s == 1.0 ? kUnitOne : unit_table(s);
}

PhotonRecord PhotonRecords::encode(const Photon& p) const {
    PhotonRecord r{};
    r.position[0] = p.position.x;
    r.position[1] = p.position.y;
    r.position[2] = p.position.z;
    Bits128 b;
    b.put(kSurfaceAt, kSurfaceBits, std::min(p.surface, kMaxPhotonSurface));
    b.put(kWiAt, 2 * kWiBits, encode_octahedral(p.wi, kWiBits));
    b.put(kNormalAt, 2 * kNormalBits, encode_octahedral(p.normal, kNormalBits));
    CHECK(p.bounces <= kMaxPhotonBounces && p.group <= kMaxPhotonGroup);
    b.put(kBouncesAt, kBouncesBits, p.bounces);
    b.put(kGroupAt, kGroupBits, p.group);
    if (p.primitive == 0) {
        r.slot = encode_unorm16(p.uv.x) | encode_unorm16(p.uv.y) << 16;
        b.put(kUvSlotAt, 1, 1);
    } else {
        r.slot = p.primitive;
    }
    // Power in units of the scale.
    if (!p.power.is_finite()) {
        b.put(kExponentAt, kExponentBits, kExponentNaN);
    } else {
        const double c[3] = {std::max(0.0f, p.power.r) / scale_, std::max(0.0f, p.power.g) / scale_,
                             std::max(0.0f, p.power.b) / scale_};
        const double largest = std::max(c[0], std::max(c[1], c[2]));
        if (largest > 0.0) {
            // Rounded up or down at random, by a hash of the photon: each
            // mantissa's expectation is the value itself, so that photons of
            // one power (a mirror's, a light's straight through) do not all
            // round the same way and bias the caches by up to 1/1024; a value
            // the mantissas hold exactly stays exact, and one offset for the
            // three channels keeps equal channels equal (grey stays grey).
            const uint64_t h = hash_values(std::bit_cast<uint32_t>(p.position.x), std::bit_cast<uint32_t>(p.position.y),
                                           std::bit_cast<uint32_t>(p.position.z), p.surface, p.primitive);
            const double u = static_cast<double>(h >> 11) * 0x1p-53;  // in [0, 1)
            int e = 0;
            std::frexp(largest, &e);  // largest < 2^e: mantissa < 512
            e = std::max(e, 1 - kBias);
            // The exponent does not depend on u, so every channel is rounded
            // at random at a fixed step (unbiased); at it the largest
            // channel's floor(x + u) stays below 512.
            if (std::ldexp(largest, kMantissaBits - e) > kMantissaMax) ++e;
            e = std::min(e, 254 - kBias);  // saturates far beyond any light's power
            uint32_t m[3];
            for (int i = 0; i < 3; ++i) {
                m[i] = static_cast<uint32_t>(
                    std::min<double>(std::floor(std::ldexp(c[i], kMantissaBits - e) + u), kMantissaMax));
            }
            if (m[0] | m[1] | m[2]) {
                b.put(kExponentAt, kExponentBits, static_cast<uint32_t>(e + kBias));
                for (int i = 0; i < 3; ++i) b.put(kMantissaAt + kMantissaBits * i, kMantissaBits, m[i]);
            }
        }
    }
    b.store(r.bits);
    return r;
}

Color PhotonRecords::power_of(const PhotonRecord& r) const {
    const Bits128 b(r.bits);
    const float unit = (*unit_)[b.get(kExponentAt, kExponentBits)];
    return Color(static_cast<float>(b.get(kMantissaAt, kMantissaBits)) * unit,
                 static_cast<float>(b.get(kMantissaAt + kMantissaBits, kMantissaBits)) * unit,
                 static_cast<float>(b.get(kMantissaAt + 2 * kMantissaBits, kMantissaBits)) * unit);
}

Photon PhotonRecords::decode(const PhotonRecord& r) const {
    const Bits128 b(r.bits);
    Photon p;
    p.position = Vec3(r.position[0], r.position[1], r.position[2]);
    p.wi = unit_octahedral(b.get(kWiAt, 2 * kWiBits), kWiBits);
    p.normal = unit_octahedral(b.get(kNormalAt, 2 * kNormalBits), kNormalBits);
    p.power = power_of(r);
    p.surface = b.get(kSurfaceAt, kSurfaceBits);
    p.primitive = primitive_of(r);
    p.uv = uv_of(r);
    p.bounces = static_cast<uint16_t>(b.get(kBouncesAt, kBouncesBits));
    p.group = static_cast<uint16_t>(b.get(kGroupAt, kGroupBits));
    return p;
}

uint32_t PhotonRecords::primitive(size_t i) const { return primitive_of(records_[i]); }

Vec2 PhotonRecords::uv(size_t i) const { return uv_of(records_[i]); }

uint16_t PhotonRecords::group(size_t i) const {
    return static_cast<uint16_t>(Bits128(records_[i].bits).get(kGroupAt, kGroupBits));
}

uint16_t PhotonRecords::bounces(size_t i) const {
    return static_cast<uint16_t>(Bits128(records_[i].bits).get(kBouncesAt, kBouncesBits));
}

PhotonRecords::Codes PhotonRecords::codes(size_t i) const {
    const Bits128 b(records_[i].bits);
    return {b.get(kWiAt, 2 * kWiBits),
            b.get(kNormalAt, 2 * kNormalBits),
            b.get(kExponentAt, kExponentBits),
            b.get(kMantissaAt, 3 * kMantissaBits),
            static_cast<uint16_t>(b.get(kBouncesAt, kBouncesBits)),
            static_cast<uint16_t>(b.get(kGroupAt, kGroupBits))};
}

void PhotonRecords::append(const PhotonRecords& other) {
    if (other.scale_ == scale_) {
        records_.insert(records_.end(), other.records_.begin(), other.records_.end());
        return;
    }
    records_.reserve(records_.size() + other.size());
    for (size_t i = 0; i < other.size(); ++i) push_back(other[i]);
}

void PhotonRecords::push_record(const PhotonRecords& other, size_t i) {
    CHECK(other.scale_ == scale_);
    records_.push_back(other.records_[i]);
}

}  // namespace caustica
