#include "core/scene_loader.h"

#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>
#include <map>

#include "core/log.h"
#include "core/mesh_check.h"
#include "core/mesh_io.h"
#include "core/photometry.h"
#include "core/toml_reader.h"

namespace caustica {

namespace {

namespace fs = std::filesystem;

struct LoadContext {
    std::string base_dir;
    std::map<std::string, uint32_t> material_ids;
    Scene* scene = nullptr;
};

// ---- camera -----------------------------------------------------------------

Camera parse_camera(const TomlTable& t) {
    Camera c;
    c.position = t.required_vec3("position");
    c.look_at = t.required_vec3("look_at");
    c.up = t.vec3("up").value_or(Vec3(0, 1, 0));
    c.fov_y = static_cast<float>(t.required_number("fov_y"));
    if (!(c.fov_y > 0.0f && c.fov_y < 180.0f)) t.fail("fov_y", "must be in (0, 180) degrees");
    const auto res = t.number_list("resolution");
    if (res.size() != 2) t.fail("resolution", "expected [width, height]");
    for (double r : res) {
        if (r < 1 || r > 32768 || r != std::floor(r)) {
            t.fail("resolution", "width and height must be whole numbers in [1, 32768]");
        }
    }
    c.width = static_cast<int>(res[0]);
    c.height = static_cast<int>(res[1]);
    c.lens_radius = static_cast<float>(t.number("lens_radius", 0.0));
    if (c.lens_radius < 0.0f) t.fail("lens_radius", "must be >= 0");
    const Vec3 forward = c.look_at - c.position;
    if (glm::length(forward) == 0.0f) t.fail("look_at", "must differ from position");
    if (glm::length(glm::cross(forward, c.up)) < 1e-6f * glm::length(forward) * glm::length(c.up)) {
        t.fail("up", "must not be parallel to the viewing direction");
    }
    c.focus_distance = static_cast<float>(t.number("focus_distance", glm::length(forward)));
    if (!(c.focus_distance > 0.0f)) t.fail("focus_distance", "must be > 0");
    t.finish();
    return c;
}

// ---- materials --------------------------------------------------------------

Color reflectance(const TomlTable& t, std::string_view key, Color fallback) {
    const Color c = t.color(key).value_or(fallback);
    if (c.has_negative()) t.fail(key, "must not be negative");
    if (c.max_component() > 1.0f) t.fail(key, "must not exceed 1 (energy conservation)");
    return c;
}

Material parse_material(const TomlTable& t) {
    const std::string type =
        t.choice("type", "", {"diffuse", "phong", "mirror", "conductor", "dielectric"});
    Material m;
    if (type == "diffuse") {
        m = DiffuseBsdf{reflectance(t, "albedo", Color(0.5f))};
    } else if (type == "phong") {
        PhongBsdf p;
        p.kd = reflectance(t, "diffuse", Color(0.5f));
        p.ks = reflectance(t, "specular", Color(0.2f));
        p.exponent = static_cast<float>(t.number("exponent", 20.0));
        if (!(p.exponent >= 0.0f)) t.fail("exponent", "must be >= 0");
        if ((p.kd + p.ks).max_component() > 1.0f) {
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
            const auto eta = t.color("eta");
            const auto k = t.color("k");
            if (!eta || !k) t.fail(eta ? "k" : "eta", "eta and k are both required");
            if (eta->has_negative() || k->has_negative()) t.fail("eta", "eta and k must be >= 0");
            c.eta = *eta;
            c.k = *k;
        }
        m = c;
    } else {
        DielectricBsdf d;
        d.eta = static_cast<float>(t.number("ior", 1.5));
        if (!(d.eta > 0.0f) || d.eta > 10.0f) t.fail("ior", "must be in (0, 10]");
        d.absorption = t.color("absorption").value_or(Color(0.0f));
        if (d.absorption.has_negative()) t.fail("absorption", "must not be negative");
        m = d;
    }
    t.finish();
    return m;
}

// ---- transforms -------------------------------------------------------------

struct Transform {
    glm::dmat4 m{1.0};
    bool identity = true;
    Vec3 point(const Vec3& p) const { return Vec3(m * glm::dvec4(DVec3(p), 1.0)); }
    Vec3 vector(const Vec3& v) const { return Vec3(glm::dmat3(m) * DVec3(v)); }
    Vec3 normal(const Vec3& n) const {
        return glm::normalize(Vec3(glm::transpose(glm::inverse(glm::dmat3(m))) * DVec3(n)));
    }
    // The uniform scale factor of a similarity transform, or nullopt.
    std::optional<float> uniform_scale() const {
        const glm::dmat3 a(m);
        const double s0 = glm::length(a[0]), s1 = glm::length(a[1]), s2 = glm::length(a[2]);
        const double tol = 1e-5 * std::max({s0, s1, s2});
        if (std::abs(s0 - s1) > tol || std::abs(s0 - s2) > tol) return std::nullopt;
        if (std::abs(glm::dot(a[0], a[1])) > tol * s0 || std::abs(glm::dot(a[0], a[2])) > tol * s0 ||
            std::abs(glm::dot(a[1], a[2])) > tol * s0) {
            return std::nullopt;
        }
        return static_cast<float>(s0);
    }
};

Transform parse_transform(const TomlTable& t) {
    Transform tr;
    tr.identity = false;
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
        if (t.has("scale")) {
            DVec3 sc(1.0);
            if (const auto c = t.color("scale")) sc = DVec3(c->r, c->g, c->b);
            if (sc.x == 0 || sc.y == 0 || sc.z == 0) t.fail("scale", "must not be zero");
            s = glm::scale(glm::dmat4(1.0), sc);
        }
        if (t.has("rotate")) {
            const auto v = t.number_list("rotate");
            if (v.size() != 4) t.fail("rotate", "expected [angle_degrees, axis_x, axis_y, axis_z]");
            const DVec3 axis(v[1], v[2], v[3]);
            if (glm::length(axis) == 0.0) t.fail("rotate", "the axis must not be zero");
            r = glm::rotate(glm::dmat4(1.0), glm::radians(v[0]), glm::normalize(axis));
        }
        if (const auto v = t.vec3("translate")) tt = glm::translate(glm::dmat4(1.0), DVec3(*v));
        tr.m = tt * r * s;
    }
    t.finish();
    return tr;
}

// ---- shapes -----------------------------------------------------------------

float positive(const TomlTable& t, std::string_view key) {
    const double v = t.required_number(key);
    if (!(v > 0.0)) t.fail(key, "must be > 0");
    return static_cast<float>(v);
}

Vec3 unit_vector(const TomlTable& t, std::string_view key, Vec3 fallback) {
    const Vec3 v = t.vec3(key).value_or(fallback);
    if (glm::length(v) == 0.0f) t.fail(key, "must not be the zero vector");
    return glm::normalize(v);
}

float scaled_radius(const TomlTable& t, const Transform& tr, float r) {
    const auto s = tr.uniform_scale();
    if (!s) t.fail("transform", "analytic shapes take only rotation, translation and uniform scale");
    return r * *s;
}

fs::path mesh_path(const TomlTable& t, const LoadContext& ctx) {
    const std::string rel = t.required_string("file");
    return fs::path(rel).is_absolute() ? fs::path(rel) : fs::path(ctx.base_dir) / rel;
}

MeshGeometry load_mesh_shape(const TomlTable& t, const LoadContext& ctx, const Transform& tr) {
    const fs::path p = mesh_path(t, ctx);
    if (!fs::exists(p)) t.fail("file", "mesh file not found: " + p.string());
    TriangleMeshData data;
    try {
        data = load_mesh(p.string());
    } catch (const InputError& e) {
        t.fail("file", e.what());
    }
    MeshGeometry m;
    m.positions = std::move(data.positions);
    m.normals = std::move(data.normals);
    m.uvs = std::move(data.uvs);
    m.indices = std::move(data.indices);
    if (!tr.identity) {
        for (Vec3& v : m.positions) v = tr.point(v);
        for (Vec3& n : m.normals) n = tr.normal(n);
        // A mirroring transform flips the winding: restore counter-clockwise.
        if (glm::determinant(glm::dmat3(tr.m)) < 0.0) {
            for (size_t i = 0; i < m.indices.size(); i += 3) std::swap(m.indices[i + 1], m.indices[i + 2]);
        }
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

// Parses one [[shapes]] entry into one or more shapes (a capped cylinder
// becomes the side plus two disks).
std::vector<ShapeGeometry> parse_geometry(const TomlTable& t, const std::string& type,
                                          const LoadContext& ctx) {
    Transform tr;
    if (const auto tt = t.table("transform")) tr = parse_transform(*tt);
    std::vector<ShapeGeometry> out;
    if (type == "sphere") {
        SphereGeometry s;
        s.center = tr.point(t.required_vec3("center"));
        s.radius = scaled_radius(t, tr, positive(t, "radius"));
        out.push_back(s);
    } else if (type == "quad") {
        const auto v = t.vec3_list("vertices");
        if (v.size() != 4) t.fail("vertices", "a quad needs exactly 4 vertices");
        const Vec3 p0 = tr.point(v[0]), p1 = tr.point(v[1]), p2 = tr.point(v[2]), p3 = tr.point(v[3]);
        const Vec3 n = glm::cross(p1 - p0, p3 - p0);
        if (glm::length(n) == 0.0f) t.fail("vertices", "the quad is degenerate (zero area)");
        const QuadGeometry q = QuadGeometry::make(p0, p1, p2, p3);
        const float off_plane = std::abs(glm::dot(glm::normalize(n), q.v[2] - q.v[0]));
        const float size = glm::length(q.v[2] - q.v[0]);
        if (off_plane > 1e-4f * size) t.fail("vertices", "the 4 vertices must lie in one plane");
        out.push_back(q);
    } else if (type == "disk") {
        DiskGeometry d;
        d.center = tr.point(t.required_vec3("center"));
        d.normal = tr.normal(unit_vector(t, "normal", Vec3(0, 1, 0)));
        d.radius = scaled_radius(t, tr, positive(t, "radius"));
        out.push_back(d);
    } else if (type == "cylinder") {
        CylinderGeometry c;
        c.base = tr.point(t.required_vec3("base"));
        c.axis = glm::normalize(tr.vector(unit_vector(t, "axis", Vec3(0, 1, 0))));
        const float s = scaled_radius(t, tr, 1.0f);
        c.radius = s * positive(t, "radius");
        c.height = s * positive(t, "height");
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

// Radiance of a uniform Lambertian emitter from radiance, power or lumens.
Color parse_emitter_radiance(const TomlTable& t, float area, bool two_sided) {
    const int given = t.has("radiance") + t.has("power") + t.has("lumens");
    if (given != 1) t.fail("radiance", "an emitter needs exactly one of radiance, power, lumens");
    const float projected = kPi * area * (two_sided ? 2.0f : 1.0f);  // Phi = L * pi * A
    Color L;
    if (t.has("radiance")) {
        L = *t.color("radiance");
    } else if (t.has("power")) {
        L = *t.color("power") / projected;
    } else {
        const float lm = static_cast<float>(*t.number("lumens"));
        if (lm < 0.0f) t.fail("lumens", "must not be negative");
        L = photometric_to_radiometric(lm, t.color("color").value_or(Color(1.0f))) / projected;
    }
    if (L.has_negative()) t.fail(t.has("radiance") ? "radiance" : "power", "must not be negative");
    return L;
}

void add_emitter(const TomlTable& e, Scene& scene, uint32_t shape_index) {
    AreaLight l;
    l.shape = shape_index;
    l.two_sided = e.boolean("two_sided", false);
    l.L = parse_emitter_radiance(e, shape_area(scene.shapes[shape_index].geometry), l.two_sided);
    e.finish();
    scene.shapes[shape_index].light = static_cast<int32_t>(scene.lights.size());
    scene.lights.push_back(l);
}

void parse_shape(const TomlTable& t, LoadContext& ctx) {
    const std::string type = t.choice("type", "", {"sphere", "quad", "disk", "cylinder", "mesh"});
    const std::string mat = t.required_string("material");
    const auto it = ctx.material_ids.find(mat);
    if (it == ctx.material_ids.end()) t.fail("material", "no material named \"" + mat + "\"");
    const std::string name = t.string("name", type + std::to_string(ctx.scene->shapes.size()));
    const auto pieces = parse_geometry(t, type, ctx);
    if (type == "mesh" && std::holds_alternative<DielectricBsdf>(ctx.scene->materials[it->second])) {
        warn_about_glass_mesh(std::get<MeshGeometry>(pieces[0]), mesh_path(t, ctx).string(), mat);
    }
    const auto emitter = t.table("emitter");
    if (emitter && pieces.size() > 1) t.fail("emitter", "capped cylinders cannot emit; use caps = \"none\"");
    for (const ShapeGeometry& g : pieces) {
        ctx.scene->shapes.push_back(Shape{name, g, it->second, -1});
    }
    if (emitter) add_emitter(*emitter, *ctx.scene, static_cast<uint32_t>(ctx.scene->shapes.size() - 1));
    t.finish();
}

// ---- delta lights -----------------------------------------------------------

// Intensity (W/sr) of a delta light from intensity, power, candela or lumens;
// `solid_angle_factor` converts power to intensity (4 pi for a point light).
Color parse_intensity(const TomlTable& t, float power_per_intensity) {
    const int given = t.has("intensity") + t.has("power") + t.has("candela") + t.has("lumens");
    if (given != 1) t.fail("intensity", "give exactly one of intensity, power, candela, lumens");
    // A colour goes with photometric quantities only (radiometric ones are RGB).
    const auto color = [&t] { return t.color("color").value_or(Color(1.0f)); };
    Color I;
    if (t.has("intensity")) {
        I = *t.color("intensity");
    } else if (t.has("power")) {
        I = *t.color("power") / power_per_intensity;
    } else if (t.has("candela")) {
        I = photometric_to_radiometric(static_cast<float>(*t.number("candela")), color());
    } else {
        I = photometric_to_radiometric(static_cast<float>(*t.number("lumens")), color()) /
            power_per_intensity;
    }
    if (I.has_negative()) t.fail("intensity", "must not be negative");
    return I;
}

Vec3 light_direction(const TomlTable& t, const Vec3& position, Vec3 fallback) {
    if (t.has("look_at") && t.has("direction")) t.fail("direction", "give direction or look_at, not both");
    if (const auto target = t.vec3("look_at")) {
        if (*target == position) t.fail("look_at", "must differ from position");
        return glm::normalize(*target - position);
    }
    return unit_vector(t, "direction", fallback);
}

void parse_light(const TomlTable& t, LoadContext& ctx) {
    const std::string type = t.choice("type", "", {"point", "spot", "ies", "sphere", "quad", "disk"});
    Scene& scene = *ctx.scene;
    if (type == "sphere" || type == "quad" || type == "disk") {
        // An emitting shape whose surface reflects nothing.
        const uint32_t black = static_cast<uint32_t>(scene.materials.size());
        scene.materials.push_back(DiffuseBsdf{Color(0.0f)});
        scene.material_names.push_back("(light " + std::to_string(scene.lights.size()) + ")");
        const auto pieces = parse_geometry(t, type, ctx);
        scene.shapes.push_back(Shape{t.string("name", "light" + std::to_string(scene.lights.size())),
                                     pieces[0], black, -1});
        add_emitter(t, scene, static_cast<uint32_t>(scene.shapes.size() - 1));
        return;
    }
    const Vec3 position = t.required_vec3("position");
    if (type == "point") {
        scene.lights.push_back(PointLight{position, parse_intensity(t, 4.0f * kPi)});
    } else if (type == "spot") {
        SpotLight s;
        s.position = position;
        s.frame = Frame(light_direction(t, position, Vec3(0, -1, 0)));
        const float cone = static_cast<float>(t.required_number("cone_angle"));
        const float falloff = static_cast<float>(t.number("falloff", 0.0));
        if (!(cone > 0.0f && cone < 360.0f)) t.fail("cone_angle", "must be in (0, 360) degrees");
        if (!(falloff >= 0.0f && falloff <= cone * 0.5f)) {
            t.fail("falloff", "must be in [0, cone_angle / 2] degrees");
        }
        s.cos_outer = std::cos(radians(cone * 0.5f));
        s.cos_inner = std::cos(radians(cone * 0.5f - falloff));
        const float power_per_intensity =
            2.0f * kPi * ((1.0f - s.cos_inner) + 0.5f * (s.cos_inner - s.cos_outer));
        s.I = parse_intensity(t, power_per_intensity);
        scene.lights.push_back(s);
    } else {
        GoniometricLight g;
        g.position = position;
        const std::string rel = t.required_string("file");
        const fs::path p = fs::path(rel).is_absolute() ? fs::path(rel) : fs::path(ctx.base_dir) / rel;
        if (!fs::exists(p)) t.fail("file", "IES file not found: " + p.string());
        g.file = p.string();
        IesProfile profile;
        try {
            profile = load_ies(p.string());
        } catch (const InputError& e) {
            t.fail("file", e.what());
        }
        const Vec3 dir = light_direction(t, position, Vec3(0, -1, 0));
        const float rotate = static_cast<float>(t.number("rotate", 0.0));
        const Frame base(dir);
        const float c = std::cos(radians(rotate)), s = std::sin(radians(rotate));
        g.frame.n = base.n;
        g.frame.s = c * base.s + s * base.t;
        g.frame.t = glm::cross(g.frame.n, g.frame.s);
        auto dist = std::make_shared<GoniometricDistribution>(profile);
        const Color color = t.color("color").value_or(Color(1.0f));
        float scale = static_cast<float>(t.number("scale", 1.0));
        if (!(scale >= 0.0f)) t.fail("scale", "must be >= 0");
        if (const auto lm = t.number("lumens")) {
            if (dist->integral() <= 0.0) t.fail("lumens", "the IES file emits no light");
            scale *= static_cast<float>(*lm / dist->integral());
        }
        // Candela to W/sr (core/photometry.h).
        g.I_per_unit = photometric_to_radiometric(scale, color);
        g.distribution = std::move(dist);
        scene.lights.push_back(g);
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

Scene load_from_table(const toml::table& root, const std::string& source, const std::string& base_dir) {
    Scene scene;
    scene.file = source;
    scene.name = output_name(source);
    const TomlTable t(root, "", source);
    LoadContext ctx{base_dir, {}, &scene};

    const auto camera = t.table("camera");
    if (!camera) t.fail("camera", "the scene needs a [camera] table");
    scene.camera = parse_camera(*camera);

    if (const auto mats = t.table("materials")) {
        for (const auto& [k, node] : *root["materials"].as_table()) {
            const std::string name(k.str());
            const auto mt = mats->table(name);
            ctx.material_ids[name] = static_cast<uint32_t>(scene.materials.size());
            scene.materials.push_back(parse_material(*mt));
            scene.material_names.push_back(name);
        }
    }
    for (const TomlTable& s : t.table_array("shapes")) parse_shape(s, ctx);
    for (const TomlTable& l : t.table_array("lights")) parse_light(l, ctx);
    t.finish();
    if (scene.lights.empty()) log_warning(source + ": the scene has no light; the image will be black");
    if (scene.shapes.empty()) log_warning(source + ": the scene has no shapes");
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Color power = light_power(scene.lights[i], scene);
        if (!power.is_finite()) {
            throw InputError(source, 0, "lights", "light " + std::to_string(i) + " has non-finite power");
        }
    }
    scene.finalize();
    return scene;
}

}  // namespace

Scene load_scene(const std::string& path) {
    if (!fs::exists(path)) throw InputError(path, 0, "", "scene file not found");
    const toml::table root = parse_toml_file(path);
    return load_from_table(root, path, fs::absolute(path).parent_path().string());
}

Scene load_scene_from_string(const std::string& text, const std::string& source_name,
                             const std::string& base_dir) {
    const toml::table root = parse_toml_string(text, source_name);
    return load_from_table(root, source_name, base_dir);
}

}  // namespace caustica
