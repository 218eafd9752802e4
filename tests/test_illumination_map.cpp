// Tests of mapping/illumination_map: the [illummap] configuration; uniform
// photon distributions of known irradiance on quads, spheres (poles and
// equator), disks (centre) and cylinders read back within a tolerance from
// the photon count in a footprint; energy conservation; the documented
// behaviour at borders and on strips narrower than a footprint; allocation
// only on surfaces, sides and mesh faces with photons; seamless meshes; mesh
// UVs; coarse against fine resolution and the texel cap; the adaptive
// radius; determinism; and a printed lookup rate. Every random stream has a
// fixed seed.
//
// Tolerance. A texel's value is E(c) = sum_i Phi_i K(|c - x_i|, r) / N_i,
// N_i ~= 1. For n photons of equal power expected in the footprint (n =
// N pi r^2 / A for N photons uniform on area A, or k with the adaptive
// radius) its relative standard error is
//
//   sigma / E = sqrt((1 + s_K^2) / n),  s_K^2 = E[(K pi r^2)^2] - 1 = 1/3
//
// for the Epanechnikov kernel (mapping/photon_map.h). A bilinear lookup
// mixes four such texels and has no larger an error. Each point is checked
// to kSigmas standard errors; uniform densities have no kernel bias away
// from borders, so that is the whole tolerance.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "mapping/illumination_map.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::scene_from_string;
using testing::TempDir;

constexpr double kSigmas = 5.0;
constexpr double kEpanechnikovVariance = 1.0 / 3.0;

double relative_sigma(double photons_in_footprint) {
    return std::sqrt((1.0 + kEpanechnikovVariance) / photons_in_footprint);
}

const char* kHeader = R"(
    [camera]
    position = [0, 3, 3]
    look_at = [0, 0, 0]
    fov_y = 40
    resolution = [8, 8]
    [materials.white]
    type = "diffuse"
    albedo = 0.8
)";

Scene make_scene(const std::string& shapes, const std::string& base_dir = ".") {
    return scene_from_string(std::string(kHeader) + shapes, base_dir);
}

// A 2 x 1 quad in y = 0 facing +y: p = (-1 + 2u, 0, 0.5 - v).
const char* kQuad = R"(
    [[shapes]]
    type = "quad"
    material = "white"
    vertices = [[-1, 0, 0.5], [1, 0, 0.5], [1, 0, -0.5], [-1, 0, -0.5]]
)";

// A photon at p on an analytic shape, arriving on `side`.
Photon analytic_photon(const Scene& scene, uint32_t shape, const Vec3& p, const Color& power,
                       SurfaceSide side = SurfaceSide::Front) {
    const SurfacePoint sp = surface_point(scene.shapes[shape].geometry, 0, Vec2(0.0f), p);
    Photon ph;
    ph.position = sp.p;
    ph.normal = side == SurfaceSide::Front ? sp.ng : -sp.ng;
    ph.wi = ph.normal;
    ph.power = power;
    ph.surface = shape;
    ph.uv = sp.uv;
    return ph;
}

// A photon at quad parameters uv.
Photon quad_photon(const Scene& scene, uint32_t shape, Vec2 uv, const Color& power,
                   SurfaceSide side = SurfaceSide::Front) {
    const SurfacePoint sp = surface_point(scene.shapes[shape].geometry, 0, uv, Vec3(0.0f));
    Photon ph;
    ph.position = sp.p;
    ph.normal = side == SurfaceSide::Front ? sp.ng : -sp.ng;
    ph.wi = ph.normal;
    ph.power = power;
    ph.surface = shape;
    ph.uv = uv;
    return ph;
}

// A photon at barycentrics b of a mesh face.
Photon mesh_photon(const Scene& scene, uint32_t shape, uint32_t face, Vec2 b, const Color& power) {
    const SurfacePoint sp = surface_point(scene.shapes[shape].geometry, face, b, Vec3(0.0f));
    Photon ph;
    ph.position = sp.p;
    ph.normal = ph.wi = sp.ng;
    ph.power = power;
    ph.surface = shape;
    ph.primitive = face;
    ph.uv = sp.uv;
    return ph;
}

IllumMapConfig fixed_radius(float r, float texels_per_unit) {
    IllumMapConfig c;
    c.splat_radius = r;
    c.texels_per_unit = texels_per_unit;
    return c;
}

double relative_error(const Color& got, double expected) {
    return std::abs(got.g - expected) / expected;
}

// Photons uniform on a quad (in its parameters, which for a parallelogram
// is uniform in area), total power E0 x area.
PhotonList uniform_on_quad(const Scene& scene, uint32_t shape, size_t n, double E0, uint64_t seed,
                           Vec2 lo = Vec2(0.0f), Vec2 hi = Vec2(1.0f)) {
    const double area = shape_area(scene.shapes[shape].geometry) * (hi.x - lo.x) * (hi.y - lo.y);
    const Color power(static_cast<float>(E0 * area / n));
    Rng rng(seed);
    PhotonList list;
    for (size_t i = 0; i < n; ++i) {
        const Vec2 u = rng.uniform2();
        list.photons.push_back(quad_photon(scene, shape, lo + u * (hi - lo), power));
    }
    list.paths_emitted = n;
    return list;
}

void expect_power_conserved(const IlluminationMaps& maps, uint32_t shape, SurfaceSide side,
                            const PhotonList& list) {
    double total[3] = {0.0, 0.0, 0.0};  // in double: PhotonList::total_power() sums in float
    for (const Photon& p : list.photons) {
        for (int ch = 0; ch < 3; ++ch) total[ch] += p.power[ch];
    }
    const Color got = maps.integrated_power(shape, side);
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_NEAR(got[ch], total[ch], 2e-4 * total[ch]) << "channel " << ch;
    }
}

// ------------------------------------------------------------------ config

TEST(IllumMapConfig, ValidateRejectsImpossibleValues) {
    IllumMapConfig c;
    c.adaptive_k = 0;
    EXPECT_THROW(c.validate(), InputError);
    c = IllumMapConfig();
    c.texels_per_unit = -1.0f;
    EXPECT_THROW(IlluminationMaps(make_scene(kQuad), PhotonList(), c), InputError);
}

// ------------------------------------------------- known uniform irradiance

// 10^6 photons on the 2 m^2 quad, r = 0.08: n = 10^6 pi 0.0064 / 2 = 10053,
// sigma = 1.15 %. Points are at least 0.3 (> 1.5 r) from the borders.
TEST(IllumMapQuad, UniformIrradianceAtInteriorPoints) {
    const Scene scene = make_scene(kQuad);
    const double E0 = 3.0;
    const size_t N = 1'000'000;
    const float r = 0.08f;
    const PhotonList list = uniform_on_quad(scene, 0, N, E0, 1);
    const IlluminationMaps maps(scene, list, fixed_radius(r, 64));
    const double tol = kSigmas * relative_sigma(N * kPi * r * r / 2.0);
    for (float u : {0.2f, 0.37f, 0.5f, 0.8f}) {
        for (float v : {0.3f, 0.5f, 0.7f}) {
            const Color E = maps.irradiance(0, 0, {u, v}, SurfaceSide::Front);
            EXPECT_LT(relative_error(E, E0), tol) << "u=" << u << " v=" << v << " E=" << E.g;
            EXPECT_EQ(E.r, E.g);
        }
    }
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    EXPECT_NEAR(maps.texel_area(0, SurfaceSide::Front), 2.0, 1e-5);
    EXPECT_EQ(maps.texel_count(0, SurfaceSide::Front), 128u * 64u);  // ceil(64 x 2), ceil(64 x 1)
}

