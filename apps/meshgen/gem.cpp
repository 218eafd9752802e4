#include "apps/meshgen/gem.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace caustica::meshgen {

namespace {

constexpr double kPi = std::numbers::pi;

double to_radians(double degrees) { return degrees * kPi / 180.0; }

// The horizontal point at radius r and azimuth phi, at height y.
DVec3 at(double r, double phi, double y) { return {r * std::cos(phi), y, r * std::sin(phi)}; }

// A plane tilted by `tilt` from horizontal towards azimuth phi (upward-facing
// for up = +1, downward for up = -1) through point x.
Plane tilted_plane(double tilt, double phi, double up, const DVec3& x) {
    const DVec3 n(std::sin(tilt) * std::cos(phi), up * std::cos(tilt),
                  std::sin(tilt) * std::sin(phi));
    return {n, glm::dot(n, x)};
}

// The construction's points (see gem.h), with the girdle's middle at y = 0.
struct BrilliantPoints {
    double R, h, tan_crown, tan_pavilion, table_height, culet_height;

    explicit BrilliantPoints(const BrilliantCut& cut)
        : R(0.5 * cut.diameter),
          h(0.5 * cut.girdle * cut.diameter),
          tan_crown(std::tan(to_radians(cut.crown_angle))),
          tan_pavilion(std::tan(to_radians(cut.pavilion_angle))),
          table_height(h + (R - cut.table * R) * tan_crown),
          culet_height(-h - R * tan_pavilion),
          cut_(cut) {}

    static double phi(int k) { return k * kPi / 4; }
    static double between(int k) { return phi(k) + kPi / 8; }  // azimuth of S_k, H_k, P_k

    DVec3 G(int k, double up) const { return at(R, phi(k), up * h); }
    DVec3 H(int k, double up) const { return at(R, between(k), up * h); }
    DVec3 C(int k) const { return at(cut_.table * R, phi(k), table_height); }
    DVec3 S(int k) const {
        const double table_edge = cut_.table * R * std::cos(kPi / 8);
        const double r = table_edge + cut_.star * (R - table_edge);
        return at(r, between(k), h + (R - r * std::cos(kPi / 8)) * tan_crown);
    }
    DVec3 P(int k) const {
        const double r = (1.0 - cut_.lower_girdle) * R;
        return at(r, between(k), -h - (R - r * std::cos(kPi / 8)) * tan_pavilion);
    }

  private:
    BrilliantCut cut_;
};

std::vector<Facet> brilliant_facets(const BrilliantCut& cut) {
    const BrilliantPoints pt(cut);
    const DVec3 centre(0.0);
    const double crown = to_radians(cut.crown_angle), pavilion = to_radians(cut.pavilion_angle);
    std::vector<Facet> f;
    f.push_back({FacetKind::Table, {DVec3(0, 1, 0), pt.table_height}});
    for (int k = 0; k < 8; ++k) {
        f.push_back({FacetKind::Star, plane_through(pt.C(k), pt.C(k + 1), pt.S(k), centre)});
    }
    for (int k = 0; k < 8; ++k) {
        f.push_back({FacetKind::Bezel, tilted_plane(crown, pt.phi(k), +1, pt.G(k, +1))});
    }
    for (int k = 0; k < 8; ++k) {
        f.push_back(
            {FacetKind::UpperGirdle, plane_through(pt.S(k), pt.G(k, +1), pt.H(k, +1), centre)});
        f.push_back(
            {FacetKind::UpperGirdle, plane_through(pt.S(k), pt.H(k, +1), pt.G(k + 1, +1), centre)});
    }
    for (int k = 0; k < 8; ++k) {
        f.push_back(
            {FacetKind::LowerGirdle, plane_through(pt.P(k), pt.G(k, -1), pt.H(k, -1), centre)});
        f.push_back(
            {FacetKind::LowerGirdle, plane_through(pt.P(k), pt.H(k, -1), pt.G(k + 1, -1), centre)});
    }
    for (int k = 0; k < 8; ++k) {
        f.push_back({FacetKind::PavilionMain, tilted_plane(pavilion, pt.phi(k), -1, pt.G(k, -1))});
    }
    // Girdle faces between the polygon's corners at multiples of 2 pi / sides.
    const double step = 2.0 * kPi / cut.girdle_sides;
    for (int j = 0; j < cut.girdle_sides; ++j) {
        const double psi = (j + 0.5) * step;
        f.push_back({FacetKind::Girdle,
                     {DVec3(std::cos(psi), 0, std::sin(psi)), pt.R * std::cos(0.5 * step)}});
    }
    return f;
}

// Raises every plane by dy.
void lift_planes(std::vector<Facet>& facets, double dy) {
    for (Facet& facet : facets) facet.plane.d += facet.plane.n.y * dy;
}

}  // namespace

