// glTF 2.0 import (core/io/gltf_import.h) on small files written here:
// camera, node transforms and shared meshes, glass (transmission, ior,
// volume, dispersion), metals, emission, KHR_lights_punctual in their units,
// UVs against the image's orientation, the one warning that lists what is
// not modelled, and [[import]] with a placement and material overrides.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "core/io/gltf_import.h"
#include "core/io/scene_loader.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using json = nlohmann::json;
using testing::TempDir;

std::string base64(const std::string& in) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
        for (int k = 18; k >= 0; k -= 6) out += t[(v >> k) & 63];
    }
    if (i < in.size()) {
        uint32_t v = uint8_t(in[i]) << 16;
        if (i + 1 < in.size()) v |= uint8_t(in[i + 1]) << 8;
        out += t[(v >> 18) & 63];
        out += t[(v >> 12) & 63];
        out += i + 1 < in.size() ? t[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

// A glTF document with one buffer holding meshes added by add_mesh.
struct Gltf {
    json doc = {{"asset", {{"version", "2.0"}}}, {"scenes", json::array({{{"nodes", json::array()}}})}, {"scene", 0},
                {"nodes", json::array()}, {"meshes", json::array()}, {"materials", json::array()},
                {"accessors", json::array()}, {"bufferViews", json::array()}};
    std::string bin;

    int view(const void* data, size_t bytes, int target) {
        while (bin.size() % 4) bin += '\0';
        const size_t offset = bin.size();
        bin.append(static_cast<const char*>(data), bytes);
        doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}, {"target", target}});
        return int(doc["bufferViews"].size() - 1);
    }
    int accessor(int view_index, int component, size_t count, const char* type, json extra = json::object()) {
        json a = {{"bufferView", view_index}, {"componentType", component}, {"count", count}, {"type", type}};
        a.update(extra);
        doc["accessors"].push_back(a);
        return int(doc["accessors"].size() - 1);
    }
    int add_mesh(const std::vector<float>& p, const std::vector<uint16_t>& idx, int material,
                 const std::vector<float>& uv = {}) {
        float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
        for (size_t i = 0; i < p.size(); ++i) lo[i % 3] = std::min(lo[i % 3], p[i]), hi[i % 3] = std::max(hi[i % 3], p[i]);
        const int pa = accessor(view(p.data(), p.size() * 4, 34962), 5126, p.size() / 3, "VEC3",
                                {{"min", {lo[0], lo[1], lo[2]}}, {"max", {hi[0], hi[1], hi[2]}}});
        const int ia = accessor(view(idx.data(), idx.size() * 2, 34963), 5123, idx.size(), "SCALAR");
        json prim = {{"attributes", {{"POSITION", pa}}}, {"indices", ia}, {"material", material}};
        if (!uv.empty()) prim["attributes"]["TEXCOORD_0"] = accessor(view(uv.data(), uv.size() * 4, 34962), 5126, uv.size() / 2, "VEC2");
        doc["meshes"].push_back({{"primitives", json::array({prim})}});
        return int(doc["meshes"].size() - 1);
    }
    int add_node(json node, bool root = true) {
        doc["nodes"].push_back(node);
        const int i = int(doc["nodes"].size() - 1);
        if (root) doc["scenes"][0]["nodes"].push_back(i);
        return i;
    }
    std::string write(const TempDir& dir, const std::string& name) const {
        json d = doc;
        d["buffers"] = json::array({{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
        return dir.write(name, d.dump(1));
    }
};

// A unit square in the xz plane (y = 0), and a small cube.
const std::vector<float> kSquare = {-0.5f, 0, -0.5f, 0.5f, 0, -0.5f, 0.5f, 0, 0.5f, -0.5f, 0, 0.5f};
const std::vector<uint16_t> kSquareIdx = {0, 2, 1, 0, 3, 2};

Gltf sample_file() {
    Gltf g;
    g.doc["extensionsUsed"] = {"KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume",
                               "KHR_materials_dispersion", "KHR_lights_punctual", "KHR_materials_clearcoat",
                               "KHR_materials_emissive_strength"};
    g.doc["materials"] = json::array({
        {{"name", "Floor"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.6, 0.4, 1}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}},
        {{"name", "Glass"},
         {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.0}}},
         {"extensions",
          {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
           {"KHR_materials_ior", {{"ior", 1.6}}},
           {"KHR_materials_volume", {{"thicknessFactor", 0.02}, {"attenuationDistance", 0.1}, {"attenuationColor", {0.5, 0.8, 1.0}}}},
           {"KHR_materials_dispersion", {{"dispersion", 0.4}}}}}},
        {{"name", "Chrome"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.9, 0.9, 0.9, 1}}, {"metallicFactor", 1.0}, {"roughnessFactor", 0.3}}},
         {"extensions", {{"KHR_materials_clearcoat", {{"clearcoatFactor", 1.0}}}}}},
        {{"name", "Lamp"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0.0}}},
         {"emissiveFactor", {1.0, 0.5, 0.25}}, {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}},
    });
    const int floor = g.add_mesh(kSquare, kSquareIdx, 0, {0, 0, 1, 0, 1, 1, 0, 1});
    const int glass = g.add_mesh(kSquare, kSquareIdx, 1);
    const int chrome = g.add_mesh(kSquare, kSquareIdx, 2);
    const int lamp = g.add_mesh(kSquare, kSquareIdx, 3);
    g.add_node({{"name", "floor"}, {"mesh", floor}, {"scale", {4, 1, 4}}});
    // One mesh, two nodes: two instances of it.
    g.add_node({{"name", "pane A"}, {"mesh", glass}, {"translation", {1, 0.5, 0}}});
    g.add_node({{"name", "pane B"}, {"mesh", glass}, {"translation", {-1, 0.5, 0}}});
    g.add_node({{"name", "chrome"}, {"mesh", chrome}, {"translation", {0, 1, -1}}});
    g.add_node({{"name", "lamp"}, {"mesh", lamp}, {"translation", {0, 2, 0}}});
    g.doc["cameras"] = json::array({{{"type", "perspective"}, {"perspective", {{"yfov", 0.6}, {"aspectRatio", 1.5}, {"znear", 0.01}}}}});
    // Camera at (0, 1, 5) turned 90 degrees about y: it looks down -x.
    const double h = std::sqrt(0.5);
    g.add_node({{"name", "cam"}, {"camera", 0}, {"translation", {0, 1, 5}}, {"rotation", {0, h, 0, h}}});
    g.doc["extensions"]["KHR_lights_punctual"]["lights"] = json::array({
        {{"type", "point"}, {"intensity", 683.0}, {"color", {1, 1, 1}}},
        {{"type", "spot"}, {"intensity", 10.0}, {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}},
        {{"type", "directional"}, {"intensity", 1000.0}, {"color", {1, 0.9, 0.8}}},
    });
    // Lights: a child node carries its parent's transform.
    const int child = g.add_node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}, {"translation", {0, 1, 0}}}, false);
    g.add_node({{"translation", {2, 2, 0}}, {"children", {child}}});
    g.add_node({{"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}, {"translation", {0, 3, 0}}, {"rotation", {-h, 0, 0, h}}});
    g.add_node({{"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}, {"rotation", {-h, 0, 0, h}}});
    return g;
}

// Assimp numbers materials as primitives first use them and adds the glTF
// default last: materials used in another order than declared keep their
// own extensions (the glass's dispersion was read from the floor's entry
// and lost), an unused default is not listed (a file of two materials
// listed "material 2"), and a used one is named as what it is.
TEST(GltfImport, MaterialsUsedOutOfOrderKeepTheirExtensions) {
    TempDir dir;
    Gltf g = sample_file();
    g.doc["meshes"] = json::array();
    g.doc["nodes"] = json::array();
    g.doc["scenes"][0]["nodes"] = json::array();
    const int glass = g.add_mesh(kSquare, kSquareIdx, 1);  // Glass first used, Floor second
    const int floor = g.add_mesh(kSquare, kSquareIdx, 0);
    g.add_node({{"name", "pane"}, {"mesh", glass}, {"translation", {0, 0.5, 0}}});
    g.add_node({{"name", "floor"}, {"mesh", floor}, {"scale", {4, 1, 4}}});
    const std::string path = g.write(dir, "order.gltf");
    const Scene s = load_scene(path);
    ASSERT_EQ(s.shapes.size(), 2u);
    const auto& pane = std::get<DielectricBsdf>(s.materials[s.shapes[0].material]);
    EXPECT_NEAR(pane.eta, 1.6f, 1e-5f);
    EXPECT_TRUE(s.material_dispersion[s.shapes[0].material]) << "the Glass entry's KHR_materials_dispersion";
    EXPECT_NEAR(pane.absorption.r, -std::log(0.5) / 0.1, 1e-3) << "its KHR_materials_volume";
    EXPECT_EQ(std::get<DiffuseBsdf>(s.materials[s.shapes[1].material]).albedo, Color(0.8f, 0.6f, 0.4f));
    const GltfImport imported = import_gltf(path, dir.file("tmp"));
    std::vector<std::string> names;
    for (const auto& [name, key] : imported.material_keys) names.push_back(name);
    EXPECT_EQ(names, (std::vector<std::string>{"Glass", "Floor"})) << "no default material listed";
    // A primitive without a material: the glTF default, by that name.
    Gltf bare = g;
    bare.doc["meshes"][1]["primitives"][0].erase("material");
    const GltfImport d = import_gltf(bare.write(dir, "bare.gltf"), dir.file("tmp2"));
    names.clear();
    for (const auto& [name, key] : d.material_keys) names.push_back(name);
    EXPECT_EQ(names, (std::vector<std::string>{"Glass", "glTF default material"}));
    EXPECT_NE(d.warning.find("\"glTF default material\""), std::string::npos) << d.warning;
}

// Materials without a name, or sharing one, are told apart by their index
// in the file whatever order Assimp gives them: the emitter first used
// takes its own emissiveFactor and strength (the other's strength of 40
// made it 40 times too bright), and a plain glass beside an unused
// dispersive one does not disperse.
TEST(GltfImport, UnnamedAndSameNamedMaterialsKeepTheirOwnExtensions) {
    TempDir dir;
    for (const bool same_name : {false, true}) {
        Gltf g;
        g.doc["extensionsUsed"] = {"KHR_materials_emissive_strength", "KHR_materials_transmission",
                                   "KHR_materials_dispersion"};
        g.doc["materials"] = json::array({
            {{"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0.0}}},
             {"emissiveFactor", {0.0, 0.0, 0.0}},
             {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 40.0}}}}}},
            {{"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0.0}}},
             {"emissiveFactor", {0.5, 0.5, 0.5}}},
            {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.0}}},
             {"extensions", {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
                             {"KHR_materials_dispersion", {{"dispersion", 0.5}}}}}},
            {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.0}}},
             {"extensions", {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}}}}},
        });
        if (same_name) {
            for (auto& m : g.doc["materials"]) m["name"] = "Material";
        }
        g.add_node({{"name", "lamp"}, {"mesh", g.add_mesh(kSquare, kSquareIdx, 1)}, {"translation", {0, 2, 0}}});
        g.add_node({{"name", "pane"}, {"mesh", g.add_mesh(kSquare, kSquareIdx, 3)}, {"translation", {0, 1, 0}}});
        const Scene s = load_scene(g.write(dir, same_name ? "same.gltf" : "unnamed.gltf"));
        ASSERT_EQ(s.shapes.size(), 2u);
        ASSERT_GE(s.shapes[0].light, 0);
        EXPECT_EQ(std::get<AreaLight>(s.lights[s.shapes[0].light]).L, Color(0.5f)) << "same name: " << same_name;
        EXPECT_FALSE(s.material_dispersion[s.shapes[1].material]) << "same name: " << same_name;
    }
}

