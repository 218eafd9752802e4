#include "core/io/scene_loader.h"

#include <algorithm>
#include <atomic>
#include <set>
#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <map>

#include "core/io/file_read.h"
#include "core/io/ies.h"
#include "core/io/image_io.h"
#include "core/io/mesh_io.h"
#include "core/io/gltf_import.h"
#include "core/io/pbrt_import.h"
#include "core/io/texture_store.h"
#include "core/io/toml_build.h"
#include "core/io/spectrum_csv.h"
#include "core/io/toml_reader.h"
#include "core/log.h"
#include "core/mesh_check.h"
#include "core/motion.h"
#include "core/photometry.h"
#include "core/spectral.h"

namespace caustica {

namespace {

namespace fs = std::filesystem;

struct ImportedGltf;

struct LoadContext {
    std::string base_dir;
    std::map<std::string, uint32_t> material_ids;
    Scene* scene = nullptr;
    std::shared_ptr<TextureStore> textures;  // made at the first texture
    // Materials an [[import]] added, by scene name: the glTF file they came
    // from (a second import of the same file shares them).
    std::map<std::string, std::string> imported_materials;
    // glTF files read so far, by canonical path: each is read once.
    std::map<std::string, std::shared_ptr<const ImportedGltf>> gltf_files;
    // [meshes]: the meshes instances share, by name, with where each came
    // from (for messages) and whether its glass check has run.
    struct SharedMesh {
        std::shared_ptr<const MeshGeometry> mesh;
        InstanceGeometry::Extent extent;
        std::string where;
        bool glass_checked = false;
    };
    std::map<std::string, SharedMesh> meshes;
    // A glTF file rendered as the scene itself (load_gltf_scene): its one
    // import's keys are the file's own, without the `import[0].` of a
    // scene's list.
    bool whole_gltf = false;
    // Where each infinite light was given (by its index in scene.lights):
    // its power, checked once the scene's bounds are known, is reported
    // there.
    struct Origin {
        std::string file;
        int line = 0;
        std::string key;
    };
    std::map<size_t, Origin> infinite_origins;
    // Where a generated scene's key came from (a pbrt-v4 file's directive),
    // for the messages that are not errors (errors are placed by the
    // caller); null for a scene file of its own.
    std::function<std::optional<Origin>(const std::string& key)> origin_of;
};

// ---- numbers ----------------------------------------------------------------
//
// Every number of a scene ends up in single precision, and every one is
// converted here, with a check, so that none overflows to infinity, flushes
// to zero or turns into a NaN on the way (the TOML getters check finiteness
// in double only).
//
// Coordinates are bounded by kMaxCoordinate. The highest power of the
// coordinates that the renderer computes in single precision is the cube in
// the ray engine's watertight triangle and quad test (Embree's Pluecker test:
// dot(v0 - o, cross(e0, e1)), each factor a difference of two points): at
// most 96 kMaxCoordinate^3 ~ 1e38, below FLT_MAX ~ 3.4e38; squared distances
// (light sampling) stay below 1e25. The bound is far inside the ray engine's
// own limit on ray origins (1.8e19). Lengths (radii, heights, apertures,
// focus distances) lie in [kMinLength, kMaxCoordinate], so that their squares
// and inverse squares (areas, densities) are normal floats.
constexpr double kMaxCoordinate = 1e12;
constexpr double kMinLength = 1e-12;
constexpr double kMaxFloat = std::numeric_limits<float>::max();

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

const std::string kCoordinateRange = "within +-" + number_text(kMaxCoordinate);

// A number of any meaning that becomes a float: representable.
float to_float(const TomlTable& t, std::string_view key, double v) {
    if (!(std::abs(v) <= kMaxFloat)) {
        t.fail(key, "must be at most 3.4e38 in magnitude (a float)");
    }
    return static_cast<float>(v);
}

// A scalar in [lo, hi], narrowed after the check.
float float_in(const TomlTable& t, std::string_view key, double fallback, double lo, double hi) {
    const double v = t.number(key, fallback);
    if (!(v >= lo && v <= hi)) {
        t.fail(key, "must be in [" + number_text(lo) + ", " + number_text(hi) + "]");
    }
    return to_float(t, key, v);
}

// Three numbers in double, finite (toml_reader's number_list).
std::optional<DVec3> dvec3(const TomlTable& t, std::string_view key) {
    if (!t.has(key)) {
        t.accept(key);
        return std::nullopt;
    }
    const auto v = t.number_list(key);
    if (v.size() != 3) t.fail(key, "expected 3 numbers, found " + std::to_string(v.size()));
    return DVec3(v[0], v[1], v[2]);
}

// A point of the scene, `after` saying what moved it there (" after the
// transform", or "").
Vec3 checked_point(const TomlTable& t, std::string_view key, const DVec3& p,
                   const std::string& after = "") {
    for (int i = 0; i < 3; ++i) {
        if (!(std::abs(p[i]) <= kMaxCoordinate)) {
            t.fail(key, "coordinates must be " + kCoordinateRange + after + " (found " +
                            number_text(p[i]) + ")");
        }
    }
    return Vec3(p);
}

Vec3 required_point(const TomlTable& t, std::string_view key) {
    const auto p = dvec3(t, key);
    if (!p) t.fail(key, "is required (an array of 3 numbers)");
    return checked_point(t, key, *p);
}

// A length, in [kMinLength, kMaxCoordinate] (checked in double, so that the
// bounds themselves pass); `after` as for checked_point.
float checked_length(const TomlTable& t, std::string_view key, double v,
                     const std::string& after = "") {
    if (!(v > 0.0)) t.fail(key, "must be > 0");
    if (!(v >= kMinLength && v <= kMaxCoordinate)) {
        t.fail(key, "must be in [" + number_text(kMinLength) + ", " + number_text(kMaxCoordinate) +
                        "]" + after + " (found " + number_text(v) + ")");
    }
    return static_cast<float>(v);
}

double positive(const TomlTable& t, std::string_view key) {
    const double v = t.required_number(key);
    checked_length(t, key, v);
    return v;
}

// The unit vector along v in double, without overflow or underflow of its
// squared length (v is rescaled by its largest component first); nullopt
// for the zero vector.
std::optional<DVec3> safe_normalize(const DVec3& v) {
    const double m = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    if (!(m > 0.0) || !std::isfinite(m)) return std::nullopt;
    return glm::normalize(v / m);
}

Vec3 unit_vector(const TomlTable& t, std::string_view key, Vec3 fallback) {
    const DVec3 v = dvec3(t, key).value_or(DVec3(fallback));
    const auto n = safe_normalize(v);
    if (!n) t.fail(key, "must not be the zero vector");
    return Vec3(*n);
}

// A colour or other per-channel quantity: representable in single precision.
std::optional<Color> float_color(const TomlTable& t, std::string_view key) {
    const auto c = t.color(key);
    if (c && !c->is_finite()) {
        t.fail(key, "must be at most 3.4e38 in magnitude (a float)");
    }
    return c;
}

Color float_color(const TomlTable& t, std::string_view key, Color fallback) {
    return float_color(t, key).value_or(fallback);
}

// An angle in degrees, reduced to (-360, 360) in double before it becomes a
// float (whose cos and sin of a huge value are noise, of infinity NaN).
float angle_degrees(const TomlTable& t, std::string_view key, double fallback) {
    return static_cast<float>(std::fmod(t.number(key, fallback), 360.0));
}

// ---- camera -----------------------------------------------------------------

// A keyframe's time, in the shutter's [open, close], normalised to [0, 1];
// after the previous keyframe's (`previous`, normalised; < 0: the first).
double keyframe_time(const TomlTable& k, double open, double close, double previous) {
    const auto time = k.number("time");
    if (!time) k.fail("time", "is required (a keyframe's time, within the camera's shutter)");
    if (!std::isfinite(*time)) k.fail("time", "must be finite");
    if (*time < open || *time > close) {
        k.fail("time", "must be within the camera's shutter [" + number_text(open) + ", " + number_text(close) +
                           "] (found " + number_text(*time) + ")");
    }
    const double tau = (*time - open) / (close - open);
    if (previous >= 0.0 && !(tau > previous)) k.fail("time", "must be later than the keyframe before it");
    return tau;
}

// [camera] shutter = [open, close] and a moving camera's motion keyframes.
void parse_shutter(const TomlTable& t, Camera& c) {
    if (t.has("shutter")) {
        const auto v = t.number_list("shutter");
        if (v.size() != 2) t.fail("shutter", "expected [open, close]");
        if (!std::isfinite(v[0]) || !std::isfinite(v[1])) t.fail("shutter", "must be finite");
        if (!(v[1] >= v[0])) t.fail("shutter", "must close no earlier than it opens ([open, close])");
        if (v[1] > v[0] && !((v[1] - v[0]) / std::max(std::abs(v[0]), std::abs(v[1])) > 1e-6)) {
            t.fail("shutter", "is open too briefly for its times in single precision");
        }
        c.shutter_open = v[0];
        c.shutter_close = v[1];
    }
    if (!t.has("motion")) return;
    if (!c.has_shutter()) t.fail("motion", "a moving camera needs a shutter (shutter = [open, close], open < close)");
    const std::vector<TomlTable> keys = t.table_array("motion");
    if (keys.size() < 2) t.fail("motion", "give at least two keyframes (one gives no motion)");
    double previous = -1.0;
    for (const TomlTable& k : keys) {
        Camera::Key key;
        key.time = keyframe_time(k, c.shutter_open, c.shutter_close, previous);
        previous = key.time;
        key.position = required_point(k, "position");
        key.look_at = required_point(k, "look_at");
        const DVec3 forward = DVec3(key.look_at) - DVec3(key.position);
        if (!(glm::length(forward) >= kMinLength)) {
            k.fail("look_at", "must be at least " + number_text(kMinLength) + " from position");
        }
        if (glm::length(glm::cross(glm::normalize(forward), DVec3(c.up))) < 1e-6) {
            k.fail("look_at", "must not look along the camera's up");
        }
        k.finish();
        c.keys.push_back(key);
    }
    // Between keyframes too the camera must look somewhere and not along up.
    for (size_t i = 0; i + 1 < c.keys.size(); ++i) {
        for (int j = 1; j < 64; ++j) {
            const double f = j / 64.0;
            const DVec3 p = glm::mix(DVec3(c.keys[i].position), DVec3(c.keys[i + 1].position), f);
            const DVec3 l = glm::mix(DVec3(c.keys[i].look_at), DVec3(c.keys[i + 1].look_at), f);
            const double d = glm::length(l - p);
            if (!(d >= kMinLength) || glm::length(glm::cross((l - p) / d, DVec3(c.up))) < 1e-6) {
                t.fail("motion", "between keyframes " + std::to_string(i) + " and " + std::to_string(i + 1) +
                                     " the camera's position reaches its look_at or looks along up");
            }
        }
    }
}

Camera parse_camera(const TomlTable& t) {
    Camera c;
    c.position = required_point(t, "position");
    c.look_at = required_point(t, "look_at");
    c.up = unit_vector(t, "up", Vec3(0, 1, 0));
    const double fov_y = t.required_number("fov_y");
    if (!(fov_y > 0.0 && fov_y < 180.0)) t.fail("fov_y", "must be in (0, 180) degrees");
    c.fov_y = static_cast<float>(fov_y);
    const auto res = t.number_list("resolution");
    if (res.size() != 2) t.fail("resolution", "expected [width, height]");
    for (double r : res) {
        if (r < 1 || r > 32768 || r != std::floor(r)) {
            t.fail("resolution", "width and height must be whole numbers in [1, 32768]");
        }
    }
    c.width = static_cast<int>(res[0]);
    c.height = static_cast<int>(res[1]);
    const double lens_radius = t.number("lens_radius", 0.0);
    if (lens_radius < 0.0) t.fail("lens_radius", "must be >= 0");
    c.lens_radius = lens_radius == 0.0 ? 0.0f : checked_length(t, "lens_radius", lens_radius);
    // The frame as Camera::prepare computes it, in single precision.
    const Vec3 forward = c.look_at - c.position;
    const double distance = glm::length(DVec3(forward));
    if (distance == 0.0) t.fail("look_at", "must differ from position");
    if (distance < kMinLength) {
        t.fail("look_at", "must be at least " + number_text(kMinLength) + " from position");
    }
    if (glm::length(glm::cross(glm::normalize(DVec3(forward)), DVec3(c.up))) < 1e-6) {
        t.fail("up", "must not be parallel to the viewing direction");
    }
    c.focus_distance = checked_length(t, "focus_distance", t.number("focus_distance", distance));
    c.mirror = t.boolean("mirror", false);
    parse_shutter(t, c);
    t.finish();
    // Every derived quantity, and the rays through the film's corners and
    // the lens's rim, must be finite: the last word on what reaches the ray
    // engine from the camera.
    c.prepare();
    if (!(std::isfinite(c.tan_half_fov) && c.tan_half_fov > 0.0f)) {
        t.fail("fov_y",
               "must be in (0, 180) degrees, not so close to either end that its "
               "tangent is lost in single precision");
    }
    if (!is_finite(c.forward) || !is_finite(c.right) || !is_finite(c.true_up)) {
        t.fail("up", "gives no camera frame in single precision");
    }
    for (const Vec2 film :
         {Vec2(0.0f), Vec2(c.width, 0), Vec2(0, c.height), Vec2(c.width, c.height)}) {
        for (const Vec2 lens : {Vec2(0.0f), Vec2(kOneMinusEpsilon)}) {
            const Ray r = c.generate_ray(film, lens);
            if (!is_finite(r.o) || !is_finite(r.d)) {
                t.fail("position", "the camera's rays are not finite in single precision");
            }
        }
    }
    return c;
}

// ---- materials --------------------------------------------------------------

Color reflectance(const TomlTable& t, std::string_view key, Color fallback) {
    const Color c = float_color(t, key, fallback);
    if (c.has_negative()) t.fail(key, "must not be negative");
    if (c.max_component() > 1.0f) t.fail(key, "must not exceed 1 (energy conservation)");
    return c;
}

// Limits of the material parameters. A Phong lobe narrower than exponent
// 1e6 (about 0.1 degree) is below the angular resolution of single-precision
// directions near the lobe's axis, and (n + 2) / (2 pi) cos^n must stay
// finite. An index of refraction below 0.1 or above 10, and a complex index
// beyond 1000, are no material; absorption is per scene unit of length, and
// 1 / kMinLength keeps sigma t finite over any distance of the scene.
constexpr double kMaxPhongExponent = 1e6;
constexpr double kMinIor = 0.1, kMaxIor = 10.0;
constexpr float kMaxConductorIor = 1000.0f;
constexpr float kMaxAbsorption = static_cast<float>(1.0 / kMinLength);

// A dielectric's index as a function of wavelength: exactly one of `ior`
// (with `abbe`, the Abbe number V_d, when it disperses: ior is then n_d),
// `glass` (a name of the catalogue, core/dispersion.h), `sellmeier` = { B =
// [..], C = [..] } (C in um^2) or `cauchy` = { A = .., B = .. } (B in um^2).
// nullopt for a constant index, which `ior` alone gives.
std::optional<Dispersion> parse_dispersion(const TomlTable& t) {
    const int given = (t.has("ior") || t.has("abbe")) + t.has("glass") + t.has("sellmeier") + t.has("cauchy");
    if (given > 1) {
        t.fail(t.has("glass") ? "glass" : (t.has("sellmeier") ? "sellmeier" : "cauchy"),
               "give one of ior (with abbe), glass, sellmeier, cauchy");
    }
    std::optional<Dispersion> d;
    std::string key;
    if (const auto name = t.string("glass")) {
        d = named_glass(*name);
        if (!d) {
            std::string names;
            for (const std::string& n : glass_names()) names += (names.empty() ? "" : ", ") + n;
            t.fail("glass", "unknown glass \"" + *name + "\"; the catalogue has " + names);
        }
        key = "glass";
    } else if (const auto sm = t.table("sellmeier")) {
        const std::vector<double> B = sm->number_list("B"), C = sm->number_list("C");
        if (B.empty() || B.size() > 4 || B.size() != C.size()) {
            sm->fail(B.empty() || B.size() > 4 ? "B" : "C",
                     "B and C need the same number of terms, 1 to 4");
        }
        std::array<double, 4> b{}, c{};
        for (size_t i = 0; i < B.size(); ++i) {
            b[i] = B[i];
            c[i] = C[i];
        }
        sm->finish();
        d = Dispersion::sellmeier(b, c);
        key = "sellmeier";
    } else if (const auto ca = t.table("cauchy")) {
        const double A = ca->required_number("A"), B = ca->number("B", 0.0);
        ca->finish();
        d = Dispersion::cauchy(A, B);
        key = "cauchy";
    } else if (t.has("abbe")) {
        const double n_d = t.number_in("ior", 1.5, kMinIor, kMaxIor);
        const double V = t.number("abbe", 0.0);
        if (!(V == 0.0 || (V >= 1.0 && V <= 1000.0))) t.fail("abbe", "must be 0 (no dispersion) or in [1, 1000]");
        d = Dispersion::abbe(n_d, V);
        key = "abbe";
    } else {
        return std::nullopt;
    }
    // problem() has checked every nm for a finite index of 1 or more; what
    // a material allows beyond that is its upper bound.
    if (const std::string why = d->problem(); !why.empty()) t.fail(key, why);
    for (double l = kVisibleMin; l <= kVisibleMax; l += 1.0) {
        const double n = d->ior(l);
        if (n > kMaxIor) {
            t.fail(key, "the index must not exceed 10 over 360-830 nm (it is " + number_text(n) + " at " +
                            number_text(l) + " nm)");
        }
    }
    return d;
}

// The file a scene key names (a required string), relative to the scene's
// folder unless absolute.
fs::path input_path(const TomlTable& t, std::string_view key, const LoadContext& ctx) {
    const std::string rel = t.required_string(key);
    return fs::path(rel).is_absolute() ? fs::path(rel) : fs::path(ctx.base_dir) / rel;
}

// Whether a file the scene names exists; a name the system cannot look up
// (too long, a component not a folder) is an error naming the key (the
// throwing fs::exists escaped as a filesystem error, found fuzzing).
bool named_file_exists(const TomlTable& t, std::string_view key, const fs::path& p) {
    std::error_code ec;
    const bool found = fs::exists(p, ec);
    if (ec && ec != std::errc::no_such_file_or_directory) t.fail(key, p.string() + ": " + ec.message());
    return found;
}

// A textured parameter: `key = { texture = "file", scale = 1 or [r, g, b],
// uv_scale = [su, sv], uv_offset = [ou, ov], wrap = "repeat" | "clamp" |
// "mirror", encoding = "auto" | "srgb" | "linear" }`. Returns the
// texture's average times scale (what the planner and diagnostics see).
Color parse_texture_ref(const TomlTable& owner, std::string_view key, LoadContext& ctx, TextureRef* ref,
                        bool reflectance_scale) {
    const TomlTable t = *owner.table(key);
    const fs::path p = input_path(t, "texture", ctx);
    if (!named_file_exists(t, "texture", p)) t.fail("texture", "texture file not found: " + p.string());
    const std::string wrap = t.choice("wrap", "repeat", {"repeat", "clamp", "mirror"});
    const std::string encoding = t.choice("encoding", "auto", {"auto", "srgb", "linear"});
    ref->scale = float_color(t, "scale", Color(1.0f));
    if (ref->scale.has_negative()) t.fail("scale", "must not be negative");
    if (reflectance_scale && ref->scale.max_component() > 1.0f) t.fail("scale", "must not exceed 1 for a reflectance");
    if (t.has("uv_scale")) {
        const auto v = t.number_list("uv_scale");
        if (v.size() != 2 || !(std::abs(v[0]) > 0 && std::abs(v[0]) < 1e6 && std::abs(v[1]) > 0 && std::abs(v[1]) < 1e6)) {
            t.fail("uv_scale", "expected [su, sv], each non-zero and within 10^6");
        }
        ref->uv_scale = Vec2(float(v[0]), float(v[1]));
    }
    if (t.has("uv_offset")) {
        const auto v = t.number_list("uv_offset");
        if (v.size() != 2 || !(std::abs(v[0]) < 1e6 && std::abs(v[1]) < 1e6)) t.fail("uv_offset", "expected [ou, ov] within 10^6");
        ref->uv_offset = Vec2(float(v[0]), float(v[1]));
    }
    t.finish();
    if (!ctx.textures) ctx.textures = std::make_shared<TextureStore>();
    try {
        ref->texture = static_cast<int32_t>(ctx.textures->add(
            p.string(),
            encoding == "srgb" ? TextureStore::Encoding::Srgb
                               : encoding == "linear" ? TextureStore::Encoding::Linear : TextureStore::Encoding::Auto,
            wrap == "clamp" ? TextureStore::Wrap::Clamp
                            : wrap == "mirror" ? TextureStore::Wrap::Mirror : TextureStore::Wrap::Repeat));
    } catch (const std::exception& e) {
        t.fail("texture", e.what());
    }
    // The coarsest level: the image's average.
    return ctx.textures->lookup(static_cast<uint32_t>(ref->texture), Vec2(0.5f), 1e6f) * ref->scale;
}

// A reflectance that may be textured.
Color textured_reflectance(const TomlTable& t, std::string_view key, Color fallback, LoadContext& ctx, TextureRef* ref) {
    if (!t.holds_table(key)) return reflectance(t, key, fallback);
    const Color avg = parse_texture_ref(t, key, ctx, ref, true);
    return Color(clamp01(avg.r), clamp01(avg.g), clamp01(avg.b));
}

Material parse_material(const TomlTable& t, std::optional<Dispersion>* dispersion, LoadContext& ctx,
                        MaterialTextures* tex) {
    const std::string type =
        t.choice("type", "", {"diffuse", "phong", "mirror", "conductor", "dielectric"});
    Material m;
    if (type == "diffuse") {
        m = DiffuseBsdf{textured_reflectance(t, "albedo", Color(0.5f), ctx, &tex->a)};
    } else if (type == "phong") {
        PhongBsdf p;
        p.kd = textured_reflectance(t, "diffuse", Color(0.5f), ctx, &tex->a);
        p.ks = textured_reflectance(t, "specular", Color(0.2f), ctx, &tex->b);
        if (t.holds_table("exponent")) {
            p.exponent = std::clamp(parse_texture_ref(t, "exponent", ctx, &tex->exponent, false).luminance(), 0.0f,
                                    float(kMaxPhongExponent));
        } else {
            p.exponent = float_in(t, "exponent", 20.0, 0.0, kMaxPhongExponent);
        }
        // Textured: each lookup is scaled back to kd + ks <= 1 (Scene::textured_material).
        if (!tex->any() && (p.kd + p.ks).max_component() > 1.0f) {
            t.fail("specular", "diffuse + specular must not exceed 1 per channel");
        }
        m = p;
    } else if (type == "mirror") {
        m = MirrorBsdf{reflectance(t, "reflectance", Color(1.0f))};
    } else if (type == "conductor") {
        ConductorBsdf c;
        const int given = t.has("metal") + t.has("reflectance") + (t.has("eta") || t.has("k"));
        if (given != 1) t.fail("type", "a conductor needs exactly one of metal, reflectance, or eta + k");
        if (const auto metal = t.string("metal")) {
            if (!named_metal(*metal, &c.eta, &c.k)) {
                t.fail("metal", "unknown metal \"" + *metal +
                                    "\"; expected gold, silver, copper or aluminium");
            }
        } else if (t.has("reflectance")) {
            const Color R = reflectance(t, "reflectance", Color(0.9f));
            if (R.max_component() >= 1.0f) t.fail("reflectance", "must be below 1 (use a mirror)");
            conductor_from_reflectance(R, &c.eta, &c.k);
        } else {
            const auto eta = float_color(t, "eta");
            const auto k = float_color(t, "k");
            if (!eta || !k) t.fail(eta ? "k" : "eta", "eta and k are both required");
            if (eta->has_negative() || k->has_negative()) t.fail("eta", "eta and k must be >= 0");
            if (eta->max_component() > kMaxConductorIor) t.fail("eta", "must not exceed 1000");
            if (k->max_component() > kMaxConductorIor) t.fail("k", "must not exceed 1000");
            for (int i = 0; i < 3; ++i) {
                if ((*eta)[i] == 0.0f && (*k)[i] == 0.0f) {
                    t.fail("eta",
                           "eta and k must not both be 0 in a channel (no Fresnel "
                           "reflectance is defined there)");
                }
            }
            c.eta = *eta;
            c.k = *k;
        }
        m = c;
    } else {
        DielectricBsdf d;
        *dispersion = parse_dispersion(t);
        // RGB rendering refracts every wavelength by the index at the d line.
        d.eta = *dispersion ? static_cast<float>((*dispersion)->ior(kLineD))
                            : float_in(t, "ior", 1.5, kMinIor, kMaxIor);
        if (*dispersion && !(*dispersion)->dispersive()) dispersion->reset();
        d.absorption = float_color(t, "absorption", Color(0.0f));
        if (d.absorption.has_negative()) t.fail("absorption", "must not be negative");
        if (d.absorption.max_component() > kMaxAbsorption) {
            t.fail("absorption",
                   "must not exceed " + number_text(kMaxAbsorption) + " per scene unit of length");
        }
        m = d;
    }
    t.finish();
    return m;
}

// ---- transforms -------------------------------------------------------------

// In double precision; the points it makes are checked (checked_point) before
// they become floats.
struct Transform {
    glm::dmat4 m{1.0};
    glm::dmat3 normal_matrix{1.0};  // inverse transpose of the linear part
    bool identity = true;
    DVec3 point(const DVec3& p) const { return DVec3(m * glm::dvec4(p, 1.0)); }
    DVec3 vector(const DVec3& v) const { return glm::dmat3(m) * v; }
    // The unit normal, or zero for a zero normal.
    Vec3 normal(const Vec3& n) const {
        return Vec3(safe_normalize(normal_matrix * DVec3(n)).value_or(DVec3(0.0)));
    }
    // The uniform scale factor of a similarity transform, or nullopt.
    std::optional<double> uniform_scale() const { return similarity_scale(glm::dmat3(m)); }
};

// Scale factors (the lengths of the linear part's columns) are bounded like
// lengths, relative to 1, and the linear part must not flatten space: its
// determinant against the product of the column lengths (1 for a similarity,
// 0 for a singular matrix) at least 1e-9. So mesh normals (inverse
// transpose) and scaled radii stay finite.
constexpr double kMinScale = kMinLength, kMaxScale = 1.0 / kMinLength;
constexpr double kMinSkew = 1e-9;

// `which` names the placement in messages (" (instance 3)"), or is empty.
void check_linear_part(const TomlTable& t, std::string_view key, Transform& tr, const std::string& which = "") {
    const glm::dmat3 a(tr.m);
    double product = 1.0;
    for (int c = 0; c < 3; ++c) {
        const double s = glm::length(a[c]);
        if (!(s >= kMinScale && s <= kMaxScale)) {
            t.fail(key, "scale factors must be in [" + number_text(kMinScale) + ", " +
                            number_text(kMaxScale) + "] (found " + number_text(s) + which + ")");
        }
        product *= s;
    }
    if (!(std::abs(glm::determinant(a)) >= kMinSkew * product)) {
        t.fail(key, "the transform is singular (it flattens the shape)" + which);
    }
    tr.normal_matrix = glm::transpose(glm::inverse(a));
}

Transform parse_transform(const TomlTable& t) {
    Transform tr;
    tr.identity = false;
    std::string_view linear_key = "matrix";
    if (t.has("matrix")) {
        const auto v = t.number_list("matrix");
        if (v.size() != 16) t.fail("matrix", "expected 16 numbers (4x4, row by row)");
        for (int r = 0; r < 4; ++r) {
            for (int c = 0; c < 4; ++c) tr.m[c][r] = v[4 * r + c];
        }
        if (v[12] != 0 || v[13] != 0 || v[14] != 0 || v[15] != 1) {
            t.fail("matrix", "the last row must be [0, 0, 0, 1] (affine transforms only)");
        }
        if (t.has("translate") || t.has("rotate") || t.has("scale")) {
            t.fail("matrix", "give either matrix or translate/rotate/scale, not both");
        }
    } else {
        glm::dmat4 s(1.0), r(1.0), tt(1.0);
        linear_key = t.has("scale") ? "scale" : "rotate";
        if (t.has("scale")) {
            DVec3 sc(1.0);
            if (const auto c = t.color("scale")) sc = DVec3(c->r, c->g, c->b);
            if (sc.x == 0 || sc.y == 0 || sc.z == 0) t.fail("scale", "must not be zero");
            s = glm::scale(glm::dmat4(1.0), sc);
        }
        if (t.has("rotate")) {
            const auto v = t.number_list("rotate");
            if (v.size() != 4) t.fail("rotate", "expected [angle_degrees, axis_x, axis_y, axis_z]");
            const auto axis = safe_normalize(DVec3(v[1], v[2], v[3]));
            if (!axis) t.fail("rotate", "the axis must not be zero");
            r = glm::rotate(glm::dmat4(1.0), glm::radians(std::fmod(v[0], 360.0)), *axis);
        }
        if (const auto v = dvec3(t, "translate")) {
            for (int i = 0; i < 3; ++i) {
                if (!(std::abs((*v)[i]) <= kMaxCoordinate)) {
                    t.fail("translate", "must be " + kCoordinateRange);
                }
            }
            tt = glm::translate(glm::dmat4(1.0), *v);
        }
        tr.m = tt * r * s;
    }
    check_linear_part(t, linear_key, tr);
    t.finish();
    return tr;
}

// ---- shapes -----------------------------------------------------------------

const std::string kAfterTransform = " after the transform";

Vec3 transformed_point(const TomlTable& t, std::string_view key, const Transform& tr) {
    const auto p = dvec3(t, key);
    if (!p) t.fail(key, "is required (an array of 3 numbers)");
    checked_point(t, key, *p);
    return checked_point(t, key, tr.point(*p), tr.identity ? "" : kAfterTransform);
}

float scaled_length(const TomlTable& t, std::string_view key, const Transform& tr) {
    const auto s = tr.uniform_scale();
    if (!s) t.fail("transform", "analytic shapes take only rotation, translation and uniform scale");
    const double r = positive(t, key);
    return checked_length(t, key, r * *s, tr.identity ? "" : kAfterTransform);
}

// A mesh given in the scene file itself: `positions` (x, y, z per vertex),
// `indices` (three per triangle), optional `normals` (per vertex) and `uvs`
// (u, v per vertex), all flat lists of numbers; checked as a mesh file's are.
TriangleMeshData inline_mesh(const TomlTable& t) {
    TriangleMeshData m;
    const std::vector<double> p = t.number_list("positions");
    if (p.empty() || p.size() % 3 != 0) t.fail("positions", "expected x, y, z for each vertex (a multiple of 3 numbers)");
    const size_t n = p.size() / 3;
    if (n > (size_t(1) << 31)) t.fail("positions", "too many vertices");
    for (size_t i = 0; i < n; ++i) {
        const DVec3 v(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
        for (int k = 0; k < 3; ++k) {
            if (!(std::abs(v[k]) <= kMaxCoordinate)) {
                t.fail("positions", "vertex " + std::to_string(i) + " is not finite or lies outside +-" +
                                        number_text(kMaxCoordinate));
            }
        }
        m.positions.push_back(Vec3(v));
    }
    const std::vector<double> idx = t.number_list("indices");
    if (idx.empty() || idx.size() % 3 != 0) t.fail("indices", "expected three vertex indices per triangle");
    for (size_t i = 0; i < idx.size(); i += 3) {
        uint32_t v[3];
        for (int k = 0; k < 3; ++k) {
            const double x = idx[i + k];
            if (!(x >= 0 && x < double(n) && x == std::floor(x))) {
                t.fail("indices", "index " + number_text(x) + " (triangle " + std::to_string(i / 3) +
                                      ") is not a vertex: expected a whole number in [0, " +
                                      std::to_string(n - 1) + "]");
            }
            v[k] = static_cast<uint32_t>(x);
        }
        if (is_degenerate(m.positions, v[0], v[1], v[2])) {
            ++m.dropped_degenerate;
            continue;
        }
        m.indices.insert(m.indices.end(), v, v + 3);
    }
    if (m.indices.empty()) t.fail("indices", "every triangle is degenerate (repeated vertex or zero area)");
    if (t.has("normals")) {
        const std::vector<double> q = t.number_list("normals");
        if (q.size() != p.size()) t.fail("normals", "expected one normal (3 numbers) per vertex");
        for (size_t i = 0; i < n; ++i) {
            const auto u = safe_normalize(DVec3(q[3 * i], q[3 * i + 1], q[3 * i + 2]));
            if (!u) t.fail("normals", "normal " + std::to_string(i) + " is zero or not finite");
            m.normals.push_back(Vec3(*u));
        }
    }
    if (t.has("uvs")) {
        const std::vector<double> q = t.number_list("uvs");
        if (q.size() != 2 * n) t.fail("uvs", "expected u, v (2 numbers) per vertex");
        for (size_t i = 0; i < n; ++i) {
            if (!(std::abs(q[2 * i]) < 1e30 && std::abs(q[2 * i + 1]) < 1e30)) t.fail("uvs", "not finite");
            m.uvs.emplace_back(float(q[2 * i]), float(q[2 * i + 1]));
        }
    }
    return m;
}

MeshGeometry load_mesh_shape(const TomlTable& t, const LoadContext& ctx, const Transform& tr) {
    if (t.has("file") && t.has("positions")) t.fail("positions", "give file or positions and indices, not both");
    const bool inline_data = t.has("positions") || t.has("indices");
    const fs::path p = inline_data ? fs::path(t.file_of(t.has("positions") ? "positions" : "indices"))
                                   : input_path(t, "file", ctx);
    if (!inline_data && !named_file_exists(t, "file", p)) t.fail("file", "mesh file not found: " + p.string());
    TriangleMeshData data;
    if (inline_data) {
        data = inline_mesh(t);
    } else {
        try {
            data = load_mesh(p.string());
        } catch (const InputError& e) {
            t.fail("file", e.what());
        }
    }
    MeshGeometry m;
    m.positions = std::move(data.positions);
    m.normals = std::move(data.normals);
    m.uvs = std::move(data.uvs);
    m.indices = std::move(data.indices);
    // Every vertex, where the transform puts it, must be a scene point.
    const std::string_view key = tr.identity ? "file" : "transform";
    for (size_t i = 0; i < m.positions.size(); ++i) {
        const DVec3 q = tr.point(DVec3(m.positions[i]));
        for (int k = 0; k < 3; ++k) {
            if (!(std::abs(q[k]) <= kMaxCoordinate)) {
                t.fail(key, p.string() + ": vertex " + std::to_string(i) + " lies outside +-" +
                                number_text(kMaxCoordinate) + (tr.identity ? "" : kAfterTransform) +
                                " (coordinate " + number_text(q[k]) + ")");
            }
        }
        m.positions[i] = Vec3(q);
    }
    if (!tr.identity) {
        for (Vec3& n : m.normals) n = tr.normal(n);
        // A mirroring transform flips the winding: restore counter-clockwise.
        if (glm::determinant(glm::dmat3(tr.m)) < 0.0) reverse_winding(m.indices);
    }
    // The side a triangle faces (an emitter's, a dielectric's outside): its
    // counter-clockwise one, or where `winding = "normals"` the side of the
    // mean of its vertex normals (a mesh without normals keeps its winding);
    // `reverse` then turns the whole surface inside out, normals too.
    const std::string winding = t.choice("winding", "counter-clockwise", {"counter-clockwise", "normals"});
    if (winding == "normals" && !m.normals.empty()) {
        for (size_t i = 0; i < m.indices.size(); i += 3) {
            const uint32_t a = m.indices[i], b = m.indices[i + 1], c = m.indices[i + 2];
            const DVec3 pa(m.positions[a]), pb(m.positions[b]), pc(m.positions[c]);
            const DVec3 mean = DVec3(m.normals[a]) + DVec3(m.normals[b]) + DVec3(m.normals[c]);
            if (glm::dot(glm::cross(pb - pa, pc - pa), mean) < 0.0) std::swap(m.indices[i + 1], m.indices[i + 2]);
        }
    }
    if (t.boolean("reverse", false)) {
        reverse_winding(m.indices);
        for (Vec3& n : m.normals) n = -n;
    }
    m.finalize();
    return m;
}

// A glass mesh must be a closed, outward-oriented surface without doubled
// triangles (core/mesh_check.h); each kind of problem is one warning line
// naming the file. Other materials scatter alike on both sides and are not
// checked.
void warn_about_glass_mesh(const MeshGeometry& m, const std::string& path,
                           const std::string& material) {
    const MeshTopology topology = analyse_mesh_topology(m.positions, m.indices);
    for (const std::string& problem : dielectric_mesh_problems(topology)) {
        log_warning(path + ": glass mesh (dielectric material \"" + material + "\") " + problem);
    }
}

// A quad is two triangles, (v0, v1, v3) and (v2, v3, v1), and its area and
// sampling assume they do not overlap: the four vertices must lie in one
// plane and form a convex outline in their order (a bowtie, whose edges
// cross, or a dart with a reflex corner, has triangles that overlap or stick
// out). Checked in double on the single-precision vertices the renderer uses.
QuadGeometry checked_quad(const TomlTable& t, const Vec3 (&v)[4]) {
    const DVec3 p[4] = {DVec3(v[0]), DVec3(v[1]), DVec3(v[2]), DVec3(v[3])};
    const DVec3 n = glm::cross(p[1] - p[0], p[3] - p[0]);
    const DVec3 d = p[2] - p[0];
    const double n_len = glm::length(n), size = glm::length(d);
    if (!(n_len > 0.0) || glm::length(glm::cross(Vec3(v[1] - v[0]), Vec3(v[3] - v[0]))) == 0.0f) {
        t.fail("vertices", "the quad is degenerate (zero area)");
    }
    if (std::abs(glm::dot(n / n_len, d)) > 1e-4 * size) {
        t.fail("vertices", "the 4 vertices must lie in one plane");
    }
    for (int i = 0; i < 4; ++i) {
        const DVec3 a = p[(i + 1) % 4] - p[i], b = p[(i + 2) % 4] - p[(i + 1) % 4];
        if (glm::dot(glm::cross(a, b), n) < -1e-6 * glm::length(a) * glm::length(b) * n_len) {
            t.fail("vertices", "the quad is not convex (vertex " + std::to_string((i + 1) % 4) +
                                   " is a reflex corner, or two edges cross); give the vertices "
                                   "in order around the outline");
        }
    }
    return QuadGeometry::make(v[0], v[1], v[2], v[3]);
}

// Parses one [[shapes]] entry into one or more shapes (a capped cylinder
// becomes the side plus two disks).
std::vector<ShapeGeometry> parse_geometry(const TomlTable& t, const std::string& type,
                                          const LoadContext& ctx) {
    Transform tr;
    if (const auto tt = t.table("transform")) tr = parse_transform(*tt);
    const std::string after = tr.identity ? "" : kAfterTransform;
    std::vector<ShapeGeometry> out;
    if (type == "sphere") {
        SphereGeometry s;
        s.center = transformed_point(t, "center", tr);
        s.radius = scaled_length(t, "radius", tr);
        out.push_back(s);
    } else if (type == "quad") {
        const auto v = t.vec3_list("vertices");
        if (v.size() != 4) t.fail("vertices", "a quad needs exactly 4 vertices");
        Vec3 p[4];
        for (int i = 0; i < 4; ++i) {
            checked_point(t, "vertices", DVec3(v[i]));
            p[i] = checked_point(t, "vertices", tr.point(DVec3(v[i])), after);
        }
        out.push_back(checked_quad(t, p));
    } else if (type == "disk") {
        DiskGeometry d;
        d.center = transformed_point(t, "center", tr);
        d.normal = tr.normal(unit_vector(t, "normal", Vec3(0, 1, 0)));
        d.radius = scaled_length(t, "radius", tr);
        out.push_back(d);
    } else if (type == "cylinder") {
        CylinderGeometry c;
        c.base = transformed_point(t, "base", tr);
        c.axis = Vec3(*safe_normalize(tr.vector(DVec3(unit_vector(t, "axis", Vec3(0, 1, 0))))));
        c.radius = scaled_length(t, "radius", tr);
        c.height = scaled_length(t, "height", tr);
        checked_point(t, "height", DVec3(c.base) + double(c.height) * DVec3(c.axis), after);
        const std::string caps = t.choice("caps", "none", {"none", "both", "top", "bottom"});
        out.push_back(c);
        if (caps == "both" || caps == "bottom") out.push_back(DiskGeometry{c.base, -c.axis, c.radius});
        if (caps == "both" || caps == "top") {
            out.push_back(DiskGeometry{c.base + c.height * c.axis, c.axis, c.radius});
        }
    } else {
        out.push_back(load_mesh_shape(t, ctx, tr));
    }
    return out;
}

// ---- light power ------------------------------------------------------------

// The key of an emitter or light table that sets its power: the one given
// of `keys` (exactly one is, checked before).
std::string_view given_key(const TomlTable& t, std::initializer_list<std::string_view> keys) {
    for (std::string_view k : keys) {
        if (t.has(k)) return k;
    }
    return *keys.begin();
}

// A photometric quantity's colour must have a luminance to carry it.
void warn_if_colour_is_dark(const TomlTable& t, std::string_view photometric_key) {
    if (!t.has(photometric_key) || !t.has("color")) return;
    if (float_color(t, "color", Color(1.0f)).luminance() > 0.0f) return;
    log_warning(t.file_of("color") + ":" + std::to_string(t.line_of("color")) + ": " +
                t.key_path("color") + ": has no luminance, so the " + std::string(photometric_key) +
                " give no light; the light emits nothing");
}

// The light just made from `t`, whose power `key` sets: its power (and
// every quantity it derives from) must be finite in single precision.
void check_light_power(const TomlTable& t, std::string_view key, const Light& light,
                       const Scene& scene) {
    const Color power = light_power(light, scene.shapes);
    if (!power.is_finite()) {
        t.fail(key, "the light's power is not finite in single precision (" + power.to_string() +
                        " W); lower it or make the emitter larger");
    }
}

// ---- emission spectra -------------------------------------------------------

// The spectrum an emitter or light table gives instead of an RGB `color`:
// `temperature` (a blackbody, kelvin) or `spectrum` (a CIE illuminant by
// name, or a CSV file of `wavelength, value` lines relative to the scene).
struct GivenSpectrum {
    std::function<double(double)> f;
};

std::optional<GivenSpectrum> parse_emission_spectrum(const TomlTable& t, const std::string& base_dir) {
    if (t.has("temperature") && t.has("spectrum")) t.fail("spectrum", "give temperature or spectrum, not both");
    std::optional<GivenSpectrum> g;
    if (t.has("temperature")) {
        const double k = t.number_in("temperature", 6500.0, 500.0, 100000.0);
        g = GivenSpectrum{[k](double l) { return blackbody(k, l); }};
    } else if (const auto name = t.string("spectrum")) {
        if (const auto ill = cie_illuminant(*name)) {
            g = GivenSpectrum{[s = *ill](double l) { return s(l); }};
        } else if (fs::path(*name).extension() == ".csv") {
            const fs::path p = fs::path(*name).is_absolute() ? fs::path(*name) : fs::path(base_dir) / *name;
            if (!named_file_exists(t, "spectrum", p)) t.fail("spectrum", "spectrum file not found: " + p.string());
            MeasuredSpectrum m;
            try {
                m = load_spectrum_csv(p.string());
            } catch (const InputError& e) {
                t.fail("spectrum", e.what());
            }
            g = GivenSpectrum{[m = std::move(m)](double l) { return m(l); }};
        } else {
            std::string names;
            for (const std::string& n : cie_illuminant_names()) names += (names.empty() ? "" : ", ") + n;
            t.fail("spectrum", "\"" + *name + "\" is neither a CIE illuminant (" + names +
                                   ") nor a .csv file");
        }
    } else {
        return std::nullopt;
    }
    if (t.has("color")) t.fail("color", "give color or a spectrum (temperature, spectrum), not both");
    if (emitter_spectrum(g->f).empty()) {
        t.fail(t.has("temperature") ? "temperature" : "spectrum", "the spectrum has no visible light");
    }
    return g;
}

// The linear sRGB of spectrum g scaled to `integral` over 360-830 nm, with
// its luminance (what RGB rendering shows of a colour outside the sRGB
// gamut: clipped to it, at the same luminance).
Color spectrum_rgb(const GivenSpectrum& g, double integral) {
    const Color c = rgb_of_spectrum(g.f, integral);
    const Color clipped(std::max(0.0f, c.r), std::max(0.0f, c.g), std::max(0.0f, c.b));
    const float y = c.luminance(), yc = clipped.luminance();
    return yc > 0.0f && y > 0.0f ? clipped * (y / yc) : Color(0.0f);
}

// The colour of a radiometric key (RGB, or with a spectrum one number: its
// integral over 360-830 nm) and of the photometric keys' `color`.
Color radiometric_value(const TomlTable& t, std::string_view key, const std::optional<GivenSpectrum>& g) {
    if (!g) return *float_color(t, key);
    std::optional<double> v;
    try {
        v = t.number(key);
    } catch (const InputError&) {
        v.reset();
    }
    if (!v) t.fail(key, "with a spectrum (temperature, spectrum), give one number: the integral over 360-830 nm");
    if (*v < 0.0) t.fail(key, "must not be negative");
    return spectrum_rgb(*g, to_float(t, key, *v));
}

Color photometric_color(const TomlTable& t, const std::optional<GivenSpectrum>& g) {
    if (g) return spectrum_rgb(*g, 1.0);
    const Color c = float_color(t, "color", Color(1.0f));
    if (c.has_negative()) t.fail("color", "must not be negative");
    return c;
}

// The light just pushed takes spectrum g (else finalize upsamples its colour).
void set_light_spectrum(Scene& scene, const std::optional<GivenSpectrum>& g) {
    scene.light_spectra.resize(scene.lights.size());
    if (g) scene.light_spectra.back() = emitter_spectrum(g->f);
}

// Radiance of a uniform Lambertian emitter from radiance, power or lumens.
Color parse_emitter_radiance(const TomlTable& t, float area, bool two_sided,
                             const std::optional<GivenSpectrum>& spectrum) {
    const int given = t.has("radiance") + t.has("power") + t.has("lumens");
    if (given != 1) t.fail("radiance", "an emitter needs exactly one of radiance, power, lumens");
    const float projected = kPi * area * (two_sided ? 2.0f : 1.0f);  // Phi = L * pi * A
    Color L;
    if (t.has("radiance")) {
        L = radiometric_value(t, "radiance", spectrum);
    } else if (t.has("power")) {
        L = radiometric_value(t, "power", spectrum) / projected;
    } else {
        const float lm = to_float(t, "lumens", *t.number("lumens"));
        if (lm < 0.0f) t.fail("lumens", "must not be negative");
        L = photometric_to_radiometric(lm, photometric_color(t, spectrum)) / projected;
        warn_if_colour_is_dark(t, "lumens");
    }
    if (L.has_negative()) t.fail(t.has("radiance") ? "radiance" : "power", "must not be negative");
    if (!L.is_finite()) {
        t.fail(given_key(t, {"radiance", "power", "lumens"}),
               "the radiance is not finite in single precision; the emitter is too small for "
               "its power");
    }
    return L;
}

void add_emitter(const TomlTable& e, Scene& scene, uint32_t shape_index, LoadContext& ctx) {
    AreaLight l;
    l.shape = shape_index;
    l.two_sided = e.boolean("two_sided", false);
    const auto spectrum = parse_emission_spectrum(e, ctx.base_dir);
    if (e.holds_table("radiance")) {
        // A textured emitter: radiance = { texture = FILE, scale = ... }.
        if (spectrum) e.fail("radiance", "a textured emitter's colour is its texture's; give no spectrum or temperature");
        if (e.has("power") || e.has("lumens")) e.fail("radiance", "a textured emitter takes radiance only, not power or lumens");
        parse_texture_ref(e, "radiance", ctx, &l.texture, false);
        l.textures = ctx.textures.get();
        l.texture_average = ctx.textures->lookup(static_cast<uint32_t>(l.texture.texture), Vec2(0.5f), 1e6f);
        l.L = Color(1.0f);
        check_light_power(e, "radiance", l, scene);
        e.finish();
        scene.shapes[shape_index].light = static_cast<int32_t>(scene.lights.size());
        scene.lights.push_back(l);
        set_light_spectrum(scene, std::nullopt);
        return;
    }
    l.L = parse_emitter_radiance(e, shape_area(scene.shapes[shape_index].geometry), l.two_sided, spectrum);
    check_light_power(e, given_key(e, {"radiance", "power", "lumens"}), l, scene);
    e.finish();
    scene.shapes[shape_index].light = static_cast<int32_t>(scene.lights.size());
    scene.lights.push_back(l);
    set_light_spectrum(scene, spectrum);
}

// ---- instances --------------------------------------------------------------

// Shape indices are 32-bit, and Embree's geometry IDs below 2^31.
constexpr uint64_t kMaxShapes = uint64_t(1) << 30;
// Rings of rings of tiers...: more levels than this is a mistake.
constexpr size_t kMaxRepeatLevels = 8;

// [meshes.NAME]: a mesh that [[shapes]] of type "instance" place, by file
// or inline data (as a mesh shape's), with an optional `transform` of its
// own applied to its vertices once.
void parse_meshes(const TomlTable& t, LoadContext& ctx) {
    for (const std::string& name : t.keys()) {
        const TomlTable mt = *t.table(name);
        Transform tr;
        if (const auto tt = mt.table("transform")) tr = parse_transform(*tt);
        LoadContext::SharedMesh m;
        m.mesh = std::make_shared<const MeshGeometry>(load_mesh_shape(mt, ctx, tr));
        m.extent = InstanceGeometry::mesh_extent(*m.mesh);
        m.where = mt.has("file") ? input_path(mt, "file", ctx).string()
                                 : mt.file_of("positions") + ":" + std::to_string(mt.line_of("positions")) + ": meshes." + name;
        if (ctx.origin_of && !mt.has("file")) {
            if (const auto o = ctx.origin_of(mt.key_path("positions"))) {
                m.where = o->file + ":" + std::to_string(o->line) + ": meshes." + name;
            }
        }
        mt.finish();
        ctx.meshes[name] = std::move(m);
    }
}

// The transforms of an instance entry: `transform` (default identity), then
// each `repeat` ({ count, transform }, or an array of them, the first the
// innermost): instance (i0, i1, ...) is S1^i1 S0^i0 T for steps S. The
// count is checked against memory before any instance is made.
std::vector<glm::dmat4> instance_transforms(const TomlTable& t, const LoadContext& ctx,
                                            const MeshGeometry& mesh, const std::string& mesh_name,
                                            uint64_t name_bytes) {
    Transform base;
    if (const auto tt = t.table("transform")) base = parse_transform(*tt);
    std::vector<TomlTable> repeats;
    if (t.holds_table("repeat")) repeats.push_back(*t.table("repeat"));
    else repeats = t.table_array("repeat");
    if (repeats.size() > kMaxRepeatLevels) {
        t.fail("repeat", "at most " + std::to_string(kMaxRepeatLevels) + " nested repeats (found " +
                             std::to_string(repeats.size()) + ")");
    }
    struct Step {
        glm::dmat4 m;
        uint64_t count;
    };
    std::vector<Step> steps;
    uint64_t total = 1;
    bool beyond = false;  // the product passed 2^40
    for (const TomlTable& r : repeats) {
        if (!r.has("count")) r.fail("count", "is required (how many times to place the mesh, a whole number >= 1)");
        const int64_t count = r.integer_in("count", 1, 1, int64_t(1) << 40);
        const auto tt = r.table("transform");
        if (!tt) r.fail("transform", "is required (the step from one placement to the next)");
        steps.push_back({parse_transform(*tt).m, static_cast<uint64_t>(count)});
        r.finish();
        if (total > (uint64_t(1) << 40) / static_cast<uint64_t>(count)) beyond = true;
        total = beyond ? (uint64_t(1) << 41) : total * static_cast<uint64_t>(count);
    }
    const std::string_view key = repeats.empty() ? "mesh" : "repeat";
    const uint64_t shapes = ctx.scene->shapes.size();
    const uint64_t budget = input_memory_budget();
    const double instanced = static_cast<double>(total) * static_cast<double>(mesh.triangle_count());
    const auto describe = [&] {
        char buf[200];
        if (beyond) {
            std::snprintf(buf, sizeof buf, "more than 2^40 instances of mesh \"%s\" (%zu triangles each)",
                          mesh_name.c_str(), mesh.triangle_count());
        } else {
            std::snprintf(buf, sizeof buf, "%llu instances of mesh \"%s\" (%zu triangles: %.4g instanced triangles)",
                          static_cast<unsigned long long>(total), mesh_name.c_str(), mesh.triangle_count(), instanced);
        }
        return std::string(buf);
    };
    if (total + shapes > kMaxShapes) {
        t.fail(key, describe() + " would take the scene beyond " + std::to_string(kMaxShapes) + " shapes");
    }
    // Each instance holds a copy of the entry's name too.
    const uint64_t each = kInstanceBytes + name_bytes;
    if ((total + shapes) * each > budget) {
        char buf[160];
        std::snprintf(buf, sizeof buf, " would take %.1f GiB (%llu bytes each, with the scene's other shapes), more than the %.1f GiB a scene's input may take (half the physical memory)",
                      static_cast<double>((total + shapes) * each) / (1 << 30),
                      static_cast<unsigned long long>(each), static_cast<double>(budget) / (1 << 30));
        t.fail(key, describe() + buf);
    }
    std::vector<glm::dmat4> out;
    out.reserve(total);
    const auto place = [&](auto& self, size_t level, const glm::dmat4& left) -> void {
        if (level == 0) {
            out.push_back(left * base.m);
            return;
        }
        glm::dmat4 m = left;
        for (uint64_t i = 0; i < steps[level - 1].count; ++i) {
            self(self, level - 1, m);
            m = m * steps[level - 1].m;
        }
    };
    place(place, steps.size(), glm::dmat4(1.0));
    return out;
}

// A [[shapes]] entry of type "instance": `mesh` (a [meshes] name) placed by
// its transforms, each placement a shape of its own.
void parse_instances(const TomlTable& t, LoadContext& ctx, const std::string& name, uint32_t material) {
    const std::string mesh_name = t.required_string("mesh");
    const auto found = ctx.meshes.find(mesh_name);
    if (found == ctx.meshes.end()) {
        std::string names;
        for (const auto& [n, m] : ctx.meshes) names += (names.empty() ? "" : ", ") + ("\"" + n + "\"");
        t.fail("mesh", "no mesh named \"" + mesh_name + "\" in [meshes] (" +
                           (names.empty() ? std::string("the scene has none") : "it has " + names) + ")");
    }
    if (t.has("emitter")) t.fail("emitter", "an instance cannot emit light; make the emitter a shape of type \"mesh\"");
    LoadContext::SharedMesh& shared = found->second;
    if (!shared.glass_checked && std::holds_alternative<DielectricBsdf>(ctx.scene->materials[material])) {
        warn_about_glass_mesh(*shared.mesh, shared.where, ctx.scene->material_names[material]);
        shared.glass_checked = true;
    }
    const std::vector<glm::dmat4> placements = instance_transforms(t, ctx, *shared.mesh, mesh_name, name.size());
    const Bounds3& box = shared.extent.box;
    const std::string_view key = t.has("repeat") ? "repeat" : "transform";
    for (size_t k = 0; k < placements.size(); ++k) {
        const glm::dmat4& m = placements[k];
        const std::string which = placements.size() > 1 ? " (instance " + std::to_string(k) + ")" : "";
        // Each placement as parse_transform checks one, and its box's corners
        // (which hold every vertex) scene points.
        Transform tr;
        tr.m = m;
        check_linear_part(t, key, tr, which);
        for (int c = 0; c < 8; ++c) {
            const DVec3 q = tr.point(DVec3(box.corner(c)));
            for (int i = 0; i < 3; ++i) {
                if (!(std::abs(q[i]) <= kMaxCoordinate)) {
                    t.fail(key, "the mesh's bounds reach " + number_text(q[i]) + which + ", outside +-" +
                                    number_text(kMaxCoordinate));
                }
            }
        }
        ctx.scene->shapes.push_back(Shape{name, InstanceGeometry::make(shared.mesh, m, shared.extent), material, -1});
    }
}

// A shape's [shapes.motion]: its keyframes over the camera's shutter
// (core/motion.h).
std::shared_ptr<const ShapeMotion> parse_motion(const TomlTable& t, const Camera& camera) {
    auto motion = std::make_shared<ShapeMotion>();
    if (!camera.has_shutter()) {
        t.fail("keyframes", "a moving shape needs the camera's shutter ([camera] shutter = [open, close], open < close)");
    }
    if (const auto p = dvec3(t, "pivot")) motion->pivot = DVec3(checked_point(t, "pivot", *p));
    const std::vector<TomlTable> keys = t.table_array("keyframes");
    if (keys.size() < 2) t.fail("keyframes", "give at least two keyframes (one gives no motion)");
    double previous = -1.0;
    for (size_t i = 0; i < keys.size(); ++i) {
        const TomlTable& k = keys[i];
        MotionKey key;
        key.time = keyframe_time(k, camera.shutter_open, camera.shutter_close, previous);
        previous = key.time;
        if (const auto v = dvec3(k, "translate")) key.translate = DVec3(checked_point(k, "translate", *v));
        if (k.has("rotate")) {
            const auto v = k.number_list("rotate");
            if (v.size() != 4) k.fail("rotate", "expected [angle_degrees, axis_x, axis_y, axis_z]");
            const auto axis = safe_normalize(DVec3(v[1], v[2], v[3]));
            if (!axis) k.fail("rotate", "the axis must not be zero");
            key.rotation = glm::angleAxis(glm::radians(std::fmod(v[0], 720.0)), *axis);
        }
        if (const auto v = dvec3(k, "scale")) {
            for (int c = 0; c < 3; ++c) {
                if (!((*v)[c] >= kMinScale && (*v)[c] <= kMaxScale)) {
                    k.fail("scale", "factors must be in [" + number_text(kMinScale) + ", " + number_text(kMaxScale) +
                                        "] (found " + number_text((*v)[c]) + ")");
                }
            }
            key.scale = *v;
        }
        if (i > 0) {
            // Interpolated the shorter way: half a turn between keyframes
            // has no shorter way.
            // The quaternions as written (an angle of 360 is -1, not 1): the
            // turn between them is 2 acos of their dot product.
            const double c = glm::dot(motion->keys.back().rotation, key.rotation);
            if (2.0 * std::acos(std::clamp(c, -1.0, 1.0)) > glm::radians(179.9)) {
                k.fail("rotate", "turns half a turn or more from the keyframe before it: the way it turns "
                                 "is ambiguous (add a keyframe between them)");
            }
        }
        k.finish();
        motion->keys.push_back(key);
    }
    t.finish();
    return motion;
}

void parse_shape(const TomlTable& t, LoadContext& ctx) {
    const std::string type = t.choice("type", "", {"sphere", "quad", "disk", "cylinder", "mesh", "instance"});
    const std::string mat = t.required_string("material");
    const auto it = ctx.material_ids.find(mat);
    if (it == ctx.material_ids.end()) t.fail("material", "no material named \"" + mat + "\"");
    const std::string name = t.string("name", type + std::to_string(ctx.scene->shapes.size()));
    if (type == "instance") {
        if (t.has("motion")) t.fail("motion", "instances cannot move (give the moving shape as a mesh)");
        parse_instances(t, ctx, name, it->second);
        t.finish();
        return;
    }
    const auto pieces = parse_geometry(t, type, ctx);
    if (type == "mesh" && std::holds_alternative<DielectricBsdf>(ctx.scene->materials[it->second])) {
        const std::string where = t.has("file") ? input_path(t, "file", ctx).string()
                                                : t.file_of("positions") + ":" + std::to_string(t.line_of("positions")) +
                                                      ": " + name;
        warn_about_glass_mesh(std::get<MeshGeometry>(pieces[0]), where, mat);
    }
    const auto emitter = t.table("emitter");
    if (emitter && pieces.size() > 1) t.fail("emitter", "capped cylinders cannot emit; use caps = \"none\"");
    std::shared_ptr<const ShapeMotion> motion;
    if (const auto mt = t.table("motion")) {
        if (emitter) t.fail("motion", "an emitting shape cannot move (only shapes that do not emit have motion)");
        motion = parse_motion(*mt, ctx.scene->camera);
    }
    for (const ShapeGeometry& g : pieces) {
        ctx.scene->shapes.push_back(Shape{name, g, it->second, -1, motion});
    }
    if (emitter) add_emitter(*emitter, *ctx.scene, static_cast<uint32_t>(ctx.scene->shapes.size() - 1), ctx);
    t.finish();
}

// ---- delta lights -----------------------------------------------------------

// Intensity (W/sr) of a delta light from intensity, power, candela or lumens;
// `power_per_intensity` converts power to intensity (4 pi for a point light).
Color parse_intensity(const TomlTable& t, float power_per_intensity,
                      const std::optional<GivenSpectrum>& spectrum) {
    const int given = t.has("intensity") + t.has("power") + t.has("candela") + t.has("lumens");
    if (given != 1) t.fail("intensity", "give exactly one of intensity, power, candela, lumens");
    if (t.has("color") && !t.has("candela") && !t.has("lumens")) {
        t.fail("color", "goes with candela or lumens (a photometric value's colour); intensity and power take "
                        "their colour as [r, g, b]");
    }
    // A colour goes with photometric quantities only (radiometric ones are RGB).
    const auto color = [&] { return photometric_color(t, spectrum); };
    Color I;
    if (t.has("intensity")) {
        I = radiometric_value(t, "intensity", spectrum);
    } else if (t.has("power")) {
        I = radiometric_value(t, "power", spectrum) / power_per_intensity;
    } else if (t.has("candela")) {
        I = photometric_to_radiometric(to_float(t, "candela", *t.number("candela")), color());
        warn_if_colour_is_dark(t, "candela");
    } else {
        I = photometric_to_radiometric(to_float(t, "lumens", *t.number("lumens")), color()) /
            power_per_intensity;
        warn_if_colour_is_dark(t, "lumens");
    }
    if (I.has_negative()) t.fail("intensity", "must not be negative");
    return I;
}

std::string_view intensity_key(const TomlTable& t) {
    return given_key(t, {"intensity", "power", "candela", "lumens"});
}

Vec3 light_direction(const TomlTable& t, const Vec3& position, Vec3 fallback) {
    if (t.has("look_at") && t.has("direction")) t.fail("direction", "give direction or look_at, not both");
    if (t.has("look_at")) {
        const Vec3 target = required_point(t, "look_at");
        const auto d = safe_normalize(DVec3(target) - DVec3(position));
        if (!d) t.fail("look_at", "must differ from position");
        return Vec3(*d);
    }
    return unit_vector(t, "direction", fallback);
}

// ---- infinite lights --------------------------------------------------------

// An equirectangular environment image's radiance texels: finite, negative
// values (a filter's ringing) clamped to 0 with a warning.
std::shared_ptr<const EnvironmentMap> load_environment_map(const TomlTable& t, const fs::path& p,
                                                           EnvironmentMap::Mapping mapping, bool grey = false) {
    LayeredImage image;
    try {
        image = read_image(p.string());
    } catch (const std::exception& e) {
        t.fail("file", e.what());
    }
    const ImageLayer* layer = image.find("");
    if (!layer && !image.layers.empty()) layer = &image.layers.front();
    if (!layer) t.fail("file", p.string() + ": the image has no R, G, B channels");
    if (image.width < 1 || image.height < 1) t.fail("file", p.string() + ": the image has no pixels");
    if (mapping == EnvironmentMap::Mapping::EqualArea && image.width != image.height) {
        t.fail("mapping", p.string() + ": an equal-area map is square (the image is " + std::to_string(image.width) +
                              " x " + std::to_string(image.height) + ")");
    }
    std::vector<Color> texels(size_t(image.width) * size_t(image.height));
    size_t negative = 0;
    // An 8-bit image (PNG, JPEG, ...) is sRGB-encoded: decoded to linear.
    const std::string ext = lowercase_extension(p.string());
    const bool srgb = ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tga" || ext == ".bmp" || ext == ".gif";
    const auto decode = [&](float v) { return srgb ? srgb_decode(v) : v; };
    for (size_t i = 0; i < texels.size(); ++i) {
        Color c(decode(layer->rgb[3 * i]), decode(layer->rgb[3 * i + 1]), decode(layer->rgb[3 * i + 2]));
        if (!c.is_finite()) {
            t.fail("file", p.string() + ": pixel (" + std::to_string(i % image.width) + ", " +
                               std::to_string(i / image.width) + ") is not finite");
        }
        if (c.has_negative()) {
            ++negative;
            c = Color(std::max(0.0f, c.r), std::max(0.0f, c.g), std::max(0.0f, c.b));
        }
        texels[i] = grey ? Color((c.r + c.g + c.b) / 3.0f) : c;
    }
    if (negative > 0) {
        log_warning(t.file_of("file") + ":" + std::to_string(t.line_of("file")) + ": " + p.string() + ": " +
                    std::to_string(negative) + " pixels with a negative channel, taken as 0 there");
    }
    // An image one pixel wide (a 1 x 1 constant sky, a column of
    // latitudes) holds the same over every longitude: each row doubled,
    // the same map for any lookup (an equal-area one doubled both ways).
    int width = image.width, height = image.height;
    if (width == 1) {
        const bool square = mapping == EnvironmentMap::Mapping::EqualArea;
        std::vector<Color> doubled;
        for (int y = 0; y < height; ++y) {
            for (int copy = 0; copy < (square ? 2 : 1); ++copy) doubled.insert(doubled.end(), 2, texels[size_t(y)]);
        }
        texels = std::move(doubled);
        width = 2;
        if (square) height *= 2;
    }
    return std::make_shared<const EnvironmentMap>(width, height, std::move(texels), mapping);
}

// The rotation from an image's frame to the world: `rotate` (degrees about
// +y) or the rotation of a `transform` (a uniform scale taken out).
glm::mat3 map_rotation(const TomlTable& t, const std::string& what, bool mirror_allowed = false) {
    if (t.has("rotate") && t.has("transform")) t.fail("transform", "give rotate or transform, not both");
    if (const auto tt = t.table("transform")) {
        const Transform tr = parse_transform(*tt);
        const auto scale = tr.uniform_scale();
        if (!scale) t.fail("transform", what + " turns by a rotation only");
        const glm::dmat3 r = glm::dmat3(tr.m) / *scale;
        if (!mirror_allowed && glm::determinant(r) < 0.0) {
            t.fail("transform", what + " turns by a rotation only (this one mirrors)");
        }
        return glm::mat3(r);
    }
    const float rotate = radians(angle_degrees(t, "rotate", 0.0));
    return glm::mat3(glm::rotate(glm::mat4(1.0f), rotate, Vec3(0, 1, 0)));
}

// A point light whose intensity over the sphere is an image (pbrt-v4's
// goniometric light): I(w) = intensity times the texel toward w.
void parse_goniometric_image(const TomlTable& t, Scene& scene, const LoadContext& ctx, const Vec3& position,
                             const std::optional<GivenSpectrum>& spectrum) {
    GoniometricLight g;
    g.position = position;
    const fs::path p = input_path(t, "file", ctx);
    if (!named_file_exists(t, "file", p)) t.fail("file", "intensity image not found: " + p.string());
    g.file = p.string();
    const std::string mapping = t.choice("mapping", "equirectangular", {"equirectangular", "equal-area"});
    // `monochrome`: each texel the average of its channels (as pbrt-v4 reads one).
    const bool grey = t.boolean("monochrome", false);
    g.map = load_environment_map(t, p,
                                 mapping == "equal-area" ? EnvironmentMap::Mapping::EqualArea
                                                         : EnvironmentMap::Mapping::Equirectangular,
                                 grey);
    for (const Color& c : g.map->texels) {
        if (c.r != c.g || c.g != c.b) {
            g.map_coloured = true;
            break;
        }
    }
    if (g.map_coloured && spectrum) {
        t.fail(t.has("spectrum") ? "spectrum" : "temperature",
               "the intensity image is coloured: its colour is its RGB, which spectral rendering upsamples "
               "(a grey image takes a spectrum)");
    }
    const float integral = g.map->integral.luminance();
    if (!(integral > 0.0f)) t.fail("file", p.string() + ": the intensity image is black");
    // A mirror is allowed: pbrt-v4's goniometric frame swaps y and z.
    const glm::mat3 r = map_rotation(t, "a goniometric image", true);
    g.frame.s = r[0];
    g.frame.t = r[1];
    g.frame.n = r[2];
    const bool given = t.has("intensity") || t.has("power") || t.has("candela") || t.has("lumens");
    if (!given && t.has("color")) {
        t.fail("color", "goes with candela or lumens (a photometric value's colour); without a value the "
                        "image's own RGB is its colour");
    }
    // Without a value, the image's own units (W/sr).
    g.I_per_unit = given ? parse_intensity(t, integral, spectrum) : Color(1.0f);
    if (!(g.I_per_unit * g.map->integral).is_finite()) {
        t.fail(given ? intensity_key(t) : "file", "the light's power is not finite in single precision");
    }
    check_light_power(t, given ? intensity_key(t) : "file", g, scene);
    scene.lights.push_back(g);
}

void parse_environment(const TomlTable& t, Scene& scene, const LoadContext& ctx) {
    for (const Light& l : scene.lights) {
        if (std::holds_alternative<EnvironmentLight>(l)) t.fail("type", "a scene has at most one environment light");
    }
    EnvironmentLight e;
    if (t.has("file") == t.has("radiance")) {
        t.fail("file", "an environment needs exactly one of file (an equirectangular image) and radiance");
    }
    if (t.has("scale") && t.has("illuminance")) t.fail("illuminance", "give scale or illuminance, not both");
    if (t.has("file")) {
        const fs::path p = input_path(t, "file", ctx);
        if (!named_file_exists(t, "file", p)) t.fail("file", "environment image not found: " + p.string());
        e.file = p.string();
        const std::string mapping = t.choice("mapping", "equirectangular", {"equirectangular", "equal-area"});
        e.map = load_environment_map(t, p,
                                     mapping == "equal-area" ? EnvironmentMap::Mapping::EqualArea
                                                             : EnvironmentMap::Mapping::Equirectangular);
        const double scale = t.number("scale", 1.0);
        if (!(scale >= 0.0)) t.fail("scale", "must be >= 0");
        e.L = Color(to_float(t, "scale", scale));
    } else {
        e.L = *float_color(t, "radiance");
        if (e.L.has_negative()) t.fail("radiance", "must not be negative");
        if (t.has("scale")) t.fail("scale", "scales an environment image (file); give the radiance itself");
    }
    if (const auto lux = t.number("illuminance")) {
        // The illuminance on an upward horizontal plane, unoccluded.
        if (!(*lux >= 0.0)) t.fail("illuminance", "must be >= 0 (lux)");
        const Color upper = e.map ? e.map->upper_irradiance : Color(kPi);
        const Color radiance = e.map ? Color(1.0f) : e.L;
        const float y = (upper * radiance).luminance();
        if (!(y > 0.0f)) t.fail("illuminance", "the environment sends no light onto an upward plane to scale");
        const float f = to_float(t, "illuminance", *lux) / (kLumensPerWatt * y);
        e.L = (e.map ? Color(1.0f) : e.L) * f;
        if (!e.L.is_finite()) t.fail("illuminance", "the radiance is not finite in single precision");
    }
    e.world_from_map = map_rotation(t, "an environment");
    if (t.has("spectrum") || t.has("temperature")) {
        t.fail(t.has("spectrum") ? "spectrum" : "temperature",
               "an environment's colour is its RGB (image or radiance); spectral rendering upsamples it");
    }
    const Color total = e.map ? e.L * e.map->integral : e.L * (4.0f * kPi);
    if (!total.is_finite()) t.fail(t.has("file") ? "file" : "radiance", "the environment's radiance integral is not finite in single precision");
    scene.lights.push_back(std::move(e));
    set_light_spectrum(scene, std::nullopt);
    t.finish();
}

void parse_sun(const TomlTable& t, Scene& scene, const LoadContext& ctx) {
    DistantLight d;
    const bool by_angles = t.has("elevation") || t.has("azimuth");
    if (by_angles && t.has("direction")) t.fail("direction", "give direction or elevation and azimuth, not both");
    Vec3 to_light;
    if (by_angles) {
        // Elevation above the horizon (+y up), azimuth from -z (north) toward +x (east).
        const double el = t.number_in("elevation", 90.0, -90.0, 90.0);
        const float az = radians(angle_degrees(t, "azimuth", 0.0));
        const float e = radians(static_cast<float>(el));
        to_light = Vec3(std::sin(az) * std::cos(e), std::sin(e), -std::cos(az) * std::cos(e));
    } else {
        to_light = -unit_vector(t, "direction", Vec3(0, -1, 0));
    }
    d.frame = Frame(glm::normalize(to_light));
    const double diameter = t.number_in("angular_diameter", 0.53, 0.0, 90.0);
    const double half = 0.5 * diameter * 3.14159265358979323846 / 180.0;
    d.one_minus_cos = static_cast<float>(2.0 * std::sin(0.5 * half) * std::sin(0.5 * half));
    if (diameter > 0.0 && !(d.one_minus_cos > 0.0f)) t.fail("angular_diameter", "is too small for single precision; give 0 for parallel light");
    const auto spectrum = parse_emission_spectrum(t, ctx.base_dir);
    const int given = t.has("irradiance") + t.has("illuminance") + t.has("radiance");
    if (given != 1) t.fail("irradiance", "a sun needs exactly one of irradiance, illuminance, radiance");
    // sin^2 of the disc's angular radius: E = L pi sin^2.
    const float sin2 = d.one_minus_cos * (2.0f - d.one_minus_cos);
    Color E;
    std::string_view key = "irradiance";
    if (t.has("irradiance")) {
        E = radiometric_value(t, "irradiance", spectrum);
    } else if (t.has("illuminance")) {
        key = "illuminance";
        const float lux = to_float(t, "illuminance", *t.number("illuminance"));
        if (lux < 0.0f) t.fail("illuminance", "must not be negative");
        E = photometric_to_radiometric(lux, photometric_color(t, spectrum));
        warn_if_colour_is_dark(t, "illuminance");
    } else {
        key = "radiance";
        if (d.parallel()) t.fail("radiance", "parallel light (angular_diameter 0) has no radiance; give irradiance");
        E = radiometric_value(t, "radiance", spectrum) * (kPi * sin2);
    }
    if (E.has_negative()) t.fail(key, "must not be negative");
    d.L = d.parallel() ? E : E / (kPi * sin2);
    if (!d.L.is_finite()) t.fail(key, "the sun's radiance is not finite in single precision");
    scene.lights.push_back(d);
    set_light_spectrum(scene, spectrum);
    t.finish();
}

void parse_light_entry(const TomlTable& t, LoadContext& ctx) {
    const std::string type = t.choice(
        "type", "", {"point", "spot", "ies", "goniometric", "sphere", "quad", "disk", "environment", "sun", "distant"});
    Scene& scene = *ctx.scene;
    if (type == "environment") return parse_environment(t, scene, ctx);
    if (type == "sun" || type == "distant") return parse_sun(t, scene, ctx);
    if (type == "sphere" || type == "quad" || type == "disk") {
        // An emitting shape whose surface reflects nothing.
        const uint32_t black = static_cast<uint32_t>(scene.materials.size());
        scene.materials.push_back(DiffuseBsdf{Color(0.0f)});
        scene.material_names.push_back("(light " + std::to_string(scene.lights.size()) + ")");
        const auto pieces = parse_geometry(t, type, ctx);
        scene.shapes.push_back(Shape{t.string("name", "light" + std::to_string(scene.lights.size())),
                                     pieces[0], black, -1});
        add_emitter(t, scene, static_cast<uint32_t>(scene.shapes.size() - 1), ctx);
        return;
    }
    const Vec3 position = required_point(t, "position");
    const auto spectrum = parse_emission_spectrum(t, ctx.base_dir);
    if (type == "goniometric") {
        parse_goniometric_image(t, scene, ctx, position, spectrum);
    } else if (type == "point") {
        const PointLight l{position, parse_intensity(t, 4.0f * kPi, spectrum)};
        check_light_power(t, intensity_key(t), l, scene);
        scene.lights.push_back(l);
    } else if (type == "spot") {
        SpotLight s;
        s.position = position;
        s.frame = Frame(light_direction(t, position, Vec3(0, -1, 0)));
        const double cone = t.required_number("cone_angle");
        const double falloff = t.number("falloff", 0.0);
        if (!(cone > 0.0 && cone < 360.0)) t.fail("cone_angle", "must be in (0, 360) degrees");
        if (!(falloff >= 0.0 && falloff <= cone * 0.5)) {
            t.fail("falloff", "must be in [0, cone_angle / 2] degrees");
        }
        s.cos_outer = std::cos(radians(static_cast<float>(cone) * 0.5f));
        s.cos_inner = std::cos(radians(static_cast<float>(cone * 0.5 - falloff)));
        // The cone's solid angle, 2 pi (1 - cos_outer), must not vanish in
        // single precision: the photons' directions are sampled in it.
        if (!(s.cos_outer < 1.0f)) {
            t.fail("cone_angle", "is too narrow for single precision (its cosine rounds to 1)");
        }
        const float power_per_intensity =
            2.0f * kPi * ((1.0f - s.cos_inner) + 0.5f * (s.cos_inner - s.cos_outer));
        s.I = parse_intensity(t, power_per_intensity, spectrum);
        check_light_power(t, intensity_key(t), s, scene);
        scene.lights.push_back(s);
    } else {
        GoniometricLight g;
        g.position = position;
        const fs::path p = input_path(t, "file", ctx);
        if (!named_file_exists(t, "file", p)) t.fail("file", "IES file not found: " + p.string());
        g.file = p.string();
        IesProfile profile;
        try {
            profile = load_ies(p.string());
        } catch (const InputError& e) {
            t.fail("file", e.what());
        }
        const Vec3 dir = light_direction(t, position, Vec3(0, -1, 0));
        const float rotate = angle_degrees(t, "rotate", 0.0);
        const Frame base(dir);
        const float c = std::cos(radians(rotate)), s = std::sin(radians(rotate));
        g.frame.n = base.n;
        g.frame.s = c * base.s + s * base.t;
        g.frame.t = glm::cross(g.frame.n, g.frame.s);
        auto dist = std::make_shared<GoniometricDistribution>(profile);
        const Color color = photometric_color(t, spectrum);
        const double scale_value = t.number("scale", 1.0);
        if (!(scale_value >= 0.0)) t.fail("scale", "must be >= 0");
        if (t.has("scale") && t.has("lumens")) {
            t.fail("lumens", "give lumens (the total flux) or scale (a factor on the file's candela), not both");
        }
        double scale = to_float(t, "scale", scale_value);
        std::string_view power_key = t.has("scale") ? "scale" : "file";
        if (const auto lm = t.number("lumens")) {
            if (*lm < 0.0) t.fail("lumens", "must not be negative");
            if (dist->integral() <= 0.0) t.fail("lumens", "the IES file emits no light");
            scale *= *lm / dist->integral();
            power_key = "lumens";
            warn_if_colour_is_dark(t, "lumens");
        }
        // The file's own bound on a candela value (load_ies), scaled too.
        if (!(double(dist->max_intensity()) * scale <= kMaxIesCandela)) {
            t.fail(power_key, "the luminaire's peak, " + number_text(double(dist->max_intensity()) * scale) + " cd, exceeds " +
                                  number_text(kMaxIesCandela) + " cd");
        }
        // Candela to W/sr (core/photometry.h).
        g.I_per_unit = photometric_to_radiometric(to_float(t, power_key, scale), color);
        g.distribution = std::move(dist);
        check_light_power(t, power_key, g, scene);
        scene.lights.push_back(g);
    }
    set_light_spectrum(scene, spectrum);
    t.finish();
}

// A [[lights]] entry, with its `name` (an emitting shape's is the shape's).
void parse_light(const TomlTable& t, LoadContext& ctx) {
    Scene& scene = *ctx.scene;
    const size_t first = scene.lights.size();
    const auto name = t.string("name");  // read first: the entry's own parser checks for unknown keys
    if (name && name->empty()) t.fail("name", "must not be empty");
    parse_light_entry(t, ctx);
    for (size_t l = first; l < scene.lights.size(); ++l) {
        if (!is_infinite(scene.lights[l])) continue;
        std::string_view key = "type";
        for (std::string_view k : {"file", "radiance", "illuminance", "irradiance", "scale"}) {
            if (t.has(k)) {
                key = k;
                break;
            }
        }
        ctx.infinite_origins[l] = {t.file_of(key), t.line_of(key), t.key_path(key)};
    }
    if (!name) return;
    scene.light_names.resize(scene.lights.size());
    for (size_t l = first; l < scene.lights.size(); ++l) scene.light_names[l] = *name;
}

// ---- glTF imports ----------------------------------------------------------


std::optional<DVec3> table_dvec3(const toml::table& t, std::string_view key) {
    const auto* a = t[key].as_array();
    if (!a || a->size() != 3) return std::nullopt;
    return DVec3((*a)[0].value_or(0.0), (*a)[1].value_or(0.0), (*a)[2].value_or(0.0));
}

// Lays transform m over a generated light table (positions, targets and
// directions).
void transform_light(toml::table& l, const glm::dmat4& m) {
    for (const char* key : {"position", "look_at"}) {
        if (const auto p = table_dvec3(l, key)) l.insert_or_assign(key, vec3_array(DVec3(m * glm::dvec4(*p, 1.0))));
    }
    if (const auto d = table_dvec3(l, "direction")) l.insert_or_assign("direction", vec3_array(glm::dmat3(m) * *d));
}

// This process's folders for glTF files' embedded images: the prefix of
// their names.
std::string import_temporary_prefix() { return "caustica-gltf-" + std::to_string(::getpid()) + "-"; }

// A temporary folder for a glTF file's embedded images, removed with it
// (the texture store has made its own copies by then).
struct TempFolder {
    fs::path path;
    TempFolder() {
        static std::atomic<int> count{0};
        path = fs::temp_directory_path() / (import_temporary_prefix() + std::to_string(count++));
    }
    ~TempFolder() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    TempFolder(const TempFolder&) = delete;
    TempFolder& operator=(const TempFolder&) = delete;
};

// A glTF file as the importer read it, with the folder its embedded images
// were written to (kept while the scene's textures are made from them).
struct ImportedGltf {
    std::shared_ptr<const TempFolder> temp;
    GltfImport import;
};

std::shared_ptr<const ImportedGltf> read_gltf(const std::string& path) {
    auto temp = std::make_shared<const TempFolder>();
    auto imported = std::make_shared<ImportedGltf>();
    imported->import = import_gltf(path, temp->path.string());
    imported->temp = std::move(temp);
    return imported;
}

void parse_material_entry(const TomlTable& mt, const std::string& name, LoadContext& ctx) {
    Scene& scene = *ctx.scene;
    ctx.material_ids[name] = static_cast<uint32_t>(scene.materials.size());
    std::optional<Dispersion> dispersion;
    MaterialTextures tex;
    scene.materials.push_back(parse_material(mt, &dispersion, ctx, &tex));
    scene.material_textures.push_back(tex);
    scene.material_names.push_back(name);
    scene.material_dispersion.resize(scene.materials.size());
    scene.material_dispersion.back() = dispersion;
}

// [[import]]: a glTF file's shapes, materials and lights, placed by
// `transform`, its materials replaced by name (`materials = { "Glass" =
// "crystal" }`, naming the scene's own).
void parse_import(const TomlTable& t, LoadContext& ctx, int index) {
    const fs::path p = input_path(t, "file", ctx);
    if (!is_gltf_file(p.string())) t.fail("file", "an import is a glTF 2.0 file (.gltf or .glb)");
    if (!named_file_exists(t, "file", p)) t.fail("file", "glTF file not found: " + p.string());
    glm::dmat4 placement(1.0);
    if (const auto tt = t.table("transform")) placement = parse_transform(*tt).m;
    std::map<std::string, std::string> overrides;
    if (const auto mt = t.table("materials")) {
        for (const std::string& k : mt->keys()) overrides[k] = mt->required_string(k);
    }
    const std::string canonical = fs::weakly_canonical(p).string();
    auto& file = ctx.gltf_files[canonical];
    if (!file) {
        try {
            file = read_gltf(p.string());
        } catch (const InputError& e) {
            ctx.gltf_files.erase(canonical);
            t.fail("file", e.what());
        }
        if (!file->import.warning.empty()) log_warning(file->import.warning);
    }
    GltfImport g = file->import;  // placed and renamed below
    const std::string prefix = ctx.whole_gltf ? std::string() : "import[" + std::to_string(index) + "]";
    const auto under = [&prefix](const std::string& key) { return prefix.empty() ? key : prefix + "." + key; };
    std::map<std::string, std::string> key_to_material;  // glTF material key -> the scene's name
    std::set<std::string> names;
    for (const auto& [name, key] : g.material_keys) names.insert(name);
    for (const auto& [name, target] : overrides) {
        if (!names.count(name)) {
            std::string list;
            for (const std::string& n : names) list += (list.empty() ? "" : ", ") + ("\"" + n + "\"");
            t.table("materials")->fail(name, "the glTF file has no material of this name (it has " + (list.empty() ? std::string("none") : list) + ")");
        }
        if (!ctx.material_ids.count(target)) t.table("materials")->fail(name, "no material named \"" + target + "\" in the scene");
    }
    const toml::table& materials = *g.scene["materials"].as_table();
    // A file's material joins the scene as "FILE: NAME"; the same file
    // imported again shares it; any other holder of the name is an error.
    const auto add_material = [&](const std::string& key, const toml::table& table) {
        const std::string scene_name = p.filename().string() + ": " + key;
        key_to_material[key] = scene_name;
        if (const auto it = ctx.imported_materials.find(scene_name); it != ctx.imported_materials.end()) {
            if (it->second == canonical) return;
            t.fail("file", "its material \"" + key + "\" would be named \"" + scene_name +
                               "\", which an import of " + it->second + " already named; rename one of the files");
        }
        if (ctx.material_ids.count(scene_name)) {
            t.fail("file", "its material \"" + key + "\" would be named \"" + scene_name +
                               "\", the name of one of the scene's own materials; rename that one");
        }
        ctx.imported_materials[scene_name] = canonical;
        parse_material_entry(TomlTable(table, under("materials." + key), p.string()), scene_name, ctx);
    };
    for (const auto& [name, key] : g.material_keys) {
        if (const auto o = overrides.find(name); o != overrides.end()) {
            key_to_material[key] = o->second;
            continue;
        }
        add_material(key, *materials[key].as_table());
    }
    if (const auto* def = materials["gltf_default"].as_table()) add_material("gltf_default", *def);
    // The file's shared meshes join the scene's [meshes] as "FILE: KEY" by
    // its canonical path (so a second import of the file shares them too).
    if (const toml::table* meshes = g.scene["meshes"].as_table()) {
        toml::table renamed;
        for (const auto& [key, node] : *meshes) {
            const std::string name = canonical + ": " + std::string(key.str());
            if (!ctx.meshes.count(name)) renamed.insert_or_assign(name, node);
        }
        parse_meshes(TomlTable(renamed, under("meshes"), p.string()), ctx);
    }
    // What a message about an entry names: the glTF node or light by its
    // name in the file, else the entry's place in the import's lists.
    const auto entry_key = [&under](const toml::table& entry, const char* kind, const char* list, size_t i) {
        const std::string name = entry["name"].value_or(std::string());
        return under(name.empty() ? std::string(list) + "[" + std::to_string(i) + "]"
                                  : std::string(kind) + " \"" + name + "\"");
    };
    toml::array& shapes = *g.scene["shapes"].as_array();
    for (size_t i = 0; i < shapes.size(); ++i) {
        toml::table& s = *shapes[i].as_table();
        s.insert_or_assign("material", key_to_material[s["material"].value_or(std::string())]);
        if (const auto mesh = s["mesh"].value<std::string>()) s.insert_or_assign("mesh", canonical + ": " + *mesh);
        const glm::dmat4 m = placement * table_matrix(s);
        if (m != glm::dmat4(1.0)) s.insert_or_assign("transform", matrix_table(m));
        parse_shape(TomlTable(s, entry_key(s, "node", "shapes", i), p.string()), ctx);
    }
    toml::array& lights = *g.scene["lights"].as_array();
    for (size_t i = 0; i < lights.size(); ++i) {
        toml::table& l = *lights[i].as_table();
        transform_light(l, placement);
        parse_light(TomlTable(l, entry_key(l, "light", "lights", i), p.string()), ctx);
    }
    t.finish();
}

std::string output_name(const std::string& path) {
    const fs::path p(path);
    if (p.filename() == "scene.toml") {
        const fs::path dir = fs::absolute(p).parent_path();
        if (!dir.filename().empty()) return dir.filename().string();
    }
    return p.stem().string();
}

Scene load_from_table(const toml::table& root, const std::string& source, const std::string& base_dir,
                      std::map<std::string, std::shared_ptr<const ImportedGltf>> gltf_files = {},
                      bool whole_gltf = false,
                      std::function<std::optional<LoadContext::Origin>(const std::string&)> origin_of = {}) {
    Scene scene;
    scene.file = source;
    scene.name = output_name(source);
    const TomlTable t(root, "", source);
    LoadContext ctx{base_dir, {}, &scene, nullptr, {}, std::move(gltf_files), {}, whole_gltf, {}, std::move(origin_of)};

    const auto camera = t.table("camera");
    if (!camera) t.fail("camera", "the scene needs a [camera] table");
    scene.camera = parse_camera(*camera);

    if (const auto mats = t.table("materials")) {
        for (const auto& [k, node] : *root["materials"].as_table()) {
            const std::string name(k.str());
            parse_material_entry(*mats->table(name), name, ctx);
        }
    }
    int imports = 0;
    if (const auto meshes = t.table("meshes")) parse_meshes(*meshes, ctx);
    for (const TomlTable& i : t.table_array("import")) parse_import(i, ctx, imports++);
    for (const TomlTable& s : t.table_array("shapes")) parse_shape(s, ctx);
    for (const TomlTable& l : t.table_array("lights")) parse_light(l, ctx);
    t.finish();
    scene.textures = ctx.textures;
    // Shorthand lights add black materials of their own: untextured.
    scene.material_textures.resize(scene.materials.size());
    if (std::none_of(scene.material_textures.begin(), scene.material_textures.end(),
                     [](const MaterialTextures& m) { return m.any(); })) {
        scene.material_textures.clear();
    }
    if (scene.lights.empty()) log_warning(source + ": the scene has no light; the image will be black");
    if (scene.shapes.empty()) log_warning(source + ": the scene has no shapes");
    scene.finalize();
    // An infinite light's power needs the scene's bounds (finalize).
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        if (is_infinite(scene.lights[i]) && !light_power(scene.lights[i], scene.shapes).is_finite()) {
            const auto o = ctx.infinite_origins.find(i);
            throw InputError(o != ctx.infinite_origins.end() ? o->second.file : source,
                             o != ctx.infinite_origins.end() ? o->second.line : 0,
                             o != ctx.infinite_origins.end() ? o->second.key : "lights[" + std::to_string(i) + "]",
                             "the light's power over the scene's bounding sphere is not finite in single "
                             "precision; lower its radiance or the scene's size");
        }
    }
    // Each light's power was checked where it was made (check_light_power).
    const bool all_dark =
        std::all_of(scene.lights.begin(), scene.lights.end(),
                    [&](const Light& l) { return light_power(l, scene.shapes).max_component() <= 0.0f; });
    if (!scene.lights.empty() && all_dark) {
        log_warning(source + ": every light has zero power; the image will be black");
    }
    return scene;
}

}  // namespace

Scene load_scene(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
        throw InputError(path, 0, "", ec && ec != std::errc::no_such_file_or_directory ? ec.message() : "scene file not found");
    }
    if (is_pbrt_file(path)) return load_pbrt_scene(path);
    if (is_gltf_file(path)) return load_gltf_scene(path);
    // A mesh or an image given where a scene goes: said so, rather than
    // read as TOML and reported as a syntax error at its first byte.
    const std::string ext = lowercase_extension(path);
    static const char* const kNotScenes[] = {".obj", ".ply", ".json", ".xml", ".stl", ".fbx", ".dae", ".3ds", ".blend", ".abc",
                                             ".usd", ".usda", ".usdc", ".usdz", ".exr", ".png", ".hdr", ".jpg",
                                             ".jpeg", ".tif", ".tiff", ".ies"};
    for (const char* e : kNotScenes) {
        if (ext == e) {
            throw InputError(path, 0, "",
                             "a " + ext + " file is not a scene: a scene is a TOML file (scenes/README.md), "
                             "a pbrt-v4 file (.pbrt) or a glTF 2.0 file (.gltf, .glb)" +
                                 (ext == ".obj" || ext == ".ply"
                                      ? std::string("; a mesh goes in a scene as a shape of type = \"mesh\" "
                                                    "with file = \"...\"")
                                      : std::string()));
        }
    }
    const toml::table root = parse_toml_file(path, "scene file");
    return load_from_table(root, path, fs::absolute(path).parent_path().string());
}