std::string BrilliantCut::problem() const {
    const auto fraction = [](double v) { return v > 0.0 && v < 1.0; };
    if (!(diameter > 0.0) || !std::isfinite(diameter)) {
        return "diameter must be a finite number > 0, got " + std::to_string(diameter);
    }
    if (!fraction(table)) return "table must lie in (0, 1), got " + std::to_string(table);
    if (!(crown_angle > 0.0 && crown_angle < 90.0)) {
        return "crown angle must lie in (0, 90) degrees, got " + std::to_string(crown_angle);
    }
    if (!(pavilion_angle > 0.0 && pavilion_angle < 90.0)) {
        return "pavilion angle must lie in (0, 90) degrees, got " + std::to_string(pavilion_angle);
    }
    if (!fraction(girdle)) return "girdle must lie in (0, 1), got " + std::to_string(girdle);
    if (!fraction(star)) return "star must lie in (0, 1), got " + std::to_string(star);
    if (!fraction(lower_girdle)) {
        return "lower girdle must lie in (0, 1), got " + std::to_string(lower_girdle);
    }
    if (girdle_sides < 16 || girdle_sides % 16 != 0 || girdle_sides > 4096) {
        return "girdle sides must be a multiple of 16 in [16, 4096], got " +
               std::to_string(girdle_sides);
    }
    if (!std::isfinite(lift)) return "lift must be finite, got " + std::to_string(lift);
    return "";
}

const char* facet_kind_name(FacetKind kind) {
    switch (kind) {
        case FacetKind::Table:
            return "table";
        case FacetKind::Star:
            return "star";
        case FacetKind::Bezel:
            return "bezel";
        case FacetKind::UpperGirdle:
            return "upper girdle";
        case FacetKind::LowerGirdle:
            return "lower girdle";
        case FacetKind::PavilionMain:
            return "pavilion main";
        case FacetKind::Girdle:
            return "girdle";
    }
    return "?";
}

int standard_facet_count(FacetKind kind, int girdle_sides) {
    switch (kind) {
        case FacetKind::Table:
            return 1;
        case FacetKind::Star:
        case FacetKind::Bezel:
        case FacetKind::PavilionMain:
            return 8;
        case FacetKind::UpperGirdle:
        case FacetKind::LowerGirdle:
            return 16;
        case FacetKind::Girdle:
            return girdle_sides;
    }
    return 0;
}

Gem brilliant(const BrilliantCut& cut) {
    const std::string problem = cut.problem();
    if (!problem.empty()) throw std::invalid_argument("brilliant: " + problem);
    Gem gem;
    gem.facets = brilliant_facets(cut);
    lift_planes(gem.facets, cut.lift - BrilliantPoints(cut).culet_height);

    std::vector<Plane> planes;
    for (const Facet& facet : gem.facets) planes.push_back(facet.plane);
    const double extent = 2.0 * cut.diameter + std::abs(cut.lift);
    const ConvexPolyhedron solid = intersect_half_spaces(planes, extent, 1e-9 * cut.diameter);
    for (size_t f = 0; f < solid.faces.size(); ++f) {
        if (solid.faces[f].empty()) {
            throw std::invalid_argument(std::string("brilliant: these proportions leave no ") +
                                        facet_kind_name(gem.facets[f].kind) + " facet " +
                                        std::to_string(f));
        }
    }
    gem.mesh = triangulate(solid, gem.facet_of_triangle);
    return gem;
}

}  // namespace caustica::meshgen
