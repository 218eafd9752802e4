// Photon records as the shooting pass stores them (docs/design.md, "Data
// flow"): one per caustic photon that reached a non-specular surface after at
// least one specular bounce. The photon map and the illumination maps build
// their own compact structures from this list.
//
// `Photon` is a record decoded; the list stores each in 32 bytes
// (PhotonRecord), quantised as the photon map's own arrays are:
//
// | field     | stored as                                        | error            |
// |-----------|--------------------------------------------------|------------------|
// | position  | 3 floats                                         | none             |
// | wi        | octahedral, 2 x 12-bit snorm                     | < 0.06 degrees   |
// | normal    | octahedral, 2 x 10-bit snorm                     | < 0.24 degrees   |
// | power     | 3 x 9-bit mantissas, 8-bit shared exponent, in   | each channel     |
// |           | units of the list's power scale, rounded at      | within largest / 255, |
// |           | random (unbiased; see photons.cpp)               | expected error 0 |
// | surface   | 30 bits (a scene holds at most 2^30 shapes)      | none             |
// | primitive | 32 bits; for primitive 0 this word holds the uv  | none             |
// | uv        | for primitive 0 only: 2 x 16-bit unorm in [0, 1] | < 2^-17          |
// | bounces   | 11 bits (at most 1024, shoot.max_depth's range)  | none             |
// | group     | 7 bits (at most 64 light groups)                 | none             |
//
// The uv is kept for primitive 0 only: it is what the analytic shapes
// (spheres, quads, disks, cylinders, each of one primitive, uv in [0, 1])
// report, and what their illumination-map charts and the scene pilot's
// coverage read; the charts of meshes and instances place a photon by its
// position and triangle, never its uv, which decodes as (0, 0) for their
// other faces. A power the mantissas hold (a 9-bit integer times a power
// of two of the unit) stays exact; any other is rounded up or down at
// random, so that its expectation is exact. Normalising the list by the
// paths emitted changes its scale, not its records.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <iterator>
#include <memory>
#include <vector>

#include "core/color.h"
#include "core/math.h"

namespace caustica {

struct Photon {
    Vec3 position;
    Vec3 wi;        // unit direction toward where the photon came from
    Vec3 normal;    // unit geometric normal on the side the photon arrived from
    Color power;    // flux Phi in W, already divided by the paths emitted
    uint32_t surface = 0;    // shape index
    uint32_t primitive = 0;  // triangle index for meshes, 0 otherwise
    Vec2 uv;                 // surface coordinates (core/shapes.h, SurfacePoint::uv); see above
    uint16_t bounces = 0;    // specular scattering events on the path before arrival (>= 1)
    uint16_t group = 0;      // light group of the light that emitted it (passes/light_groups.h); 0 without
};

// One stored photon: 32 bytes, trivially copyable (the ranks exchange them
// as bytes, core/distributed.h).
struct PhotonRecord {
    float position[3];
    uint32_t slot;     // primitive; for primitive 0, u | v << 16 (16-bit unorm)
    uint32_t bits[4];  // surface 30 | wi 24 | normal 20 | power 35 | bounces 11 | group 7 | uv in slot 1
};
static_assert(sizeof(PhotonRecord) == 32);

constexpr uint32_t kMaxPhotonSurface = (1u << 30) - 1;
constexpr uint32_t kMaxPhotonBounces = (1u << 11) - 1;
constexpr uint32_t kMaxPhotonGroup = (1u << 7) - 1;
constexpr int kPhotonWiBits = 12;      // per octahedral coordinate
constexpr int kPhotonNormalBits = 10;  // per octahedral coordinate

// Octahedral map of a unit vector to two `bits`-bit snorm values (bits in
// [2, 16]), and back: decode_octahedral's result is a positive multiple of
// the direction (enough for sign tests), unit_octahedral's is unit.
uint32_t encode_octahedral(const Vec3& v, int bits);
Vec3 decode_octahedral(uint32_t code, int bits);
inline Vec3 unit_octahedral(uint32_t code, int bits) { return glm::normalize(decode_octahedral(code, bits)); }

// The stored photons with the power scale they share: a vector of
// PhotonRecord that reads and writes Photon values.
class PhotonRecords {
  public:
    PhotonRecords() { set_scale(1.0); }
    PhotonRecords(std::initializer_list<Photon> photons);

    size_t size() const { return records_.size(); }
    bool empty() const { return records_.empty(); }
    void reserve(size_t n) { records_.reserve(n); }
    void shrink_to_fit() { records_.shrink_to_fit(); }
    // New records are zero: photons of no power at the origin.
    void resize(size_t n) { records_.resize(n, PhotonRecord{}); }
    PhotonRecord* data() { return records_.data(); }
    const PhotonRecord* data() const { return records_.data(); }

    // Powers are encoded in units of the scale (W): non-negative channels
    // (a negative one is stored as 0; a non-finite power as NaN, so that
    // the caches' checks still refuse it).
    void push_back(const Photon& p) { records_.push_back(encode(p)); }
    void set(size_t i, const Photon& p) { records_[i] = encode(p); }
    Photon operator[](size_t i) const { return decode(records_[i]); }
    Photon back() const { return decode(records_.back()); }

