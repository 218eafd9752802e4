#include "core/io/gltf_import.h"

#include <assimp/DefaultIOSystem.h>
#include <assimp/MemoryIOWrapper.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/toml_build.h"
#include "core/math.h"

namespace caustica {

namespace fs = std::filesystem;
using json = nlohmann::json;

bool is_gltf_file(const std::string& path) {
    const std::string ext = lowercase_extension(path);
    return ext == ".gltf" || ext == ".glb";
}

namespace {

constexpr double kPiDouble = 3.14159265358979323846;

// A metal rougher than this is a glossy Phong lobe, a smoother one a
// smooth conductor (warned as rough above 0.05).
constexpr float kRoughMetal = 0.5f;

// A mesh of more vertices than this goes to the scene as a PLY file
// (Importer::write_mesh_file), a smaller one as numbers of its table.
constexpr size_t kInlineVertices = 65536;

// A glTF file as read: its bytes, whether they are a binary container
// (GLB, told by its magic, whatever the file's extension), and its JSON
// (a .glb's first chunk).
struct GltfFile {
    std::string bytes;
    bool glb = false;
    size_t json_end = 0;  // a GLB's: the byte after its JSON chunk
    // A GLB's BIN chunk (its buffer without a uri), when one follows the
    // JSON whole.
    std::optional<std::string_view> bin;
    json doc;
};

GltfFile read_gltf(const std::string& path) {
    GltfFile f;
    f.bytes = read_input_file(path, "glTF file", input_memory_budget());
    std::string text = f.bytes;
    f.glb = f.bytes.size() >= 4 && f.bytes.compare(0, 4, "glTF") == 0;
    if (f.glb) {
        uint32_t length = 0, chunk_length = 0, chunk_type = 0;
        if (f.bytes.size() < 20) {
            throw InputError(path, 0, "", "truncated: a GLB header and its first chunk's take 20 bytes, the file has " +
                                              std::to_string(f.bytes.size()));
        }
        std::memcpy(&length, f.bytes.data() + 8, 4);
        std::memcpy(&chunk_length, f.bytes.data() + 12, 4);
        std::memcpy(&chunk_type, f.bytes.data() + 16, 4);
        if (chunk_type != 0x4E4F534Au) throw InputError(path, 0, "", "the GLB file's first chunk is not its JSON");
        if (length > f.bytes.size() || uint64_t(chunk_length) + 20 > f.bytes.size()) {
            throw InputError(path, 0, "",
                             "truncated: its header declares " + std::to_string(length) + " bytes and its JSON chunk " +
                                 std::to_string(chunk_length) + ", the file has " + std::to_string(f.bytes.size()));
        }
        text = f.bytes.substr(20, chunk_length);
        f.json_end = 20 + size_t(chunk_length);
        uint32_t bin_length = 0;
        if (f.json_end + 8 <= f.bytes.size()) std::memcpy(&bin_length, f.bytes.data() + f.json_end, 4);
        if (f.json_end + 8 <= f.bytes.size() && f.bytes.compare(f.json_end + 4, 4, std::string("BIN\0", 4)) == 0 &&
            uint64_t(f.json_end) + 8 + bin_length <= f.bytes.size()) {
            f.bin = std::string_view(f.bytes).substr(f.json_end + 8, bin_length);
        }
    }
    try {
        f.doc = json::parse(text);
    } catch (const json::exception& e) {
        throw InputError(path, 0, "", std::string("malformed glTF JSON: ") + e.what());
    }
    return f;
}

// The name a material is given for Assimp: Assimp numbers materials in the
// order primitives first use them, leaves out unused ones and adds its own
// default last, so a material's own JSON entry (its extensions) is found by
// the index this name carries, whatever its name in the file (none, or one
// it shares with another).
constexpr const char* kMaterialTag = "\x1f" "caustica material ";

std::optional<unsigned> tagged_material(const aiString& name) {
    const std::string s = name.C_Str();
    const std::string tag = kMaterialTag;
    if (s.rfind(tag, 0) != 0) return std::nullopt;
    return static_cast<unsigned>(std::stoul(s.substr(tag.size())));
}

// The file Assimp reads: the JSON with every material tagged by its index,
// re-assembled into a GLB's container for a binary file.
std::string tagged_bytes(const GltfFile& f) {
    json doc = f.doc;
    if (doc.contains("materials") && doc["materials"].is_array()) {
        for (size_t i = 0; i < doc["materials"].size(); ++i) {
            if (doc["materials"][i].is_object()) doc["materials"][i]["name"] = kMaterialTag + std::to_string(i);
        }
    }
    std::string text = doc.dump();
    if (!f.glb) return text;
    while (text.size() % 4 != 0) text += ' ';
    const std::string rest = f.bytes.substr(f.json_end);
    const uint32_t chunk_length = static_cast<uint32_t>(text.size());
    const uint32_t total = static_cast<uint32_t>(20 + text.size() + rest.size());
    std::string out = f.bytes.substr(0, 8);  // magic and version
    out.append(reinterpret_cast<const char*>(&total), 4);
    out.append(reinterpret_cast<const char*>(&chunk_length), 4);
    out.append(f.bytes, 16, 4);  // the chunk type, JSON
    return out + text + rest;
}

// A data uri's base64 text decoded (white space and padding skipped; a
// character outside the alphabet ends it).
std::string base64_decoded(std::string_view text) {
    std::string out;
    out.reserve(text.size() / 4 * 3);
    uint32_t bits = 0;
    int have = 0;
    for (const char c : text) {
        int v = -1;
        if (c >= 'A' && c <= 'Z') v = c - 'A';
        else if (c >= 'a' && c <= 'z') v = c - 'a' + 26;
        else if (c >= '0' && c <= '9') v = c - '0' + 52;
        else if (c == '+' || c == '-') v = 62;
        else if (c == '/' || c == '_') v = 63;
        else if (c == '=' || c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
        else break;
        bits = (bits << 6) | uint32_t(v);
        have += 6;
        if (have >= 8) {
            have -= 8;
            out += static_cast<char>((bits >> have) & 0xffu);
        }
    }
    return out;
}

// A URI's percent-encoded octets decoded ("box%20data.bin" -> "box data.bin"):
// glTF's uris are URI references, so a space or a non-ASCII name is
// encoded; a malformed escape is kept as it is.
std::string percent_decoded(const std::string& uri) {
    std::string out;
    out.reserve(uri.size());
    const auto hex = [](char c) -> int {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
    };
    for (size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '%' && i + 2 < uri.size() && hex(uri[i + 1]) >= 0 && hex(uri[i + 2]) >= 0) {
            out += static_cast<char>(hex(uri[i + 1]) * 16 + hex(uri[i + 2]));
            i += 2;
        } else {
            out += uri[i];
        }
    }
    return out;
}

// The file a uri names in `dir`: as written when a file has that name,
// else percent-decoded when one has that (a name decoding to a NUL names
// none), else as written. An absolute uri is itself.
fs::path uri_file(const fs::path& dir, const std::string& uri) {
    const auto exists = [](const fs::path& file) {
        std::error_code ec;  // a name the system cannot look up: not there
        return fs::exists(file, ec);
    };
    const fs::path as_written = dir / uri;
    if (exists(as_written)) return as_written;
    const std::string name = percent_decoded(uri);
    if (name.find('\0') != std::string::npos) return as_written;
    const fs::path decoded = dir / name;
    return exists(decoded) ? decoded : as_written;
}

// What Assimp opens: the main file from memory (tagged_bytes, under a name
// whose extension says its format), the files it refers to from disk, a
// percent-encoded name decoded when no file has it as it is written.
class GltfFileSystem : public Assimp::DefaultIOSystem {
  public:
    GltfFileSystem(std::string main, std::string bytes)
        : main_(std::move(main)), dir_(folder_of(main_)), bytes_(std::move(bytes)) {}
    bool Exists(const char* file) const override {
        return file == main_ || DefaultIOSystem::Exists(found(file).c_str());
    }
    Assimp::IOStream* Open(const char* file, const char* mode) override {
        if (file == main_) return new Assimp::MemoryIOStream(reinterpret_cast<const uint8_t*>(bytes_.data()), bytes_.size());
        return DefaultIOSystem::Open(found(file).c_str(), mode);
    }

