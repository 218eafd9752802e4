#include "core/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "core/sampling.h"

namespace caustica {

void Camera::scale_resolution(double scale) {
    if (scale == 1.0) return;
    width = std::max(1, static_cast<int>(std::lround(width * scale)));
    height = std::max(1, static_cast<int>(std::lround(height * scale)));
    prepare();
}

void Camera::prepare() {
    forward = glm::normalize(look_at - position);
    right = glm::normalize(glm::cross(forward, up));
    true_up = glm::cross(right, forward);
    if (mirror) right = -right;
    tan_half_fov = std::tan(radians(fov_y) * 0.5f);
}

namespace {

// The frame of a camera at `position` looking at `look_at` (Camera::prepare).
struct CameraFrame {
    Vec3 position, forward, right, true_up;
};

CameraFrame frame_of(const Vec3& position, const Vec3& look_at, const Vec3& up, bool mirror) {
    CameraFrame f;
    f.position = position;
    f.forward = glm::normalize(look_at - position);
    f.right = glm::normalize(glm::cross(f.forward, up));
    f.true_up = glm::cross(f.right, f.forward);
    if (mirror) f.right = -f.right;
    return f;
}

Ray ray_from(const Camera& c, const CameraFrame& f, Vec2 film, Vec2 u_lens) {
    const float aspect = static_cast<float>(c.width) / static_cast<float>(c.height);
    const float sx = (2.0f * film.x / c.width - 1.0f) * c.tan_half_fov * aspect;
    const float sy = (1.0f - 2.0f * film.y / c.height) * c.tan_half_fov;
    const Vec3 d = glm::normalize(f.forward + sx * f.right + sy * f.true_up);
    if (c.lens_radius <= 0.0f) return {f.position, d};
    // Thin lens: the ray through the lens point converges on the focus plane.
    const float t_focus = c.focus_distance / glm::dot(d, f.forward);
    const Vec3 p_focus = f.position + t_focus * d;
    const Vec2 lens = c.lens_radius * sample_uniform_disk_concentric(u_lens);
    const Vec3 o = f.position + lens.x * f.right + lens.y * f.true_up;
    return {o, glm::normalize(p_focus - o)};
}

// A moving camera's position and look_at at normalised time tau.
std::pair<Vec3, Vec3> placement_at(const std::vector<Camera::Key>& keys, float time) {
    const double tau = std::clamp(static_cast<double>(time), 0.0, 1.0);
    if (tau <= keys.front().time) return {keys.front().position, keys.front().look_at};
    if (tau >= keys.back().time) return {keys.back().position, keys.back().look_at};
    size_t i = 0;
    while (i + 2 < keys.size() && keys[i + 1].time <= tau) ++i;
    const float f = static_cast<float>((tau - keys[i].time) / (keys[i + 1].time - keys[i].time));
    return {glm::mix(keys[i].position, keys[i + 1].position, f), glm::mix(keys[i].look_at, keys[i + 1].look_at, f)};
}

}  // namespace

Ray Camera::generate_ray(Vec2 film, Vec2 u_lens) const {
    return ray_from(*this, CameraFrame{position, forward, right, true_up}, film, u_lens);
}

Ray Camera::generate_ray(Vec2 film, Vec2 u_lens, float time) const {
    Ray r;
    if (keys.empty()) {
        r = generate_ray(film, u_lens);
    } else {
        const auto [p, look] = placement_at(keys, time);
        r = ray_from(*this, frame_of(p, look, up, mirror), film, u_lens);
    }
    r.time = time;
    return r;
}

std::string Camera::to_string() const {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "camera(position=[%g, %g, %g], look_at=[%g, %g, %g], fov_y=%g, %dx%d, "
                  "lens_radius=%g, focus_distance=%g)",
                  position.x, position.y, position.z, look_at.x, look_at.y, look_at.z, fov_y,
                  width, height, lens_radius, focus_distance);
    return buf;
}

}  // namespace caustica
