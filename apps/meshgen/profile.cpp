#include "apps/meshgen/profile.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace caustica::meshgen {

namespace {

double cross(DVec2 a, DVec2 b) { return a.x * b.y - a.y * b.x; }
DVec2 left_normal(DVec2 d) { return {-d.y, d.x}; }
double orient(DVec2 a, DVec2 b, DVec2 c) { return cross(b - a, c - a); }

// Whether the closed segments [a, b] and [c, d] share a point.
bool segments_touch(DVec2 a, DVec2 b, DVec2 c, DVec2 d) {
    const double o1 = orient(a, b, c), o2 = orient(a, b, d);
    const double o3 = orient(c, d, a), o4 = orient(c, d, b);
    if (o1 == 0 && o2 == 0) {  // collinear: do the projections overlap?
        const DVec2 axis = b - a;
        const double t0 = glm::dot(c - a, axis), t1 = glm::dot(d - a, axis);
        return std::max(t0, t1) >= 0 && std::min(t0, t1) <= glm::dot(axis, axis);
    }
    return o1 * o2 <= 0 && o3 * o4 <= 0;
}

// The first pair of edges of the closed polygon that are not neighbours and
// touch, as a message, or "".
std::string self_intersection(const std::vector<DVec2>& p) {
    const size_t n = p.size();
    for (size_t i = 0; i < n; ++i) {
        for (size_t j = i + 2; j < n; ++j) {
            if (i == 0 && j == n - 1) continue;  // neighbours across the closing edge
            if (segments_touch(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n])) {
                return "edges " + std::to_string(i) + " and " + std::to_string(j) + " cross";
            }
        }
    }
    return "";
}

std::string point_name(size_t i, DVec2 p) {
    return "point " + std::to_string(i) + " (r = " + std::to_string(p.x) +
           ", y = " + std::to_string(p.y) + ")";
}

// The arc around `centre` from `from` by `sweep`, in pieces of at most
// `max_step`, without its first point; its last point is exactly `to`.
void append_arc(DVec2 centre, DVec2 from, DVec2 to, double sweep, double max_step,
                std::vector<DVec2>& out) {
    const double radius = glm::length(from - centre);
    const double start = std::atan2(from.y - centre.y, from.x - centre.x);
    const int pieces = std::max(1, int(std::ceil(std::abs(sweep) / max_step - 1e-9)));
    for (int k = 1; k < pieces; ++k) {
        const double a = start + sweep * k / pieces;
        out.push_back(centre + radius * DVec2(std::cos(a), std::sin(a)));
    }
    out.push_back(to);
}

// The round at corner c between the edge from prev and the edge to next: a
// circle of radius c.fillet tangent to both, touching them at distance
// c.fillet / tan(theta / 2) from the corner (theta: the angle between the
// edges), its centre on the bisector at c.fillet / sin(theta / 2).
struct Round {
    double tangent_length = 0.0;  // 0: no round (none asked for, or a straight corner)
    DVec2 t_in, t_out, centre;
    double sweep = 0.0;  // signed: the way the polygon turns there
};

Round round_at(DVec2 prev, const Corner& c, DVec2 next) {
    Round round;
    if (c.fillet == 0.0) return round;
    const DVec2 u = glm::normalize(prev - c.p), v = glm::normalize(next - c.p);
    const double theta = std::acos(std::clamp(glm::dot(u, v), -1.0, 1.0));
    round.tangent_length = c.fillet / std::tan(0.5 * theta);
    if (!(round.tangent_length > 0.0)) return Round{};
    round.t_in = c.p + round.tangent_length * u;
    round.t_out = c.p + round.tangent_length * v;
    round.centre = c.p + glm::normalize(u + v) * (c.fillet / std::sin(0.5 * theta));
    const double turn = cross(c.p - prev, next - c.p) > 0 ? 1.0 : -1.0;
    round.sweep = turn * (std::numbers::pi - theta);
    return round;
}