// A glTF uri is a URI reference: "box%20data.bin" is the file "box data.bin"
// (a buffer, and an image); a binary file is read as one whatever its
// name's extension says.
TEST(GltfImport, PercentEncodedUrisAndABinaryFileNamedGltf) {
    TempDir dir;
    Gltf g = sample_file();
    json doc = g.doc;
    doc["buffers"] = json::array({{{"byteLength", g.bin.size()}, {"uri", "box%20data%E2%9D%A4.bin"}}});
    dir.write("box data\xe2\x9d\xa4.bin", g.bin);
    const std::string path = dir.write("encoded.gltf", doc.dump());
    const Scene s = load_scene(path);
    EXPECT_EQ(s.shapes.size(), load_scene(g.write(dir, "embedded.gltf")).shapes.size());
    // Named from its own folder, without one (Assimp then asks for the uri alone).
    EXPECT_EQ(std::system(("cd '" + dir.file("") + "' && " + CAUSTICA_BINARY + " plan encoded.gltf --threads 1 > /dev/null 2>&1").c_str()),
              0);
    // The same file as a GLB container, under a .gltf name and a .glb one.
    std::string json_text = g.doc.dump();
    json_text.resize((json_text.size() + 3) / 4 * 4, ' ');
    json glb_doc = json::parse(json_text);
    glb_doc["buffers"] = json::array({{{"byteLength", g.bin.size()}}});
    json_text = glb_doc.dump();
    json_text.resize((json_text.size() + 3) / 4 * 4, ' ');
    std::string bin = g.bin;
    bin.resize((bin.size() + 3) / 4 * 4, '\0');
    const auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
    const std::string glb = "glTF" + u32(2) + u32(uint32_t(12 + 8 + json_text.size() + 8 + bin.size())) +
                            u32(uint32_t(json_text.size())) + "JSON" + json_text + u32(uint32_t(bin.size())) +
                            std::string("BIN\0", 4) + bin;
    for (const char* name : {"binary.glb", "binary.gltf"}) {
        const Scene b = load_scene(dir.write(name, glb));
        EXPECT_EQ(b.shapes.size(), s.shapes.size()) << name;
    }
}

