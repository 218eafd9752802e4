// pbrt-v4 import (core/io/pbrt_import.h): each directive against what it
// must produce, every unsupported construct warned with its file and line,
// malformed files refused with theirs, and the canonical scenes' pbrt files
// (../shared/scenes/pbrt, skipped without it) against their scene.toml:
// the same camera, lights and materials, and images equal within noise.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/bsdf.h"
#include "core/dispersion.h"
#include "core/error.h"
#include "core/io/image_io.h"
#include "core/io/mesh_io.h"
#include "core/io/pbrt_import.h"
#include "core/io/scene_loader.h"
#include "core/log.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

constexpr double kSigmas = 4.5;

// Loads a pbrt text through the real loader (load_scene of a .pbrt file);
// `warnings` receives the importer's.
Scene load_text(const TempDir& dir, const std::string& text, std::vector<std::string>* warnings = nullptr,
                const std::string& name = "scene.pbrt") {
    const std::string path = dir.write(name, text);
    if (warnings) *warnings = import_pbrt(path).warnings;
    return load_scene(path);
}

std::string error_of(const TempDir& dir, const std::string& text) {
    try {
        load_text(dir, text);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

const char* kCamera = R"(
Scale -1 1 1
LookAt 0 1 4  0 1 0  0 1 0
Camera "perspective" "float fov" 40
Film "rgb" "integer xresolution" 64 "integer yresolution" 48 "string filename" "x.exr"
WorldBegin
)";

TEST(PbrtImport, CameraFrameFovAndMirror) {
    TempDir dir;
    const Scene s = load_text(dir, std::string(kCamera) + "Shape \"sphere\"\n");
    EXPECT_NEAR(glm::distance(s.camera.position, Vec3(0, 1, 4)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::dot(s.camera.forward, Vec3(0, 0, -1)), 1.0f, 1e-6f);
    EXPECT_NEAR(glm::dot(s.camera.true_up, Vec3(0, 1, 0)), 1.0f, 1e-6f);
    EXPECT_FLOAT_EQ(s.camera.fov_y, 40.0f) << "fov is the shorter (vertical) axis's";
    EXPECT_EQ(s.camera.width, 64);
    EXPECT_EQ(s.camera.height, 48);
    EXPECT_FALSE(s.camera.mirror) << "Scale -1 1 1 undoes LookAt's left-handedness";
    // Image right is world +x here, as pbrt renders it.
    EXPECT_NEAR(glm::dot(s.camera.right, Vec3(1, 0, 0)), 1.0f, 1e-6f);

    // Without the flip pbrt's image is mirrored: image right is world -x.
    const Scene m = load_text(dir, "LookAt 0 1 4  0 1 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\n"
                                   "Film \"rgb\" \"integer xresolution\" 48 \"integer yresolution\" 64\nWorldBegin\nShape \"sphere\"\n");
    EXPECT_TRUE(m.camera.mirror);
    EXPECT_NEAR(glm::dot(m.camera.right, Vec3(-1, 0, 0)), 1.0f, 1e-6f);
    // Portrait: fov is the horizontal field's; fov_y = 2 atan(tan(20) / (48 / 64)).
    EXPECT_NEAR(m.camera.fov_y, 2.0 * std::atan(std::tan(20.0 * kPi / 180.0) * 64.0 / 48.0) * 180.0 / kPi, 1e-4);
}

TEST(PbrtImport, ShapesUnderTransforms) {
    TempDir dir;
    const Scene s = load_text(dir, std::string(kCamera) + R"(
AttributeBegin
  Translate 0.5 1 -2
  Scale 2 2 2
  Shape "sphere" "float radius" 0.25
AttributeEnd
AttributeBegin
  Rotate -90 1 0 0
  Shape "cylinder" "float radius" 0.5 "float zmin" 0 "float zmax" 0.25
AttributeEnd
AttributeBegin
  Translate 0 0.1 0
  Rotate 90 1 0 0
  Shape "disk" "float radius" 0.3 "float height" 0.2
AttributeEnd
Shape "trianglemesh" "point3 P" [0 0 0 1 0 0 1 0 1 0 0 1] "integer indices" [0 1 2 0 2 3] "point2 uv" [0 0 1 0 1 1 0 1]
Shape "bilinearmesh" "point3 P" [0 2 0 1 2 0 0 2 1 1 2 1]
)");
    ASSERT_EQ(s.shapes.size(), 5u);
    const auto& sphere = std::get<SphereGeometry>(s.shapes[0].geometry);
    EXPECT_NEAR(glm::distance(sphere.center, Vec3(0.5f, 1, -2)), 0.0f, 1e-6f);
    EXPECT_NEAR(sphere.radius, 0.5f, 1e-6f);
    const auto& cyl = std::get<CylinderGeometry>(s.shapes[1].geometry);
    EXPECT_NEAR(glm::dot(cyl.axis, Vec3(0, 1, 0)), 1.0f, 1e-6f) << "Rotate -90 about x maps +z to +y";
    EXPECT_NEAR(cyl.height, 0.25f, 1e-6f);
    const auto& disk = std::get<DiskGeometry>(s.shapes[2].geometry);
    // Rotate 90 about x maps +z to -y; the disk at z = 0.2 lands at y = 0.1 - 0.2.
    EXPECT_NEAR(glm::distance(disk.center, Vec3(0, -0.1f, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::dot(disk.normal, Vec3(0, -1, 0)), 1.0f, 1e-6f);
    const auto& mesh = std::get<MeshGeometry>(s.shapes[3].geometry);
    EXPECT_EQ(mesh.triangle_count(), 2u);
    ASSERT_EQ(mesh.uvs.size(), 4u);
    EXPECT_EQ(mesh.uvs[2], Vec2(1, 1));
    const auto& patch = std::get<MeshGeometry>(s.shapes[4].geometry);
    EXPECT_EQ(patch.triangle_count(), 2u) << "one bilinear patch, two triangles";
    EXPECT_NEAR(shape_area(s.shapes[4].geometry), 1.0f, 1e-6f);
}

// A disk or cylinder under a scale that is not uniform in its plane (across
// its axis) is an ellipse (an elliptic cylinder): a mesh of the transformed
// shape, warned. Scaled only along its normal (its axis), it is still a
// disk (a round cylinder) and stays analytic.
TEST(PbrtImport, DisksAndCylindersUnderNonUniformScales) {
    TempDir dir;
    std::vector<std::string> warnings;
    const Scene s = load_text(dir, std::string(kCamera) + R"(
AttributeBegin
  Scale 2 1 1
  Shape "disk" "float radius" 1 "float height" 0.5
  Shape "disk" "float radius" 1 "float innerradius" 0.5
  Shape "cylinder" "float radius" 1 "float zmin" 0 "float zmax" 0.5
AttributeEnd
AttributeBegin
  Scale 1 1 3
  Shape "disk" "float radius" 1 "float height" 0.5
  Shape "cylinder" "float radius" 1 "float zmin" -1 "float zmax" 1
AttributeEnd
AttributeBegin
  Scale 1 2 1
  Rotate -90 1 0 0
  Shape "disk" "float radius" 1
AttributeEnd
)",
                              &warnings);
    ASSERT_EQ(s.shapes.size(), 6u);
    const auto box = [](const Shape& shape) {
        Bounds3 b;
        for (const Vec3& p : std::get<MeshGeometry>(shape.geometry).positions) b.extend(p);
        return b;
    };
    const auto near = [](const Vec3& a, const Vec3& b) { return glm::distance(a, b) < 1e-5f; };
    const auto str = [](const Vec3& v) { return " (" + std::to_string(v.x) + ", " + std::to_string(v.y) + ", " + std::to_string(v.z) + ")"; };
    // The ellipse of semi-axes 2 and 1 at z = 0.5: its box, and its area
    // within the inscribed 128-gon's deficit (2e-4 of it).
    const Bounds3 e = box(s.shapes[0]);
    EXPECT_TRUE(near(e.lo, Vec3(-2, -1, 0.5f)) && near(e.hi, Vec3(2, 1, 0.5f))) << str(e.lo) << str(e.hi);
    const float ellipse = float(kPi) * 2.0f;
    EXPECT_NEAR(shape_area(s.shapes[0].geometry), ellipse, 1e-3f * ellipse);
    EXPECT_NEAR(shape_area(s.shapes[1].geometry), 0.75f * ellipse, 1e-3f * ellipse) << "the annulus";
    // The elliptic cylinder: the ellipse's perimeter (Ramanujan's, exact to
    // 1e-5 here) times its height.
    const Bounds3 c = box(s.shapes[2]);
    EXPECT_TRUE(near(c.lo, Vec3(-2, -1, 0)) && near(c.hi, Vec3(2, 1, 0.5f))) << str(c.lo) << str(c.hi);
    const float perimeter = float(kPi) * (9.0f - std::sqrt(35.0f));
    EXPECT_NEAR(shape_area(s.shapes[2].geometry), 0.5f * perimeter, 1e-3f * perimeter);
    const auto& side = std::get<MeshGeometry>(s.shapes[2].geometry);
    ASSERT_FALSE(side.normals.empty());
    EXPECT_NEAR(glm::dot(side.normals[0], Vec3(1, 0, 0)), 1.0f, 1e-5f) << "its normals face away from the axis";
    // Scaled along the normal (the axis) only: analytic.
    const auto& d = std::get<DiskGeometry>(s.shapes[3].geometry);
    EXPECT_TRUE(near(d.center, Vec3(0, 0, 1.5f))) << str(d.center);
    EXPECT_NEAR(glm::dot(d.normal, Vec3(0, 0, 1)), 1.0f, 1e-6f);
    EXPECT_NEAR(d.radius, 1.0f, 1e-6f);
    const auto& cyl = std::get<CylinderGeometry>(s.shapes[4].geometry);
    EXPECT_TRUE(near(cyl.base, Vec3(0, 0, -3))) << str(cyl.base);
    EXPECT_NEAR(cyl.height, 6.0f, 1e-5f);
    EXPECT_NEAR(cyl.radius, 1.0f, 1e-6f);
    // A disk turned into the xz plane and stretched along y, its normal.
    const auto& f = std::get<DiskGeometry>(s.shapes[5].geometry);
    EXPECT_NEAR(glm::dot(f.normal, Vec3(0, 1, 0)), 1.0f, 1e-6f);
    EXPECT_NEAR(f.radius, 1.0f, 1e-6f);
    int meshes = 0;
    for (const std::string& w : warnings) meshes += w.find("approximated by") != std::string::npos;
    EXPECT_EQ(meshes, 3) << "each tessellated shape warned, the analytic ones not";
}

TEST(PbrtImport, MaterialsNamedAndNearest) {
    TempDir dir;
    std::vector<std::string> warnings;
    const Scene s = load_text(dir, std::string(kCamera) + R"(
MakeNamedMaterial "glass" "string type" "dielectric" "float eta" 1.6
Texture "grey" "spectrum" "constant" "rgb value" [0.2 0.4 0.6]
AttributeBegin
  Material "diffuse" "texture reflectance" "grey"
  Shape "sphere"
AttributeEnd
AttributeBegin
  NamedMaterial "glass"
  Shape "sphere"
AttributeEnd
AttributeBegin
  Material "conductor" "rgb reflectance" [0.9 0.9 0.9]
  Shape "sphere"
  Material "conductor" "spectrum eta" "metal-Au-eta" "spectrum k" "metal-Au-k"
  Shape "sphere"
  Material "coateddiffuse" "rgb reflectance" [0.5 0.5 0.5] "float roughness" 0.1
  Shape "sphere"
AttributeEnd
)",
                              &warnings);
    ASSERT_EQ(s.shapes.size(), 5u);
    EXPECT_EQ(std::get<DiffuseBsdf>(s.materials[s.shapes[0].material]).albedo, Color(0.2f, 0.4f, 0.6f));
    EXPECT_FLOAT_EQ(std::get<DielectricBsdf>(s.materials[s.shapes[1].material]).eta, 1.6f);
    EXPECT_TRUE(std::holds_alternative<ConductorBsdf>(s.materials[s.shapes[2].material]));
    EXPECT_TRUE(std::holds_alternative<ConductorBsdf>(s.materials[s.shapes[3].material]));
    EXPECT_TRUE(std::holds_alternative<PhongBsdf>(s.materials[s.shapes[4].material]));
    bool coated = false;
    for (const std::string& w : warnings) coated = coated || w.find("coateddiffuse becomes") != std::string::npos;
    EXPECT_TRUE(coated) << "the nearest material is warned";
}

// The table of the material of the import's shape `i`.
const toml::table& material_of(const PbrtImport& im, size_t i) {
    const std::string key = (*im.scene["shapes"].as_array())[i].as_table()->get("material")->value_or(std::string());
    return *im.scene["materials"][key].as_table();
}

std::vector<double> numbers_of(const toml::node* n) {
    std::vector<double> v;
    if (const auto* a = n ? n->as_array() : nullptr) {
        for (const auto& x : *a) v.push_back(x.value_or(0.0));
    } else if (n) {
        v.push_back(n->value_or(0.0));
    }
    return v;
}

// A sampled reflectance is the RGB that reproduces it under D65, its values
// as they are (only a light's spectrum is normalised): a constant 0.25 is
// 0.25, not rescaled to 1.
TEST(PbrtImport, SampledReflectanceKeepsItsValues) {
    const PbrtImport im = import_pbrt_string(std::string(kCamera) + R"(
Material "diffuse" "spectrum reflectance" [300 0.25 800 0.25]
Shape "sphere"
Material "coateddiffuse" "spectrum reflectance" [300 0.5 800 0.5]
Shape "sphere"
Material "diffuse" "spectrum reflectance" [400 0.1 700 0.6]
Shape "sphere"
)",
                                             "scene.pbrt", ".");
    const auto a = numbers_of(material_of(im, 0).get("albedo"));
    ASSERT_EQ(a.size(), 3u);
    for (double x : a) EXPECT_NEAR(x, 0.25, 1e-6);
    for (double x : numbers_of(material_of(im, 1).get("diffuse"))) EXPECT_NEAR(x, 0.5 * 0.96, 1e-6);
    // Rising towards the red: more red than blue, and no channel rescaled to 1.
    const auto c = numbers_of(material_of(im, 2).get("albedo"));
    ASSERT_EQ(c.size(), 3u);
    EXPECT_GT(c[0], c[2]);
    EXPECT_LT(c[0], 0.6);
    EXPECT_GT(c[2], 0.1);
}

// Outside its samples a sampled reflectance is 0, as pbrt-v4's piecewise
// linear spectrum is: a band of 0.5 over 500-600 nm is green, its red and
// blue well below 0.5 (held at its end values it would be a grey 0.5).
TEST(PbrtImport, ASampledReflectanceIsZeroOutsideItsSamples) {
    const PbrtImport im = import_pbrt_string(std::string(kCamera) + R"(
Material "diffuse" "spectrum reflectance" [500 0.5 600 0.5]
Shape "sphere"
)",
                                             "scene.pbrt", ".");
    const auto c = numbers_of(material_of(im, 0).get("albedo"));
    ASSERT_EQ(c.size(), 3u);
    EXPECT_GT(c[1], 0.3);
    EXPECT_LT(c[0], 0.35);
    EXPECT_LT(c[2], 0.1);
    EXPECT_GT(c[1], c[0]);
}