// Uniform on the unit sphere; the kernel of the chord distance is exactly
// normalised on a sphere (a cap of chord radius r has area pi r^2), and the
// texels' true areas are R^2 dphi (cos theta0 - cos theta1), so the poles
// read like the equator. 400000 photons, r = 0.2: n = N r^2 / 4 = 4000,
// sigma = 1.8 %.
TEST(IllumMapSphere, UniformIrradianceAtPolesAndEquator) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "sphere"
        material = "white"
        center = [0.5, 1, -0.25]
        radius = 1.0
    )");
    const Vec3 centre(0.5f, 1.0f, -0.25f);
    const double E0 = 2.0;
    const size_t N = 400'000;
    const float r = 0.2f;
    Rng rng(2);
    PhotonList list;
    const Color power(static_cast<float>(E0 * 4.0 * kPi / N));
    for (size_t i = 0; i < N; ++i) {
        list.photons.push_back(
            analytic_photon(scene, 0, centre + sample_uniform_sphere(rng.uniform2()), power));
    }
    const IlluminationMaps maps(scene, list, fixed_radius(r, 32));
    const double tol = kSigmas * relative_sigma(N * r * r / 4.0);
    for (float v : {0.0f, 0.004f, 0.01f, 0.03f, 0.1f, 0.5f, 0.9f, 0.97f, 0.99f, 1.0f}) {
        for (float u : {0.0f, 0.25f, 0.6f, 0.999f}) {
            const Color E = maps.irradiance(0, 0, {u, v}, SurfaceSide::Front);
            EXPECT_LT(relative_error(E, E0), tol) << "u=" << u << " v=" << v << " E=" << E.g;
        }
    }
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    EXPECT_NEAR(maps.texel_area(0, SurfaceSide::Front), 4.0 * kPi, 1e-4);
}

// Uniform on a unit disk; 400000 photons, r = 0.1: n = N r^2 = 4000.
TEST(IllumMapDisk, UniformIrradianceNearTheCentre) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "disk"
        material = "white"
        center = [0, 0.5, 0]
        normal = [0.6, 0.8, 0]
        radius = 1.0
    )");
    const auto& disk = std::get<DiskGeometry>(scene.shapes[0].geometry);
    const double E0 = 5.0;
    const size_t N = 400'000;
    const float r = 0.1f;
    Rng rng(3);
    PhotonList list;
    const Color power(static_cast<float>(E0 * kPi / N));
    const Frame f = disk.frame();
    for (size_t i = 0; i < N; ++i) {
        const Vec2 d = sample_uniform_disk_concentric(rng.uniform2());
        list.photons.push_back(
            analytic_photon(scene, 0, disk.center + f.s * d.x + f.t * d.y, power));
    }
    const IlluminationMaps maps(scene, list, fixed_radius(r, 64));
    const double tol = kSigmas * relative_sigma(N * r * r);
    for (float rho : {0.0f, 0.005f, 0.02f, 0.05f, 0.2f, 0.5f, 0.8f}) {
        for (float phi : {0.0f, 0.3f, 0.75f, 0.9999f}) {
            const Color E = maps.irradiance(0, 0, {rho, phi}, SurfaceSide::Front);
            EXPECT_LT(relative_error(E, E0), tol)
                << "rho=" << rho << " phi=" << phi << " E=" << E.g;
        }
    }
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    EXPECT_NEAR(maps.texel_area(0, SurfaceSide::Front), kPi, 1e-5);
}

// Uniform on a cylinder of radius 0.5 and height 2 (area 2 pi); lookups
// across the phi seam. 400000 photons, r = 0.1: n = N pi r^2 / A = 2000.
TEST(IllumMapCylinder, UniformIrradianceAcrossTheSeam) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "cylinder"
        material = "white"
        base = [0, 0, 0]
        axis = [0, 0, 1]
        radius = 0.5
        height = 2.0
    )");
    const double E0 = 1.5, area = 2.0 * kPi;
    const size_t N = 400'000;
    const float r = 0.1f;
    Rng rng(4);
    PhotonList list;
    const Color power(static_cast<float>(E0 * area / N));
    for (size_t i = 0; i < N; ++i) {
        const AreaSample s = sample_area(scene.shapes[0].geometry, 0.0f, rng.uniform2());
        list.photons.push_back(analytic_photon(scene, 0, s.p, power));
    }
    const IlluminationMaps maps(scene, list, fixed_radius(r, 64));
    const double tol = kSigmas * relative_sigma(N * kPi * r * r / area);
    for (float u : {0.0f, 0.001f, 0.5f, 0.999f, 1.0f}) {
        for (float v : {0.2f, 0.5f, 0.8f}) {
            const Color E = maps.irradiance(0, 0, {u, v}, SurfaceSide::Front);
            EXPECT_LT(relative_error(E, E0), tol) << "u=" << u << " v=" << v << " E=" << E.g;
        }
    }
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    EXPECT_NEAR(maps.texel_area(0, SurfaceSide::Front), area, 1e-4);
}

// A trapezoid: its (u, v) are affine on each half (v0 v1 v3 below the
// diagonal, v2 v3 v1 beyond, as in surface_point()), with different
// Jacobians, so texels straddling the diagonal have mixed areas. 200000
// photons on 1.5 m^2, r = 0.08: n = 2681, sigma = 2.2 %.
TEST(IllumMapQuad, TrapezoidHalvesHaveTheirOwnJacobians) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 0, 0.5], [1, 0, 0.5], [0.5, 0, -0.5], [-0.5, 0, -0.5]]
    )");
    const auto& q = std::get<QuadGeometry>(scene.shapes[0].geometry);
    ASSERT_NEAR(shape_area(scene.shapes[0].geometry), 1.5f, 1e-6f);
    // (u, v) of a point: solve the half it lies in, in the xz plane.
    auto solve = [](Vec3 d, Vec3 a, Vec3 b) {
        const float det = a.x * b.z - b.x * a.z;
        return Vec2((d.x * b.z - b.x * d.z) / det, (a.x * d.z - d.x * a.z) / det);
    };
    auto uv_of = [&](const Vec3& p) {
        const Vec2 low = solve(p - q.v[0], q.v[1] - q.v[0], q.v[3] - q.v[0]);
        if (low.x + low.y <= 1.0f) return low;
        return Vec2(1.0f) - solve(p - q.v[2], q.v[3] - q.v[2], q.v[1] - q.v[2]);
    };
    const double E0 = 2.0;
    const size_t N = 200'000;
    const float r = 0.08f;
    Rng rng(21);
    PhotonList list;
    const Color power(static_cast<float>(E0 * 1.5 / N));
    size_t misplaced = 0;
    for (size_t i = 0; i < N; ++i) {
        const float uc = rng.uniform();
        const AreaSample a = sample_area(scene.shapes[0].geometry, uc, rng.uniform2());
        list.photons.push_back(quad_photon(scene, 0, uv_of(a.p), power));
        misplaced += glm::length(list.photons.back().position - a.p) > 1e-5f;
    }
    EXPECT_EQ(misplaced, 0u) << "uv_of must invert surface_point()";
    const IlluminationMaps maps(scene, list, fixed_radius(r, 64));
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    EXPECT_NEAR(maps.texel_area(0, SurfaceSide::Front), 1.5, 1e-5);
    const double tol = kSigmas * relative_sigma(N * kPi * r * r / 1.5);
    for (const Vec2 uv : {Vec2(0.3f, 0.3f), Vec2(0.5f, 0.5f), Vec2(0.45f, 0.52f), Vec2(0.7f, 0.6f),
                          Vec2(0.5f, 0.25f), Vec2(0.5f, 0.75f)}) {
        const Color E = maps.irradiance(0, 0, uv, SurfaceSide::Front);
        EXPECT_LT(relative_error(E, E0), tol) << "uv=" << uv.x << "," << uv.y << " E=" << E.g;
    }
}

// ------------------------------------------------------------------ borders