  private:
    // The folder Assimp puts before a uri: the main file's as given ("" for
    // a name without one).
    static std::string folder_of(const std::string& main) {
        const std::string dir = fs::path(main).parent_path().string();
        return dir.empty() ? dir : dir + "/";
    }
    // The file Assimp asks for, the uri after the folder it put before it
    // looked up as uri_file does (a folder named with a literal "%20"
    // stays as it is).
    std::string found(const std::string& file) const {
        if (file.rfind(dir_, 0) != 0) return file;
        return uri_file(dir_, file.substr(dir_.size())).string();
    }
    std::string main_, dir_, bytes_;
};

// A count or offset from the file for a message, as the file gives it
// (a double of any size: no conversion to an integer type).
std::string whole(double v) {
    char text[64];
    std::snprintf(text, sizeof text, "%.0f", v);
    return text;
}

double number_or(const json& j, const char* key, double fallback) {
    const auto it = j.find(key);
    return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

// The bytes of one component of an accessor's componentType (BYTE to
// FLOAT); 0 for another.
int component_bytes(const json& accessor) {
    const double type = number_or(accessor, "componentType", 0.0);
    return type == 5120 || type == 5121 ? 1 : type == 5122 || type == 5123 ? 2 : type == 5125 || type == 5126 ? 4 : 0;
}

// j[key] when it is a string (json::value throws for another type).
std::string string_or(const json& j, const char* key, const std::string& fallback) {
    const auto it = j.find(key);
    return it != j.end() && it->is_string() ? it->get<std::string>() : fallback;
}

glm::dmat4 to_dmat4(const aiMatrix4x4& a) {
    glm::dmat4 m;
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) m[c][r] = a[r][c];
    }
    return m;
}

// A JSON node's local matrix (matrix, or translation * rotation * scale).
glm::dmat4 node_matrix(const json& n) {
    if (n.contains("matrix") && n["matrix"].is_array() && n["matrix"].size() == 16) {
        glm::dmat4 m;
        for (int i = 0; i < 16; ++i) m[i / 4][i % 4] = n["matrix"][i].is_number() ? n["matrix"][i].get<double>() : 0.0;
        return m;
    }
    glm::dmat4 t(1.0), r(1.0), s(1.0);
    if (n.contains("translation") && n["translation"].is_array() && n["translation"].size() == 3) {
        const auto& v = n["translation"];
        t = glm::translate(glm::dmat4(1.0), DVec3(v[0].is_number() ? v[0].get<double>() : 0.0,
                                                  v[1].is_number() ? v[1].get<double>() : 0.0,
                                                  v[2].is_number() ? v[2].get<double>() : 0.0));
    }
    if (n.contains("rotation") && n["rotation"].is_array() && n["rotation"].size() == 4) {
        const auto& q = n["rotation"];
        const auto at = [&](int i) { return q[i].is_number() ? q[i].get<double>() : 0.0; };
        glm::dquat quat(at(3), at(0), at(1), at(2));  // glTF stores x, y, z, w
        if (glm::length(quat) > 0.0) r = glm::mat4_cast(glm::normalize(quat));
    }
    if (n.contains("scale") && n["scale"].is_array() && n["scale"].size() == 3) {
        const auto& v = n["scale"];
        s = glm::scale(glm::dmat4(1.0), DVec3(v[0].is_number() ? v[0].get<double>() : 1.0,
                                              v[1].is_number() ? v[1].get<double>() : 1.0,
                                              v[2].is_number() ? v[2].get<double>() : 1.0));
    }
    return t * r * s;
}

toml::array color_array(double r, double g, double b) { return toml::array{r, g, b}; }


double luminance(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }

// What the import could not model: feature -> where.
class Unsupported {
  public:
    void add(const std::string& feature, const std::string& where) { found_[feature].insert(where); }
    std::string text(const std::string& file) const {
        if (found_.empty()) return "";
        std::string out = file + ": not modelled, left out or approximated:";
        bool first = true;
        for (const auto& [feature, where] : found_) {
            out += first ? " " : "; ";
            first = false;
            out += feature;
            if (!where.empty() && !(where.size() == 1 && where.begin()->empty())) {
                out += " (";
                size_t n = 0;
                for (const std::string& w : where) {
                    if (w.empty()) continue;
                    if (n == 4) {
                        out += ", ... " + std::to_string(where.size()) + " in all";
                        break;
                    }
                    out += (n++ ? ", " : "") + w;
                }
                out += ")";
            }
        }
        return out;
    }

  private:
    std::map<std::string, std::set<std::string>> found_;
};

class Importer {
  public:
    Importer(const std::string& path, const std::string& temp_dir, GltfImport& out)
        : path_(path), temp_dir_(temp_dir), out_(out) {}

    void run() {
        require_regular_file(path_, "glTF file");
        const GltfFile file = read_gltf(path_);
        json_ = file.doc;
        check_before_assimp();
        check_extensions();
        check_accessor_sizes();
        check_triangle_counts();
        check_index_ranges(file);
        Assimp::Importer importer;
        // Assimp picks its reader by the name's extension: the main file's
        // name as Assimp sees it says what its bytes are.
        const fs::path as_read = fs::path(path_).replace_extension(file.glb ? ".glb" : ".gltf");
        importer.SetIOHandler(new GltfFileSystem(as_read.string(), tagged_bytes(file)));  // Assimp owns it
        // Lines and points are dropped by SortByPType + the loop below.
        const aiScene* scene = importer.ReadFile(as_read.string(), aiProcess_Triangulate | aiProcess_SortByPType);
        if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
            throw InputError(path_, 0, "", std::string("cannot read the glTF file: ") + importer.GetErrorString());
        }
        scene_ = scene;
        materials(*scene);
        mesh_uses_.assign(scene->mNumMeshes, 0);
        count_mesh_uses(*scene->mRootNode);
        nodes(*scene->mRootNode, glm::dmat4(1.0));
        json_nodes();
        if (json_.contains("animations") && json_["animations"].is_array() && !json_["animations"].empty()) {
            unsupported_.add("animations", "");
        }
        if (json_.contains("skins") && json_["skins"].is_array() && !json_["skins"].empty()) unsupported_.add("skins", "");
        // The material Assimp adds beyond the file's own (its default) is
        // left out unless a primitive without a material uses it: a file of
        // two materials listed a third, "material 2".
        if (!material_keys_.empty() && !material_used_.back() && is_assimp_default(*scene, scene->mNumMaterials - 1)) {
            materials_.erase(material_keys_.back());
            std::erase_if(out_.material_keys, [&](const auto& nk) { return nk.second == material_keys_.back(); });
        }
        out_.scene.insert_or_assign("materials", std::move(materials_));
        out_.scene.insert_or_assign("shapes", std::move(shapes_));
        if (!meshes_.empty()) out_.scene.insert_or_assign("meshes", std::move(meshes_));
        out_.scene.insert_or_assign("lights", std::move(lights_));
        out_.warning = unsupported_.text(path_);
    }