// A sampled index of refraction: its value at 587.56 nm (interpolated) is
// the ior; where it varies over the visible, its Abbe number from n_F, n_d
// and n_C, warned as approximated. A constant one is exact, unwarned.
TEST(PbrtImport, SampledIndexOfRefraction) {
    const PbrtImport im = import_pbrt_string(std::string(kCamera) + R"(
Material "dielectric" "spectrum eta" [300 1.7 800 1.7]
Shape "sphere"
Material "dielectric" "spectrum eta" [400 1.53 500 1.52 600 1.515 700 1.51]
Shape "sphere"
)",
                                             "scene.pbrt", ".");
    const toml::table& flat = material_of(im, 0);
    EXPECT_NEAR(flat["ior"].value_or(0.0), 1.7, 1e-12);
    EXPECT_FALSE(flat.contains("abbe"));
    EXPECT_FALSE(flat.contains("glass"));
    const toml::table& dispersive = material_of(im, 1);
    // n_d between 500 and 600 nm, n_F between 400 and 500, n_C between 600 and 700.
    const double nd = 1.52 - 0.005 * 0.8756, nF = 1.53 - 0.01 * 0.8613, nC = 1.515 - 0.005 * 0.5627;
    EXPECT_NEAR(dispersive["ior"].value_or(0.0), nd, 1e-9);
    EXPECT_NEAR(dispersive["abbe"].value_or(0.0), (nd - 1.0) / (nF - nC), 1e-6);
    // From a spectrum file, relative to the main file's folder.
    TempDir dir;
    dir.write("spds/glass.eta.spd", "# a flint\n400 1.53\n500 1.52\n600 1.515\n700 1.51\n");
    const PbrtImport file = import_pbrt(dir.write("scene.pbrt", std::string(kCamera) + "Material \"dielectric\" \"spectrum eta\" \"spds/glass.eta.spd\"\nShape \"sphere\"\n"));
    EXPECT_NEAR(material_of(file, 0)["ior"].value_or(0.0), nd, 1e-9);
    EXPECT_NEAR(material_of(file, 0)["abbe"].value_or(0.0), (nd - 1.0) / (nF - nC), 1e-6);
    int first = 0, second = 0;
    for (const std::string& w : im.warnings) {
        first += w.rfind("scene.pbrt:8:", 0) == 0;
        second += w.rfind("scene.pbrt:10:", 0) == 0 && w.find("Abbe number") != std::string::npos;
    }
    EXPECT_EQ(first, 0) << "a constant index is exact";
    EXPECT_EQ(second, 1) << "the dispersion is approximated";
}