// What the file requires and caustica does not read refuses it (quantized
// positions read as floats collapsed a mesh); an accessor whose import
// would not fit is refused before anything is allocated for it.
TEST(GltfImport, RefusesRequiredExtensionsItLacksAndAccessorsThatWouldNotFit) {
    TempDir dir;
    Gltf g = sample_file();
    g.doc["extensionsUsed"].push_back("KHR_mesh_quantization");
    g.doc["extensionsRequired"] = {"KHR_mesh_quantization"};
    try {
        load_scene(g.write(dir, "quantized.gltf"));
        ADD_FAILURE() << "a required extension caustica lacks";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("extensionsRequired: the file requires KHR_mesh_quantization"),
                  std::string::npos) << e.what();
    }
    Gltf big = sample_file();
    // 10^9 vertices, all zero but for a sparse few: a tiny file.
    big.doc["accessors"][0].erase("bufferView");
    big.doc["accessors"][0]["count"] = 1000000000;
    try {
        load_scene(big.write(dir, "sparse.gltf"));
        ADD_FAILURE() << "an accessor of 10^9 vertices";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("accessors[0]: 1000000000 elements"), std::string::npos) << e.what();
    }
    // Accessors laid out against the specification: refused, naming them
    // (Assimp read them as given: a mesh lost or garbled without a word).
    const auto refused = [&](Gltf bad, const std::string& name, const std::string& expect) {
        try {
            load_scene(bad.write(dir, name));
            ADD_FAILURE() << name;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
        }
    };
    Gltf misaligned = sample_file();
    misaligned.doc["accessors"][0]["byteOffset"] = 2;
    refused(misaligned, "misaligned.gltf", "accessors[0]: starts at byte 2 of its buffer, not a multiple of its components' 4 bytes");
    Gltf stride = sample_file();
    stride.doc["bufferViews"][0]["byteStride"] = 8;
    refused(stride, "stride.gltf", "accessors[0]: its buffer view's byteStride 8 is shorter than an element (12 bytes)");
    Gltf beyond = sample_file();
    beyond.doc["accessors"][0]["count"] = 5;
    refused(beyond, "beyond.gltf", "accessors[0]: its 5 elements reach byte 60 of buffer view 0, which holds 48");
    Gltf odd = sample_file();
    odd.doc["accessors"][1]["count"] = 5;
    refused(odd, "odd.gltf", "meshes[0].primitives[0].indices: a triangle list of 5 indices, not a multiple of 3");
    // An index beyond the vertices (Assimp left its triangle out), read
    // from the data uri's bytes.
    Gltf far = sample_file();
    const uint16_t nine = 9;
    far.bin.replace(far.doc["bufferViews"][1]["byteOffset"].get<size_t>() + 2 * 4, 2,
                    std::string(reinterpret_cast<const char*>(&nine), 2));
    refused(far, "index.gltf", "meshes[0].primitives[0].indices: index 4 is 9, beyond the 4 vertices of its POSITION accessor");
}

