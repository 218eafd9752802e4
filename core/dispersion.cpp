#include "core/dispersion.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace caustica {

Dispersion Dispersion::constant(double n) {
    Dispersion d;
    d.model = Model::Constant;
    d.n = n;
    return d;
}

Dispersion Dispersion::sellmeier(std::array<double, 4> B, std::array<double, 4> C) {
    Dispersion d;
    d.model = Model::Sellmeier;
    d.B = B;
    d.C = C;
    return d;
}

Dispersion Dispersion::cauchy(double A, double B) {
    Dispersion d;
    d.model = Model::Cauchy;
    d.cauchy_A = A;
    d.cauchy_B = B;
    return d;
}

Dispersion Dispersion::abbe(double n_d, double V_d) {
    if (!(V_d > 0.0)) return constant(n_d);
    const double lf = kLineF * 1e-3, ld = kLineD * 1e-3, lc = kLineC * 1e-3;
    // n_F - n_C = B (1 / L_F^2 - 1 / L_C^2) = (n_d - 1) / V_d.
    const double B = (n_d - 1.0) / V_d / (1.0 / (lf * lf) - 1.0 / (lc * lc));
    return cauchy(n_d - B / (ld * ld), B);
}

double Dispersion::ior(double lambda_nm) const {
    const double L = lambda_nm * 1e-3;
    const double L2 = L * L;
    switch (model) {
        case Model::Constant:
            return n;
        case Model::Cauchy:
            return cauchy_A + cauchy_B / L2;
        case Model::Sellmeier: {
            double n2 = 1.0;
            for (size_t i = 0; i < B.size(); ++i) {
                if (B[i] != 0.0) n2 += B[i] * L2 / (L2 - C[i]);
            }
            return std::sqrt(std::max(n2, 0.0));
        }
    }
    return n;
}

double Dispersion::abbe_number() const {
    if (!dispersive()) return 0.0;
    const double spread = ior(kLineF) - ior(kLineC);
    return spread != 0.0 ? (ior(kLineD) - 1.0) / spread : 0.0;
}

std::string Dispersion::problem() const {
    constexpr double kLow = 360.0, kHigh = 830.0;
    if (model == Model::Sellmeier) {
        for (size_t i = 0; i < B.size(); ++i) {
            if (!std::isfinite(B[i]) || !std::isfinite(C[i])) return "a coefficient is not finite";
            if (B[i] == 0.0) continue;
            const double pole = std::sqrt(std::max(C[i], 0.0)) * 1e3;  // nm
            if (C[i] > 0.0 && pole >= kLow && pole <= kHigh) {
                char text[128];
                std::snprintf(text, sizeof text, "C%zu = %g um^2 puts a pole at %.1f nm, inside 360-830 nm",
                              i + 1, C[i], pole);
                return text;
            }
        }
    }
    for (double l = kLow; l <= kHigh; l += 1.0) {
        const double v = ior(l);
        if (!std::isfinite(v) || !(v >= 1.0)) {
            char text[96];
            std::snprintf(text, sizeof text, "n(%.0f nm) = %g, not a finite index of 1 or more", l, v);
            return text;
        }
    }
    return "";
}