// pbrt-v4's named glasses are caustica's catalogue glasses, each its own
// (LASF9 does not become BK7), unwarned.
TEST(PbrtImport, NamedGlassesAreTheCataloguesOwn) {
    const std::pair<const char*, const char*> names[] = {
        {"glass-BK7", "BK7"},         {"glass-BAF10", "BAF10"}, {"glass-FK51A", "N-FK51A"}, {"glass-LASF9", "N-LASF9"},
        {"glass-F5", "N-SF5"},        {"glass-F10", "N-SF10"},  {"glass-F11", "SF11"}};
    std::string text = kCamera;
    for (const auto& [pbrt, ours] : names) text += "Material \"dielectric\" \"spectrum eta\" \"" + std::string(pbrt) + "\"\nShape \"sphere\"\n";
    const PbrtImport im = import_pbrt_string(text, "scene.pbrt", ".");
    for (size_t k = 0; k < std::size(names); ++k) {
        const toml::table& m = material_of(im, k);
        EXPECT_EQ(m["glass"].value_or(std::string()), names[k].second) << names[k].first;
        ASSERT_TRUE(named_glass(names[k].second).has_value()) << names[k].second;
    }
    EXPECT_NEAR(named_glass("N-LASF9")->ior(kLineD), 1.850, 1e-3);
    for (const std::string& w : im.warnings) EXPECT_EQ(w.find("glass-"), std::string::npos) << w;
}

// A reflectance outside [0, 1] is clamped per channel, warned at its
// parameter (pbrt-v4 refuses it); one inside is not warned.
TEST(PbrtImport, OutOfRangeReflectanceIsClampedAndWarned) {
    const PbrtImport im = import_pbrt_string(std::string(kCamera) + R"(
Material "diffuse" "rgb reflectance" [1.5 0.5 -0.1]
Shape "sphere"
Material "diffuse" "spectrum reflectance" [300 1.2 800 1.2]
Shape "sphere"
Material "diffuse" "rgb reflectance" [1 0.5 0]
Shape "sphere"
Material "conductor" "rgb reflectance" [1.2 0.9 0.9]
Shape "sphere"
)",
                                             "scene.pbrt", ".");
    const auto a = numbers_of(material_of(im, 0).get("albedo"));
    EXPECT_EQ(a, (std::vector<double>{1.0, 0.5, 0.0}));
    EXPECT_NE(std::find(im.warnings.begin(), im.warnings.end(),
                        "scene.pbrt:8: Material \"diffuse\": \"reflectance\" [1.5, 0.5, -0.1] is outside [0, 1] as a reflectance; "
                        "clamped to [1.0, 0.5, 0.0]"),
              im.warnings.end());
    for (double x : numbers_of(material_of(im, 1).get("albedo"))) EXPECT_EQ(x, 1.0);
    int sampled = 0, inside = 0, conductor = 0;
    for (const std::string& w : im.warnings) {
        const bool outside = w.find("is outside [0, 1] as a reflectance") != std::string::npos;
        sampled += outside && w.rfind("scene.pbrt:10:", 0) == 0;
        inside += outside && w.rfind("scene.pbrt:12:", 0) == 0;
        conductor += outside && w.rfind("scene.pbrt:14:", 0) == 0;
    }
    EXPECT_EQ(sampled, 1);
    EXPECT_EQ(inside, 0);
    EXPECT_EQ(conductor, 1);
    EXPECT_EQ(numbers_of(material_of(im, 3).get("reflectance")), (std::vector<double>{1.0, 0.9f, 0.9f}));
}