  private:
    std::string path_, temp_dir_;
    GltfImport& out_;
    json json_;
    const aiScene* scene_ = nullptr;
    toml::table materials_;
    toml::array shapes_, lights_;
    // Meshes several nodes place (the scene's [meshes]), and how many
    // nodes place each Assimp mesh.
    toml::table meshes_;
    std::vector<unsigned> mesh_uses_;
    std::vector<std::string> material_keys_;  // by Assimp material index
    std::vector<toml::table> emitters_;       // by material: an emitter table, or empty
    Unsupported unsupported_;
    // A material's features not modelled, reported once a mesh uses it.
    std::vector<std::vector<std::pair<std::string, std::string>>> material_features_;
    std::vector<bool> material_used_;
    int embedded_ = 0, mesh_files_ = 0;

    // What Assimp 5.2 crashes on, refused before it reads the file: a glTF
    // 1.0 file (its reader follows node cycles forever; caustica reads glTF
    // 2.0 only), and an image media type without a '/' (it takes the
    // subtype after a '/' that is not there), and a scene without a node
    // (nothing to render; with an animation channel that names no node, its
    // animation import dereferences the missing root).
    void check_before_assimp() {
        std::string version;
        if (json_.is_object() && json_.contains("asset") && json_["asset"].is_object()) {
            const auto it = json_["asset"].find("version");
            if (it != json_["asset"].end() && it->is_string()) version = it->get<std::string>();
        }
        if (version.empty() || version[0] != '2') {
            throw InputError(path_, 0, "asset.version", "\"" + version + "\": caustica reads glTF 2.0 files only");
        }
        if (json_.contains("scenes") && json_["scenes"].is_array()) {
            // The scene Assimp shows: "scene", or the first.
            const auto sc = json_.find("scene");
            const long long index = sc != json_.end() && sc->is_number_integer() ? sc->get<long long>() : 0;
            if (index >= 0 && size_t(index) < json_["scenes"].size() && json_["scenes"][size_t(index)].is_object()) {
                const json& scene = json_["scenes"][size_t(index)];
                size_t roots = 0;
                if (const auto n = scene.find("nodes"); n != scene.end() && n->is_array()) {
                    for (const auto& r : *n) roots += r.is_number_integer() ? 1 : 0;
                }
                if (roots == 0) {
                    throw InputError(path_, 0, "scenes[" + std::to_string(index) + "].nodes",
                                     "the scene holds no nodes: nothing to render");
                }
            }
        }
        if (json_.contains("images") && json_["images"].is_array()) {
            for (size_t i = 0; i < json_["images"].size(); ++i) {
                const json& img = json_["images"][i];
                if (!img.is_object()) continue;
                std::string type;
                if (const auto m = img.find("mimeType"); m != img.end() && m->is_string()) type = m->get<std::string>();
                if (const auto u = img.find("uri"); u != img.end() && u->is_string()) {
                    const std::string uri = u->get<std::string>();
                    if (uri.rfind("data:", 0) == 0) type = uri.substr(5, uri.find_first_of(";,") - 5);
                }
                if (!type.empty() && type.find('/') == std::string::npos) {
                    throw InputError(path_, 0, "images[" + std::to_string(i) + "]",
                                     "media type \"" + type + "\" is not a type/subtype (image/png)");
                }
            }
        }
    }

    void check_extensions() {
        static const std::set<std::string> supported = {
            "KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume",
            "KHR_materials_emissive_strength", "KHR_materials_dispersion"};
        // One the file requires cannot be approximated: the asset is not
        // what it says without it (quantized positions read as floats
        // collapsed a mesh), and a reader that lacks it must refuse it.
        if (json_.contains("extensionsRequired") && json_["extensionsRequired"].is_array()) {
            for (const auto& e : json_["extensionsRequired"]) {
                if (e.is_string() && !supported.count(e.get<std::string>())) {
                    throw InputError(path_, 0, "extensionsRequired",
                                     "the file requires " + e.get<std::string>() + ", which caustica does not read");
                }
            }
        }
        if (!json_.contains("extensionsUsed") || !json_["extensionsUsed"].is_array()) return;
        for (const auto& e : json_["extensionsUsed"]) {
            if (e.is_string() && !supported.count(e.get<std::string>())) unsupported_.add("extension " + e.get<std::string>(), "");
        }
    }

    // An accessor's bytes as the specification requires them (Assimp reads
    // what it is given: a misaligned offset lost a mesh, a short stride
    // garbled one, without a word): each component at a multiple of its
    // size, a stride no shorter than an element, the elements inside
    // their buffer view.
    void check_accessor_layout(const json& a, size_t i, int components) const {
        const auto view_index = a.find("bufferView");
        if (view_index == a.end() || !view_index->is_number_integer()) return;  // sparse or zero
        if (!json_.contains("bufferViews") || !json_["bufferViews"].is_array()) return;
        const long long v = view_index->get<long long>();
        if (v < 0 || size_t(v) >= json_["bufferViews"].size() || !json_["bufferViews"][size_t(v)].is_object()) return;
        const json& view = json_["bufferViews"][size_t(v)];
        const int size = component_bytes(a);
        if (size == 0) return;
        const std::string key = "accessors[" + std::to_string(i) + "]";
        const double offset = number_or(a, "byteOffset", 0.0) + number_or(view, "byteOffset", 0.0);
        if (std::fmod(offset, size) != 0.0) {
            throw InputError(path_, 0, key, "starts at byte " + whole(offset) +
                                                " of its buffer, not a multiple of its components' " +
                                                std::to_string(size) + " bytes");
        }
        const double element = double(components) * size;
        const double stride = number_or(view, "byteStride", element);
        if (stride < element) {
            throw InputError(path_, 0, key, "its buffer view's byteStride " + whole(stride) +
                                                " is shorter than an element (" + whole(element) +
                                                " bytes)");
        }
        const double count = number_or(a, "count", 0.0);
        const double reach = number_or(a, "byteOffset", 0.0) + (count > 0.0 ? (count - 1.0) * stride + element : 0.0);
        const double length = number_or(view, "byteLength", 0.0);
        if (reach > length) {
            throw InputError(path_, 0, key, "its " + whole(count) + " elements reach byte " +
                                                whole(reach) + " of buffer view " +
                                                std::to_string(v) + ", which holds " +
                                                whole(length));
        }
    }