// The glTF default material (rough white metal) and rough metals are a
// glossy lobe, not a mirror (a file without materials rendered black); an
// absent attenuationDistance (infinite) is not warned of; vertex colours,
// alpha modes and a second uv set are; a camera under a mirroring node
// sees the mirrored image.
TEST(GltfImport, RoughMetalsUnreadFeaturesAndAMirroredCamera) {
    TempDir dir;
    Gltf g = sample_file();
    g.doc["meshes"][0]["primitives"][0].erase("material");
    g.doc["materials"][1]["extensions"]["KHR_materials_volume"].erase("attenuationDistance");
    g.doc["materials"][2]["pbrMetallicRoughness"]["roughnessFactor"] = 0.8;
    g.doc["materials"][3]["alphaMode"] = "MASK";
    g.doc["materials"][3]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}, {"texCoord", 1}};
    g.doc["textures"] = json::array({{{"source", 0}}});
    g.doc["images"] = json::array({{{"uri", "missing.png"}}});
    // A COLOR_0 on the lamp's square.
    const std::vector<float> colours(16, 0.5f);
    g.doc["meshes"][3]["primitives"][0]["attributes"]["COLOR_0"] =
        g.accessor(g.view(colours.data(), colours.size() * 4, 34962), 5126, 4, "VEC4");
    // The camera node under a parent that mirrors x.
    const int cam = 5;
    ASSERT_TRUE(g.doc["nodes"][cam].contains("camera"));
    auto& roots = g.doc["scenes"][0]["nodes"];
    roots.erase(std::remove(roots.begin(), roots.end(), json(cam)), roots.end());
    g.add_node({{"name", "mirror"}, {"scale", {-1, 1, 1}}, {"children", {cam}}});
    const GltfImport imported = import_gltf(g.write(dir, "features.gltf"), dir.file("tmp"));
    const std::string& w = imported.warning;
    EXPECT_NE(w.find("rough metal (a Phong lobe of its roughness"), std::string::npos) << w;
    EXPECT_NE(w.find("\"glTF default material\""), std::string::npos) << w;
    EXPECT_EQ(w.find("attenuationDistance"), std::string::npos) << w;
    EXPECT_NE(w.find("vertex colours (COLOR_0"), std::string::npos) << w;
    EXPECT_NE(w.find("alpha (alphaMode MASK"), std::string::npos) << w;
    EXPECT_NE(w.find("another uv set than TEXCOORD_0"), std::string::npos) << w;
    EXPECT_EQ(imported.scene["camera"]["mirror"].value_or(false), true);
    const toml::table* chrome = imported.scene["materials"]["Chrome"].as_table();
    ASSERT_NE(chrome, nullptr);
    EXPECT_EQ((*chrome)["type"].value_or(std::string()), "phong");
    const toml::table* fallback = imported.scene["materials"]["glTF default material"].as_table();
    ASSERT_NE(fallback, nullptr);
    EXPECT_EQ((*fallback)["type"].value_or(std::string()), "phong");
    EXPECT_EQ((*fallback)["exponent"].value_or(-1.0), 0.0) << "roughness 1: the widest lobe";
}

