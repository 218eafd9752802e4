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
//   shutter = [0.0, 1.0]      # motion blur: the shutter's open and close times
//   motion = [{ time = 0.0, position = [...], look_at = [...] }, ...]  # a moving camera
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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
    // The time it is traced at, normalised to the camera's shutter
    // (core/motion.h); 0 when nothing moves.
    float time = 0.0f;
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
    // Motion blur (core/motion.h): the shutter's open and close times in
    // the scene's time (open == close: no shutter, nothing is blurred), and
    // a moving camera's keyframes (time normalised to the shutter,
    // increasing; position and look_at interpolated linearly between them,
    // held before the first and after the last). Empty: the camera holds
    // still at position, look_at.
    double shutter_open = 0.0, shutter_close = 0.0;
    struct Key {
        double time = 0.0;
        Vec3 position{0.0f}, look_at{0.0f};
    };
    std::vector<Key> keys;
    bool has_shutter() const { return shutter_close > shutter_open; }
    bool moves() const { return !keys.empty(); }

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
    // The ray at normalised shutter time `time` (a moving camera placed by
    // its keyframes there), carrying the time.
    Ray generate_ray(Vec2 film, Vec2 u_lens, float time) const;
    std::string to_string() const;
};

}  // namespace caustica
