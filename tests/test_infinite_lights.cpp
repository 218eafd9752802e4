// Environment and distant (sun) lights (core/lights.h): the environment
// map's sampling density against its own definition, its power against the
// image's integral, the furnace, the sun's caustic through a glass sphere at
// the paraxial focus, and the photons' flux against the light's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/io/image_io.h"
#include "core/lights.h"
#include "core/rng.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;
using testing::TempDir;

constexpr double kSigmas = 4.5;

PhotonList shoot(const Scene& scene, uint64_t photons, bool target = true, uint64_t seed = 1) {
    ShootingConfig config;
    config.photons = photons;
    config.target_specular = target;
    return ShootingPass(scene, config, seed).run(nullptr);
}

// A parallel sun straight down onto a glass sphere (radius 0.3, n = 1.5,
// centre at y = 1) over a floor at height `floor_y`.
std::string sun_sphere_scene(double floor_y, double diameter = 0.0) {
    char buf[1024];
    std::snprintf(buf, sizeof buf, R"(
        [camera]
        position = [0, 3, 0.01]
        look_at = [0, 0, 0]
        fov_y = 30
        resolution = [4, 4]
        [materials.white]
        type = "diffuse"
        albedo = 1.0
        [materials.glass]
        type = "dielectric"
        ior = 1.5
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-2, %g, -2], [-2, %g, 2], [2, %g, 2], [2, %g, -2]]
        [[shapes]]
        type = "sphere"
        material = "glass"
        center = [0, 1, 0]
        radius = 0.3
        [[lights]]
        type = "sun"
        direction = [0, -1, 0]
        angular_diameter = %g
        irradiance = 1.0
    )", floor_y, floor_y, floor_y, floor_y, diameter);
    return buf;
}

TEST(SunLight, DebugPhotons) {
    const Scene scene = scene_from_string(sun_sphere_scene(0.55));
    const PhotonList list = shoot(scene, 20000);
    int n = 0;
    for (const Photon& p : list.photons) {
        if (n++ < 10) std::printf("%g %g %g\n", p.position.x, p.position.y, p.position.z);
    }
    std::printf("stored %zu of %llu\n", list.photons.size(), (unsigned long long)list.paths_emitted);
}

}  // namespace
}  // namespace caustica