Scene load_gltf_scene(const std::string& path) {
    // The file as one [[import]] of a scene of its own: its camera, or one
    // looking at its bounds from +z.
    const std::shared_ptr<const ImportedGltf> file = read_gltf(path);
    if (!file->import.warning.empty()) log_warning(file->import.warning);
    const GltfImport& probe = file->import;
    toml::table root;
    if (probe.has_camera) {
        root.insert_or_assign("camera", *probe.scene["camera"].as_table());
    } else {
        // Every triangle the file places, instances and meshes read from a
        // file too (the shapes' own positions held only the small meshes).
        const DVec3 lo = probe.bounds_lo, hi = probe.bounds_hi;
        if (!(lo.x <= hi.x)) throw InputError(path, 0, "", "the glTF file has no perspective camera and no triangles");
        const DVec3 c = 0.5 * (lo + hi);
        const double r = std::max(0.5 * glm::length(hi - lo), 1e-3);
        toml::table cam;
        cam.insert_or_assign("position", vec3_array(c + DVec3(0, 0, r / std::tan(20.0 * 3.14159265358979323846 / 180.0) + r)));
        cam.insert_or_assign("look_at", vec3_array(c));
        cam.insert_or_assign("fov_y", 40.0);
        cam.insert_or_assign("resolution", toml::array{1280, 720});
        root.insert_or_assign("camera", std::move(cam));
        log_warning(path + ": the file has no perspective camera; one looks at its bounds from +z (40 degrees, 1280 x 720)");
    }
    toml::table import;
    import.insert_or_assign("file", fs::absolute(path).string());
    root.insert_or_assign("import", toml::array{std::move(import)});
    // The import reads the file already read.
    try {
        return load_from_table(root, path, fs::absolute(path).parent_path().string(),
                               {{fs::weakly_canonical(fs::absolute(path)).string(), file}}, true);
    } catch (const InputError& e) {
        // What the import table itself is refused for (its `file`) is the
        // file's own error, without a key.
        if (e.key().rfind("import[0]", 0) != 0) throw;
        throw InputError(e.file(), e.line(), "", e.message());
    }
}