// A conductor's eta and k given as spectra, in a file (relative to the main
// file's folder, as pbrt-v4 reads one) or as (wavelength, value) pairs:
// their RGB under D65, as a reflectance's (a constant keeps its value),
// warned; the one not given is pbrt's default, copper's.
TEST(PbrtImport, ConductorSpectraFromFilesAndPairs) {
    TempDir dir;
    dir.write("spds/flat.eta.spd", "# wavelength eta\n300 0.5\n800 0.5\n");
    dir.write("spds/au.eta.spd", "400 1.66 450 1.5 500 0.95 550 0.43\n600 0.25 650 0.16 700 0.16\n");
    dir.write("spds/bad.k.spd", "400 3\n500 x\n");
    const PbrtImport im = import_pbrt(dir.write("scene.pbrt", std::string(kCamera) + R"(
Material "conductor" "spectrum eta" "spds/flat.eta.spd" "spectrum k" [300 3 800 3]
Shape "sphere"
Material "conductor" "spectrum eta" "spds/au.eta.spd" "rgb k" [4 2.4 1.6]
Shape "sphere"
Material "conductor" "spectrum eta" "spds/flat.eta.spd"
Shape "sphere"
Material "conductor" "spectrum eta" "metal-Au-eta" "spectrum k" "metal-Au-k"
Shape "sphere"
)"));
    const auto near = [](const std::vector<double>& v, double x) {
        return v.size() == 3 && std::abs(v[0] - x) < 1e-5 && std::abs(v[1] - x) < 1e-5 && std::abs(v[2] - x) < 1e-5;
    };
    EXPECT_TRUE(near(numbers_of(material_of(im, 0).get("eta")), 0.5));
    EXPECT_TRUE(near(numbers_of(material_of(im, 0).get("k")), 3.0));
    // Gold's index falls from blue to red.
    const auto au = numbers_of(material_of(im, 1).get("eta"));
    ASSERT_EQ(au.size(), 3u);
    EXPECT_GT(au[2], au[1]);
    EXPECT_GT(au[1], au[0]);
    EXPECT_EQ(numbers_of(material_of(im, 1).get("k")), (std::vector<double>{4.0, 2.4f, 1.6f}));
    // k not given: copper's.
    Color cu_eta, cu_k;
    ASSERT_TRUE(named_metal("copper", &cu_eta, &cu_k));
    EXPECT_EQ(numbers_of(material_of(im, 2).get("k")), (std::vector<double>{cu_k.r, cu_k.g, cu_k.b}));
    EXPECT_EQ(material_of(im, 3)["metal"].value_or(std::string()), "gold");
    int files = 0;
    for (const std::string& w : im.warnings) files += w.find("from the file \"spds/") != std::string::npos;
    EXPECT_EQ(files, 3);
    // A file that is not pairs of numbers: its own line.
    const std::string e = error_of(dir, std::string(kCamera) + "Material \"conductor\" \"spectrum eta\" \"spds/flat.eta.spd\" \"spectrum k\" \"spds/bad.k.spd\"\nShape \"sphere\"\n");
    EXPECT_EQ(e, dir.file("spds/bad.k.spd") + ":2: \"x\" is not a finite number");
}

TEST(PbrtImport, ImageTexturesBecomeTextures) {
    TempDir dir;
    LayeredImage image;
    image.width = image.height = 2;
    image.layers.push_back(ImageLayer{"", {0.2f, 0.2f, 0.2f, 0.4f, 0.4f, 0.4f, 0.6f, 0.6f, 0.6f, 0.8f, 0.8f, 0.8f}});
    write_exr(dir.file("t.exr"), image);
    const Scene s = load_text(dir, std::string(kCamera) + R"(
Texture "wood" "spectrum" "imagemap" "string filename" "t.exr" "float uscale" 4 "float vscale" 2 "float scale" 0.5
Material "diffuse" "texture reflectance" "wood"
Shape "sphere"
)");
    ASSERT_EQ(s.material_textures.size(), s.materials.size());
    const MaterialTextures& t = s.material_textures[s.shapes[0].material];
    ASSERT_TRUE(t.a.textured());
    EXPECT_EQ(t.a.uv_scale, Vec2(4, 2));
    EXPECT_EQ(t.a.scale, Color(0.5f));
    // The material's own albedo is the texture's average times scale.
    EXPECT_NEAR(std::get<DiffuseBsdf>(s.materials[s.shapes[0].material]).albedo.g, 0.25f, 1e-4f);
}

// pbrt-v4's image environment: an equal-area square in the light's frame
// (+z up), turned by the CTM; here Rotate -90 about x takes its +z to
// world +y, so the square's centre (the pole) is what straight up sees.
TEST(PbrtImport, ImageEnvironmentIsEqualAreaInTheLightsFrame) {
    TempDir dir;
    const int n = 8;
    LayeredImage image;
    image.width = image.height = n;
    ImageLayer layer{"", std::vector<float>(size_t(n) * n * 3, 0.1f)};
    for (int k = 0; k < 3; ++k) layer.rgb[(size_t(n / 2) * n + n / 2) * 3 + k] = 7.0f;  // just right of and below the centre
    image.layers.push_back(std::move(layer));
    write_exr(dir.file("sky.exr"), image);
    const Scene s = load_text(dir, std::string(kCamera) + R"(
AttributeBegin
  Rotate -90 1 0 0
  LightSource "infinite" "string filename" "sky.exr" "float scale" 2
AttributeEnd
Shape "sphere"
)");
    const auto& env = std::get<EnvironmentLight>(s.lights[0]);
    ASSERT_TRUE(env.map);
    EXPECT_EQ(env.map->mapping, EnvironmentMap::Mapping::EqualArea);
    // Square (0.5 + e, 0.5 + e) is direction (+x, +y, ~+z) in the light's
    // frame: in the world, Rotate -90 about x takes (x, y, z) to (x, z, -y).
    const Vec3 local = EnvironmentMap::equal_area_direction(Vec2(0.5f + 0.5f / n, 0.5f + 0.5f / n));
    const Vec3 world(local.x, local.z, -local.y);
    EXPECT_EQ(env.radiance(world), Color(14.0f));
    EXPECT_EQ(env.radiance(Vec3(0, -1, 0)), Color(0.2f));
}

TEST(PbrtImport, LightsAndTheirUnits) {
    TempDir dir;
    const Scene s = load_text(dir, std::string(kCamera) + R"(
LightSource "point" "point3 from" [0 2 0] "rgb I" [1 2 3]
LightSource "point" "point3 from" [0 2 0] "rgb I" [1 1 1] "float power" 10
LightSource "spot" "point3 from" [0 2 0] "point3 to" [0 0 0] "float coneangle" 20 "float conedeltaangle" 5 "rgb I" [4 4 4]
AttributeBegin
  Rotate 90 0 0 1
  LightSource "distant" "point3 from" [0 0 0] "point3 to" [1 0 0] "rgb L" [2 2 2]
AttributeEnd
LightSource "infinite" "rgb L" [0.5 0.5 0.5]
LightSource "point" "point3 from" [0 2 0] "blackbody I" 3000 "float scale" 2
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [5 5 5] "bool twosided" true
  Shape "sphere" "float radius" 0.1
AttributeEnd
)");
    // The emitting shapes' lights come first (scene.toml's order: shapes, then lights).
    ASSERT_EQ(s.lights.size(), 7u);
    const auto& p = std::get<PointLight>(s.lights[1]);
    EXPECT_EQ(p.I, Color(1, 2, 3));
    EXPECT_NEAR(glm::distance(p.position, Vec3(0, 2, 0)), 0.0f, 1e-6f);
    // "power" is the luminance of the power: 4 pi I.
    EXPECT_NEAR(light_power(s.lights[2], s.shapes).luminance(), 10.0f, 1e-4f);
    const auto& spot = std::get<SpotLight>(s.lights[3]);
    EXPECT_NEAR(spot.cos_outer, std::cos(20.0 * kPi / 180.0), 1e-6);
    EXPECT_NEAR(spot.cos_inner, std::cos(15.0 * kPi / 180.0), 1e-6);
    const auto& sun = std::get<DistantLight>(s.lights[4]);
    EXPECT_TRUE(sun.parallel());
    // Travelling along +x turned 90 degrees about z: along +y, so the light is below.
    EXPECT_NEAR(glm::dot(sun.frame.n, Vec3(0, -1, 0)), 1.0f, 1e-6f);
    EXPECT_EQ(sun.L, Color(2.0f));
    EXPECT_EQ(std::get<EnvironmentLight>(s.lights[5]).L, Color(0.5f));
    // A blackbody's spectrum is normalised to luminance 1, times scale.
    EXPECT_NEAR(std::get<PointLight>(s.lights[6]).I.luminance(), 2.0f, 2e-3f);
    const auto& area = std::get<AreaLight>(s.lights[0]);
    EXPECT_EQ(area.L, Color(5.0f));
    EXPECT_TRUE(area.two_sided);
}

// pbrt-v4 emits on the side of a mesh's normals N (its triangles face
// their interpolated N; ReverseOrientation negates N), not on the side its
// winding gives: an emitting mesh's triangles are wound to face their
// normals, under mirrors too. Without an area light the winding is kept.
TEST(PbrtImport, EmittingMeshFacesItsNormals) {
    TempDir dir;
    // Wound to face down (-y), normals up.
    const std::string quad = "Shape \"trianglemesh\" \"point3 P\" [-1 2 -1 1 2 -1 1 2 1 -1 2 1] \"integer indices\" [0 1 2 0 2 3]";
    const auto facing = [](const Shape& shape) {
        const auto& m = std::get<MeshGeometry>(shape.geometry);
        std::vector<float> ys;
        for (size_t t = 0; t < m.triangle_count(); ++t) {
            const Vec3 a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]], c = m.positions[m.indices[3 * t + 2]];
            ys.push_back(glm::normalize(glm::cross(b - a, c - a)).y);
        }
        return ys;
    };
    const Scene s = load_text(dir, std::string(kCamera) +
                                       "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n" + quad +
                                       " \"normal N\" [0 1 0 0 1 0 0 1 0 0 1 0]\n"
                                       // ReverseOrientation negates N (pbrt-v4's mesh): down, so it faces down.
                                       "ReverseOrientation\n" + quad + " \"normal N\" [0 1 0 0 1 0 0 1 0 0 1 0]\n"
                                       "AttributeEnd\n"
                                       // A mirror of y: the normals (inverse transpose) point down in the world.
                                       "AttributeBegin\nScale 1 -1 1\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n" + quad +
                                       " \"normal N\" [0 1 0 0 1 0 0 1 0 0 1 0]\nAttributeEnd\n"
                                       // Not emitting: its winding, as given.
                                       + quad + " \"normal N\" [0 1 0 0 1 0 0 1 0 0 1 0]\n"
                                       // Without N, ReverseOrientation turns the winding's side: up.
                                       "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\nReverseOrientation\n" +
                                       quad + "\nAttributeEnd\n");
    ASSERT_EQ(s.shapes.size(), 5u);
    for (float y : facing(s.shapes[0])) EXPECT_NEAR(y, 1.0f, 1e-6f) << "faces its normals, up";
    for (float y : facing(s.shapes[1])) EXPECT_NEAR(y, -1.0f, 1e-6f) << "ReverseOrientation: its normals negated, down";
    for (float y : facing(s.shapes[2])) EXPECT_NEAR(y, -1.0f, 1e-6f) << "mirrored: its normals point down";
    for (float y : facing(s.shapes[3])) EXPECT_NEAR(y, -1.0f, 1e-6f) << "no area light: the winding's side";
    for (float y : facing(s.shapes[4])) EXPECT_NEAR(y, 1.0f, 1e-6f) << "no N, ReverseOrientation: the clockwise side";
    const auto& reversed = std::get<MeshGeometry>(s.shapes[1].geometry);
    ASSERT_FALSE(reversed.normals.empty());
    EXPECT_NEAR(reversed.normals[0].y, -1.0f, 1e-6f) << "its shading normals negated with it";

    // The same from a PLY file with normals, as a plymesh: the file's normals decide.
    dir.write("panel.ply",
              "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\nelement face 2\n"
              "property list uchar int vertex_indices\nend_header\n"
              "-1 2 -1 0 1 0\n1 2 -1 0 1 0\n1 2 1 0 1 0\n-1 2 1 0 1 0\n3 0 1 2\n3 0 2 3\n");
    const Scene ply = load_text(dir, std::string(kCamera) +
                                         "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n"
                                         "Shape \"plymesh\" \"string filename\" \"panel.ply\"\n"
                                         "ReverseOrientation\nShape \"plymesh\" \"string filename\" \"panel.ply\"\nAttributeEnd\n"
                                         "Shape \"plymesh\" \"string filename\" \"panel.ply\"\n"
                                         "AttributeBegin\nReverseOrientation\nShape \"plymesh\" \"string filename\" \"panel.ply\"\nAttributeEnd\n");
    ASSERT_EQ(ply.shapes.size(), 4u);
    for (float y : facing(ply.shapes[0])) EXPECT_NEAR(y, 1.0f, 1e-6f) << "plymesh: faces its file's normals, up";
    for (float y : facing(ply.shapes[1])) EXPECT_NEAR(y, -1.0f, 1e-6f) << "plymesh, ReverseOrientation: down";
    for (float y : facing(ply.shapes[2])) EXPECT_NEAR(y, -1.0f, 1e-6f) << "plymesh without an area light: its winding";
    for (float y : facing(ply.shapes[3])) EXPECT_NEAR(y, 1.0f, 1e-6f) << "plymesh, ReverseOrientation, not emitting: turned round as a trianglemesh is";
    EXPECT_NEAR(std::get<MeshGeometry>(ply.shapes[3].geometry).normals[0].y, -1.0f, 1e-6f);
}