    // A triangle list's indices (or vertices, without indices) come in
    // threes: a remainder is a truncated file (Assimp dropped the last
    // triangle without a word).
    void check_triangle_counts() const {
        for_each_triangle_list([&](size_t m, size_t p, const json& prim) {
            const bool indexed = prim.contains("indices") && prim["indices"].is_number_integer();
            const json* counted = indexed ? accessor_of(prim, "indices") : position_accessor(prim);
            const std::string what = indexed ? "indices" : "attributes.POSITION";
            if (!counted) return;
            const double count = number_or(*counted, "count", 0.0);
            if (std::fmod(count, 3.0) != 0.0) {
                throw InputError(path_, 0,
                                 "meshes[" + std::to_string(m) + "].primitives[" + std::to_string(p) + "]." + what,
                                 "a triangle list of " + whole(count) +
                                     " indices, not a multiple of 3");
            }
        });
    }

    // The accessor holder[key] names (a primitive's "indices", its
    // attributes' "POSITION"); nullptr when it names none.
    const json* accessor_of(const json& holder, const char* key) const {
        if (!holder.is_object() || !holder.contains(key) || !holder[key].is_number_integer() ||
            !json_.contains("accessors") || !json_["accessors"].is_array()) {
            return nullptr;
        }
        const long long i = holder[key].get<long long>();
        const json& accessors = json_["accessors"];
        return i >= 0 && size_t(i) < accessors.size() && accessors[size_t(i)].is_object() ? &accessors[size_t(i)] : nullptr;
    }
    const json* position_accessor(const json& prim) const {
        return prim.contains("attributes") ? accessor_of(prim["attributes"], "POSITION") : nullptr;
    }

    // f(mesh index, primitive index, primitive) for each primitive of the
    // file's meshes that is a triangle list (mode 4, the default).
    template <typename F>
    void for_each_triangle_list(F f) const {
        if (!json_.contains("meshes") || !json_["meshes"].is_array()) return;
        for (size_t m = 0; m < json_["meshes"].size(); ++m) {
            const json& mesh = json_["meshes"][m];
            if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
            for (size_t p = 0; p < mesh["primitives"].size(); ++p) {
                const json& prim = mesh["primitives"][p];
                if (prim.is_object() && number_or(prim, "mode", 4.0) == 4.0) f(m, p, prim);
            }
        }
    }

    // The bytes of buffer b: a GLB's BIN chunk (its buffer without a uri),
    // a data uri's, or the file its uri names (percent-decoded when no file
    // has the name as written); nullopt where they cannot be had (Assimp
    // then says why).
    std::optional<std::string> buffer_bytes(const GltfFile& f, size_t b) const {
        if (!json_.contains("buffers") || !json_["buffers"].is_array() || b >= json_["buffers"].size() ||
            !json_["buffers"][b].is_object()) {
            return std::nullopt;
        }
        const std::string uri = string_or(json_["buffers"][b], "uri", "");
        if (uri.empty()) return b == 0 && f.bin ? std::optional<std::string>(*f.bin) : std::nullopt;
        if (uri.rfind("data:", 0) == 0) {
            const size_t comma = uri.find(',');
            if (comma == std::string::npos || uri.rfind(";base64", comma) == std::string::npos) return std::nullopt;
            return base64_decoded(std::string_view(uri).substr(comma + 1));
        }
        std::error_code ec;
        const fs::path file = uri_file(fs::absolute(path_).parent_path(), uri);
        if (!fs::is_regular_file(file, ec)) return std::nullopt;
        return read_input_file(file.string(), "glTF buffer", input_memory_budget());
    }

    // A triangle list's indices below its vertex count (Assimp left out,
    // without a word, each triangle using one beyond: a mesh lost some).
    void check_index_ranges(const GltfFile& f) const {
        if (!json_.contains("bufferViews") || !json_["bufferViews"].is_array()) return;
        const json& views = json_["bufferViews"];
        std::map<size_t, std::optional<std::string>> buffers;  // read once, when an index needs them
        for_each_triangle_list([&](size_t m, size_t p, const json& prim) {
            const json* indices = accessor_of(prim, "indices");
            const json* positions = position_accessor(prim);
            if (!indices || !positions || indices->contains("sparse")) return;
            // Indices are unsigned: UNSIGNED_BYTE, _SHORT or _INT.
            const double type = number_or(*indices, "componentType", 0.0);
            const size_t size = type == 5121 || type == 5123 || type == 5125 ? size_t(component_bytes(*indices)) : 0;
            const auto view_index = indices->find("bufferView");
            if (size == 0 || view_index == indices->end() || !view_index->is_number_integer()) return;
            const long long v = view_index->get<long long>();
            if (v < 0 || size_t(v) >= views.size() || !views[size_t(v)].is_object()) return;
            const json& view = views[size_t(v)];
            const double buffer = number_or(view, "buffer", -1.0);
            if (!(buffer >= 0.0) || buffer != std::floor(buffer)) return;
            auto [it, fresh] = buffers.try_emplace(size_t(buffer));
            if (fresh) it->second = buffer_bytes(f, size_t(buffer));
            if (!it->second) return;
            const std::string& bytes = *it->second;
            const double start = number_or(view, "byteOffset", 0.0) + number_or(*indices, "byteOffset", 0.0);
            const double stride = number_or(view, "byteStride", double(size));
            const double count = number_or(*indices, "count", 0.0);
            const double vertices = number_or(*positions, "count", 0.0);
            if (!(count > 0.0) || start < 0.0 || start + (count - 1.0) * stride + double(size) > double(bytes.size())) return;
            for (size_t k = 0; k < size_t(count); ++k) {
                uint32_t value = 0;
                std::memcpy(&value, bytes.data() + size_t(start + double(k) * stride), size);
                if (double(value) >= vertices) {
                    throw InputError(path_, 0,
                                     "meshes[" + std::to_string(m) + "].primitives[" + std::to_string(p) + "].indices",
                                     "index " + std::to_string(k) + " is " + std::to_string(value) +
                                         ", beyond the " + whole(vertices) +
                                         " vertices of its POSITION accessor");
                }
            }
        });
    }