// Appends corner c rounded with its fillet: the tangent point on the edge
// from prev, the arc, the tangent point on the edge to next.
void append_rounded(DVec2 prev, const Corner& c, DVec2 next, double max_step,
                    std::vector<DVec2>& out) {
    const Round round = round_at(prev, c, next);
    if (round.tangent_length == 0.0) {
        out.push_back(c.p);
        return;
    }
    // Two fillets that use up their edge meet at one tangent point: keep it once.
    if (out.empty() || glm::length(out.back() - round.t_in) > 1e-9 * glm::length(prev - c.p)) {
        out.push_back(round.t_in);
    }
    append_arc(round.centre, round.t_in, round.t_out, round.sweep, max_step, out);
}

}  // namespace

std::string Profile::problem() const {
    const size_t n = points.size();
    if (n < 3) return "needs at least 3 points, has " + std::to_string(n);
    for (size_t i = 0; i < n; ++i) {
        const DVec2 p = points[i];
        if (!std::isfinite(p.x) || !std::isfinite(p.y)) return point_name(i, p) + " is not finite";
        const bool on_axis = i == 0 || i == n - 1;
        if (on_axis && p.x != 0.0) return point_name(i, p) + " must lie on the axis (r = 0)";
        if (!on_axis && !(p.x > 0.0)) return point_name(i, p) + " must lie off the axis (r > 0)";
        if (i > 0 && p == points[i - 1]) return point_name(i, p) + " repeats the point before";
    }
    if (!(enclosed_area(*this) > 0.0)) return "is not counter-clockwise in the (r, y) plane";
    const std::string crossing = self_intersection(points);
    return crossing.empty() ? "" : "is not simple: " + crossing;
}

Profile Profile::transformed(double scale, double lift) const {
    Profile out;
    out.points.reserve(points.size());
    for (const DVec2& p : points) out.points.push_back({scale * p.x, scale * p.y + lift});
    return out;
}

double enclosed_area(const Profile& profile) {
    const std::vector<DVec2>& p = profile.points;
    double twice_area = 0.0;
    for (size_t i = 0; i < p.size(); ++i) twice_area += cross(p[i], p[(i + 1) % p.size()]);
    return 0.5 * twice_area;
}

double revolved_volume(const Profile& profile) {
    const std::vector<DVec2>& p = profile.points;
    double six_moment = 0.0;  // 6 int int r dA
    for (size_t i = 0; i < p.size(); ++i) {
        const DVec2 a = p[i], b = p[(i + 1) % p.size()];
        six_moment += (a.x + b.x) * cross(a, b);
    }
    return 2.0 * std::numbers::pi * six_moment / 6.0;
}

std::vector<Corner> offset_chain(const std::vector<Corner>& chain, double distance) {
    if (chain.size() < 2) throw std::invalid_argument("offset_chain: needs at least 2 corners");
    std::vector<DVec2> normal;  // left unit normal of each edge
    for (size_t i = 0; i + 1 < chain.size(); ++i) {
        normal.push_back(left_normal(glm::normalize(chain[i + 1].p - chain[i].p)));
    }
    std::vector<Corner> out;
    out.push_back({chain.front().p + distance * normal.front(), 0.0});
    for (size_t i = 1; i + 1 < chain.size(); ++i) {
        const DVec2 d_in = chain[i].p - chain[i - 1].p, d_out = chain[i + 1].p - chain[i].p;
        const double turn = cross(d_in, d_out);
        // Shifted edge lines: q_in + s d_in and q_out + t d_out; they meet at s.
        const DVec2 q_in = chain[i - 1].p + distance * normal[i - 1];
        const DVec2 q_out = chain[i].p + distance * normal[i];
        const DVec2 p = turn == 0.0 ? q_out : q_in + d_in * (cross(q_out - q_in, d_out) / turn);
        const double fillet =
            chain[i].fillet == 0.0
                ? 0.0
                : std::max(0.0, chain[i].fillet + (turn > 0 ? -distance : distance));
        out.push_back({p, fillet});
    }
    out.push_back({chain.back().p + distance * normal.back(), 0.0});
    return out;
}