    // The fields alone, for loops that read no more.
    Vec3 position(size_t i) const {
        const PhotonRecord& r = records_[i];
        return {r.position[0], r.position[1], r.position[2]};
    }
    uint32_t surface(size_t i) const { return records_[i].bits[0] & kMaxPhotonSurface; }
    uint32_t primitive(size_t i) const;
    Vec2 uv(size_t i) const;
    Color power(size_t i) const { return power_of(records_[i]); }
    uint16_t group(size_t i) const;
    uint16_t bounces(size_t i) const;
    // The codes as stored: the octahedral directions (decode_octahedral
    // with kPhotonWiBits, kPhotonNormalBits), the power's exponent (0:
    // none, 255: not finite; else a step of the list's unit times
    // 2^(exponent - 136)) and its three 9-bit mantissas, red in the lowest
    // bits, the bounces and the group.
    struct Codes {
        uint32_t wi, normal, power_exponent, power_mantissas;
        uint16_t bounces, group;
    };
    Codes codes(size_t i) const;

    // Appends `other`'s photons: its records as they are when its scale is
    // this list's, else re-encoded in this list's units.
    void append(const PhotonRecords& other);
    // Appends record i of `other` as it is stored (same scale).
    void push_record(const PhotonRecords& other, size_t i);
    // Calls f(Photon&) on each photon decoded, and stores it back.
    template <class F>
    void update(F f) {
        for (size_t i = 0; i < records_.size(); ++i) {
            Photon p = decode(records_[i]);
            f(p);
            records_[i] = encode(p);
        }
    }
    template <class Pred>
    void erase_if(Pred pred) {
        size_t out = 0;
        for (size_t i = 0; i < records_.size(); ++i) {
            if (!pred(decode(records_[i]))) records_[out++] = records_[i];
        }
        records_.resize(out);
    }

    double scale() const { return scale_; }
    // Multiplies every power by f > 0: exact, the records unchanged.
    void scale_power(double f) { set_scale(scale_ * f); }

    class const_iterator {
      public:
        using iterator_category = std::forward_iterator_tag;
        using value_type = Photon;
        using difference_type = std::ptrdiff_t;
        using pointer = void;
        using reference = Photon;
        const_iterator() = default;
        const_iterator(const PhotonRecords* list, size_t i) : list_(list), i_(i) {}
        Photon operator*() const { return (*list_)[i_]; }
        const_iterator& operator++() {
            ++i_;
            return *this;
        }
        const_iterator operator++(int) {
            const_iterator t = *this;
            ++i_;
            return t;
        }
        bool operator==(const const_iterator& o) const { return i_ == o.i_; }

      private:
        const PhotonRecords* list_ = nullptr;
        size_t i_ = 0;
    };
    const_iterator begin() const { return {this, 0}; }
    const_iterator end() const { return {this, records_.size()}; }

  private:
    PhotonRecord encode(const Photon& p) const;
    Photon decode(const PhotonRecord& r) const;
    Color power_of(const PhotonRecord& r) const;
    void set_scale(double s);

    using UnitTable = std::array<float, 256>;
    std::vector<PhotonRecord> records_;
    double scale_ = 1.0;
    // Shared: the lists of unit 1 (the shooting pass's chunks, one per 4096
    // paths) hold one table between them.
    std::shared_ptr<const UnitTable> unit_;
};

// The power a cache takes from each photon: every photon's, or only that of
// the photons of one light group (passes/light_groups.h), the others' zero
// while they still count where a cache counts photons (the illumination
// maps' adaptive footprints), so that every group's map has the footprints
// of the whole.
struct PowerMask {
    bool masked = false;  // false: every photon's power
    uint16_t group = 0;   // masked: only the photons of this group (Photon::group)
    Color power(const Photon& p) const { return !masked || p.group == group ? p.power : Color(0.0f); }
    Color power(const PhotonRecords& list, size_t i) const {
        return !masked || list.group(i) == group ? list.power(i) : Color(0.0f);
    }
};

struct PhotonList {
    PhotonRecords photons;
    uint64_t paths_emitted = 0;  // photon paths traced, stored or not
    // Motion blur (docs/motion.md): the paths traced in each slice of the
    // shutter, whose photons hold the slice in their group field; empty
    // when nothing moves.
    std::vector<uint64_t> paths_by_slice;
    // Summed in double: a float sum of 10^6 small powers drifts by percents.
    Color total_power() const {
        double sum[3] = {0.0, 0.0, 0.0};
        for (size_t i = 0; i < photons.size(); ++i) {
            const Color c = photons.power(i);
            for (int k = 0; k < 3; ++k) sum[k] += c[k];
        }
        return Color(static_cast<float>(sum[0]), static_cast<float>(sum[1]),
                     static_cast<float>(sum[2]));
    }
};

}  // namespace caustica