    // What the meshes' accessors take once imported, refused before Assimp
    // allocates it: each of their numbers becomes a value of the scene's
    // table beside Assimp's copy (about 160 bytes a number, measured on a
    // mesh of 1.2 M triangles), so a small file with a sparse accessor of
    // 10^8 vertices is refused here, not out of memory.
    void check_accessor_sizes() const {
        if (!json_.contains("accessors") || !json_["accessors"].is_array()) return;
        static const std::map<std::string, int> kComponents = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4},
                                                               {"MAT2", 4},   {"MAT3", 9}, {"MAT4", 16}};
        // A mesh of more than kInlineVertices vertices goes through a PLY
        // file instead (Importer::write_mesh_file): about 33 bytes a
        // number (274 MB for the 1.2 M triangles' 8.4 M numbers).
        constexpr double kBytesPerNumber = 160.0, kBytesPerFileNumber = 40.0;
        const double budget = double(input_memory_budget());
        double total = 0.0;
        for (size_t i = 0; i < json_["accessors"].size(); ++i) {
            const json& a = json_["accessors"][i];
            if (!a.is_object()) continue;
            const double count = number_or(a, "count", 0.0);
            const auto type = kComponents.find(string_or(a, "type", ""));
            const int components = type == kComponents.end() ? 1 : type->second;
            const double bytes = std::max(count, 0.0) * components *
                                 (count > double(kInlineVertices) ? kBytesPerFileNumber : kBytesPerNumber);
            total += bytes;
            check_accessor_layout(a, i, components);
            if (bytes > budget || total > budget) {
                char text[256];
                std::snprintf(text, sizeof text,
                              "%.0f elements%s: importing them would take about %.3g GB, more than the %.3g GB "
                              "the input may take on this machine",
                              count, bytes > budget ? "" : " (with the accessors before it)",
                              (bytes > budget ? bytes : total) * 1e-9, budget * 1e-9);
                throw InputError(path_, 0, "accessors[" + std::to_string(i) + "]", text);
            }
        }
    }

    // Assimp adds the glTF default material, for primitives without one:
    // whether material i is that one (the file's carry kMaterialTag).
    static bool is_assimp_default(const aiScene& scene, unsigned i) {
        aiString name;
        scene.mMaterials[i]->Get(AI_MATKEY_NAME, name);
        return !tagged_material(name);
    }

    const json* json_material(unsigned index) const {
        if (!json_.contains("materials") || !json_["materials"].is_array()) return nullptr;
        if (index >= json_["materials"].size()) return nullptr;
        return &json_["materials"][index];
    }

    // A texture file for the texture system: an external file by its path
    // relative to the glTF file, an embedded one written to temp_dir.
    std::optional<std::string> texture_file(const aiMaterial& m, aiTextureType type) {
        aiString p;
        if (m.GetTexture(type, 0, &p) != AI_SUCCESS) return std::nullopt;
        const std::string s = p.C_Str();
        if (const aiTexture* t = scene_->GetEmbeddedTexture(s.c_str())) {
            if (t->mHeight != 0) return std::nullopt;  // uncompressed texels: not written
            fs::create_directories(temp_dir_);
            const std::string hint = t->achFormatHint[0] ? t->achFormatHint : "png";
            const fs::path file = fs::path(temp_dir_) / ("embedded" + std::to_string(embedded_++) + "." + hint);
            std::ofstream f(file, std::ios::binary);
            f.write(reinterpret_cast<const char*>(t->pcData), std::streamsize(t->mWidth));
            if (!f) throw InputError(path_, 0, "", "cannot write an embedded texture to " + file.string());
            return file.string();
        }
        return uri_file(fs::absolute(path_).parent_path(), s).lexically_normal().string();
    }

    void materials(const aiScene& scene) {
        material_features_.resize(scene.mNumMaterials);
        material_used_.assign(scene.mNumMaterials, false);
        for (unsigned i = 0; i < scene.mNumMaterials; ++i) {
            const auto feature = [&, i](const std::string& what, const std::string& where) {
                material_features_[i].emplace_back(what, where);
            };
            const aiMaterial& m = *scene.mMaterials[i];
            aiString ainame;
            m.Get(AI_MATKEY_NAME, ainame);
            // Assimp's order is not the file's (kMaterialTag): the file's own
            // entry (its extensions, its name) is the one the tag names.
            const std::optional<unsigned> index = tagged_material(ainame);
            const json* jm = index ? json_material(*index) : nullptr;
            std::string name = !index ? std::string("glTF default material")
                               : jm && jm->is_object() && jm->contains("name") && (*jm)["name"].is_string() &&
                                       !(*jm)["name"].get<std::string>().empty()
                                   ? (*jm)["name"].get<std::string>()
                                   : "material " + std::to_string(*index);
            std::string where = "\"";
            where += name;
            where += "\"";
            std::string key = name;
            for (int k = 2; materials_.contains(key); ++k) key = name + "#" + std::to_string(k);
            aiColor4D base(1, 1, 1, 1);
            m.Get(AI_MATKEY_BASE_COLOR, base);
            float metallic = 1.0f, roughness = 1.0f, transmission = 0.0f, ior = 1.5f;
            m.Get(AI_MATKEY_METALLIC_FACTOR, metallic);
            m.Get(AI_MATKEY_ROUGHNESS_FACTOR, roughness);
            m.Get(AI_MATKEY_TRANSMISSION_FACTOR, transmission);
            m.Get(AI_MATKEY_REFRACTI, ior);
            toml::table t;
            if (transmission >= 0.5f) {
                if (transmission < 1.0f) feature("partial transmission (taken as full)", where);
                t.insert_or_assign("type", "dielectric");
                const double eta = std::clamp(double(ior), 1.0, 10.0);
                if (!(ior >= 1.0f && ior <= 10.0f)) {
                    char text[96];
                    std::snprintf(text, sizeof text, "an index of refraction outside [1, 10] (%g, taken as %g)",
                                  double(ior), eta);
                    feature(text, where);
                }
                t.insert_or_assign("ior", eta);
                if (jm && jm->contains("extensions") && (*jm)["extensions"].contains("KHR_materials_dispersion")) {
                    const double d = number_or((*jm)["extensions"]["KHR_materials_dispersion"], "dispersion", 0.0);
                    if (d > 0.0) t.insert_or_assign("abbe", std::clamp(20.0 / d, 1.0, 1000.0));
                }
                float thickness = 0.0f, distance = 0.0f;
                aiColor3D attenuation(1, 1, 1);
                m.Get(AI_MATKEY_VOLUME_THICKNESS_FACTOR, thickness);
                // Absent, the distance is infinite (no absorption): only a
                // value the file gives is checked (Assimp reports its default).
                const bool has_distance = jm && jm->contains("extensions") && (*jm)["extensions"].is_object() &&
                                          (*jm)["extensions"].contains("KHR_materials_volume") &&
                                          (*jm)["extensions"]["KHR_materials_volume"].is_object() &&
                                          (*jm)["extensions"]["KHR_materials_volume"].contains("attenuationDistance") &&
                                          m.Get(AI_MATKEY_VOLUME_ATTENUATION_DISTANCE, distance) == AI_SUCCESS;
                m.Get(AI_MATKEY_VOLUME_ATTENUATION_COLOR, attenuation);
                if (!(thickness > 0.0f)) feature("thin-walled transmission (no KHR_materials_volume thickness; solid glass used)", where);
                if (has_distance && !(distance > 0.0f && std::isfinite(distance))) {
                    feature("an attenuationDistance that is not a positive number (no absorption)", where);
                }
                if (has_distance && distance > 0.0f && std::isfinite(distance)) {
                    // Beer-Lambert: the colour left after `distance` inside.
                    const auto sigma = [&](float c) { return c > 0.0f ? std::min(-std::log(double(std::min(c, 1.0f))) / distance, 1e12) : 1e12; };
                    t.insert_or_assign("absorption", color_array(sigma(attenuation.r), sigma(attenuation.g), sigma(attenuation.b)));
                }
                if (roughness > 0.05f) feature("rough transmission (caustica's glass is smooth)", where);
                if (base.r < 0.999f || base.g < 0.999f || base.b < 0.999f) feature("a tinted glass surface (baseColor; the volume's attenuation is used)", where);
            } else if (metallic >= 0.5f && roughness > kRoughMetal) {
                // A rough metal is a glossy lobe of its colour, not a mirror
                // (the glTF default material, rough white metal, rendered
                // black as one): Phong's lobe of the roughness, no diffuse.
                if (metallic < 1.0f) feature("partial metallic (taken as metal)", where);
                feature("rough metal (a Phong lobe of its roughness: caustica's conductors are smooth)", where);
                const double alpha = double(roughness) * roughness;
                t.insert_or_assign("type", "phong");
                t.insert_or_assign("diffuse", 0.0);
                t.insert_or_assign("specular", color_array(std::clamp(double(base.r), 0.0, 1.0),
                                                           std::clamp(double(base.g), 0.0, 1.0),
                                                           std::clamp(double(base.b), 0.0, 1.0)));
                t.insert_or_assign("exponent", std::clamp(2.0 / (alpha * alpha) - 2.0, 0.0, 1e6));
            } else if (metallic >= 0.5f) {
                if (metallic < 1.0f) feature("partial metallic (taken as metal)", where);
                if (std::max({base.r, base.g, base.b}) >= 1.0f) {
                    t.insert_or_assign("type", "mirror");
                    t.insert_or_assign("reflectance", color_array(std::min(base.r, 1.0f), std::min(base.g, 1.0f), std::min(base.b, 1.0f)));
                } else {
                    t.insert_or_assign("type", "conductor");
                    t.insert_or_assign("reflectance", color_array(std::max(base.r, 0.0f), std::max(base.g, 0.0f), std::max(base.b, 0.0f)));
                }
                if (roughness > 0.05f) feature("rough metal (caustica's conductors are smooth)", where);
            } else {
                if (metallic > 0.0f) feature("partial metallic (taken as dielectric)", where);
                const auto c = [](float v) { return std::clamp(double(v), 0.0, 1.0); };
                const auto tex = texture_file(m, aiTextureType_BASE_COLOR);
                const auto tex2 = tex ? tex : texture_file(m, aiTextureType_DIFFUSE);
                const auto colour = [&](double f) -> toml::table {
                    toml::table x;
                    x.insert_or_assign("texture", *tex2);
                    const double r = c(base.r) * f, g = c(base.g) * f, b = c(base.b) * f;
                    if (r != 1.0 || g != 1.0 || b != 1.0) x.insert_or_assign("scale", color_array(r, g, b));
                    return x;
                };
                if (std::max({base.r, base.g, base.b}) > 1.0f) {
                    feature("a base colour above 1 (clamped to 1: a surface reflects no more than it receives)", where);
                }
                if (roughness >= 0.9f) {
                    t.insert_or_assign("type", "diffuse");
                    if (tex2) t.insert_or_assign("albedo", colour(1.0));
                    else t.insert_or_assign("albedo", color_array(c(base.r), c(base.g), c(base.b)));
                } else {
                    // The nearest: Lambertian base under a 4 % Fresnel lobe.
                    const double alpha = std::max(double(roughness) * roughness, 1e-3);
                    t.insert_or_assign("type", "phong");
                    if (tex2) t.insert_or_assign("diffuse", colour(0.96));
                    else t.insert_or_assign("diffuse", color_array(c(base.r) * 0.96, c(base.g) * 0.96, c(base.b) * 0.96));
                    t.insert_or_assign("specular", color_array(0.04, 0.04, 0.04));
                    t.insert_or_assign("exponent", std::clamp(2.0 / (alpha * alpha) - 2.0, 0.0, 1e6));
                }
                if (base.a < 0.999f) feature("alpha (opacity)", where);
            }
            if (jm && jm->is_object()) {
                const std::string alpha_mode = string_or(*jm, "alphaMode", "OPAQUE");
                if (alpha_mode == "MASK" || alpha_mode == "BLEND") feature("alpha (alphaMode " + alpha_mode + "; opaque)", where);
                // A base-colour texture on a second uv set: caustica reads TEXCOORD_0.
                const auto pbr = jm->find("pbrMetallicRoughness");
                if (pbr != jm->end() && pbr->is_object()) {
                    const auto info = pbr->find("baseColorTexture");
                    if (info != pbr->end() && info->is_object() && number_or(*info, "texCoord", 0.0) != 0.0) {
                        feature("a texture on another uv set than TEXCOORD_0 (TEXCOORD_0 is used)", where);
                    }
                }
            }
            for (const auto& [type, what] : std::vector<std::pair<aiTextureType, const char*>>{
                     {aiTextureType_NORMALS, "normal textures"},
                     {aiTextureType_LIGHTMAP, "occlusion textures"},
                     {aiTextureType_EMISSIVE, "emissive textures (the factor is used)"},
                     {aiTextureType_UNKNOWN, "metallic-roughness textures (the factors are used)"},
                     {aiTextureType_TRANSMISSION, "transmission and thickness textures"}}) {
                if (m.GetTextureCount(type) > 0) feature(what, where);
            }
            if (transmission >= 0.5f || metallic >= 0.5f) {
                if (m.GetTextureCount(aiTextureType_BASE_COLOR) + m.GetTextureCount(aiTextureType_DIFFUSE) > 0) {
                    feature("base-colour textures on glass and metal", where);
                }
            }
            // Emission: emissiveFactor times KHR_materials_emissive_strength.
            aiColor3D emissive(0, 0, 0);
            m.Get(AI_MATKEY_COLOR_EMISSIVE, emissive);
            double strength = 1.0;
            if (jm && jm->contains("extensions") && (*jm)["extensions"].contains("KHR_materials_emissive_strength")) {
                strength = number_or((*jm)["extensions"]["KHR_materials_emissive_strength"], "emissiveStrength", 1.0);
            }
            toml::table emitter;
            if (emissive.r + emissive.g + emissive.b > 0.0f && strength > 0.0) {
                emitter.insert_or_assign("radiance", color_array(emissive.r * strength, emissive.g * strength, emissive.b * strength));
                int two_sided = 0;
                if (m.Get(AI_MATKEY_TWOSIDED, two_sided) == AI_SUCCESS && two_sided) emitter.insert_or_assign("two_sided", true);
            }
            emitters_.push_back(std::move(emitter));
            materials_.insert_or_assign(key, std::move(t));
            material_keys_.push_back(key);
            out_.material_keys.emplace_back(name, key);
        }
    }

    void count_mesh_uses(const aiNode& node) {
        for (unsigned k = 0; k < node.mNumMeshes; ++k) {
            if (node.mMeshes[k] < mesh_uses_.size()) ++mesh_uses_[node.mMeshes[k]];
        }
        for (unsigned c = 0; c < node.mNumChildren; ++c) count_mesh_uses(*node.mChildren[c]);
    }

    void nodes(const aiNode& node, const glm::dmat4& parent) {
        const glm::dmat4 world = parent * to_dmat4(node.mTransformation);
        for (unsigned k = 0; k < node.mNumMeshes; ++k) {
            const aiMesh& mesh = *scene_->mMeshes[node.mMeshes[k]];
            std::string where = "\"";  // built in steps: GCC 12's -Wrestrict misfires on a + chain
            where += mesh.mName.C_Str();
            where += "\"";
            if (!(mesh.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) {
                unsupported_.add("points and lines", where);
                continue;
            }
            std::vector<double> p, n, uv, idx;
            for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
                p.insert(p.end(), {mesh.mVertices[v].x, mesh.mVertices[v].y, mesh.mVertices[v].z});
                if (mesh.mNormals) n.insert(n.end(), {mesh.mNormals[v].x, mesh.mNormals[v].y, mesh.mNormals[v].z});
                if (mesh.mTextureCoords[0]) uv.insert(uv.end(), {mesh.mTextureCoords[0][v].x, mesh.mTextureCoords[0][v].y});
            }
            for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
                if (mesh.mFaces[f].mNumIndices != 3) continue;
                for (int c = 0; c < 3; ++c) idx.push_back(mesh.mFaces[f].mIndices[c]);
            }
            if (idx.empty()) continue;
            // A zero normal (some exporters write them) would be refused: flat then.
            bool normals_ok = !n.empty();
            for (size_t i = 0; normals_ok && i + 2 < n.size(); i += 3) {
                normals_ok = std::isfinite(n[i]) && std::isfinite(n[i + 1]) && std::isfinite(n[i + 2]) &&
                             (n[i] != 0.0 || n[i + 1] != 0.0 || n[i + 2] != 0.0);
            }
            if (!n.empty() && !normals_ok) unsupported_.add("zero or non-finite vertex normals (the mesh is shaded flat)", where);
            if (mesh.mMaterialIndex < material_used_.size() && !material_used_[mesh.mMaterialIndex]) {
                material_used_[mesh.mMaterialIndex] = true;
                for (const auto& [what, at] : material_features_[mesh.mMaterialIndex]) unsupported_.add(what, at);
            }
            toml::table s;
            s.insert_or_assign("name", std::string(node.mName.C_Str()));
            s.insert_or_assign("material", mesh.mMaterialIndex < material_keys_.size() ? material_keys_[mesh.mMaterialIndex] : default_material());
            const bool emits = mesh.mMaterialIndex < emitters_.size() && !emitters_[mesh.mMaterialIndex].empty();
            // A mesh that several nodes place is one shared mesh, each node
            // an instance of it; an emitting one is copied (instances do not emit).
            // The geometry's keys, in the shape or in the shared mesh.
            for (size_t i = 0; i + 2 < p.size(); i += 3) {
                if (!std::isfinite(p[i]) || !std::isfinite(p[i + 1]) || !std::isfinite(p[i + 2])) {
                    throw InputError(path_, 0, "mesh " + where,
                                     "vertex " + std::to_string(i / 3) + "'s position is not finite");
                }
                const DVec3 q(world * glm::dvec4(p[i], p[i + 1], p[i + 2], 1.0));
                out_.bounds_lo = glm::min(out_.bounds_lo, q);
                out_.bounds_hi = glm::max(out_.bounds_hi, q);
            }
            const auto add_geometry = [&](toml::table& t) {
                if (p.size() / 3 > kInlineVertices) {
                    t.insert_or_assign("file", write_mesh_file(mesh.mName.C_Str(), p, normals_ok ? n : std::vector<double>(), uv, idx));
                    return;
                }
                t.insert_or_assign("positions", number_array(p));
                t.insert_or_assign("indices", number_array(idx));
                if (normals_ok) t.insert_or_assign("normals", number_array(n));
                if (!uv.empty()) t.insert_or_assign("uvs", number_array(uv));
            };
            if (mesh_uses_[node.mMeshes[k]] > 1 && !emits) {
                const std::string key = "mesh " + std::to_string(node.mMeshes[k]);
                if (!meshes_.contains(key)) {
                    toml::table m;
                    add_geometry(m);
                    meshes_.insert_or_assign(key, std::move(m));
                }
                s.insert_or_assign("type", "instance");
                s.insert_or_assign("mesh", key);
            } else {
                s.insert_or_assign("type", "mesh");
                add_geometry(s);
            }
            if (world != glm::dmat4(1.0)) s.insert_or_assign("transform", matrix_table(world));
            if (emits) s.insert_or_assign("emitter", emitters_[mesh.mMaterialIndex]);
            if (mesh.mNumAnimMeshes > 0) unsupported_.add("morph targets", where);
            if (mesh.mColors[0]) unsupported_.add("vertex colours (COLOR_0; the material's colour is used)", where);
            shapes_.push_back(std::move(s));
        }
        for (unsigned c = 0; c < node.mNumChildren; ++c) nodes(*node.mChildren[c], world);
    }

    // A large mesh as a binary PLY file in temp_dir (the folder of the
    // embedded images, kept while the scene loads), read by the mesh
    // reader: as numbers of the scene's table, a mesh of 1.2 M triangles
    // took 6.4 s and 1.26 GB to load, as a PLY file 2.1 s and 215 MB. The
    // values are the same floats.
    std::string write_mesh_file(const std::string& mesh_name, const std::vector<double>& p, const std::vector<double>& n,
                                const std::vector<double>& uv, const std::vector<double>& idx) {
        fs::create_directories(temp_dir_);
        // Named after the glTF file and mesh, for the mesh reader's
        // messages about it (its dropped degenerate triangles).
        std::string label = fs::path(path_).filename().string() + "." + mesh_name;
        for (char& c : label) {
            if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_')) c = '_';
        }
        if (label.size() > 100) label.resize(100);
        const fs::path file = fs::path(temp_dir_) / (label + "." + std::to_string(mesh_files_++) + ".ply");
        const size_t vertices = p.size() / 3, triangles = idx.size() / 3;
        std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices) +
                          "\nproperty float x\nproperty float y\nproperty float z\n";
        if (!n.empty()) out += "property float nx\nproperty float ny\nproperty float nz\n";
        if (!uv.empty()) out += "property float u\nproperty float v\n";
        out += "element face " + std::to_string(triangles) + "\nproperty list uchar int vertex_indices\nend_header\n";
        const size_t per_vertex = 4 * (3 + (n.empty() ? 0 : 3) + (uv.empty() ? 0 : 2));
        out.reserve(out.size() + vertices * per_vertex + triangles * 13);
        const auto put_float = [&out](double v) {
            const float f = static_cast<float>(v);
            out.append(reinterpret_cast<const char*>(&f), 4);
        };
        for (size_t v = 0; v < vertices; ++v) {
            for (int c = 0; c < 3; ++c) put_float(p[3 * v + c]);
            if (!n.empty()) for (int c = 0; c < 3; ++c) put_float(n[3 * v + c]);
            if (!uv.empty()) for (int c = 0; c < 2; ++c) put_float(uv[2 * v + c]);
        }
        for (size_t t = 0; t < triangles; ++t) {
            out += '\x03';
            for (int c = 0; c < 3; ++c) {
                const int32_t i = static_cast<int32_t>(idx[3 * t + c]);
                out.append(reinterpret_cast<const char*>(&i), 4);
            }
        }
        static_assert(std::endian::native == std::endian::little, "the PLY file is written little-endian");
        std::ofstream f(file, std::ios::binary);
        f.write(out.data(), std::streamsize(out.size()));
        if (!f) throw InputError(path_, 0, "", "cannot write a mesh to " + file.string());
        return file.string();
    }

    std::string default_material() {
        if (!materials_.contains("gltf_default")) {
            toml::table m;
            m.insert_or_assign("type", "diffuse");
            m.insert_or_assign("albedo", 0.5);
            materials_.insert_or_assign("gltf_default", std::move(m));
        }
        return "gltf_default";
    }

    // Cameras and KHR_lights_punctual lights from the JSON node tree (their
    // units as the spec gives them).
    void json_nodes() {
        if (!json_.contains("nodes") || !json_["nodes"].is_array()) return;
        const json& nodes = json_["nodes"];
        std::vector<int> roots;
        const int scene = json_.contains("scene") && json_["scene"].is_number_integer() ? json_["scene"].get<int>() : 0;
        if (json_.contains("scenes") && json_["scenes"].is_array() && scene >= 0 && size_t(scene) < json_["scenes"].size() &&
            json_["scenes"][scene].contains("nodes")) {
            for (const auto& r : json_["scenes"][scene]["nodes"]) {
                if (r.is_number_integer()) roots.push_back(r.get<int>());
            }
        }
        std::set<int> visited;
        const std::function<void(int, const glm::dmat4&)> walk = [&](int i, const glm::dmat4& parent) {
            if (i < 0 || size_t(i) >= nodes.size() || !visited.insert(i).second) return;  // a cycle is malformed: stop
            const json& n = nodes[i];
            const glm::dmat4 world = parent * node_matrix(n);
            if (n.contains("camera") && n["camera"].is_number_integer() && !out_.has_camera) camera(n["camera"].get<int>(), world);
            if (n.contains("extensions") && n["extensions"].contains("KHR_lights_punctual")) {
                const json& l = n["extensions"]["KHR_lights_punctual"];
                if (l.contains("light") && l["light"].is_number_integer()) light(l["light"].get<int>(), world);
            }
            if (n.contains("children") && n["children"].is_array()) {
                for (const auto& c : n["children"]) {
                    if (c.is_number_integer()) walk(c.get<int>(), world);
                }
            }
        };
        for (int r : roots) walk(r, glm::dmat4(1.0));
    }

    void camera(int index, const glm::dmat4& world) {
        // (is_array: with a repeated key, Assimp reads the first and nlohmann the last.)
        if (!json_.contains("cameras") || !json_["cameras"].is_array() || index < 0 ||
            size_t(index) >= json_["cameras"].size()) {
            return;
        }
        const json& c = json_["cameras"][index];
        if (!c.contains("perspective")) {
            unsupported_.add("orthographic cameras", "");
            return;
        }
        const json& p = c["perspective"];
        const double yfov = number_or(p, "yfov", 0.8);
        const double aspect = number_or(p, "aspectRatio", 16.0 / 9.0);
        const int height = 720;
        const int width = std::clamp(int(std::lround(height * (aspect > 0.0 ? aspect : 16.0 / 9.0))), 1, 32768);
        // A glTF camera looks down its -z with +y up.
        const DVec3 pos(world * glm::dvec4(0, 0, 0, 1));
        const DVec3 fwd = glm::normalize(glm::dmat3(world) * DVec3(0, 0, -1));
        const DVec3 up = glm::normalize(glm::dmat3(world) * DVec3(0, 1, 0));
        toml::table cam;
        cam.insert_or_assign("position", vec3_array(pos));
        cam.insert_or_assign("look_at", vec3_array(pos + fwd));
        cam.insert_or_assign("up", vec3_array(up));
        cam.insert_or_assign("fov_y", std::clamp(yfov * 180.0 / kPiDouble, 1e-3, 179.0));
        // The camera's +x is the image's right: under a mirroring transform
        // it is the left of cross(forward, up), caustica's right.
        if (glm::determinant(glm::dmat3(world)) < 0.0) cam.insert_or_assign("mirror", true);
        cam.insert_or_assign("resolution", toml::array{width, height});
        out_.scene.insert_or_assign("camera", std::move(cam));
        out_.has_camera = true;
    }

    void light(int index, const glm::dmat4& world) {
        if (!json_.contains("extensions") || !json_["extensions"].contains("KHR_lights_punctual") ||
            !json_["extensions"]["KHR_lights_punctual"].is_object()) {
            return;
        }
        const json& all = json_["extensions"]["KHR_lights_punctual"]["lights"];
        if (!all.is_array() || index < 0 || size_t(index) >= all.size()) return;
        const json& l = all[index];
        const std::string type = string_or(l, "type", "");
        double r = 1, g = 1, b = 1;
        if (l.contains("color") && l["color"].is_array() && l["color"].size() == 3) {
            r = l["color"][0].is_number() ? l["color"][0].get<double>() : 1.0;
            g = l["color"][1].is_number() ? l["color"][1].get<double>() : 1.0;
            b = l["color"][2].is_number() ? l["color"][2].get<double>() : 1.0;
        }
        const double intensity = number_or(l, "intensity", 1.0);
        const double y = luminance(r, g, b);
        const std::string name = string_or(l, "name", "light " + std::to_string(index));
        if (l.contains("range")) unsupported_.add("light range (lights fall off by distance alone)", "\"" + name + "\"");
        // The emitted quantity is colour times intensity (candela or lux):
        // its photometric value intensity * Y(colour), its chromaticity the colour's.
        toml::table t;
        const DVec3 pos(world * glm::dvec4(0, 0, 0, 1));
        const DVec3 dir = glm::dmat3(world) * DVec3(0, 0, -1);
        const auto colour = [&] {
            if (y > 0.0) t.insert_or_assign("color", color_array(r, g, b));
        };
        if (type == "point" || type == "spot") {
            t.insert_or_assign("type", type);
            t.insert_or_assign("position", vec3_array(pos));
            t.insert_or_assign("candela", std::max(0.0, intensity * y));
            colour();
            if (type == "spot") {
                const json& s = l.contains("spot") ? l["spot"] : json::object();
                const double outer = std::clamp(number_or(s, "outerConeAngle", kPiDouble / 4), 1e-4, kPiDouble / 2);
                const double inner = std::clamp(number_or(s, "innerConeAngle", 0.0), 0.0, outer);
                if (!(glm::length(dir) > 0.0)) return;
                t.insert_or_assign("direction", vec3_array(glm::normalize(dir)));
                t.insert_or_assign("cone_angle", 2.0 * outer * 180.0 / kPiDouble);
                t.insert_or_assign("falloff", (outer - inner) * 180.0 / kPiDouble);
            }
        } else if (type == "directional") {
            if (!(glm::length(dir) > 0.0)) return;
            t.insert_or_assign("type", "sun");
            t.insert_or_assign("direction", vec3_array(glm::normalize(dir)));
            t.insert_or_assign("angular_diameter", 0.0);
            t.insert_or_assign("illuminance", std::max(0.0, intensity * y));
            colour();
        } else {
            unsupported_.add("light type \"" + type + "\"", "\"" + name + "\"");
            return;
        }
        // The file's name for it, for output.light_groups.
        if (const std::string given = string_or(l, "name", ""); !given.empty()) t.insert_or_assign("name", given);
        lights_.push_back(std::move(t));
    }
};

}  // namespace

GltfImport import_gltf(const std::string& path, const std::string& temp_dir) {
    GltfImport out;
    Importer(path, temp_dir, out).run();
    return out;
}

}  // namespace caustica
