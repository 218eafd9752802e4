#include "core/motion.h"

#include <algorithm>
#include <cmath>

namespace caustica {

namespace {

glm::dquat shorter_slerp(const glm::dquat& a, glm::dquat b, double f) {
    if (glm::dot(a, b) < 0.0) b = -b;
    return glm::normalize(glm::slerp(a, b, f));
}

}  // namespace

MotionStep ShapeMotion::at(double tau) const {
    MotionStep s;
    if (keys.empty()) return s;
    tau = std::clamp(tau, 0.0, 1.0);
    const auto to_step = [](const MotionKey& k) { return MotionStep{k.translate, k.rotation, k.scale}; };
    if (tau <= keys.front().time) return to_step(keys.front());
    if (tau >= keys.back().time) return to_step(keys.back());
    size_t i = 0;
    while (i + 2 < keys.size() && keys[i + 1].time <= tau) ++i;
    const MotionKey& a = keys[i];
    const MotionKey& b = keys[i + 1];
    const double f = (tau - a.time) / (b.time - a.time);
    s.translate = glm::mix(a.translate, b.translate, f);
    s.scale = glm::mix(a.scale, b.scale, f);
    s.rotation = shorter_slerp(a.rotation, b.rotation, f);
    return s;
}

glm::dmat4 motion_matrix(const MotionStep& s, const DVec3& pivot) {
    glm::dmat4 m = glm::translate(glm::dmat4(1.0), pivot + s.translate);
    m = m * glm::mat4_cast(s.rotation);
    m = glm::scale(m, s.scale);
    return glm::translate(m, -pivot);
}

glm::dmat4 ShapeMotion::matrix(double tau) const { return motion_matrix(at(tau), pivot); }

int ShapeMotion::step_count() const {
    for (int n = 2; n <= kMaxExactSteps; ++n) {
        bool on_grid = true;
        for (const MotionKey& k : keys) {
            const double x = k.time * (n - 1);
            if (std::abs(x - std::round(x)) > 1e-9 * (n - 1)) {
                on_grid = false;
                break;
            }
        }
        if (on_grid) return n;
    }
    return kFineSteps;
}

std::vector<MotionStep> ShapeMotion::steps() const {
    const int n = step_count();
    std::vector<MotionStep> out(n);
    for (int i = 0; i < n; ++i) {
        out[i] = at(static_cast<double>(i) / (n - 1));
        if (i > 0 && glm::dot(out[i - 1].rotation, out[i].rotation) < 0.0) out[i].rotation = -out[i].rotation;
    }
    return out;
}

Bounds3 swept_bounds(const Bounds3& box, const ShapeMotion& motion) {
    // Samples at most 2 degrees of turn apart (at most 64 a step).
    const std::vector<double> times = motion.sample_times([&](double t0, double t1) {
        const double c = std::min(1.0, std::abs(glm::dot(motion.at(t0).rotation, motion.at(t1).rotation)));
        return static_cast<int>(std::clamp(std::ceil(2.0 * std::acos(c) / glm::radians(2.0)), 1.0, 64.0));
    });
    Bounds3 out;
    double pad = 0.0;
    MotionStep prev;
    for (size_t i = 0; i < times.size(); ++i) {
        const MotionStep step = motion.at(times[i]);
        const glm::dmat4 m = motion_matrix(step, motion.pivot);
        for (int k = 0; k < 8; ++k) out.extend(Vec3(DVec3(m * glm::dvec4(DVec3(box.corner(k)), 1.0))));
        if (i > 0) {
            // Between two samples a corner leaves their chord by at most its
            // distance from the axis times (1 / cos(half the turn) - 1), and
            // by the change of scale turned through the angle.
            const double cos_half = std::min(1.0, std::abs(glm::dot(prev.rotation, step.rotation)));
            const double angle = 2.0 * std::acos(cos_half);
            double r = 0.0, grow = 0.0;
            for (int k = 0; k < 8; ++k) {
                const DVec3 d = DVec3(box.corner(k)) - motion.pivot;
                r = std::max({r, glm::length(d * step.scale), glm::length(d * prev.scale)});
                grow = std::max(grow, glm::length(d * (step.scale - prev.scale)));
            }
            if (cos_half > 0.0) pad = std::max(pad, r * (1.0 / cos_half - 1.0) + 0.5 * angle * grow);
        }
        prev = step;
    }
    const Vec3 p(static_cast<float>(pad * 1.0001 + 1e-6 * (glm::length(DVec3(out.hi)) + glm::length(DVec3(out.lo)))));
    out.lo -= p;
    out.hi += p;
    return out;
}

}  // namespace caustica