DVec2 at_height(DVec2 a, DVec2 b, double y) {
    if (a.y == b.y) throw std::invalid_argument("at_height: the line is horizontal");
    return a + (b - a) * ((y - a.y) / (b.y - a.y));
}

DVec2 at_radius(DVec2 a, DVec2 b, double r) {
    if (a.x == b.x) throw std::invalid_argument("at_radius: the line is vertical");
    return a + (b - a) * ((r - a.x) / (b.x - a.x));
}

ProfileBuilder::ProfileBuilder(double max_arc_step) : max_arc_step_(max_arc_step) {
    if (!(max_arc_step > 0.0)) throw std::invalid_argument("ProfileBuilder: arc step must be > 0");
}

ProfileBuilder& ProfileBuilder::corner(DVec2 p, double fillet) {
    corners_.push_back({p, fillet});
    return *this;
}

ProfileBuilder& ProfileBuilder::corners(const std::vector<Corner>& chain) {
    corners_.insert(corners_.end(), chain.begin(), chain.end());
    return *this;
}

ProfileBuilder& ProfileBuilder::arc_to(DVec2 end, DVec2 centre, Turn turn) {
    if (corners_.empty()) {
        throw std::invalid_argument("ProfileBuilder::arc_to: no corner to start from");
    }
    const DVec2 from = corners_.back().p;
    const double radius = glm::length(from - centre);
    if (std::abs(glm::length(end - centre) - radius) > 1e-9 * radius) {
        throw std::invalid_argument("ProfileBuilder::arc_to: the end is not on the circle");
    }
    const double turned = std::atan2(end.y - centre.y, end.x - centre.x) -
                          std::atan2(from.y - centre.y, from.x - centre.x);
    // The counter-clockwise sweep in (0, 2 pi], or the clockwise one in [-2 pi, 0).
    double sweep = std::fmod(turned + 4.0 * std::numbers::pi, 2.0 * std::numbers::pi);
    if (sweep <= 0.0) sweep += 2.0 * std::numbers::pi;
    if (turn == Turn::Clockwise) sweep -= 2.0 * std::numbers::pi;
    std::vector<DVec2> points;
    append_arc(centre, from, end, sweep, max_arc_step_, points);
    for (const DVec2& p : points) corners_.push_back({p, 0.0});
    return *this;
}

Profile ProfileBuilder::build() const {
    const size_t n = corners_.size();
    if (n < 3) throw std::invalid_argument("profile needs at least 3 corners");
    if (corners_.front().fillet != 0.0 || corners_.back().fillet != 0.0) {
        throw std::invalid_argument("profile: the corners on the axis cannot be rounded");
    }
    // How much of its two edges corner i's round takes (the axis corners: none).
    const auto tangent = [&](size_t i) {
        if (i == 0 || i + 1 == n) return 0.0;
        return round_at(corners_[i - 1].p, corners_[i], corners_[i + 1].p).tangent_length;
    };
    for (size_t i = 0; i + 1 < n; ++i) {
        const double edge = glm::length(corners_[i + 1].p - corners_[i].p);
        const double used = tangent(i) + tangent(i + 1);
        if (used > edge * (1.0 + 1e-9)) {
            throw std::invalid_argument("profile: the fillets at corners " + std::to_string(i) +
                                        " and " + std::to_string(i + 1) + " need " +
                                        std::to_string(used) + " m of an edge " +
                                        std::to_string(edge) + " m long");
        }
    }
    Profile profile;
    profile.points.push_back(corners_.front().p);
    for (size_t i = 1; i + 1 < n; ++i) {
        append_rounded(corners_[i - 1].p, corners_[i], corners_[i + 1].p, max_arc_step_,
                       profile.points);
    }
    profile.points.push_back(corners_.back().p);
    const std::string problem = profile.problem();
    if (!problem.empty()) throw std::invalid_argument("profile " + problem);
    return profile;
}

}  // namespace caustica::meshgen
