// Perspective camera: pinhole, or thin lens when lens_radius > 0.
// Image +x is the camera's right, normalize(cross(forward, up)); rows run top
// to bottom; fov_y is the full vertical field of view.
//   [camera]
//   position = [0.0, 1.0, 3.6]
//   look_at = [0.0, 1.0, 0.0]
//   up = [0.0, 1.0, 0.0]
//   fov_y = 38.0              # degrees, in (0, 180)
//   resolution = [384, 384]
//   lens_radius = 0.0         # thin lens aperture radius; 0 = pinhole
//   focus_distance = 3.6      # distance of the plane in focus (default: to look_at)
//   mirror = false            # image +x the camera's left (a left-handed camera frame)
#pragma once

#include <cstdint>
#include <string>

#include "core/math.h"

namespace caustica {

// No shape: a ray whose origin was offset off its surface, or lies on none.
inline constexpr uint32_t kNoShape = 0xffffffffu;

struct Ray {
    Vec3 o;
    Vec3 d;  // unit
    // The sphere or cylinder whose surface the origin lies on, not offset
    // from it (Scene::spawn_ray): its intersector skips the origin itself.
    uint32_t origin_shape = kNoShape;
};

struct Camera {
    Vec3 position{0.0f, 0.0f, 1.0f};
    Vec3 look_at{0.0f};
    Vec3 up{0.0f, 1.0f, 0.0f};
    float fov_y = 40.0f;
    int width = 256, height = 256;
    float lens_radius = 0.0f;
    float focus_distance = 1.0f;
    bool mirror = false;  // image left to right along -right: the image mirrored

    // Derived by prepare().
    Vec3 forward, right, true_up;
    float tan_half_fov = 0.0f;
    void prepare();
    // The resolution times `scale` (each side at least one pixel), the
    // framing unchanged (--scale).
    void scale_resolution(double scale);

    // Ray through film position (x, y) in pixels (x right, y down, pixel
    // centres at i + 0.5), lens sample u in [0,1)^2.
    Ray generate_ray(Vec2 film, Vec2 u_lens) const;
    std::string to_string() const;
};

}  // namespace caustica