namespace {

struct Named {
    const char* name;
    Dispersion (*make)();
};

// Published coefficients (Sellmeier, C in um^2):
// - N-BK7 ("BK7"), N-BAF10 ("BAF10"), SF11, F2, N-FK51A, N-LASF9, N-SF5
//   and N-SF10: the Schott optical glass catalogue.
// - Fused silica: I. H. Malitson, JOSA 55, 1205 (1965).
// - Sapphire (ordinary ray): I. H. Malitson and M. J. Dodge, JOSA 62,
//   1405 (1972).
// - Diamond: F. Peter, Z. Phys. 15, 358 (1923).
// - Cubic zirconia: D. L. Wood and K. Nassau, Appl. Opt. 21, 2978 (1982).
// - Water at 20 C: n_d = 1.3330, V_d = 55.8 (the Abbe form).
// - Lead crystal: Schott LF5 (glass code 581409: n_d 1.58144, V_d 40.85),
//   the catalogue's light lead flint, standing for full lead crystal
//   glassware (at least 30 % PbO and n_D >= 1.545 by EU directive
//   69/493/EEC, which quotes no dispersion). Also by its own name, "LF5".
const Named kCatalogue[] = {
    {"BK7", [] { return Dispersion::sellmeier({1.03961212, 0.231792344, 1.01046945, 0.0},
                                               {0.00600069867, 0.0200179144, 103.560653, 0.0}); }},
    {"BAF10", [] { return Dispersion::sellmeier({1.5851495, 0.143559385, 1.08521269, 0.0},
                                                 {0.00926681282, 0.0424489805, 105.613573, 0.0}); }},
    {"SF11", [] { return Dispersion::sellmeier({1.73759695, 0.313747346, 1.89878101, 0.0},
                                                {0.013188707, 0.0623068142, 155.23629, 0.0}); }},
    {"F2", [] { return Dispersion::sellmeier({1.34533359, 0.209073176, 0.937357162, 0.0},
                                              {0.00997743871, 0.0470450767, 111.886764, 0.0}); }},
    {"N-FK51A", [] { return Dispersion::sellmeier({0.971247817, 0.216901417, 0.904651666, 0.0},
                                                   {0.00472301995, 0.0153575612, 168.68133, 0.0}); }},
    {"N-LASF9", [] { return Dispersion::sellmeier({2.00029547, 0.298926886, 1.80691843, 0.0},
                                                   {0.0121426017, 0.0538736236, 156.530829, 0.0}); }},
    {"N-SF5", [] { return Dispersion::sellmeier({1.52481889, 0.187085527, 1.42729015, 0.0},
                                                 {0.011254756, 0.0588995392, 129.141675, 0.0}); }},
    {"N-SF10", [] { return Dispersion::sellmeier({1.62153902, 0.256287842, 1.64447552, 0.0},
                                                  {0.0122241457, 0.0595736775, 147.468793, 0.0}); }},
    {"fused silica", [] {
         return Dispersion::sellmeier({0.6961663, 0.4079426, 0.8974794, 0.0},
                                      {0.0684043 * 0.0684043, 0.1162414 * 0.1162414, 9.896161 * 9.896161, 0.0});
     }},
    {"sapphire", [] {
         return Dispersion::sellmeier({1.4313493, 0.65054713, 5.3414021, 0.0},
                                      {0.0726631 * 0.0726631, 0.1193242 * 0.1193242, 18.028251 * 18.028251, 0.0});
     }},
    {"diamond", [] { return Dispersion::sellmeier({0.3306, 4.3356, 0.0, 0.0}, {0.1750 * 0.1750, 0.1060 * 0.1060, 0.0, 0.0}); }},
    {"cubic zirconia", [] {
         return Dispersion::sellmeier({1.347091, 2.117788, 9.452943, 0.0},
                                      {0.062543 * 0.062543, 0.166739 * 0.166739, 24.320570 * 24.320570, 0.0});
     }},
    {"water", [] { return Dispersion::abbe(1.3330, 55.8); }},
    {"lead crystal", [] {
         return Dispersion::sellmeier({1.28035628, 0.163505973, 0.893930112, 0.0},
                                      {0.00929854416, 0.0449135769, 110.493685, 0.0});
     }},
};

// Lower case, without spaces, dashes and underscores; "N-BK7" and
// "N-BAF10" are the catalogue's BK7 and BAF10 (their coefficients are the
// lead-free glasses'), "FK51A" and "LASF9" its N-FK51A and N-LASF9 (the
// only ones Schott makes). SF11 and F2 are the lead glasses: N-SF11 and
// N-F2 are other glasses, not in the catalogue; N-SF5 and N-SF10 are the
// lead-free ones, and SF5 and SF10 other glasses.
std::string glass_key(std::string_view name) {
    std::string key;
    for (char c : name) {
        if (c == ' ' || c == '-' || c == '_') continue;
        key += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    if (key == "nbk7" || key == "nbaf10") key.erase(0, 1);
    if (key == "fk51a") key = "nfk51a";
    if (key == "lasf9") key = "nlasf9";
    if (key == "lf5") key = "leadcrystal";
    return key;
}

}  // namespace

std::optional<Dispersion> named_glass(std::string_view name) {
    const std::string key = glass_key(name);
    for (const Named& g : kCatalogue) {
        if (glass_key(g.name) == key) return g.make();
    }
    return std::nullopt;
}

const std::vector<std::string>& glass_names() {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> v;
        for (const Named& g : kCatalogue) v.emplace_back(g.name);
        return v;
    }();
    return names;
}

}  // namespace caustica
