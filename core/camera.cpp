#include "core/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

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

Ray Camera::generate_ray(Vec2 film, Vec2 u_lens) const {
    const float aspect = static_cast<float>(width) / static_cast<float>(height);
    const float sx = (2.0f * film.x / width - 1.0f) * tan_half_fov * aspect;
    const float sy = (1.0f - 2.0f * film.y / height) * tan_half_fov;
    const Vec3 d = glm::normalize(forward + sx * right + sy * true_up);
    if (lens_radius <= 0.0f) return {position, d};
    // Thin lens: the ray through the lens point converges on the focus plane.
    const float t_focus = focus_distance / glm::dot(d, forward);
    const Vec3 p_focus = position + t_focus * d;
    const Vec2 lens = lens_radius * sample_uniform_disk_concentric(u_lens);
    const Vec3 o = position + lens.x * right + lens.y * true_up;
    return {o, glm::normalize(p_focus - o)};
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