// Every photon's kernel is renormalised onto the surface, so the power is
// kept exactly even where footprints cross the border, and the irradiance
// near a straight border follows the 2D integral quoted in the header:
// 0.69 at the border, 0.77 at 0.08 r, 1.10 at 0.7 r, 1.00 beyond 1.5 r. On a unit square,
// 10^6 photons and r = 0.1 (n = 31416 inside, half at the border):
// sigma <= 0.9 %; the lattice adds about 1 % (r is 6.4 texels).
TEST(IllumMapQuad, BordersKeepEnergyAndFollowTheDocumentedProfile) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[0, 0, 1], [1, 0, 1], [1, 0, 0], [0, 0, 0]]
    )");
    const double E0 = 1.0;
    const size_t N = 1'000'000;
    const float r = 0.1f;
    const PhotonList list = uniform_on_quad(scene, 0, N, E0, 5);
    const IlluminationMaps maps(scene, list, fixed_radius(r, 64));
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    // Profile along v at a texel-centre distance from the border v = 0
    // (64 texels: centres at (j + 0.5) / 64), averaged along u in the middle.
    auto profile = [&](float v) {
        double sum = 0.0;
        int n = 0;
        for (float u = 0.3f; u <= 0.7f; u += 0.01f, ++n) {
            sum += maps.irradiance(0, 0, {u, v}, SurfaceSide::Front).g;
        }
        return sum / n;
    };
    const double tol = kSigmas * relative_sigma(N * kPi * r * r / 2.0) + 0.01;
    EXPECT_NEAR(profile(0.5f / 64.0f), 0.767, tol) << "0.08 r from the border";
    EXPECT_NEAR(profile(4.5f / 64.0f), 1.098, tol) << "0.7 r";
    EXPECT_NEAR(profile(16.5f / 64.0f), 1.0, tol) << "2.6 r";
}

// A strip 0.02 wide, narrower than the footprint (r = 0.05): renormalised
// kernels keep it at the right irradiance (a truncated one would read a
// fraction of it). 200000 photons; n ~ N (2 r) / 1 = 20000 per footprint.
TEST(IllumMapQuad, StripNarrowerThanTheFootprint) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[0, 0, 0.01], [1, 0, 0.01], [1, 0, -0.01], [0, 0, -0.01]]
    )");
    const double E0 = 4.0;
    const PhotonList list = uniform_on_quad(scene, 0, 200'000, E0, 6);
    const IlluminationMaps maps(scene, list, fixed_radius(0.05f, 256));
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    for (float u : {0.2f, 0.5f, 0.8f}) {
        for (float v : {0.0f, 0.5f, 1.0f}) {
            const Color E = maps.irradiance(0, 0, {u, v}, SurfaceSide::Front);
            EXPECT_LT(relative_error(E, E0), 0.03) << "u=" << u << " v=" << v << " E=" << E.g;
        }
    }
}

// ------------------------------------------------------------- allocation

TEST(IllumMapAllocation, OnlySurfacesAndSidesWithPhotonsGetMaps) {
    const Scene scene = make_scene(std::string(kQuad) + R"(
        [[shapes]]
        type = "sphere"
        material = "white"
        center = [0, 2, 0]
        radius = 0.5
        [[shapes]]
        type = "disk"
        material = "white"
        center = [0, 1, 0]
        radius = 0.5
    )");
    PhotonList list;
    const Color power(0.01f);
    Rng rng(7);
    for (int i = 0; i < 2000; ++i) {
        list.photons.push_back(quad_photon(scene, 0, rng.uniform2(), power));
        list.photons.push_back(analytic_photon(
            scene, 2, Vec3(0.3f * rng.uniform() - 0.15f, 1.0f, 0.3f * rng.uniform() - 0.15f), power,
            SurfaceSide::Back));
    }
    // Invalid records are dropped, not splatted.
    Photon bad = list.photons[0];
    bad.surface = 17;
    list.photons.push_back(bad);
    bad = list.photons[0];
    bad.power = Color(std::nanf(""), 0.0f, 0.0f);
    list.photons.push_back(bad);
    const IlluminationMaps maps(scene, list, IllumMapConfig());
    EXPECT_TRUE(maps.has_map(0, SurfaceSide::Front));
    EXPECT_FALSE(maps.has_map(0, SurfaceSide::Back));
    EXPECT_FALSE(maps.has_map(1, SurfaceSide::Front));
    EXPECT_FALSE(maps.has_map(1, SurfaceSide::Back));
    EXPECT_FALSE(maps.has_map(2, SurfaceSide::Front));
    EXPECT_TRUE(maps.has_map(2, SurfaceSide::Back));
    EXPECT_EQ(maps.stats().surfaces, 2u);
    EXPECT_EQ(maps.stats().photons_dropped, 2u);
    EXPECT_EQ(maps.stats().photons_splatted, 4000u);
    EXPECT_EQ(maps.stats().texels,
              maps.texel_count(0, SurfaceSide::Front) + maps.texel_count(2, SurfaceSide::Back));
    EXPECT_EQ(maps.texel_count(1, SurfaceSide::Front), 0u);

    const Vec2 mid(0.5f, 0.5f);
    EXPECT_GT(maps.irradiance(0, 0, mid, SurfaceSide::Front).g, 0.0f);
    EXPECT_TRUE(maps.irradiance(0, 0, mid, SurfaceSide::Back).is_black());
    EXPECT_TRUE(maps.irradiance(1, 0, mid, SurfaceSide::Front).is_black());
    EXPECT_GT(maps.irradiance(2, 0, {0.1f, 0.3f}, SurfaceSide::Back).g, 0.0f);
    EXPECT_TRUE(maps.irradiance(2, 0, {0.1f, 0.3f}, SurfaceSide::Front).is_black());
    EXPECT_TRUE(maps.irradiance(99, 0, mid, SurfaceSide::Front).is_black());
    EXPECT_TRUE(maps.irradiance(0, 0, {std::nanf(""), 0.5f}, SurfaceSide::Front).is_black());
    EXPECT_TRUE(maps.irradiance(0, 0, {1e30f, -1e30f}, SurfaceSide::Front).is_finite());
    EXPECT_TRUE(IlluminationMaps().irradiance(0, 0, mid, SurfaceSide::Front).is_black());
    EXPECT_GT(maps.memory_bytes(), maps.stats().texels * sizeof(Color));
    EXPECT_NE(maps.summary().find("2 surface sides"), std::string::npos) << maps.summary();
}

// A 4 x 4 grid of unit squares in y = 0 as 32 triangles.
std::string grid_obj(bool with_uvs) {
    std::string obj;
    for (int z = 0; z <= 4; ++z) {
        for (int x = 0; x <= 4; ++x) {
            obj += "v " + std::to_string(x) + " 0 " + std::to_string(z) + "\n";
            if (with_uvs) {  // mirrored and scaled UVs
                obj +=
                    "vt " + std::to_string(1.0 - 0.25 * x) + " " + std::to_string(0.1 * z) + "\n";
            }
        }
    }
    for (int z = 0; z < 4; ++z) {
        for (int x = 0; x < 4; ++x) {
            const int a = 1 + z * 5 + x, b = a + 1, c = a + 5, d = a + 6;
            auto v = [&](int i) {
                return with_uvs ? std::to_string(i) + "/" + std::to_string(i) : std::to_string(i);
            };
            obj += "f " + v(a) + " " + v(c) + " " + v(d) + "\n";  // counter-clockwise from +y
            obj += "f " + v(a) + " " + v(d) + " " + v(b) + "\n";
        }
    }
    return obj;
}

Scene grid_scene(const TempDir& dir, bool with_uvs) {
    dir.write("grid.obj", grid_obj(with_uvs));
    return make_scene(R"(
        [[shapes]]
        type = "mesh"
        material = "white"
        file = "grid.obj"
    )",
                      dir.path().string());
}

TEST(IllumMapMesh, OnlyFacesWithPhotonsGetTexels) {
    const TempDir dir;
    const Scene scene = grid_scene(dir, false);
    const auto& mesh = std::get<MeshGeometry>(scene.shapes[0].geometry);
    ASSERT_EQ(mesh.triangle_count(), 32u);
    // Photons within 0.05 of two faces' centroids, r = 0.05: the footprints
    // (< 0.1 from the centroid) stay 0.13 inside faces whose inradius is 0.29.
    PhotonList list;
    Rng rng(8);
    const uint32_t lit[2] = {5, 20};
    for (uint32_t f : lit) {
        for (int i = 0; i < 500; ++i) {
            const Vec2 b = Vec2(1.0f / 3.0f) + 0.05f * (rng.uniform2() - 0.5f);
            list.photons.push_back(mesh_photon(scene, 0, f, b, Color(0.002f)));
        }
    }
    PhotonList with_invalid = list;
    Photon invalid = list.photons[0];
    invalid.primitive = 32;
    with_invalid.photons.push_back(invalid);
    const IlluminationMaps maps(scene, with_invalid, fixed_radius(0.05f, 64));
    EXPECT_EQ(maps.stats().photons_dropped, 1u);
    EXPECT_EQ(maps.mapped_faces(0, SurfaceSide::Front), 2u);
    for (uint32_t f = 0; f < 32; ++f) {
        const bool expected = f == lit[0] || f == lit[1];
        EXPECT_EQ(maps.has_map(0, f, SurfaceSide::Front), expected) << "face " << f;
        const Color E = maps.irradiance(0, f, Vec2(1.0f / 3.0f), SurfaceSide::Front);
        EXPECT_EQ(E.g > 0.0f, expected) << "face " << f;
    }
    // Each face is a right triangle with unit legs at its corner: 64 x 64
    // barycentric texels in rows ending at the hypotenuse, 64 (65) / 2.
    EXPECT_EQ(maps.texel_count(0, SurfaceSide::Front), 2u * 64u * 65u / 2u);
    EXPECT_NEAR(maps.texel_area(0, SurfaceSide::Front), 1.0, 1e-5);
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
}