// A mesh of more than 65536 vertices goes to the scene as a PLY file in
// the import's temporary folder (as numbers of the scene's table, 1.2 M
// triangles took 6.4 s and 1.26 GB to load), the same geometry; the
// folder goes with the load. A position that is not finite is an error
// naming the glTF mesh.
TEST(GltfImport, LargeMeshesGoThroughAMeshFileAndBadPositionsNameTheMesh) {
    TempDir dir;
    constexpr int n = 300;  // n x n quads: 90601 vertices
    std::vector<float> p;
    std::vector<uint16_t> unused;
    for (int j = 0; j <= n; ++j) {
        for (int i = 0; i <= n; ++i) p.insert(p.end(), {float(i) / n - 0.5f, 0.0f, float(j) / n - 0.5f});
    }
    std::vector<uint32_t> idx;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            idx.insert(idx.end(), {a, c, b, b, c, d});
        }
    }
    Gltf g = sample_file();
    const int pa = g.accessor(g.view(p.data(), p.size() * 4, 34962), 5126, p.size() / 3, "VEC3",
                              {{"min", {-0.5, 0, -0.5}}, {"max", {0.5, 0, 0.5}}});
    const int ia = g.accessor(g.view(idx.data(), idx.size() * 4, 34963), 5125, idx.size(), "SCALAR");
    g.doc["meshes"][0]["primitives"][0] = {{"attributes", {{"POSITION", pa}}}, {"indices", ia}, {"material", 0}};
    const std::string path = g.write(dir, "large.gltf");
    {
        const GltfImport imported = import_gltf(path, dir.file("tmp"));
        const toml::table& floor = *imported.scene["shapes"][0].as_table();
        ASSERT_TRUE(floor.contains("file"));
        EXPECT_FALSE(floor.contains("positions"));
        EXPECT_TRUE(std::filesystem::exists(floor["file"].value_or(std::string())));
    }
    const Scene s = load_scene(path);
    const auto& mesh = std::get<MeshGeometry>(s.shapes[0].geometry);
    EXPECT_EQ(mesh.triangle_count(), size_t(2 * n * n));
    // Without a camera the one made frames the large mesh too (the bounds
    // were read from the shapes' positions, which it no longer has).
    Gltf uncamera = g;
    uncamera.doc["scenes"][0]["nodes"] = {0};  // the large floor alone
    const Scene framed = load_scene(uncamera.write(dir, "uncamera.gltf"));
    EXPECT_NEAR(glm::length(framed.camera.look_at), 0.0, 1e-6) << "the floor's centre";
    EXPECT_NEAR(mesh.total_area, 16.0, 1e-3) << "the unit grid under the floor node's scale of 4";
    for (const auto& e : std::filesystem::directory_iterator(std::filesystem::temp_directory_path())) {
        EXPECT_NE(e.path().filename().string().rfind("caustica-gltf-" + std::to_string(::getpid()) + "-", 0), 0u)
            << e.path() << " left behind";
    }
    p[3 * 7 + 1] = std::nanf("");
    Gltf bad = g;
    bad.bin.replace(bad.doc["bufferViews"][pa]["byteOffset"].get<size_t>(), p.size() * 4,
                    std::string(reinterpret_cast<const char*>(p.data()), p.size() * 4));
    try {
        load_scene(bad.write(dir, "nan.gltf"));
        ADD_FAILURE() << "a NaN vertex";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("vertex 7's position is not finite"), std::string::npos) << e.what();
    }
    // What the loader refuses in an imported node is said of the node by its name.
    Gltf far = sample_file();
    const std::vector<float> away = {-0.5f, 0, -0.5f, 0.5f, 0, -0.5f, 0.5f, 0, 0.5f, -0.5f, 0, 1e13f};
    far.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] =
        far.accessor(far.view(away.data(), away.size() * 4, 34962), 5126, 4, "VEC3");
    try {
        load_scene(far.write(dir, "far.gltf"));
        ADD_FAILURE() << "a vertex 1e13 away";
    } catch (const InputError& e) {
        // The file rendered as the scene: its own keys, without the import's place.
        EXPECT_NE(std::string(e.what()).find("far.gltf: node \"floor\".positions"), std::string::npos) << e.what();
        EXPECT_EQ(std::string(e.what()).find("import["), std::string::npos) << e.what();
    }
}