// An emitting sphere or cylinder under ReverseOrientation emits inward in
// pbrt-v4 (a sphere around the scene lighting it): a mesh whose every
// triangle faces the centre or the axis. Without an area light, or without
// ReverseOrientation, they stay analytic.
TEST(PbrtImport, AnEmittingSphereOrCylinderUnderReverseOrientationFacesIn) {
    TempDir dir;
    std::vector<std::string> warnings;
    const Scene s = load_text(dir, std::string(kCamera) +
                                       "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\nReverseOrientation\n"
                                       "Shape \"sphere\" \"float radius\" 20\n"
                                       "Shape \"cylinder\" \"float radius\" 5 \"float zmin\" -1 \"float zmax\" 1\nAttributeEnd\n"
                                       "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd\n"
                                       "AttributeBegin\nReverseOrientation\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd\n",
                              &warnings);
    ASSERT_EQ(s.shapes.size(), 4u);
    for (size_t k : {0u, 1u}) {
        const auto& m = std::get<MeshGeometry>(s.shapes[k].geometry);
        size_t outward = 0;
        for (size_t t = 0; t < m.triangle_count(); ++t) {
            const Vec3 a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]], c = m.positions[m.indices[3 * t + 2]];
            Vec3 from_centre = (a + b + c) / 3.0f;
            if (k == 1) from_centre.z = 0.0f;  // the cylinder's axis is z
            outward += glm::dot(glm::cross(b - a, c - a), from_centre) > 0.0f;
        }
        EXPECT_GT(m.triangle_count(), 200u);
        EXPECT_EQ(outward, 0u) << (k == 0 ? "sphere" : "cylinder") << ": every triangle faces in";
    }
    EXPECT_TRUE(std::holds_alternative<SphereGeometry>(s.shapes[2].geometry)) << "emitting outward: analytic";
    EXPECT_TRUE(std::holds_alternative<SphereGeometry>(s.shapes[3].geometry)) << "not emitting: analytic";
    int inward = 0;
    for (const std::string& w : warnings) inward += w.find("under ReverseOrientation emits inward, as a mesh") != std::string::npos;
    EXPECT_EQ(inward, 2);
}

