// Stability case 6 (docs/stability.md): broken glass meshes. One clear
// warning, finite pixels, no energy gain.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "passes/render_job.h"
#include "passes/shooting_pass.h"
#include "tests/stability/stability_util.h"
#include "tests/test_util.h"

namespace caustica::stability {
namespace {

struct BrokenMeshCase {
    const char* file;
    const char* problem;  // in the warning; "" for the sound mesh
};

void PrintTo(const BrokenMeshCase& c, std::ostream* os) { *os << c.file; }

class GlassMesh : public ::testing::TestWithParam<BrokenMeshCase> {};

TEST_P(GlassMesh, OneWarningFinitePixelsNoEnergyGain) {
    const BrokenMeshCase& c = GetParam();
    ::testing::internal::CaptureStderr();
    const Scene scene = load_test_scene(
        "glass_mesh", {{"file = \"glass_closed.obj\"", std::string("file = \"") + c.file + "\""}});
    const std::string log = ::testing::internal::GetCapturedStderr();
    const std::string path = test_scene_path(c.file);
    std::printf("[ %s ] loader said:\n%s", c.file, log.c_str());
    if (*c.problem == '\0') {
        EXPECT_EQ(count_lines(log, "warning:"), 0) << log;
    } else {
        EXPECT_EQ(count_lines(log, "warning:"), 1) << log;
        EXPECT_EQ(count_lines(log, "warning: " + path + ": glass mesh"), 1) << log;
        EXPECT_NE(log.find(c.problem), std::string::npos) << log;
    }

    // Energy: the light's power toward the mesh's bounding sphere bounds
    // the stored caustic flux, with the photons' standard error.
    ShootingConfig shoot;
    shoot.photons = 100'000;
    ShootStats stats;
    const PhotonList photons = ShootingPass(scene, shoot, 5).run(&stats);
    const Flux stored = stored_flux(photons);
    const BoundingSphere b = specular_bounding_spheres(scene).at(0);
    const Vec3 light(0.4f, 1.8f, 0.2f);
    const double sin2 = sq(b.radius) / glm::dot(b.center - light, b.center - light);
    const double toward = 3.0 * 2.0 * kPi * (1.0 - std::sqrt(1.0 - sin2));
    std::printf(
        "[ %s ] stored caustic flux %.5f +- %.5f W of %.5f W sent toward the mesh; %llu "
        "rays for %llu paths\n",
        c.file, stored.phi, stored.se, toward, static_cast<unsigned long long>(stats.rays),
        static_cast<unsigned long long>(stats.paths_emitted));
    EXPECT_GT(stored.phi, 0.0);
    EXPECT_LT(stored.phi, toward + kSigmas * stored.se);
    EXPECT_LE(stats.rays, stats.paths_emitted * (shoot.max_depth + 1)) << "bounded paths";

    // The whole render, every estimator, lookups at every diffuse vertex.
    PassConfig config = pass_config({"shoot.photons=50000", "caustic.compare=[illummap,pathtraced]",
                                     "illummap.texels_per_unit=64"});
    config.gather.spp = 8;
    const RenderResult r = render_scene(scene, config, 5, RenderControl{});
    EXPECT_EQ(r.gather.passes, 8);
    EXPECT_EQ(r.gather.nonfinite_samples, 0u);
    EXPECT_TRUE(film_is_finite(r.film));
}

INSTANTIATE_TEST_SUITE_P(
    Stability, GlassMesh,
    ::testing::Values(BrokenMeshCase{"glass_closed.obj", ""},
                      BrokenMeshCase{"glass_open.obj", "is not closed (4 boundary edges)"},
                      BrokenMeshCase{"glass_flipped.obj", "is inside out"},
                      BrokenMeshCase{"glass_doubled.obj", "has 12 duplicated triangles"}),
    [](const ::testing::TestParamInfo<BrokenMeshCase>& p) {
        std::string name = p.param.file;
        return testing::test_name(name.substr(0, name.find('.')));
    });

}  // namespace
}  // namespace caustica::stability