// Values outside the glTF specification are corrected with a word in the
// warning, not silently: a base colour above 1, an index of refraction
// below 1, an attenuation distance that is not positive.
TEST(GltfImport, OutOfRangeMaterialValuesAreWarnedOf) {
    TempDir dir;
    Gltf g = sample_file();
    g.doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = {1.5, 0.8, 0.8, 1};
    g.doc["materials"][1]["extensions"]["KHR_materials_ior"]["ior"] = 0.5;
    g.doc["materials"][1]["extensions"]["KHR_materials_volume"]["attenuationDistance"] = -1.0;
    const GltfImport imported = import_gltf(g.write(dir, "bad.gltf"), dir.file("tmp"));
    EXPECT_NE(imported.warning.find("a base colour above 1 (clamped to 1"), std::string::npos) << imported.warning;
    EXPECT_NE(imported.warning.find("an index of refraction outside [1, 10] (0.5, taken as 1)"), std::string::npos)
        << imported.warning;
    EXPECT_NE(imported.warning.find("an attenuationDistance that is not a positive number"), std::string::npos)
        << imported.warning;
    const GltfImport good = import_gltf(sample_file().write(dir, "good.gltf"), dir.file("tmp2"));
    EXPECT_EQ(good.warning.find("base colour above"), std::string::npos) << good.warning;
    EXPECT_EQ(good.warning.find("index of refraction outside"), std::string::npos) << good.warning;
}

TEST(GltfImport, CameraTransformsMaterialsLightsAndItsWarning) {
    TempDir dir;
    const std::string path = sample_file().write(dir, "sample.gltf");
    const GltfImport g = import_gltf(path, dir.file("tmp"));
    // One warning naming what is not modelled.
    EXPECT_NE(g.warning.find("extension KHR_materials_clearcoat"), std::string::npos) << g.warning;
    EXPECT_NE(g.warning.find("rough metal"), std::string::npos) << g.warning;
    EXPECT_NE(g.warning.find("\"Chrome\""), std::string::npos) << g.warning;
    EXPECT_EQ(g.warning.find("KHR_materials_ior"), std::string::npos) << "supported: " << g.warning;

    const Scene s = load_scene(path);
    // Camera: (0, 1, 5), turned +90 degrees about y: -z becomes -x.
    EXPECT_NEAR(glm::distance(s.camera.position, Vec3(0, 1, 5)), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::dot(s.camera.forward, Vec3(-1, 0, 0)), 1.0f, 1e-5f);
    EXPECT_NEAR(s.camera.fov_y, 0.6 * 180.0 / kPi, 1e-3);
    EXPECT_EQ(s.camera.width, 1080);
    EXPECT_EQ(s.camera.height, 720);
    // Shapes: floor, two panes of one mesh, chrome, lamp.
    ASSERT_EQ(s.shapes.size(), 5u);
    EXPECT_NEAR(shape_area(s.shapes[0].geometry), 16.0f, 1e-4f) << "the floor's node scale";
    const auto centre = [&](int i) { return shape_bounds(s.shapes[i].geometry).center(); };
    EXPECT_NEAR(glm::distance(centre(1), Vec3(1, 0.5f, 0)), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::distance(centre(2), Vec3(-1, 0.5f, 0)), 0.0f, 1e-5f);
    // The panes are instances of one shared mesh; the floor, placed once, a mesh.
    EXPECT_TRUE(std::holds_alternative<MeshGeometry>(s.shapes[0].geometry));
    const auto* pane_a = std::get_if<InstanceGeometry>(&s.shapes[1].geometry);
    const auto* pane_b = std::get_if<InstanceGeometry>(&s.shapes[2].geometry);
    ASSERT_TRUE(pane_a && pane_b);
    EXPECT_EQ(pane_a->mesh.get(), pane_b->mesh.get());
    EXPECT_NEAR(shape_area(s.shapes[1].geometry), 1.0f, 1e-5f);
    // Materials.
    EXPECT_EQ(std::get<DiffuseBsdf>(s.materials[s.shapes[0].material]).albedo, Color(0.8f, 0.6f, 0.4f));
    const auto& glass = std::get<DielectricBsdf>(s.materials[s.shapes[1].material]);
    EXPECT_NEAR(glass.eta, 1.6f, 1e-5f);
    // Beer-Lambert: the attenuation colour after 0.1.
    EXPECT_NEAR(glass.absorption.r, -std::log(0.5) / 0.1, 1e-3);
    EXPECT_NEAR(glass.absorption.g, -std::log(0.8) / 0.1, 1e-3);
    EXPECT_NEAR(glass.absorption.b, 0.0, 1e-6);
    ASSERT_TRUE(s.material_dispersion[s.shapes[1].material]) << "dispersion 0.4 is an Abbe number of 50";
    EXPECT_TRUE(std::holds_alternative<ConductorBsdf>(s.materials[s.shapes[3].material]));
    // Emission: factor times strength.
    ASSERT_GE(s.shapes[4].light, 0);
    EXPECT_EQ(std::get<AreaLight>(s.lights[s.shapes[4].light]).L, Color(4.0f, 2.0f, 1.0f));
    // Lights: 683 cd of white is 1 W/sr; the child at (2, 3, 0).
    const PointLight* point = nullptr;
    const SpotLight* spot = nullptr;
    const DistantLight* sun = nullptr;
    for (const Light& l : s.lights) {
        if (const auto* p = std::get_if<PointLight>(&l)) point = p;
        if (const auto* p = std::get_if<SpotLight>(&l)) spot = p;
        if (const auto* p = std::get_if<DistantLight>(&l)) sun = p;
    }
    ASSERT_TRUE(point && spot && sun);
    EXPECT_NEAR(point->I.g, 1.0f, 1e-5f);
    EXPECT_NEAR(glm::distance(point->position, Vec3(2, 3, 0)), 0.0f, 1e-5f);
    // The spot's -z turned -90 degrees about x points down.
    EXPECT_NEAR(glm::dot(spot->frame.n, Vec3(0, -1, 0)), 1.0f, 1e-5f);
    EXPECT_NEAR(spot->cos_outer, std::cos(0.5), 1e-5);
    EXPECT_NEAR(spot->cos_inner, std::cos(0.2), 1e-5);
    EXPECT_TRUE(sun->parallel());
    EXPECT_NEAR(glm::dot(sun->frame.n, Vec3(0, 1, 0)), 1.0f, 1e-5f) << "light travels down: the sun is up";
    EXPECT_NEAR(sun->L.luminance() * 683.0f, 1000.0f * Color(1, 0.9f, 0.8f).luminance(), 0.5f);
}