// Uniform photons over the grid read E0 everywhere, on shared edges and at
// shared vertices too: footprints spread over neighbouring faces. 400000
// photons on 16 m^2, r = 0.2: n = 3142, sigma = 2.1 %.
TEST(IllumMapMesh, UniformIrradianceIsSeamlessAcrossFaces) {
    const TempDir dir;
    const Scene scene = grid_scene(dir, false);
    const auto& mesh = std::get<MeshGeometry>(scene.shapes[0].geometry);
    const double E0 = 2.5, area = 16.0;
    const size_t N = 400'000;
    const float r = 0.2f;
    PhotonList list;
    Rng rng(9);
    const Color power(static_cast<float>(E0 * area / N));
    for (size_t i = 0; i < N; ++i) {
        float pmf = 0.0f;
        const auto f =
            static_cast<uint32_t>(mesh.area_distribution.sample_discrete(rng.uniform(), &pmf));
        list.photons.push_back(
            mesh_photon(scene, 0, f, sample_uniform_triangle(rng.uniform2()), power));
    }
    const IlluminationMaps maps(scene, list, fixed_radius(r, 32));
    EXPECT_EQ(maps.mapped_faces(0, SurfaceSide::Front), 32u);
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    // The texel cap applies to the mesh side as a whole.
    IllumMapConfig capped = fixed_radius(r, 32);
    capped.max_texels = 3000;
    const IlluminationMaps small(scene, list, capped);
    EXPECT_LE(small.texel_count(0, SurfaceSide::Front), 3000u);
    EXPECT_GE(small.texel_count(0, SurfaceSide::Front), 2400u);
    expect_power_conserved(small, 0, SurfaceSide::Front, list);
    const double tol = kSigmas * relative_sigma(N * kPi * r * r / area);
    // Interior faces (x, z in [1, 3]) at their vertices, edge midpoints and centroid.
    const Vec2 points[] = {
        {0, 0}, {1, 0}, {0, 1}, {0.5f, 0}, {0, 0.5f}, {0.5f, 0.5f}, {1.0f / 3.0f, 1.0f / 3.0f}};
    for (uint32_t f = 0; f < 32; ++f) {
        const SurfacePoint c = surface_point(scene.shapes[0].geometry, f, Vec2(1.0f / 3.0f), {});
        if (c.p.x < 1.0f || c.p.x > 3.0f || c.p.z < 1.0f || c.p.z > 3.0f) continue;
        for (const Vec2& b : points) {
            const Color E = maps.irradiance(0, f, b, SurfaceSide::Front);
            EXPECT_LT(relative_error(E, E0), tol)
                << "face " << f << " b=" << b.x << "," << b.y << " E=" << E.g;
        }
    }
}

// With UVs (mirrored and scaled: u = 1 - x / 4, v = z / 10) a lookup takes
// the mesh's uv; photons on x < 2 light u > 0.5 only.
TEST(IllumMapMesh, LookupsTakeTheMeshUvs) {
    const TempDir dir;
    const Scene scene = grid_scene(dir, true);
    const auto& mesh = std::get<MeshGeometry>(scene.shapes[0].geometry);
    ASSERT_FALSE(mesh.uvs.empty());
    PhotonList list;
    Rng rng(10);
    const double E0 = 1.0;
    const size_t N = 200'000;
    const Color power(static_cast<float>(E0 * 8.0 / N));
    for (size_t i = 0; i < N; ++i) {
        uint32_t f;
        SurfacePoint sp;
        do {
            f = static_cast<uint32_t>(rng.uniform() * 32.0f);
            sp = surface_point(scene.shapes[0].geometry, f, Vec2(1.0f / 3.0f), {});
        } while (sp.p.x > 2.0f);
        list.photons.push_back(
            mesh_photon(scene, 0, f, sample_uniform_triangle(rng.uniform2()), power));
    }
    const IlluminationMaps maps(scene, list, fixed_radius(0.15f, 32));
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    const double tol = kSigmas * relative_sigma(N * kPi * 0.15 * 0.15 / 8.0);
    int lit = 0, dark = 0;
    for (uint32_t f = 0; f < 32; ++f) {
        const SurfacePoint c = surface_point(scene.shapes[0].geometry, f, Vec2(1.0f / 3.0f), {});
        if (c.p.z < 1.0f || c.p.z > 3.0f) continue;
        const Color E = maps.irradiance(0, f, c.uv, SurfaceSide::Front);
        EXPECT_NEAR(c.uv.x, 1.0f - c.p.x / 4.0f, 1e-5f);
        if (c.p.x < 1.7f) {
            EXPECT_LT(relative_error(E, E0), tol) << "face " << f << " E=" << E.g;
            ++lit;
        } else if (c.p.x > 2.3f) {
            EXPECT_TRUE(E.is_black()) << "face " << f << " E=" << E.g;
            ++dark;
        }
    }
    EXPECT_GT(lit, 4);
    EXPECT_GT(dark, 4);
}

// Adaptive radii on a mesh: with k above the photons of a face (2000 per
// face, k = 4096) the density comes from the faces around it; below (k =
// 256), from the face's own pyramid. Either way about k photons fall in a
// footprint, so the spread over well-separated face centroids is
// sqrt((1 + 1/3) / k) and the values scatter around E0. 64000 photons on
// 16 m^2: r = 0.57 and 0.14.
TEST(IllumMapMesh, AdaptiveRadiusOnAMesh) {
    const TempDir dir;
    const Scene scene = grid_scene(dir, false);
    const auto& mesh = std::get<MeshGeometry>(scene.shapes[0].geometry);
    const double E0 = 1.0;
    const size_t N = 64'000;
    PhotonList list;
    Rng rng(18);
    const Color power(static_cast<float>(E0 * 16.0 / N));
    for (size_t i = 0; i < N; ++i) {
        const auto f = static_cast<uint32_t>(i % 32);
        list.photons.push_back(
            mesh_photon(scene, 0, f, sample_uniform_triangle(rng.uniform2()), power));
    }
    ASSERT_EQ(mesh.triangle_count(), 32u);
    for (int k : {4096, 256}) {
        IllumMapConfig config;
        config.adaptive_k = k;
        config.texels_per_unit = 16;
        const IlluminationMaps maps(scene, list, config);
        expect_power_conserved(maps, 0, SurfaceSide::Front, list);
        // Points 0.4 apart (> 2 r for k = 256), farther than 1.5 r from the border.
        const float margin = k == 256 ? 0.5f : 1.2f;
        testing::RunningStats s;
        for (uint32_t f = 0; f < 32; ++f) {
            for (const Vec2 b : {Vec2(0.2f, 0.2f), Vec2(0.6f, 0.2f), Vec2(0.2f, 0.6f)}) {
                const Vec3 p = surface_point(scene.shapes[0].geometry, f, b, {}).p;
                if (std::min(p.x, p.z) < margin || std::max(p.x, p.z) > 4.0f - margin) continue;
                s.add(maps.irradiance(0, f, b, SurfaceSide::Front).g / E0);
            }
        }
        const double sigma = relative_sigma(k);
        EXPECT_NEAR(s.mean, 1.0, kSigmas * sigma / std::sqrt(double(s.n)) + 0.01) << "k=" << k;
        if (k == 4096) {
            EXPECT_LT(std::sqrt(s.variance()), 2.0 * sigma) << "k=" << k;
        } else {
            EXPECT_GT(std::sqrt(s.variance()), 0.5 * sigma) << "k=" << k;
            EXPECT_LT(std::sqrt(s.variance()), 1.6 * sigma) << "k=" << k;
        }
    }
}