TEST(PbrtImport, IncludeAndInstances) {
    TempDir dir;
    fs::create_directories(dir.path() / "parts");
    dir.write("parts/drop.pbrt", "Shape \"sphere\" \"float radius\" 0.1\n");
    const Scene s = load_text(dir, std::string(kCamera) + R"(
ObjectBegin "drop"
  Translate 0 1 0
  Include "parts/drop.pbrt"
ObjectEnd
AttributeBegin
  Translate 1 0 0
  ObjectInstance "drop"
AttributeEnd
AttributeBegin
  Translate -1 0 0
  Scale 2 2 2
  ObjectInstance "drop"
AttributeEnd
)");
    ASSERT_EQ(s.shapes.size(), 2u);
    const auto& a = std::get<SphereGeometry>(s.shapes[0].geometry);
    const auto& b = std::get<SphereGeometry>(s.shapes[1].geometry);
    EXPECT_NEAR(glm::distance(a.center, Vec3(1, 1, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(b.center, Vec3(-1, 2, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(b.radius, 0.2f, 1e-6f);

    // An object's mesh: one shared mesh (its transform within the object
    // applied once), each instance an InstanceGeometry of it; an object
    // defined again is another mesh.
    const char* pane = "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]\n";
    std::vector<std::string> warnings;
    const Scene m = load_text(dir, std::string(kCamera) + "ObjectBegin \"pane\"\n  Translate 0 0 1\n  " + pane +
                                       "ObjectEnd\n"
                                       "AttributeBegin\n  Translate 1 0 0\n  ObjectInstance \"pane\"\nAttributeEnd\n"
                                       "AttributeBegin\n  Scale 2 2 2\n  ObjectInstance \"pane\"\nAttributeEnd\n"
                                       "ObjectBegin \"pane\"\n  " + pane + "ObjectEnd\nObjectInstance \"pane\"\n",
                              &warnings);
    ASSERT_EQ(m.shapes.size(), 3u);
    const auto& p0 = std::get<InstanceGeometry>(m.shapes[0].geometry);
    const auto& p1 = std::get<InstanceGeometry>(m.shapes[1].geometry);
    const auto& p2 = std::get<InstanceGeometry>(m.shapes[2].geometry);
    EXPECT_EQ(p0.mesh.get(), p1.mesh.get());
    EXPECT_NE(p0.mesh.get(), p2.mesh.get()) << "the second definition";
    EXPECT_NEAR(glm::distance(p0.point(p0.mesh->positions[1]), Vec3(2, 0, 1)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(p1.point(p1.mesh->positions[1]), Vec3(2, 0, 2)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(p2.point(p2.mesh->positions[1]), Vec3(1, 0, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(shape_area(m.shapes[1].geometry), 2.0f, 1e-6f);
    // The redefinition is warned at its line (pbrt-v4 refuses it), naming the first.
    const std::string path = dir.file("scene.pbrt");
    EXPECT_NE(std::find(warnings.begin(), warnings.end(),
                        path + ":19: ObjectBegin \"pane\": the object is defined again (first at " + path +
                            ":7); the instances after this use this definition, those before it the earlier one"),
              warnings.end())
        << [&] { std::string all; for (auto& x : warnings) all += "  " + x + "\n"; return all; }();
}

// An object's sphere, disk or cylinder under an instance's non-uniform
// transform becomes what the same shape becomes outside an object: a disk
// or cylinder scaled along its normal or axis stays analytic (in a frame
// of its own), one made an ellipse or an ellipsoid a mesh, which the
// instances share. Each has the area of the shape placed directly.
TEST(PbrtImport, AnalyticShapesUnderANonUniformInstanceAreTheDirectOnes) {
    TempDir dir;
    // The disk an annulus: an ellipse keeps its hole, instanced or not.
    const std::string shapes = "Shape \"disk\" \"float radius\" 1 \"float height\" 0.5 \"float innerradius\" 0.4\n"
                               "Shape \"cylinder\" \"float radius\" 1\n"
                               "Shape \"sphere\" \"float radius\" 1\n";
    const char* transforms[] = {"Scale 1 1 3", "Scale 2 1 1", "Rotate 30 0 1 0\nScale 2 1 1", "Scale 2 2 2"};
    std::string instanced = "ObjectBegin \"o\"\n" + shapes + "ObjectEnd\n", direct;
    for (const char* t : transforms) {
        instanced += "AttributeBegin\n" + std::string(t) + "\nObjectInstance \"o\"\nAttributeEnd\n";
        direct += "AttributeBegin\n" + std::string(t) + "\n" + shapes + "AttributeEnd\n";
    }
    std::vector<std::string> warnings;
    const Scene a = load_text(dir, std::string(kCamera) + instanced, &warnings);
    const Scene b = load_text(dir, std::string(kCamera) + direct);
    ASSERT_EQ(a.shapes.size(), 12u);
    ASSERT_EQ(b.shapes.size(), 12u);
    for (size_t i = 0; i < 12; ++i) {
        const float direct_area = shape_area(b.shapes[i].geometry);
        EXPECT_NEAR(shape_area(a.shapes[i].geometry), direct_area, 1e-5f * direct_area) << "shape " << i;
    }
    // Scaled along its normal or axis: analytic, as placed directly.
    EXPECT_TRUE(std::holds_alternative<DiskGeometry>(a.shapes[0].geometry));
    EXPECT_TRUE(std::holds_alternative<CylinderGeometry>(a.shapes[1].geometry));
    EXPECT_NEAR(shape_area(a.shapes[1].geometry), 12.0f * kPi, 1e-4f);
    EXPECT_NEAR(std::get<DiskGeometry>(a.shapes[0].geometry).center.z, 1.5f, 1e-6f);
    // An ellipse, an elliptic cylinder and ellipsoids: one shared mesh each.
    for (size_t i : {2u, 3u, 4u, 5u, 7u, 8u}) EXPECT_TRUE(std::holds_alternative<InstanceGeometry>(a.shapes[i].geometry)) << i;
    EXPECT_EQ(std::get<InstanceGeometry>(a.shapes[3].geometry).mesh.get(), std::get<InstanceGeometry>(a.shapes[6].geometry).mesh.get());
    // A uniform scale: analytic.
    EXPECT_TRUE(std::holds_alternative<SphereGeometry>(a.shapes[11].geometry));
    int tessellated = 0;
    for (const std::string& w : warnings) tessellated += w.find("of object \"o\": the ObjectInstance at") != std::string::npos;
    EXPECT_EQ(tessellated, 3) << "warned once for each shape, at the first instance that needs it";
}

// The loader's glass check of an object's mesh (a shared mesh the
// importer made) names the object's Shape line, not line 0 of the file.
TEST(PbrtImport, AGlassObjectMeshIsWarnedOfAtItsShapeLine) {
    TempDir dir;
    ::testing::internal::CaptureStderr();
    load_text(dir, std::string(kCamera) + "Material \"dielectric\" \"float eta\" 1.5\nObjectBegin \"pane\"\n"
                                          "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]\n"
                                          "ObjectEnd\nObjectInstance \"pane\"\n");
    const std::string err = ::testing::internal::GetCapturedStderr();
    const std::string camera = kCamera;
    const int shape_line = static_cast<int>(std::count(camera.begin(), camera.end(), '\n')) + 3;
    EXPECT_NE(err.find("scene.pbrt:" + std::to_string(shape_line) + ": meshes.object1_shape0: glass mesh"), std::string::npos)
        << err;
}

// Every construct caustica does not model is one warning naming its file
// and line.
TEST(PbrtImport, EveryUnsupportedFeatureIsWarned) {
    TempDir dir;
    LayeredImage sky;
    sky.width = sky.height = 4;
    sky.layers.push_back(ImageLayer{"", std::vector<float>(48, 1.0f)});
    write_exr(dir.file("sky.exr"), sky);
    struct Case {
        const char* text;
        const char* needle;
    };
    const Case cases[] = {
        {"Shape \"sphere\" \"float zmax\" 0.5\n", "partial spheres"},
        {"Shape \"disk\" \"float innerradius\" 0.5\n", "annuli"},
        {"Shape \"curve\" \"point3 P\" [0 0 0 1 1 1 2 2 2 3 3 3]\n", "Shape \"curve\" is not supported"},
        {"Shape \"loopsubdiv\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]\n", "Shape \"loopsubdiv\""},
        {"Shape \"sphere\" \"float alpha\" 0.5\n", "\"alpha\" is not supported"},
        {"Shape \"sphere\" \"float frobnicate\" 1\n", "\"float frobnicate\" is not supported"},
        {"Material \"hair\"\nShape \"sphere\"\n", "material \"hair\" is not supported"},
        {"Material \"dielectric\" \"float roughness\" 0.2\nShape \"sphere\"\n", "is smooth"},
        {"Material \"thindielectric\"\nShape \"sphere\"\n", "thindielectric becomes"},
        {"Material \"diffuse\" \"float displacement\" 0.1\nShape \"sphere\"\n", "\"displacement\" is not supported"},
        {"LightSource \"projection\" \"string filename\" \"g.exr\"\nShape \"sphere\"\n", "\"projection\" is not supported"},
        {"LightSource \"projection\" \"string filename\" \"g.exr\"\nShape \"sphere\"\n", "\"projection\" is not supported"},
        {"LightSource \"infinite\" \"string filename\" \"sky.exr\" \"rgb L\" [1 1 1]\nShape \"sphere\"\n", "L with filename"},
        {"LightSource \"infinite\" \"rgb L\" [1 1 1] \"point3 portal\" [0 0 0 1 0 0 1 1 0 0 1 0]\nShape \"sphere\"\n", "portals"},
        {"AreaLightSource \"diffuse\" \"string filename\" \"e.exr\"\nShape \"sphere\"\n", "image emission"},
        {"MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\nShape \"sphere\"\n", "MakeNamedMedium \"fog\" is not supported"},
        {"MediumInterface \"fog\" \"\"\nShape \"sphere\"\n", "MediumInterface"},
        {"Attribute \"shape\" \"float radius\" 2\nShape \"sphere\"\n", "Attribute"},
        {"Option \"bool disablepixeljitter\" true\nShape \"sphere\"\n", "Option"},
        {"ColorSpace \"aces2065-1\"\nShape \"sphere\"\n", "ColorSpace \"aces2065-1\""},
        {"Texture \"t\" \"spectrum\" \"checkerboard\"\nShape \"sphere\"\n", "class \"checkerboard\""},
        // Named where the one not ended began (it named the file read last, at line 0).
        {"Shape \"sphere\"\nAttributeBegin\n", "scene.pbrt:7: this AttributeBegin is not ended before the end of the scene (1 not ended)"},
    };
    const std::string head =
        "LookAt 0 1 4  0 1 0  0 1 0\nCamera \"perspective\"\nPixelFilter \"gaussian\"\n"
        "Film \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 8 \"float iso\" 200\nWorldBegin\n";
    for (const Case& c : cases) {
        std::vector<std::string> w;
        load_text(dir, head + c.text, &w);
        bool found = false;
        for (const std::string& x : w) {
            found = found || (x.find(c.needle) != std::string::npos && x.find("scene.pbrt:") != std::string::npos);
        }
        EXPECT_TRUE(found) << c.text << "has no warning with \"" << c.needle << "\"; warnings:\n"
                           << [&] { std::string all; for (auto& x : w) all += "  " + x + "\n"; return all; }();
        // The header's own unsupported pieces are warned too.
        bool filter = false, iso = false;
        for (const std::string& x : w) {
            filter = filter || x.find("scene.pbrt:3: PixelFilter \"gaussian\"") != std::string::npos;
            iso = iso || x.find("scene.pbrt:4: Film \"rgb\": parameter \"float iso\"") != std::string::npos;
        }
        EXPECT_TRUE(filter && iso);
    }
}

TEST(PbrtImport, MalformedFilesNameFileAndLine) {
    TempDir dir;
    dir.write("loop.pbrt", "\nInclude \"loop.pbrt\"\n");
    const std::string h = "LookAt 0 1 4  0 1 0  0 1 0\nCamera \"perspective\"\nWorldBegin\n";
    const struct {
        std::string text, needle;
    } cases[] = {
        {h + "Shape \"sphere\" \"float radius\" [ 1\n", "scene.pbrt:4: radius: a [ without its ]"},
        {h + "Shape \"sphere \n", "scene.pbrt:4: unterminated string"},
        {h + "Frobnicate 1 2\n", "scene.pbrt:4: unknown directive \"Frobnicate\""},
        // pbrt-v4's escapes only.
        {h + "Shape \"plymesh\" \"string filename\" \"a\\qb.ply\"\n", "scene.pbrt:4: unexpected escaped character \\q in a string"},
        {h + "Shape \"plymesh\" \"string filename\" \"a\\\x01" "b.ply\"\n", "scene.pbrt:4: unexpected escaped character (a backslash before byte 0x01) in a string"},
        {h + "Translate 1 2\nShape \"sphere\"\n", "scene.pbrt:5: Translate: expected a number"},
        {h + "Shape \"sphere\" \"float radius\" nan\n", "scene.pbrt:4: radius: unexpected \"nan\""},
        {h + "Shape \"sphere\" \"float radius\" 1e999\n", "is not a finite number"},
        {h + "Shape \"sphere\" \"float radius\" [1 2]\n", "scene.pbrt:4: radius: expected one number"},
        {h + "Shape \"sphere\" \"float radius\" -1\n", "scene.pbrt:4: radius: must be > 0"},
        {h + "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 5]\n", "indices: index 5 is not a vertex (there are 3)"},
        {h + "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0]\n", "expected a multiple of 3"},
        {h + "Include \"missing.pbrt\"\n", "scene.pbrt:4: Include:"},
        {h + "NamedMaterial \"nothing\"\n", "no material named \"nothing\""},
        {h + "ObjectInstance \"nothing\"\n", "no object named \"nothing\""},
        // Options inside the world block, as pbrt-v4 refuses them.
        {h + "LookAt 0 0 -5 0 0 0 0 1 0\nCamera \"perspective\"\n", "scene.pbrt:5: Camera: options directive Camera inside the world block (after the WorldBegin at "},
        {h + "Film \"rgb\"\n", "scene.pbrt:4: Film: options directive Film inside the world block"},
        {h + "Sampler \"halton\"\n", "scene.pbrt:4: Sampler: options directive Sampler inside the world block"},
        {h + "Integrator \"path\"\n", "scene.pbrt:4: Integrator: options directive Integrator inside the world block"},
        {h + "PixelFilter \"box\"\n", "scene.pbrt:4: PixelFilter: options directive PixelFilter inside the world block"},
        {h + "Accelerator \"bvh\"\n", "scene.pbrt:4: Accelerator: options directive Accelerator inside the world block"},
        {h + "WorldBegin\n", "scene.pbrt:4: WorldBegin: options directive WorldBegin inside the world block (after the WorldBegin at " },
        {h + "AttributeEnd\n", "AttributeEnd without AttributeBegin"},
        {h + "Rotate 10 0 0 0\n", "axis must not be zero"},
        // At the Include that nests too deep, and at the ObjectBegin not ended.
        {h + "Include \"loop.pbrt\"\n", "loop.pbrt:2: Include: Include nests more than 32 deep"},
        {h + "ObjectBegin \"a\"\nShape \"sphere\"\n", "scene.pbrt:4: ObjectBegin: the file ends inside the definition of \"a\""},
        // The loader's own refusal, at the directive the entry came from.
        {h + "\n\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [3e38 3e38 3e38]\nShape \"sphere\" \"float radius\" 1000\nAttributeEnd\n",
         "scene.pbrt:8: shapes[0].emitter"},
        // An object's mesh: at its Shape directive, not its instance.
        {h + "ObjectBegin \"o\"\nShape \"plymesh\" \"string filename\" \"missing.ply\"\nObjectEnd\nObjectInstance \"o\"\n",
         "scene.pbrt:5: meshes.object1_shape0.file: mesh file not found"},
    };
    for (const auto& c : cases) {
        const std::string e = error_of(dir, c.text);
        EXPECT_NE(e.find(c.needle), std::string::npos) << c.text << "\ngave: " << e;
    }
}

// A parameter given twice: the later is used, as in pbrt-v4, and the earlier
// is warned as given twice (not as unsupported). A partial sphere is one
// warning, whatever it gives; escapes are pbrt-v4's.
TEST(PbrtImport, RepeatedParametersPartialSpheresAndEscapes) {
    const PbrtImport im = import_pbrt_string(std::string(kCamera) + R"(
Shape "sphere" "float radius" 1 "float radius" 2
Shape "sphere" "float zmax" 0.5 "float phimax" 180
Material "coateddiffuse"
Shape "plymesh" "string filename" "a\"b\tc.ply"
)",
                                             "scene.pbrt", "/x");
    const auto& shapes = *im.scene["shapes"].as_array();
    EXPECT_EQ(shapes[0].as_table()->get("radius")->value_or(0.0), 2.0);
    EXPECT_EQ(shapes[2].as_table()->get("file")->value_or(std::string()), "/x/a\"b\tc.ply");
    std::vector<std::string> on8, on9;
    bool coated = false;
    for (const std::string& w : im.warnings) {
        if (w.rfind("scene.pbrt:8:", 0) == 0) on8.push_back(w);
        if (w.rfind("scene.pbrt:9:", 0) == 0) on9.push_back(w);
        coated = coated || w.find("diffuse: the reflectance times 0.96") != std::string::npos;
    }
    ASSERT_EQ(on8.size(), 1u);
    EXPECT_EQ(on8[0], "scene.pbrt:8: Shape \"sphere\": parameter \"radius\" is given twice; the later one (\"float radius\" at line 8) is used, as pbrt-v4 does");
    ASSERT_EQ(on9.size(), 1u) << on9[1];
    EXPECT_NE(on9[0].find("partial spheres"), std::string::npos);
    EXPECT_TRUE(coated) << "the coateddiffuse warning says what it writes";
    // Given three times, the last is used and each earlier one names it.
    const PbrtImport thrice = import_pbrt_string(std::string(kCamera) + R"(
Shape "sphere"
  "float radius" 1
  "float radius" 2
  "float radius" 3
Material "conductor" "spectrum eta" "metal-Au-eta"
Shape "sphere"
)",
                                                 "scene.pbrt", "/x");
    EXPECT_EQ((*thrice.scene["shapes"].as_array())[0].as_table()->get("radius")->value_or(0.0), 3.0);
    int naming_the_last = 0;
    for (const std::string& w : thrice.warnings) naming_the_last += w.find("at line 11) is used") != std::string::npos;
    EXPECT_EQ(naming_the_last, 2);
    // A named metal's eta alone: its k is pbrt-v4's default, copper's,
    // not the named metal's.
    const toml::table* gold = nullptr;
    for (const auto& [name, node] : *thrice.scene["materials"].as_table()) {
        if (node.as_table()->get("type")->value_or(std::string()) == "conductor") gold = node.as_table();
    }
    ASSERT_NE(gold, nullptr);
    EXPECT_FALSE(gold->contains("metal"));
    EXPECT_TRUE(gold->contains("eta") && gold->contains("k"));
}

// A transform that flattens an analytic shape (a Scale of 0) leaves it
// out with a warning at its line: nothing of it is seen (its frame was a
// matrix of NaNs the loader refused without saying why).
TEST(PbrtImport, AFlattenedAnalyticShapeIsLeftOut) {
    for (const char* scale : {"1 1 0", "0 0 1", "1e-200 1e-200 1"}) {
        const PbrtImport im = import_pbrt_string(std::string(kCamera) + "AttributeBegin\nScale " + scale +
                                                     "\nShape \"cylinder\"\nShape \"disk\"\nShape \"sphere\"\nAttributeEnd\n"
                                                     "Shape \"sphere\"\n",
                                                 "scene.pbrt", "/x");
        EXPECT_EQ(im.scene["shapes"].as_array()->size(), 1u) << scale;
        int flattened = 0;
        for (const std::string& w : im.warnings) flattened += w.find("the current transform flattens it") != std::string::npos;
        EXPECT_EQ(flattened, 3) << scale;
    }
}

// What concerns a file as a whole names it without a line; a missing
// Camera is named at the WorldBegin it should have come before.
TEST(PbrtImport, WarningsNameTheirLineOrTheFile) {
    TempDir dir;
    const std::string path = dir.write("scene.pbrt", "Shape \"sphere\"\n");
    std::vector<std::string> w = import_pbrt(path).warnings;
    EXPECT_NE(std::find(w.begin(), w.end(), path + ": the file has no WorldBegin"), w.end());
    EXPECT_NE(std::find(w.begin(), w.end(), path + ": the file has no Camera; pbrt's default (at the origin, looking down +z) is used"), w.end());
    w = import_pbrt(dir.write("scene.pbrt", "\nWorldBegin\nShape \"sphere\"\n")).warnings;
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0], path + ":2: WorldBegin without a Camera before it; pbrt's default (at the origin, looking down +z) is used");
    // An object defined a third time still names its first definition.
    w = import_pbrt(dir.write("scene.pbrt", "WorldBegin\nObjectBegin \"a\"\nObjectEnd\nObjectBegin \"a\"\nObjectEnd\nObjectBegin \"a\"\nObjectEnd\n")).warnings;
    int first = 0;
    for (const std::string& x : w) first += x.rfind(path + ":6: ObjectBegin \"a\": the object is defined again (first at " + path + ":2)", 0) == 0;
    EXPECT_EQ(first, 1);
}

// `caustica convert` writes the scene.toml the import reads, and it loads
// to the same scene.
TEST(PbrtImport, ConvertWritesAnEquivalentSceneToml) {
    TempDir dir;
    const std::string pbrt = dir.write("scene.pbrt", "Integrator \"path\" \"integer maxdepth\" 7" + std::string(kCamera) + R"(
LightSource "spot" "point3 from" [0 2 0] "point3 to" [0 0 0] "float coneangle" 20 "rgb I" [4 4 4]
Material "dielectric" "float eta" 1.5
Shape "sphere" "float radius" 0.3
Material "diffuse"
Shape "trianglemesh" "point3 P" [-1 0 -1 1 0 -1 1 0 1 -1 0 1] "integer indices" [0 1 2 0 2 3]
)");
    fs::create_directories(dir.path() / "out");
    const auto r = testing::run_caustica("convert " + pbrt + " --out " + dir.file("out/scene.toml"));
    ASSERT_EQ(r.status, 0) << r.output;
    ASSERT_TRUE(fs::exists(dir.file("out/passes.toml"))) << r.output;
    EXPECT_NE(testing::read_text(dir.file("out/passes.toml")).find("max_depth = 7"), std::string::npos);
    const Scene a = load_scene(pbrt), b = load_scene(dir.file("out/scene.toml"));
    ASSERT_EQ(a.shapes.size(), b.shapes.size());
    ASSERT_EQ(a.lights.size(), b.lights.size());
    EXPECT_EQ(a.camera.to_string(), b.camera.to_string());
    for (size_t i = 0; i < a.lights.size(); ++i) EXPECT_EQ(to_string(a.lights[i]), to_string(b.lights[i]));
    EXPECT_NEAR(shape_area(a.shapes[1].geometry), shape_area(b.shapes[1].geometry), 1e-6f);
    // It refuses to overwrite without --force.
    const auto again = testing::run_caustica("convert " + pbrt + " --out " + dir.file("out/scene.toml"));
    EXPECT_EQ(again.status, 2) << again.output;
}

TEST(PbrtImport, RendersFromTheCommandLine) {
    TempDir dir;
    const std::string pbrt = dir.write("box.pbrt", "Integrator \"path\" \"integer maxdepth\" 4" + std::string(kCamera) + R"(
LightSource "point" "point3 from" [0 2 1] "rgb I" [2 2 2]
Material "dielectric" "float eta" 1.5
Shape "sphere" "float radius" 0.3
Material "diffuse"
Shape "trianglemesh" "point3 P" [-1 -0.3 -1 1 -0.3 -1 1 -0.3 1 -1 -0.3 1] "integer indices" [0 2 1 0 3 2]
)");
    const auto r = testing::run_caustica("render " + pbrt + " --out " + dir.file("out") + " --preset preview --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(fs::exists(dir.file("out/box.exr")));
    // The Integrator's depth is the render's.
    EXPECT_NE(testing::read_text(dir.file("out/box.stats.json")).find("\"max_depth\": 4"), std::string::npos);
}

// `text` as a gzip file (one member, zlib's default compression).
std::string gzipped(const std::string& text) {
    z_stream z{};
    EXPECT_EQ(deflateInit2(&z, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
    std::string out(deflateBound(&z, uLong(text.size())) + 64, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(text.data()));
    z.avail_in = uInt(text.size());
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = uInt(out.size());
    EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(out.size() - z.avail_out);
    deflateEnd(&z);
    return out;
}

// A plymesh may be a gzipped PLY, as pbrt-v4 reads one: decompressed in
// memory, within the input memory budget.
TEST(PbrtImport, GzippedPlyMeshes) {
    TempDir dir;
    const std::string ply =
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
    dir.write("meshes/square.ply.gz", gzipped(ply));
    const Scene s = load_text(dir, std::string(kCamera) + "Shape \"plymesh\" \"string filename\" \"meshes/square.ply.gz\"\n");
    ASSERT_EQ(s.shapes.size(), 1u);
    EXPECT_EQ(std::get<MeshGeometry>(s.shapes[0].geometry).triangle_count(), 2u);
    EXPECT_NEAR(shape_area(s.shapes[0].geometry), 1.0f, 1e-6f);
    // Two members concatenated are one file.
    const std::string half = ply.substr(0, 100);
    dir.write("two.PLY.GZ", gzipped(half) + gzipped(ply.substr(100)));
    EXPECT_EQ(load_mesh(dir.file("two.PLY.GZ")).indices.size(), 6u);
    const auto error = [&](const std::string& path, uint64_t budget) {
        try {
            load_mesh(path, budget);
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("(no error)");
    };
    // Beyond the budget: refused while it inflates (a small file of a
    // million bytes of text).
    std::string big = ply;
    big.append(size_t(1) << 20, ' ');
    const std::string bomb = dir.write("big.ply.gz", gzipped(big));
    ASSERT_LT(fs::file_size(bomb), 8192u);
    EXPECT_EQ(error(bomb, 65536),
              bomb + ": the gzip file decompresses to more than the " + std::to_string(65536 - fs::file_size(bomb)) +
                  " bytes allowed for it (what an input may take in memory)");
    // Not gzip, cut short.
    const std::string plain = dir.write("plain.ply.gz", ply);
    EXPECT_EQ(error(plain, 1 << 20), plain + ": not a gzip file (its first two bytes are not 1f 8b)");
    const std::string whole = gzipped(ply);
    const std::string cut = dir.write("cut.ply.gz", whole.substr(0, whole.size() / 2));
    EXPECT_EQ(error(cut, 1 << 20), cut + ": not a readable gzip file: it ends inside its compressed data");
}

// ---------------------------------------------------------------- canonical scenes

struct Canonical {
    const char* scene;  // scenes/NAME/scene.toml
    const char* pbrt;   // ../shared/scenes/pbrt/NAME-path.pbrt
};

class CanonicalPbrt : public ::testing::TestWithParam<Canonical> {};

// The pbrt file and the scene.toml of a canonical scene describe one scene:
// the same camera, the same lights' power, and (path traced at 40 x 30
// pixels, 64 samples each) the same image within the two estimates' noise,
// over the whole image and in each quarter.
TEST_P(CanonicalPbrt, MatchesItsSceneToml) {
    const std::string shared = testing::shared_dir();
    if (shared.empty()) GTEST_SKIP() << "../shared is not here";
    const Canonical& c = GetParam();
    Scene a = load_scene(testing::source_path(std::string("scenes/") + c.scene + "/scene.toml"));
    Scene b = load_scene(shared + "/scenes/pbrt/" + c.pbrt);
    EXPECT_NEAR(glm::distance(a.camera.position, b.camera.position), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(a.camera.forward, b.camera.forward), 1.0f, 1e-6f);
    EXPECT_NEAR(glm::dot(a.camera.right, b.camera.right), 1.0f, 1e-6f);
    EXPECT_NEAR(a.camera.fov_y, b.camera.fov_y, 1e-4f);
    EXPECT_EQ(a.camera.width, b.camera.width);
    EXPECT_EQ(a.camera.height, b.camera.height);
    Color pa(0.0f), pb(0.0f);
    for (const Light& l : a.lights) pa += light_power(l, a.shapes);
    for (const Light& l : b.lights) pb += light_power(l, b.shapes);
    EXPECT_NEAR(pa.luminance(), pb.luminance(), 1e-3f * pa.luminance());
    for (Scene* s : {&a, &b}) {
        s->camera.width = 40;
        s->camera.height = 30;
        s->camera.prepare();
    }
    GatherConfig config;
    config.max_depth = 10;
    const int rects[5][4] = {{0, 0, 40, 30}, {0, 0, 20, 15}, {20, 0, 40, 15}, {0, 15, 20, 30}, {20, 15, 40, 30}};
    for (const auto& r : rects) {
        const auto ea = testing::estimate_region(a, config, r[0], r[1], r[2], r[3], 64, 11);
        const auto eb = testing::estimate_region(b, config, r[0], r[1], r[2], r[3], 64, 12);
        const double se = std::hypot(ea.total.standard_error(), eb.total.standard_error());
        EXPECT_NEAR(eb.total.mean, ea.total.mean, kSigmas * se)
            << c.pbrt << " region " << r[0] << "," << r[1] << "-" << r[2] << "," << r[3];
        std::printf("[ %s %d,%d-%d,%d ] pbrt %.5f toml %.5f +- %.5f\n", c.scene, r[0], r[1], r[2], r[3], eb.total.mean,
                    ea.total.mean, se);
    }
}

INSTANTIATE_TEST_SUITE_P(Shared, CanonicalPbrt,
                         ::testing::Values(Canonical{"cornell-glass", "cornell-glass-path.pbrt"},
                                           Canonical{"crystal-spot", "crystal-spot-path.pbrt"},
                                           Canonical{"ring-caustic", "ring-caustic-path.pbrt"}),
                         [](const auto& p) { return testing::test_name(p.param.scene); });

}  // namespace
}  // namespace caustica