// glTF's texture coordinates start at the image's top left; caustica's v
// runs up the image: (u, v) of the file becomes (u, 1 - v).
TEST(GltfImport, UvsFollowTheImage) {
    TempDir dir;
    const std::string path = sample_file().write(dir, "sample.gltf");
    const Scene s = load_scene(path);
    const auto& m = std::get<MeshGeometry>(s.shapes[0].geometry);
    ASSERT_EQ(m.uvs.size(), 4u);
    EXPECT_NEAR(m.uvs[0].x, 0.0f, 1e-6f);
    EXPECT_NEAR(m.uvs[0].y, 1.0f, 1e-6f) << "file (0, 0), the image's top left";
    EXPECT_NEAR(m.uvs[2].y, 0.0f, 1e-6f) << "file (1, 1), its bottom right";
}

TEST(GltfImport, ImportPlacesAndOverridesMaterials) {
    TempDir dir;
    sample_file().write(dir, "sample.gltf");
    const Scene s = testing::scene_from_string(R"(
        [camera]
        position = [0, 1, 6]
        look_at = [0, 1, 0]
        fov_y = 40
        resolution = [8, 8]
        [materials.crystal]
        type = "dielectric"
        glass = "lead crystal"
        [[import]]
        file = "sample.gltf"
        transform = { translate = [10, 0, 0] }
        materials = { Glass = "crystal" }
    )",
                                               dir.path().string());
    ASSERT_EQ(s.shapes.size(), 5u);
    EXPECT_EQ(s.material_names[s.shapes[1].material], "crystal");
    EXPECT_EQ(s.material_names[s.shapes[0].material], "sample.gltf: Floor");
    const auto& pane = std::get<InstanceGeometry>(s.shapes[1].geometry);
    EXPECT_NEAR(pane.point(pane.mesh->positions[0]).x, 10.5f, 1e-5f) << "placed by the import's transform";
    const auto* point = [&]() -> const PointLight* {
        for (const Light& l : s.lights) {
            if (const auto* p = std::get_if<PointLight>(&l)) return p;
        }
        return nullptr;
    }();
    ASSERT_TRUE(point);
    EXPECT_NEAR(glm::distance(point->position, Vec3(12, 3, 0)), 0.0f, 1e-5f);
    EXPECT_NEAR(s.camera.position.z, 6.0f, 1e-6f) << "the scene's own camera";

    const auto error_of = [&](const std::string& imp) -> std::string {
        try {
            testing::scene_from_string("[camera]\nposition = [0, 1, 6]\nlook_at = [0, 1, 0]\nfov_y = 40\nresolution = [8, 8]\n"
                                       "[materials.crystal]\ntype = \"diffuse\"\n[[import]]\n" + imp,
                                       dir.path().string());
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    };
    EXPECT_NE(error_of("file = \"sample.gltf\"\nmaterials = { Nothing = \"crystal\" }\n").find("has no material of this name"), std::string::npos);
    EXPECT_NE(error_of("file = \"sample.gltf\"\nmaterials = { Glass = \"nothing\" }\n").find("no material named \"nothing\""), std::string::npos);
    EXPECT_NE(error_of("file = \"none.glb\"\n").find("not found"), std::string::npos);
    EXPECT_NE(error_of("file = \"scene.obj\"\n").find("glTF 2.0 file"), std::string::npos);
    dir.write("broken.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [");
    EXPECT_NE(error_of("file = \"broken.gltf\"\n").find("import[0].file"), std::string::npos);

    // The same file imported twice: its shapes twice, its materials once.
    const Scene twice = testing::scene_from_string(
        "[camera]\nposition = [0, 1, 6]\nlook_at = [0, 1, 0]\nfov_y = 40\nresolution = [8, 8]\n"
        "[[import]]\nfile = \"sample.gltf\"\n[[import]]\nfile = \"sample.gltf\"\ntransform = { translate = [5, 0, 0] }\n",
        dir.path().string());
    ASSERT_EQ(twice.shapes.size(), 10u);
    EXPECT_EQ(twice.shapes[0].material, twice.shapes[5].material);
    EXPECT_EQ(std::count(twice.material_names.begin(), twice.material_names.end(), "sample.gltf: Floor"), 1);
    EXPECT_EQ(std::get<InstanceGeometry>(twice.shapes[1].geometry).mesh.get(),
              std::get<InstanceGeometry>(twice.shapes[7].geometry).mesh.get())
        << "both imports' panes share the file's mesh";
    // Another file of the same name, or a scene material holding the name: an error.
    std::filesystem::create_directories(dir.file("other"));
    sample_file().write(dir, "other/sample.gltf");
    EXPECT_NE(error_of("file = \"sample.gltf\"\n[[import]]\nfile = \"other/sample.gltf\"\n").find("already named"),
              std::string::npos);
    const std::string own = "[camera]\nposition = [0, 1, 6]\nlook_at = [0, 1, 0]\nfov_y = 40\nresolution = [8, 8]\n"
                            "[materials.\"sample.gltf: Floor\"]\ntype = \"diffuse\"\n[[import]]\nfile = \"sample.gltf\"\n";
    try {
        testing::scene_from_string(own, dir.path().string());
        ADD_FAILURE() << "a scene material named like an import's";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("the scene's own materials"), std::string::npos) << e.what();
    }
}