// A floor and a wall meeting at 90 degrees: footprints do not turn the
// corner, so the wall gets neither texels nor light, and the floor keeps
// the power.
TEST(IllumMapMesh, FootprintsStopAtCreases) {
    const TempDir dir;
    dir.write("corner.obj",
              "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nv 0 1 0\nv 1 1 0\n"
              "f 1 4 3\nf 1 3 2\n"    // floor, facing +y
              "f 1 2 6\nf 1 6 5\n");  // wall at z = 0, facing +z
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "mesh"
        material = "white"
        file = "corner.obj"
    )",
                                   dir.path().string());
    PhotonList list;
    Rng rng(19);
    for (int i = 0; i < 20000; ++i) {
        list.photons.push_back(mesh_photon(scene, 0, static_cast<uint32_t>(i % 2),
                                           sample_uniform_triangle(rng.uniform2()), Color(1e-4f)));
    }
    const IlluminationMaps maps(scene, list, fixed_radius(0.2f, 32));
    EXPECT_EQ(maps.mapped_faces(0, SurfaceSide::Front), 2u);
    EXPECT_FALSE(maps.has_map(0, 2, SurfaceSide::Front));
    EXPECT_FALSE(maps.has_map(0, 3, SurfaceSide::Front));
    EXPECT_TRUE(maps.irradiance(0, 2, Vec2(0.1f), SurfaceSide::Front).is_black());
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
}

// ----------------------------------------------------------- resolution

