// The index of refraction of a dielectric as a function of wavelength:
// constant, Sellmeier, Cauchy, or n_d with the Abbe number V_d (the form of
// glTF's KHR_materials_dispersion), and a catalogue of named glasses and
// gems from published coefficients. Wavelengths in nanometres; the
// formulas' own in micrometres.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace caustica {

// The Fraunhofer lines the optical glass catalogues quote indices at (nm):
// F (hydrogen), d (helium), C (hydrogen).
inline constexpr double kLineF = 486.1327;
inline constexpr double kLineD = 587.5618;
inline constexpr double kLineC = 656.2725;

struct Dispersion {
    enum class Model { Constant, Sellmeier, Cauchy };
    Model model = Model::Constant;
    // Constant: n.
    double n = 1.5;
    // Sellmeier: n^2 = 1 + sum_i B_i L^2 / (L^2 - C_i), L in um, C_i in um^2
    // (terms with B_i = 0 left out).
    std::array<double, 4> B{}, C{};
    // Cauchy: n = A + B / L^2 (L in um).
    double cauchy_A = 1.5, cauchy_B = 0.0;

    static Dispersion constant(double n);
    static Dispersion sellmeier(std::array<double, 4> B, std::array<double, 4> C);
    static Dispersion cauchy(double A, double B);
    // n_d at the d line and the Abbe number V_d = (n_d - 1) / (n_F - n_C):
    // the Cauchy curve through n_d whose n_F - n_C gives V_d, as glTF's
    // KHR_materials_dispersion defines it. V_d = 0 means no dispersion.
    static Dispersion abbe(double n_d, double V_d);

    double ior(double lambda_nm) const;
    bool dispersive() const { return model != Model::Constant && !(model == Model::Cauchy && cauchy_B == 0.0); }
    // (n_d - 1) / (n_F - n_C); 0 when not dispersive.
    double abbe_number() const;
    // Why `ior` is not a usable index over 360-830 nm (below 1, not
    // finite, a pole of the Sellmeier sum inside it), or "" when it is.
    std::string problem() const;
};

// A named glass or gem of the catalogue (case-insensitive, spaces and
// dashes ignored: "BK7", "n-bk7", "fused silica"), or nullopt.
std::optional<Dispersion> named_glass(std::string_view name);
// The catalogue's names as documented, in order.
const std::vector<std::string>& glass_names();

}  // namespace caustica