// What Assimp 5.2 crashes on is refused before it reads the file, with an
// error naming the key: a glTF 1.0 file, an image media type that is not
// type/subtype, and a scene holding no node (with an animation channel naming
// no node, Assimp dereferences the missing root).
TEST(GltfImport, RefusesWhatAssimpCrashesOn) {
    TempDir dir;
    const auto error_of = [&](const Gltf& g) -> std::string {
        const std::string path = g.write(dir, "refused.gltf");
        try {
            load_scene(path);
        } catch (const InputError& e) {
            return e.what();
        }
        return "";
    };
    Gltf g1 = sample_file();
    g1.doc["asset"]["version"] = "1.0";
    EXPECT_NE(error_of(g1).find("asset.version"), std::string::npos) << error_of(g1);
    Gltf image = sample_file();
    image.doc["images"] = json::array({{{"uri", "data:png;base64,AAAA"}}});
    EXPECT_NE(error_of(image).find("images[0]"), std::string::npos) << error_of(image);
    for (const json& roots : {json(), json::array(), json::array({"0"})}) {
        Gltf empty = sample_file();
        json channel = {{"sampler", 0}, {"target", {{"path", "rotation"}}}};
        json sampler = {{"input", 0}, {"output", 0}};
        json animation = json::object();
        animation["channels"] = json::array({channel});
        animation["samplers"] = json::array({sampler});
        empty.doc["animations"] = json::array({animation});
        if (roots.is_null()) {
            empty.doc["scenes"][0].erase("nodes");
        } else {
            empty.doc["scenes"][0]["nodes"] = roots;
        }
        const std::string e = error_of(empty);
        EXPECT_NE(e.find("scenes[0].nodes"), std::string::npos) << roots << ": " << e;
        EXPECT_NE(e.find("nothing to render"), std::string::npos) << e;
    }
}

// From the command line: `caustica render model.gltf` renders it (its
// camera, a preview), and the outputs are named after the file.
TEST(GltfImport, RendersFromTheCommandLine) {
    TempDir dir;
    const std::string path = sample_file().write(dir, "sample.gltf");
    const auto r = testing::run_caustica("render " + path + " --out " + dir.file("out") +
                                         " --preset preview --scale 0.05 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(std::filesystem::exists(dir.file("out/sample.exr")));
    EXPECT_NE(r.output.find("not modelled"), std::string::npos) << "the one warning: " << r.output;
}

}  // namespace
}  // namespace caustica