// A lit square [-0.5, 0.5]^2 on a 2 x 2 quad. Fine (128 texels per unit,
// r = 0.05) keeps the edge sharp; coarse (4 per unit: texels of 0.25, so r
// grows to 1.5 x 0.25) blurs it over about 0.4; both read E0 in the middle
// and keep the power.
TEST(IllumMapResolution, CoarseAndFineBehaveSensibly) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]]
    )");
    const double E0 = 2.0;
    const size_t N = 400'000;
    const PhotonList list = uniform_on_quad(scene, 0, N, E0, 11, Vec2(0.25f), Vec2(0.75f));
    // uv of world x (z = 0): u = (x + 1) / 2.
    auto at_x = [](const IlluminationMaps& m, float x) {
        return m.irradiance(0, 0, {(x + 1.0f) / 2.0f, 0.5f}, SurfaceSide::Front).g;
    };
    const IlluminationMaps fine(scene, list, fixed_radius(0.05f, 128));
    const IlluminationMaps coarse(scene, list, fixed_radius(0.05f, 4));
    EXPECT_EQ(fine.texel_count(0, SurfaceSide::Front), 256u * 256u);
    EXPECT_EQ(coarse.texel_count(0, SurfaceSide::Front), 8u * 8u);
    expect_power_conserved(fine, 0, SurfaceSide::Front, list);
    expect_power_conserved(coarse, 0, SurfaceSide::Front, list);

    EXPECT_NEAR(at_x(fine, 0.0f), E0, E0 * kSigmas * relative_sigma(N * kPi * 0.0025));
    EXPECT_NEAR(at_x(coarse, 0.0f), E0, E0 * kSigmas * relative_sigma(N * kPi * 0.14));
    EXPECT_EQ(at_x(fine, 0.57f), 0.0f) << "nothing beyond r + half a texel from the edge";
    EXPECT_GT(at_x(coarse, 0.625f), 0.1 * E0) << "a coarse map blurs the edge";
    EXPECT_EQ(at_x(coarse, 0.95f), 0.0f);
    // Sharpness: the fine map drops from > 0.9 E0 to < 0.1 E0 within 2 r.
    EXPECT_GT(at_x(fine, 0.44f), 0.9 * E0);
    EXPECT_LT(at_x(fine, 0.54f), 0.1 * E0);

    // The texel cap lowers the resolution to fit.
    IllumMapConfig capped = fixed_radius(0.05f, 256);
    capped.max_texels = 10'000;
    const IlluminationMaps small(scene, list, capped);
    EXPECT_LE(small.texel_count(0, SurfaceSide::Front), 10'000u);
    EXPECT_GE(small.texel_count(0, SurfaceSide::Front), 9'000u);
    expect_power_conserved(small, 0, SurfaceSide::Front, list);
    EXPECT_NEAR(at_x(small, 0.0f), E0, 0.05 * E0);
}

// Each receiver's texels at its own density: its last entry in `receivers`
// (by name, the loader's "quad0" for an unnamed quad, or "#N"), before
// texels_per_unit; progressive
// rounds refine them all alike; a name no shape has is an error naming the
// entry's file and line.
TEST(IllumMapResolution, EachReceiverTakesItsOwnDensity) {
    const Scene scene = make_scene(std::string(kQuad) + R"(
        [[shapes]]
        name = "wall"
        type = "quad"
        material = "white"
        vertices = [[-1, 1, 0.5], [1, 1, 0.5], [1, 1, -0.5], [-1, 1, -0.5]]
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 2, 0.5], [1, 2, 0.5], [1, 2, -0.5], [-1, 2, -0.5]]
    )");
    const double E0 = 2.0;
    const size_t N = 200'000;
    PhotonList list = uniform_on_quad(scene, 0, N, E0, 3);
    for (uint32_t shape : {1u, 2u}) {
        const PhotonList more = uniform_on_quad(scene, shape, N, E0, 4 + shape);
        list.photons.append(more.photons);
    }
    IllumMapConfig c = fixed_radius(0.1f, 64);
    c.receivers = {{"quad0", 16.0f, "passes.toml", 3},
                   {"wall", 8.0f, "passes.toml", 4},
                   {"#0", 32.0f, "passes.toml", 5}};
    const std::vector<float> by_shape = texels_by_shape(scene, c);
    ASSERT_EQ(by_shape.size(), 3u);
    EXPECT_EQ(by_shape[0], 32.0f);
    EXPECT_EQ(by_shape[1], 8.0f);
    EXPECT_EQ(by_shape[2], 64.0f);
    const IlluminationMaps maps(scene, list, c);
    EXPECT_EQ(maps.texel_count(0, SurfaceSide::Front), 64u * 32u);
    EXPECT_EQ(maps.texel_count(1, SurfaceSide::Front), 16u * 8u);
    EXPECT_EQ(maps.texel_count(2, SurfaceSide::Front), 128u * 64u);
    // Each map reads E0 (n = N pi r^2 / 2 = 3142 photons a footprint).
    const double tol = kSigmas * relative_sigma(N * kPi * 0.01 / 2.0);
    for (uint32_t shape = 0; shape < 3; ++shape) {
        const Color E = maps.irradiance(shape, 0, {0.5f, 0.5f}, SurfaceSide::Front);
        EXPECT_LT(relative_error(E, E0), tol) << "shape " << shape << " E=" << E.g;
    }
    for (uint32_t shape = 0; shape < 3; ++shape) {
        EXPECT_NEAR(maps.integrated_power(shape, SurfaceSide::Front).g, E0 * 2.0, 2e-4 * E0 * 2.0);
    }

    IllumMapConfig refined = c;
    refined.refine_texels(0.5f);
    EXPECT_EQ(refined.texels_per_unit, 128.0f);
    EXPECT_EQ(refined.receivers[1].texels_per_unit, 16.0f);
    EXPECT_EQ(refined.receivers[2].texels_per_unit, 64.0f);
    refined.refine_texels(1e-9f);
    EXPECT_EQ(refined.texels_per_unit, IllumMapConfig::kMaxTexelsPerUnit);

    IllumMapConfig unknown = c;
    unknown.receivers.push_back({"tabel", 10.0f, "passes.toml", 5});
    try {
        texels_by_shape(scene, unknown);
        ADD_FAILURE() << "no error for a receiver no shape has";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("passes.toml:5: illummap.receivers.tabel: no shape "
                                             "of the scene is named \"tabel\" (shapes: quad0, "
                                             "wall, quad2)"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_THROW(IlluminationMaps(scene, list, unknown), InputError);
    IllumMapConfig zero = c;
    zero.receivers[0].texels_per_unit = 0.0f;
    EXPECT_THROW(zero.validate(), InputError);
}

// The adaptive radius holds about k photons wherever the density is: on a
// quad with a 16x denser right half, the texels' relative spread is
// sqrt((1 + 1/3) / k) on both halves (a fixed radius would give the sparse
// half 4x the dense half's). k = 64: 14 %. Sampled at texel centres spaced
// more than 2 r apart (r = 0.0143 sparse, 0.0036 dense) away from the
// halves' boundary and the borders.
TEST(IllumMapAdaptive, FootprintsHoldAboutKPhotons) {
    const Scene scene = make_scene(kQuad);
    const double E_sparse = 1.0, E_dense = 16.0;
    PhotonList list = uniform_on_quad(scene, 0, 100'000, E_sparse, 12, {0.0f, 0.0f}, {0.5f, 1.0f});
    const PhotonList dense =
        uniform_on_quad(scene, 0, 1'600'000, E_dense, 13, {0.5f, 0.0f}, {1.0f, 1.0f});
    list.photons.append(dense.photons);
    IllumMapConfig config;
    config.adaptive_k = 64;
    config.texels_per_unit = 512;
    const IlluminationMaps maps(scene, list, config);
    expect_power_conserved(maps, 0, SurfaceSide::Front, list);
    const double expected = std::sqrt((1.0 + kEpanechnikovVariance) / config.adaptive_k);
    auto spread = [&](float u0, float u1, int step, double E) {
        testing::RunningStats s;
        const int nu = 1024, nv = 512;
        for (int j = 52; j < nv - 52; j += step) {
            for (int i = int(u0 * nu); i < int(u1 * nu); i += step) {
                const Vec2 uv((i + 0.5f) / nu, (j + 0.5f) / nv);
                s.add(maps.irradiance(0, 0, uv, SurfaceSide::Front).g / E);
            }
        }
        EXPECT_NEAR(s.mean, 1.0, 0.03) << "u in " << u0 << ".." << u1;
        return std::sqrt(s.variance());
    };
    const double sparse = spread(0.1f, 0.4f, 16, E_sparse), fine = spread(0.6f, 0.9f, 4, E_dense);
    EXPECT_GT(sparse, 0.6 * expected) << sparse;
    EXPECT_LT(sparse, 1.5 * expected) << sparse;
    EXPECT_GT(fine, 0.6 * expected) << fine;
    EXPECT_LT(fine, 1.5 * expected) << fine;
    EXPECT_LT(std::max(sparse, fine) / std::min(sparse, fine), 1.6);
}

// --------------------------------------------------- determinism and speed

TEST(IllumMapBuild, IsDeterministic) {
    const Scene scene = make_scene(kQuad);
    const PhotonList list = uniform_on_quad(scene, 0, 50'000, 1.0, 14);
    const IlluminationMaps a(scene, list, IllumMapConfig()), b(scene, list, IllumMapConfig());
    Rng rng(15);
    for (int i = 0; i < 1000; ++i) {
        const Vec2 uv = rng.uniform2();
        EXPECT_EQ(a.irradiance(0, 0, uv, SurfaceSide::Front),
                  b.irradiance(0, 0, uv, SurfaceSide::Front));
    }
}

// The build is parallel (photons sorted by band and tile of texels, bands
// three apart splatted at once, wide footprints band by band): one and two
// threads give the same maps bit for bit, on every chart kind (a
// trapezoid's cut diagonal texels and a parallelogram included), both
// sides, adaptive and fixed radii, and a mesh.
TEST(IllumMapBuild, OneAndTwoThreadsGiveIdenticalMaps) {
    const TempDir dir;
    dir.write("grid.obj", grid_obj(false));
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 0, 0.5], [1, 0, 0.5], [0.6, 0, -0.5], [-0.4, 0, -0.5]]
        [[shapes]]
        type = "sphere"
        material = "white"
        center = [0.5, 1, -0.25]
        radius = 0.5
        [[shapes]]
        type = "disk"
        material = "white"
        center = [0, 0.5, 0]
        normal = [0.6, 0.8, 0]
        radius = 0.7
        [[shapes]]
        type = "cylinder"
        material = "white"
        base = [0, 0, 0]
        axis = [0, 0, 1]
        radius = 0.5
        height = 1.0
        [[shapes]]
        type = "mesh"
        material = "white"
        file = "grid.obj"
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 1, 0.5], [1, 1, 0.5], [1.5, 1.5, -0.5], [-0.5, 1.5, -0.5]]
    )",
                                   dir.path().string());
    const auto& mesh = std::get<MeshGeometry>(scene.shapes[4].geometry);
    // Each shape: a uniform part and a tight cluster (small adaptive radii
    // beside large ones), a fifth of the photons on the back side.
    Rng rng(21);
    PhotonList list;
    for (uint32_t shape : {0u, 1u, 2u, 3u, 5u}) {
        for (int i = 0; i < 12'000; ++i) {
            Vec2 u = rng.uniform2();
            if (i % 2) u = Vec2(0.3f) + 0.05f * u;
            const SurfaceSide side = i % 5 == 0 ? SurfaceSide::Back : SurfaceSide::Front;
            const Color power(1e-4f, 2e-4f, 3e-4f);
            if (shape == 0 || shape == 5) {
                list.photons.push_back(quad_photon(scene, shape, u, power, side));
            } else {
                const AreaSample a = sample_area(scene.shapes[shape].geometry, 0.0f, u);
                list.photons.push_back(analytic_photon(scene, shape, a.p, power, side));
            }
        }
    }
    for (int i = 0; i < 12'000; ++i) {
        const auto f = static_cast<uint32_t>(i % 2 ? 9 : rng.uniform() * mesh.triangle_count());
        Photon p = mesh_photon(scene, 4, std::min(f, 31u), sample_uniform_triangle(rng.uniform2()),
                               Color(2e-4f));
        if (i % 5 == 0) p.normal = p.wi = -p.wi;
        list.photons.push_back(p);
    }
    IllumMapConfig adaptive;
    adaptive.texels_per_unit = 200;
    for (const IllumMapConfig& config : {adaptive, fixed_radius(0.03f, 150)}) {
        auto build = [&](int threads) {
            tbb::task_arena arena(threads);
            return arena.execute([&] { return IlluminationMaps(scene, list, config); });
        };
        const IlluminationMaps one = build(1), two = build(2);
        EXPECT_EQ(one.stats().texels, two.stats().texels);
        EXPECT_EQ(one.stats().texel_visits, two.stats().texel_visits);
        Rng probe(22);
        for (uint32_t shape = 0; shape < 6; ++shape) {
            for (SurfaceSide side : {SurfaceSide::Front, SurfaceSide::Back}) {
                ASSERT_TRUE(one.has_map(shape, side)) << "shape " << shape;
                EXPECT_EQ(one.texel_count(shape, side), two.texel_count(shape, side));
                EXPECT_EQ(one.integrated_power(shape, side), two.integrated_power(shape, side))
                    << "shape " << shape;
                EXPECT_EQ(one.texel_area(shape, side), two.texel_area(shape, side));
                int lit = 0;
                for (int i = 0; i < 4000; ++i) {
                    const Vec2 uv = probe.uniform2();
                    const auto face = static_cast<uint32_t>(probe.uniform() * 32.0f) % 32;
                    const Color a = one.irradiance(shape, face, uv, side);
                    ASSERT_EQ(a, two.irradiance(shape, face, uv, side))
                        << "shape " << shape << " uv " << uv.x << " " << uv.y;
                    lit += a.g > 0.0f;
                }
                EXPECT_GT(lit, 100) << "shape " << shape;
            }
        }
    }
}

