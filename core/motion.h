// Motion blur (docs/motion.md): a shape's motion over the camera's shutter,
// as transform keyframes applied to the shape as scene.toml places it.
//
// Time is normalised to the shutter: tau = (t - open) / (close - open) in
// [0, 1]. Keyframe k moves a point x of the placed shape to
//   pivot + translate_k + R_k (scale_k * (x - pivot)),
// and between keyframes the scale and the translation are interpolated
// linearly and the rotation by spherical linear interpolation (the shorter
// way; the loader refuses keyframes half a turn or more apart). Before the
// first keyframe and after the last, the shape holds still.
//
// The ray engine (core/embree_scene.cpp) takes the motion as an Embree
// motion-blur instance of `step_count()` transforms evenly spaced over the
// shutter (in the decomposed, quaternion form, so that rotations are
// interpolated as rotations): the keyframes' own times when they fall on
// such a grid of at most kMaxExactSteps, else kFineSteps samples of the
// interpolation above. Shading asks the ray engine for the transform at a
// ray's time, so hits and surface points always agree.
#pragma once

#include <glm/gtc/quaternion.hpp>

#include <algorithm>
#include <vector>

#include "core/math.h"
#include "core/shapes.h"

namespace caustica {

struct MotionKey {
    double time = 0.0;  // normalised to the shutter, in [0, 1]
    DVec3 translate{0.0};
    glm::dquat rotation{1.0, 0.0, 0.0, 0.0};
    DVec3 scale{1.0};
};

// A transform by its parts, as the interpolation and the ray engine take it.
struct MotionStep {
    DVec3 translate{0.0};
    glm::dquat rotation{1.0, 0.0, 0.0, 0.0};
    DVec3 scale{1.0};
};

struct ShapeMotion {
    static constexpr int kMaxExactSteps = 65;
    static constexpr int kFineSteps = 129;

    DVec3 pivot{0.0};
    std::vector<MotionKey> keys;  // at least two, times increasing

    // The interpolated parts at normalised time tau (clamped to [0, 1]).
    MotionStep at(double tau) const;
    // The point map x -> world at tau, as a 4x4 affine matrix.
    glm::dmat4 matrix(double tau) const;
    // Evenly spaced steps over [0, 1] for the ray engine (see above); step i
    // is at time i / (step_count() - 1). Consecutive steps' quaternions
    // have a positive dot product, so any interpolation of them takes the
    // same (shorter) way.
    int step_count() const;
    std::vector<MotionStep> steps() const;
    // Sample times of the motion, increasing: 0, 1, every keyframe's (the
    // way bends there), and each of the ray engine's steps [t0, t1] split
    // into parts(t0, t1) equal parts, so that the motion between two
    // samples is as smooth as a caller needs.
    template <typename Parts>
    std::vector<double> sample_times(Parts parts) const;
};

template <typename Parts>
std::vector<double> ShapeMotion::sample_times(Parts parts) const {
    const int n = step_count();
    std::vector<double> times;
    for (int k = 0; k + 1 < n; ++k) {
        const double t0 = double(k) / (n - 1), t1 = double(k + 1) / (n - 1);
        const int count = parts(t0, t1);
        for (int p = 0; p < count; ++p) times.push_back(t0 + (t1 - t0) * p / count);
    }
    times.push_back(1.0);
    for (const MotionKey& k : keys) times.push_back(std::clamp(k.time, 0.0, 1.0));
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end()), times.end());
    return times;
}

// The matrix of a transform given by its parts about `pivot`.
glm::dmat4 motion_matrix(const MotionStep& s, const DVec3& pivot);

// A box holding `box` moved by `motion` at every time of the shutter: the
// box's corners at samples of the motion at most 2 degrees of turn apart,
// padded by what the motion between two samples can sweep beyond their
// chords (a turn bows a corner out by r (1 / cos(half the angle) - 1), a
// change of scale turned with it by up to half the angle times the change).
Bounds3 swept_bounds(const Bounds3& box, const ShapeMotion& motion);

}  // namespace caustica