Scene load_pbrt_scene(const std::string& path) {
    const PbrtImport imported = import_pbrt(path);
    for (const std::string& w : imported.warnings) log_warning(w);
    try {
        // A shared mesh's glass warning names the object's Shape line.
        const auto origin = [&imported](const std::string& key) -> std::optional<LoadContext::Origin> {
            const PbrtImport::Origin* o = imported.origin_of(key);
            if (!o) return std::nullopt;
            return LoadContext::Origin{o->file, o->line, key};
        };
        return load_from_table(imported.scene, path, fs::absolute(path).parent_path().string(), {}, false, origin);
    } catch (const InputError& e) {
        // What the loader found wrong in the imported scene, at the pbrt
        // directive it came from.
        const PbrtImport::Origin* o = imported.origin_of(e.key());
        if (!o) throw;
        throw InputError(o->file, o->line, e.key(), e.message());
    }
}

Scene load_scene_from_string(const std::string& text, const std::string& source_name,
                             const std::string& base_dir) {
    const toml::table root = parse_toml_string(text, source_name);
    return load_from_table(root, source_name, base_dir);
}

void remove_import_temporaries() {
    std::error_code ec;
    const std::string prefix = import_temporary_prefix();
    for (fs::directory_iterator it(fs::temp_directory_path(ec), ec), end; !ec && it != end; it.increment(ec)) {
        if (it->path().filename().string().rfind(prefix, 0) == 0) {
            std::error_code remove_ec;
            fs::remove_all(it->path(), remove_ec);
        }
    }
}

int scene_key_line(const std::string& path, std::string_view dotted_key) {
    try {
        const toml::table root = parse_toml_file(path, "scene file");
        const toml::node* node = &root;
        for (size_t begin = 0; node;) {
            const size_t end = std::min(dotted_key.find('.', begin), dotted_key.size());
            const toml::table* table = node->as_table();
            node = table ? table->get(dotted_key.substr(begin, end - begin)) : nullptr;
            if (end == dotted_key.size()) break;
            begin = end + 1;
        }
        return node ? static_cast<int>(node->source().begin.line) : 0;
    } catch (const std::exception&) {
        return 0;  // the message still names the key
    }
}

}  // namespace caustica