// A caustic concentrated in one band of texel rows is splatted in chunks
// of its photons in parallel (mapping/illumination_splat.cpp), all but the
// first into buffers of their own added afterwards. 2 x 16384 photons in
// one tile of one band: the map they make is the sum of the maps each half
// makes alone (a fixed radius, so that the halves' footprints are those of
// the whole; each half is one chunk, splatted in place), to float
// rounding, and one and two threads give it bit for bit.
TEST(IllumMapBuild, AConcentratedCausticSplatsInChunksAsItsHalvesAdd) {
    const Scene scene = make_scene(kQuad);
    // 512 x 256 texels at 256 per unit; the cluster's centre is 40 texels
    // into a tile of 64 columns and 8 rows into a band of 16 along both
    // parameter directions, its photons within 2 texels of it and their
    // footprints within 2.6 texels: all in one band and one tile.
    const Vec2 centre(232.0f / 512.0f, 104.0f / 256.0f);
    const Vec2 spread(2.0f / 512.0f, 2.0f / 256.0f);
    Rng rng(31);
    PhotonList a, b, both;
    for (int i = 0; i < 2 * 16384; ++i) {
        const Vec2 u = centre + spread * (2.0f * rng.uniform2() - Vec2(1.0f));
        const Photon p = quad_photon(scene, 0, u, Color(1e-4f, 2e-4f, 3e-4f));
        (i < 16384 ? a : b).photons.push_back(p);
        both.photons.push_back(p);
    }
    a.paths_emitted = b.paths_emitted = both.paths_emitted = 1;
    const IllumMapConfig config = fixed_radius(0.01f, 256);
    auto build = [&](const PhotonList& list, int threads) {
        tbb::task_arena arena(threads);
        return arena.execute([&] { return IlluminationMaps(scene, list, config); });
    };
    const IlluminationMaps whole = build(both, 2), whole_one = build(both, 1);
    const IlluminationMaps first = build(a, 2), second = build(b, 2);
    EXPECT_EQ(whole.stats().photons_splatted, 2u * 16384u);
    EXPECT_EQ(whole.stats().texel_visits, first.stats().texel_visits + second.stats().texel_visits);
    const double power = whole.integrated_power(0, SurfaceSide::Front).g;
    EXPECT_NEAR(power,
                first.integrated_power(0, SurfaceSide::Front).g +
                    second.integrated_power(0, SurfaceSide::Front).g,
                1e-5 * power);
    EXPECT_NEAR(power, 2 * 16384 * 2e-4, 1e-4 * power);
    float peak = 0.0f;
    for (int i = 0; i < 4000; ++i) {
        const Vec2 uv = centre + 2.0f * spread * (2.0f * rng.uniform2() - Vec2(1.0f));
        peak = std::max(peak, whole.irradiance(0, 0, uv, SurfaceSide::Front).b);
    }
    ASSERT_GT(peak, 0.0f);
    int lit = 0;
    for (int i = 0; i < 4000; ++i) {
        const Vec2 uv = centre + 2.0f * spread * (2.0f * rng.uniform2() - Vec2(1.0f));
        const Color got = whole.irradiance(0, 0, uv, SurfaceSide::Front);
        ASSERT_EQ(got, whole_one.irradiance(0, 0, uv, SurfaceSide::Front));
        const Color sum = first.irradiance(0, 0, uv, SurfaceSide::Front) +
                          second.irradiance(0, 0, uv, SurfaceSide::Front);
        for (int ch = 0; ch < 3; ++ch) {
            ASSERT_NEAR(got[ch], sum[ch], 1e-5f * peak) << "uv " << uv.x << " " << uv.y;
        }
        lit += got.g > 0.0f;
    }
    EXPECT_GT(lit, 1000);
}

// Median of three timed runs of `lookups` calls of f(i), in calls per second.
template <class F>
double median_rate(int lookups, F&& f) {
    std::vector<double> rates;
    for (int run = 0; run < 3; ++run) {
        const auto t0 = std::chrono::steady_clock::now();
        f();
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        rates.push_back(lookups / s);
    }
    std::sort(rates.begin(), rates.end());
    return rates[1];
}

