// The goniometric intensity distribution of a luminaire (type C photometry)
// and its sampling table, as an IES LM-63 file gives it (read by
// core/io/ies.h).
//
// Local frame of a goniometric luminaire: +z is the photometric nadir
// (vertical angle gamma = 0), the C = 0 half-plane contains +x, and C grows
// from +x toward +y. A goniometric light in the scene maps +z to its
// `direction` (default straight down).
#pragma once

#include <string>
#include <vector>

#include "core/math.h"
#include "core/sampling.h"

namespace caustica {

// Angles closer than this (degrees) count as equal: when a file's angle
// ranges are classified, and when a table's knots are found in a cell.
inline constexpr float kIesAngleToleranceDeg = 1e-3f;

enum class IesSymmetry {
    Axial,          // a single horizontal angle (0): rotationally symmetric
    Quadrilateral,  // horizontal angles 0..90: symmetric in both C-plane axes
    Bilateral,      // 0..180: symmetric about the C0-C180 plane
    Full,           // 0..360 (or -180..180 style full coverage): no symmetry
};

struct IesProfile {
    std::string file;
    int photometric_type = 1;            // 1 = type C (the only supported type)
    int num_lamps = 1;
    float lumens_per_lamp = -1.0f;       // -1: absolute photometry
    float multiplier = 1.0f;             // candela multiplier (already applied)
    std::vector<float> vertical_deg;     // gamma, ascending, within [0, 180]
    std::vector<float> horizontal_deg;   // C, ascending, as in the file (the older
                                         // 90..270 form is mirrored into a Full 0..360 table)
    std::vector<float> candela;          // [h * vertical_deg.size() + v], multiplier and
                                         // ballast factor applied
    IesSymmetry symmetry = IesSymmetry::Axial;

    // Candela at (gamma, C) in degrees, bilinear in the table, with the
    // file's symmetry unfolded; 0 outside the vertical range.
    float intensity(float gamma_deg, float c_deg) const;
    // Total luminous flux in lumens: the integral of intensity over the
    // sphere, exactly for the bilinear interpolant used by intensity().
    double total_lumens() const;
};

// Intensity table over the whole sphere of local directions, resampled from
// a profile (or any function), importance-sampled as a 2D piecewise-constant
// density in (cos gamma, C). Intensities in the profile's units (candela).
class GoniometricDistribution {
public:
    GoniometricDistribution() = default;
    explicit GoniometricDistribution(const IesProfile& profile, int n_gamma = 256, int n_c = 512);

    // Intensity toward a local unit direction: the profile's own bilinear
    // interpolant (IesProfile::intensity), not the sampling table.
    float intensity(const Vec3& w) const;
    // Samples a local direction with density `pdf` (per steradian) roughly
    // proportional to intensity. The table is conservative: wherever
    // intensity() can be non-zero the density is non-zero, so I(w) / pdf(w)
    // is an unbiased estimate of integral().
    Vec3 sample(Vec2 u, float* pdf) const;
    float pdf(const Vec3& w) const;
    // Integral of intensity over the sphere (lumens for candela).
    double integral() const { return integral_; }
    float max_intensity() const { return max_intensity_; }

private:
    IesProfile profile_;
    int n_gamma_ = 0, n_c_ = 0;
    Distribution2D distribution_;
    double integral_ = 0.0;
    float max_intensity_ = 0.0f;
};

}  // namespace caustica