// Prints the lookup rate (median of three runs of 4 million random lookups)
// on a 2 x 1 quad at 256 texels per unit and on the 32-face grid mesh, and
// the memory per texel; checks that the lookups read the right irradiance.
TEST(IllumMapBuild, LookupRateAndMemory) {
    constexpr int kLookups = 4'000'000;
    Rng rng(17);
    std::vector<Vec2> uvs(4096);
    std::vector<uint32_t> faces(4096);
    for (size_t i = 0; i < uvs.size(); ++i) {
        uvs[i] = sample_uniform_triangle(rng.uniform2());
        faces[i] = static_cast<uint32_t>(rng.uniform() * 32.0f);
    }
    auto report = [](const char* what, double rate, const IlluminationMaps& maps) {
        const IllumMapStats& st = maps.stats();
        std::printf(
            "[ illummap ] %s: %.1f M lookups/s (median of 3); %llu texels in %u charts, "
            "%.2f bytes/texel; build %.3f s for %llu photons\n",
            what, rate * 1e-6, static_cast<unsigned long long>(st.texels), st.charts,
            double(maps.memory_bytes()) / double(st.texels), st.build_seconds,
            static_cast<unsigned long long>(st.photons_splatted));
    };

    const Scene quad = make_scene(kQuad);
    const IlluminationMaps quad_maps(quad, uniform_on_quad(quad, 0, 200'000, 1.0, 16),
                                     IllumMapConfig());
    double sum = 0.0;
    const double quad_rate = median_rate(kLookups, [&] {
        Color acc;
        for (int i = 0; i < kLookups; ++i) {
            acc += quad_maps.irradiance(0, 0, uvs[i & 4095], SurfaceSide::Front);
        }
        sum += acc.g;
    });
    EXPECT_NEAR(sum / (3.0 * kLookups), 1.0, 0.05);
    report("quad", quad_rate, quad_maps);

    const TempDir dir;
    const Scene grid = grid_scene(dir, false);
    PhotonList list;
    for (size_t i = 0; i < 200'000; ++i) {
        list.photons.push_back(mesh_photon(grid, 0, static_cast<uint32_t>(i % 32),
                                           sample_uniform_triangle(rng.uniform2()),
                                           Color(float(16.0 / 200'000))));
    }
    const IlluminationMaps mesh_maps(grid, list, IllumMapConfig());
    sum = 0.0;
    const double mesh_rate = median_rate(kLookups, [&] {
        Color acc;
        for (int i = 0; i < kLookups; ++i) {
            acc += mesh_maps.irradiance(0, faces[i & 4095], uvs[i & 4095], SurfaceSide::Front);
        }
        sum += acc.g;
    });
    EXPECT_NEAR(sum / (3.0 * kLookups), 1.0, 0.05);
    report("mesh", mesh_rate, mesh_maps);
}

}  // namespace
}  // namespace caustica

namespace caustica {
namespace {

// The texel view (the illummap_texels diagnostic layer) shows the stored
// texels themselves: constant across a texel, equal to the filtered lookup
// at the texel's centre, with the parity alternating between neighbours,
// and nothing where no map exists.
TEST(IllumMapTexelView, ShowsTheStoredTexelGrid) {
    const Scene scene = make_scene(kQuad);
    // 8 x 4 texels over the 2 x 1 quad; photons on its left half only.
    const PhotonList list = uniform_on_quad(scene, 0, 20000, 1.0, 3, Vec2(0.0f), Vec2(0.5f, 1.0f));
    const IlluminationMaps maps(scene, list, fixed_radius(0.2f, 4));
    ASSERT_EQ(maps.texel_count(0, SurfaceSide::Front), 32u);
    for (int j = 0; j < 4; ++j) {
        for (int i = 0; i < 8; ++i) {
            const Vec2 centre((i + 0.5f) / 8, (j + 0.5f) / 4);
            const auto t = maps.texel_view(0, 0, centre, SurfaceSide::Front);
            ASSERT_TRUE(t.mapped);
            EXPECT_EQ(t.odd, ((i + j) & 1) == 1) << i << "," << j;
            EXPECT_NEAR(t.E.g, maps.irradiance(0, 0, centre, SurfaceSide::Front).g,
                        1e-6f * std::max(1.0f, t.E.g));
            // Within the texel: less than half a texel (1/16, 1/8) from its centre.
            for (const Vec2 d : {Vec2(0.05f, 0.1f), Vec2(-0.05f, -0.1f)}) {
                const auto inside = maps.texel_view(0, 0, centre + d, SurfaceSide::Front);
                EXPECT_EQ(inside.E.g, t.E.g) << "constant across texel " << i << "," << j;
            }
        }
    }
    EXPECT_FALSE(maps.texel_view(0, 0, {0.5f, 0.5f}, SurfaceSide::Back).mapped);
    EXPECT_FALSE(maps.texel_view(1, 0, {0.5f, 0.5f}, SurfaceSide::Front).mapped);
}

// ------------------------------------------------------- coarse lattices

// Wide footprints are splatted into coarser lattices of their chart and
// added to the texels once (mapping/illumination_map.h, "Coarse
// lattices"). A uniform irradiance through them stays uniform, at a
// sphere's poles, a disk's centre and a cylinder's seam, with its power
// kept, as does a trapezoid's (uniform in its parameters: not in area),
// cut diagonal texels included; and they visit a fraction of the texels.
// Lookups near borders, which follow the renormalised kernel's profile
// there, match the fine-only build's. r = 0.1 is 9 texel spacings at 90
// texels per unit: the footprints go to level 1, 4.5 of its spacings
// wide, the coarsest a footprint gets.
TEST(IllumMapCoarse, UniformIrradianceOnEveryChartKind) {
    const Scene scene = make_scene(R"(
        [[shapes]]
        type = "sphere"
        material = "white"
        center = [0.5, 1, -0.25]
        radius = 1.0
        [[shapes]]
        type = "disk"
        material = "white"
        center = [0, 0.5, 0]
        normal = [0.6, 0.8, 0]
        radius = 1.0
        [[shapes]]
        type = "cylinder"
        material = "white"
        base = [0, 0, 0]
        axis = [0, 0, 1]
        radius = 0.5
        height = 2.0
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 0, 0.5], [1, 0, 0.5], [0.6, 0, -0.5], [-0.4, 0, -0.5]]
        [[shapes]]
        type = "quad"
        material = "white"
        vertices = [[-1, 0, 1.5], [1, 0, 1.5], [1, 0, 0.5], [-1, 0, 0.5]]
    )");
    const double E0 = 2.0;
    const size_t N = 200'000;  // per shape
    const float r = 0.1f;
    Rng rng(41);
    PhotonList list;
    std::vector<PhotonList> by_shape(5);
    std::vector<double> areas;
    for (uint32_t shape = 0; shape < 5; ++shape) {
        const double area = shape_area(scene.shapes[shape].geometry);
        areas.push_back(area);
        const Color power(static_cast<float>(E0 * area / N));
        for (size_t i = 0; i < N; ++i) {
            if (shape >= 3) {
                by_shape[shape].photons.push_back(quad_photon(scene, shape, rng.uniform2(), power));
            } else {
                const AreaSample s =
                    sample_area(scene.shapes[shape].geometry, 0.0f, rng.uniform2());
                by_shape[shape].photons.push_back(analytic_photon(scene, shape, s.p, power));
            }
        }
        list.photons.append(by_shape[shape].photons);
    }
    IllumMapConfig coarse = fixed_radius(r, 90), fine = coarse;
    fine.coarse_levels = false;
    const IlluminationMaps maps(scene, list, coarse), exact(scene, list, fine);
    EXPECT_LT(maps.stats().texel_visits, exact.stats().texel_visits / 3);
    for (uint32_t shape = 0; shape < 5; ++shape) {
        // Photons in a footprint: N pi r^2 / A (a fraction of it at borders).
        const double tol = kSigmas * relative_sigma(N * kPi * r * r / areas[shape]);
        for (float u : {0.0f, 0.001f, 0.3f, 0.5f, 0.999f}) {
            for (float v : {0.0f, 0.004f, 0.2f, 0.5f, 0.8f, 0.996f, 1.0f}) {
                // Borders of the quads and the cylinder's ends follow the
                // renormalised kernel's profile, tested below; the sphere's
                // poles, the disk's centre and the seams are interior.
                const bool interior =
                    shape == 0 || (shape == 1 && u < 0.9f) ||
                    (shape >= 2 && v > 0.1f && v < 0.9f && (shape == 2 || (u > 0.1f && u < 0.9f)));
                const Color E = maps.irradiance(shape, 0, {u, v}, SurfaceSide::Front);
                const Color F = exact.irradiance(shape, 0, {u, v}, SurfaceSide::Front);
                if (interior && shape != 3) {
                    EXPECT_LT(relative_error(E, E0), tol)
                        << "shape " << shape << " u=" << u << " v=" << v << " E=" << E.g;
                }
                EXPECT_LT(relative_error(E, F.g), tol)
                    << "shape " << shape << " u=" << u << " v=" << v << " E=" << E.g << " fine "
                    << F.g;
            }
        }
        expect_power_conserved(maps, shape, SurfaceSide::Front, by_shape[shape]);
    }
}

// A caustic's gradients through coarse lattices: a Gaussian spot of few
// photons on the 2 x 1 quad at 1024 texels per unit, adaptive footprints of
// 32 photons (its faint skirt's footprints reach far into coarse levels).
// Against the exact irradiance, its squared error over the spot stays
// within 10 % of the fine-only build's, over four photon sets.
TEST(IllumMapCoarse, AGaussianSpotIsAsAccurateAsInTheFineLattice) {
    const Scene scene = make_scene(kQuad);
    const double sigma = 0.08, Phi = 1.0;
    const size_t N = 20'000;
    IllumMapConfig coarse;
    coarse.texels_per_unit = 1024;
    IllumMapConfig fine = coarse;
    fine.coarse_levels = false;
    double err_coarse = 0.0, err_fine = 0.0;
    uint64_t visits_coarse = 0, visits_fine = 0;
    for (uint64_t seed = 0; seed < 4; ++seed) {
        Rng rng(50 + seed);
        PhotonList list;
        const Color power(static_cast<float>(Phi / N));
        for (size_t i = 0; i < N; ++i) {
            const Vec2 g = rng.uniform2();
            const double rad = sigma * std::sqrt(-2.0 * std::log(1.0 - g.x)), a = 2.0 * kPi * g.y;
            const Vec2 xy(static_cast<float>(rad * std::cos(a)),
                          static_cast<float>(rad * std::sin(a)));
            // p = (-1 + 2u, 0, 0.5 - v): centre (0, 0, 0) at uv (0.5, 0.5).
            const Vec2 uv(0.5f + xy.x / 2.0f, 0.5f - xy.y);
            if (uv.x < 0.0f || uv.x > 1.0f || uv.y < 0.0f || uv.y > 1.0f) continue;
            list.photons.push_back(quad_photon(scene, 0, uv, power));
        }
        const IlluminationMaps a(scene, list, coarse), b(scene, list, fine);
        visits_coarse += a.stats().texel_visits;
        visits_fine += b.stats().texel_visits;
        for (int j = 0; j < 100; ++j) {
            for (int i = 0; i < 200; ++i) {
                const Vec2 uv((i + 0.5f) / 200, (j + 0.5f) / 100);
                const double x = 2.0 * uv.x - 1.0, z = 0.5 - uv.y;
                const double E = Phi / (2.0 * kPi * sigma * sigma) *
                                 std::exp(-(x * x + z * z) / (2.0 * sigma * sigma));
                if (E < 0.01 * Phi / (2.0 * kPi * sigma * sigma)) continue;
                err_coarse += sqr(a.irradiance(0, 0, uv, SurfaceSide::Front).g - E);
                err_fine += sqr(b.irradiance(0, 0, uv, SurfaceSide::Front).g - E);
            }
        }
    }
    std::printf("squared error: coarse %.5g, fine-only %.5g (ratio %.3f); visits %.3g vs %.3g\n",
                err_coarse, err_fine, err_coarse / err_fine, double(visits_coarse),
                double(visits_fine));
    EXPECT_LT(err_coarse, 1.1 * err_fine);
    EXPECT_LT(visits_coarse, visits_fine / 2);
}

}  // namespace
}  // namespace caustica
