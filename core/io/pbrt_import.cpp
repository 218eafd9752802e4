#include "core/io/pbrt_import.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>

#include "core/bsdf.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/image_io.h"
#include "core/io/mesh_data.h"
#include "core/io/number_text.h"
#include "core/io/scene_loader.h"
#include "core/io/toml_build.h"
#include "core/math.h"
#include "core/spectral.h"
#include "core/spectrum.h"

namespace caustica {

namespace fs = std::filesystem;

const PbrtImport::Origin* PbrtImport::origin_of(const std::string& key) const {
    const Origin* best = nullptr;
    for (const Origin& o : origins) {
        const bool prefix = key.compare(0, o.key.size(), o.key) == 0 &&
                            (key.size() == o.key.size() || key[o.key.size()] == '.' || key[o.key.size()] == '[');
        if (prefix && (!best || o.key.size() > best->key.size())) best = &o;
    }
    return best;
}

bool is_pbrt_file(const std::string& path) {
    return lowercase_extension(path) == ".pbrt";
}

namespace {

constexpr int kMaxIncludeDepth = 32;
// What the inline meshes of one import may hold in all, in numbers
// (positions, indices, normals and uvs; an ObjectInstance's copies count
// again): each takes some 60 bytes in the table and more in the scene
// built from it, and a few bytes of pbrt text can make 70,000 (an
// ellipsoid) or copy any number of them (an instance).
constexpr uint64_t kMaxInlineNumbers = uint64_t(1) << 24;
// Shapes in all, instances included: an ObjectInstance's meshes are
// instances of meshes defined once (the scene's [meshes]), some 640 bytes
// each; its analytic shapes are copies.
constexpr uint64_t kMaxShapes = uint64_t(1) << 22;
// What an instance of an object's mesh takes while imported and loaded: its
// table (type, mesh, material, name and a 16-number transform, some 1.5 to
// 2 KB in toml++) and its shape (kInstanceBytes, core/io/scene_loader.h).
constexpr uint64_t kInstanceTableBytes = 2048 + kInstanceBytes;
constexpr double kPiDouble = 3.14159265358979323846;

// ---------------------------------------------------------------- tokens

struct Token {
    enum Kind { Word, String, Number, Open, Close, End } kind = End;
    std::string text;
    double number = 0.0;
    int line = 0;
};

class Lexer {
  public:
    Lexer(std::string text, std::string file, std::string dir)
        : text_(std::move(text)), file_(std::move(file)), dir_(std::move(dir)) {}
    const std::string& file() const { return file_; }
    const std::string& dir() const { return dir_; }
    int line() const { return line_; }

    Token next() {
        for (;;) {
            while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
                if (text_[pos_] == '\n') ++line_;
                ++pos_;
            }
            if (pos_ < text_.size() && text_[pos_] == '#') {
                while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
                continue;
            }
            break;
        }
        Token t;
        t.line = line_;
        if (pos_ >= text_.size()) return t;
        const char c = text_[pos_];
        if (c == '[' || c == ']') {
            ++pos_;
            t.kind = c == '[' ? Token::Open : Token::Close;
            t.text = std::string(1, c);
            return t;
        }
        if (c == '"') {
            ++pos_;
            std::string s;
            while (pos_ < text_.size() && text_[pos_] != '"') {
                if (text_[pos_] == '\n') throw InputError(file_, line_, "", "unterminated string (a newline inside quotes)");
                if (text_[pos_] == '\\' && pos_ + 1 < text_.size()) {
                    s += escaped(text_[++pos_]);
                    ++pos_;
                    continue;
                }
                s += text_[pos_++];
            }
            if (pos_ >= text_.size()) throw InputError(file_, line_, "", "unterminated string at the end of the file");
            ++pos_;
            t.kind = Token::String;
            t.text = std::move(s);
            return t;
        }
        const size_t start = pos_;
        while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) && text_[pos_] != '[' &&
               text_[pos_] != ']' && text_[pos_] != '"' && text_[pos_] != '#') {
            ++pos_;
        }
        t.text = text_.substr(start, pos_ - start);
        const char f = t.text[0];
        if (std::isdigit(static_cast<unsigned char>(f)) || f == '-' || f == '+' || f == '.') {
            char* end = nullptr;
            t.number = std::strtod(t.text.c_str(), &end);
            if (end != t.text.c_str() + t.text.size()) throw InputError(file_, line_, "", "\"" + t.text + "\" is not a number");
            if (!std::isfinite(t.number)) throw InputError(file_, line_, "", "\"" + t.text + "\" is not a finite number");
            t.kind = Token::Number;
        } else {
            t.kind = Token::Word;
        }
        return t;
    }

  private:
    std::string text_, file_, dir_;
    size_t pos_ = 0;
    int line_ = 1;

    // The character a backslash and `c` stand for in a string: pbrt-v4's
    // escapes, any other an error.
    char escaped(char c) const {
        switch (c) {
            case 'b': return '\b';
            case 'f': return '\f';
            case 'n': return '\n';
            case 'r': return '\r';
            case 't': return '\t';
            case '\\': return '\\';
            case '\'': return '\'';
            case '"': return '"';
            default: break;
        }
        const auto u = static_cast<unsigned char>(c);
        char shown[40];
        std::snprintf(shown, sizeof shown, std::isprint(u) ? "\\%c" : "(a backslash before byte 0x%02x)", u);
        throw InputError(file_, line_, "", std::string("unexpected escaped character ") + shown +
                                               " in a string (the escapes are \\b \\f \\n \\r \\t \\\\ \\' \\\")");
    }
};

// ---------------------------------------------------------------- parameters

struct Param {
    std::string type, name;
    std::vector<double> numbers;
    std::vector<std::string> strings;
    std::vector<bool> bools;
    std::string file;
    int line = 0;
    mutable bool used = false;
};

// A spectrum-valued parameter: RGB, a blackbody temperature, a named
// spectrum, sampled (wavelength, value) pairs, or a texture's name.
struct SpectrumValue {
    enum Kind { Rgb, Blackbody, Named, Samples, Texture } kind = Rgb;
    Color rgb{0.0f};
    double temperature = 0.0;
    std::string name;
    std::vector<double> samples;
};

class Params {
  public:
    std::vector<Param> list;
    std::string directive;  // for messages: `Shape "sphere"`

    // The parameter of that name; of two, the later (pbrt-v4's lookup
    // order: it reverses a directive's parameters).
    const Param* find(const std::string& name) const {
        for (auto p = list.rbegin(); p != list.rend(); ++p) {
            if (p->name == name) {
                p->used = true;
                return &*p;
            }
        }
        return nullptr;
    }
    [[noreturn]] void fail(const Param& p, const std::string& message) const {
        throw InputError(p.file, p.line, p.name, message);
    }
    double number(const std::string& name, double fallback) const {
        const Param* p = find(name);
        if (!p) return fallback;
        if (p->type != "float" && p->type != "integer") fail(*p, "expected a float or integer parameter, found \"" + p->type + "\"");
        if (p->numbers.size() != 1) fail(*p, "expected one number, found " + std::to_string(p->numbers.size()));
        if (p->type == "integer" && p->numbers[0] != std::floor(p->numbers[0])) fail(*p, "an integer parameter must be a whole number");
        return p->numbers[0];
    }
    bool boolean(const std::string& name, bool fallback) const {
        const Param* p = find(name);
        if (!p) return fallback;
        if (p->type != "bool") fail(*p, "expected a bool parameter, found \"" + p->type + "\"");
        if (p->bools.size() != 1) fail(*p, "expected one value, true or false");
        return p->bools[0];
    }
    std::optional<std::string> string(const std::string& name) const {
        const Param* p = find(name);
        if (!p) return std::nullopt;
        if (p->type != "string" && p->type != "texture") fail(*p, "expected a string parameter, found \"" + p->type + "\"");
        if (p->strings.size() != 1) fail(*p, "expected one string");
        return p->strings[0];
    }
    // n-tuples of numbers ("point3 P": 3 per point) of a type among `types`.
    std::vector<double> numbers(const std::string& name, std::initializer_list<const char*> types, size_t per) const {
        const Param* p = find(name);
        if (!p) return {};
        bool ok = false;
        for (const char* t : types) ok = ok || p->type == t;
        if (!ok) fail(*p, "unexpected parameter type \"" + p->type + "\"");
        if (p->numbers.size() % per != 0 || (p->numbers.empty() && !p->strings.empty())) {
            fail(*p, "expected a multiple of " + std::to_string(per) + " numbers, found " + std::to_string(p->numbers.size()));
        }
        return p->numbers;
    }
    std::optional<DVec3> point(const std::string& name) const {
        const auto v = numbers(name, {"point3", "point", "vector3", "vector", "normal3", "normal"}, 3);
        if (v.empty()) return std::nullopt;
        if (v.size() != 3) fail(*find(name), "expected one point (3 numbers)");
        return DVec3(v[0], v[1], v[2]);
    }
    std::optional<SpectrumValue> spectrum(const std::string& name) const {
        const Param* p = find(name);
        if (!p) return std::nullopt;
        SpectrumValue s;
        if (p->type == "rgb" || p->type == "color") {
            if (p->numbers.size() != 3) fail(*p, "expected 3 numbers (r, g, b)");
            s.rgb = Color(float(p->numbers[0]), float(p->numbers[1]), float(p->numbers[2]));
            if (!s.rgb.is_finite()) fail(*p, "must be at most 3.4e38 in magnitude (a float)");
        } else if (p->type == "blackbody") {
            if (p->numbers.empty() || p->numbers.size() > 2) fail(*p, "expected a temperature in kelvin");
            s.kind = SpectrumValue::Blackbody;
            s.temperature = p->numbers[0];
            if (!(s.temperature >= 500.0 && s.temperature <= 100000.0)) fail(*p, "the temperature must be in [500, 100000] K");
        } else if (p->type == "spectrum") {
            if (p->strings.size() == 1 && p->numbers.empty()) {
                s.kind = SpectrumValue::Named;
                s.name = p->strings[0];
            } else if (!p->numbers.empty() && p->numbers.size() % 2 == 0) {
                s.kind = SpectrumValue::Samples;
                s.samples = p->numbers;
            } else {
                fail(*p, "expected a named spectrum or (wavelength, value) pairs");
            }
        } else if (p->type == "texture") {
            if (p->strings.size() != 1) fail(*p, "expected one texture name");
            s.kind = SpectrumValue::Texture;
            s.name = p->strings[0];
        } else if (p->type == "float") {
            if (p->numbers.size() != 1) fail(*p, "expected one number");
            s.rgb = Color(float(p->numbers[0]));
        } else {
            fail(*p, "unexpected parameter type \"" + p->type + "\" for a spectrum");
        }
        return s;
    }
};

// ---------------------------------------------------------------- the reader

toml::array color_array(const Color& c) { return toml::array{double(c.r), double(c.g), double(c.b)}; }


bool is_similarity(const glm::dmat4& m) {
    const glm::dmat3 a(m);
    const double s0 = glm::length(a[0]), s1 = glm::length(a[1]), s2 = glm::length(a[2]);
    const double tol = 1e-5 * std::max({s0, s1, s2});
    return std::abs(s0 - s1) <= tol && std::abs(s0 - s2) <= tol && std::abs(glm::dot(a[0], a[1])) <= tol * s0 &&
           std::abs(glm::dot(a[0], a[2])) <= tol * s0 && std::abs(glm::dot(a[1], a[2])) <= tol * s0;
}

// Whether linear map `a` keeps circles in the plane its first two columns
// span round: those columns orthogonal and of one length.
bool round_in_plane(const glm::dmat3& a) {
    const double s0 = glm::length(a[0]), s1 = glm::length(a[1]);
    const double tol = 1e-5 * std::max(s0, s1);
    return std::abs(s0 - s1) <= tol && std::abs(glm::dot(a[0], a[1])) <= tol * s0;
}

DVec3 point_of(const glm::dmat4& m, const DVec3& p) { return DVec3(m * glm::dvec4(p, 1.0)); }

// A disk of normal +z at height h that `m` keeps round but scales or shears
// along its normal: the same disk in a similar frame (the plane's two axes,
// and its normal as long, on the side m's z is) whose origin is the disk's
// centre. None where m makes it an ellipse.
std::optional<glm::dmat4> round_disk_frame(const glm::dmat4& m, double h) {
    const glm::dmat3 a(m);
    if (!round_in_plane(a)) return std::nullopt;
    const DVec3 n = glm::normalize(glm::cross(a[0], a[1])) * (glm::determinant(a) < 0.0 ? -1.0 : 1.0);
    return glm::dmat4(glm::dvec4(a[0], 0.0), glm::dvec4(a[1], 0.0), glm::dvec4(glm::length(a[0]) * n, 0.0),
                      glm::dvec4(point_of(m, DVec3(0.0, 0.0, h)), 1.0));
}

// A cylinder of axis z that `m` keeps round across its axis, scaled along
// it only: the same cylinder in a similar frame (the axis as long as the
// cross-section's), its heights scaled by `*k`. None where m makes it
// elliptic or oblique.
std::optional<glm::dmat4> round_cylinder_frame(const glm::dmat4& m, double* k) {
    const glm::dmat3 a(m);
    const double tol = 1e-5 * glm::length(a[0]) * glm::length(a[2]);
    if (!round_in_plane(a) || std::abs(glm::dot(a[0], a[2])) > tol || std::abs(glm::dot(a[1], a[2])) > tol) {
        return std::nullopt;
    }
    *k = glm::length(a[2]) / glm::length(a[0]);
    glm::dmat4 frame = m;
    frame[2] = glm::dvec4(a[2] / *k, 0.0);
    return frame;
}

struct ShapeEntry {
    toml::table shape;  // without its transform
    glm::dmat4 m{1.0};  // world from object
    std::string file;
    int line = 0;
    // What an analytic shape's table does not say and its mesh needs, made
    // for an instance that does not keep it analytic: ReverseOrientation
    // where it was defined, a disk's inner radius.
    bool reverse = false;
    double inner_radius = 0.0;
};

struct AreaLightState {
    toml::table emitter;
    bool power_given = false;  // "power": pbrt gives it to each shape (each triangle)
};

struct GraphicsState {
    glm::dmat4 ctm{1.0};
    bool reverse = false;
    std::string material;  // a key of the scene's materials; "" for the default
    std::optional<AreaLightState> area;
};

class Importer {
  public:
    explicit Importer(PbrtImport& out) : out_(out) {}

    void run(std::string text, const std::string& file, const std::string& dir) {
        push(std::move(text), file, dir);
        for (;;) {
            const Token t = next();
            if (t.kind == Token::End) break;
            if (t.kind != Token::Word) throw InputError(file_(), t.line, "", "expected a directive, found \"" + t.text + "\"");
            directive(t);
        }
        finish();
    }

  private:
    PbrtImport& out_;
    std::vector<std::unique_ptr<Lexer>> lexers_;
    std::optional<Token> peeked_;
    std::string peeked_file_;
    std::string last_file_;

    GraphicsState state_;
    std::vector<GraphicsState> stack_;
    std::vector<std::pair<std::string, int>> attribute_begins_;  // each of stack_'s file and line
    std::vector<glm::dmat4> transform_stack_;
    std::map<std::string, glm::dmat4> coordinate_systems_;
    std::map<std::string, std::string> named_materials_;  // pbrt name -> key
    struct Texture {
        Color value{0.5f};
        // An imagemap: the scene.toml texture table (texture, scale,
        // uv_scale, uv_offset, wrap, encoding); empty for a constant.
        toml::table image;
    };
    std::map<std::string, Texture> textures_;        // "spectrum" textures
    std::map<std::string, Texture> float_textures_;  // "float" textures
    std::map<std::string, std::vector<ShapeEntry>> objects_;
    // By object name, which ObjectBegin defined it (a name may be defined
    // again); the meshes instances share, by key.
    std::map<std::string, int> object_generation_;
    int object_definitions_ = 0;
    toml::table meshes_;
    uint64_t instance_bytes_ = 0;
    std::vector<ShapeEntry>* object_ = nullptr;  // inside ObjectBegin
    std::string object_name_;
    std::string object_file_;  // the ObjectBegin's
    int object_line_ = 0;
    std::map<std::string, std::pair<std::string, int>> object_begins_;  // by name, the first ObjectBegin's file and line
    std::vector<ShapeEntry> shapes_;
    toml::table materials_;
    toml::array lights_;
    int material_count_ = 0;
    uint64_t inline_numbers_ = 0;
    uint64_t shape_count_ = 0;
    bool world_ = false;
    std::string world_file_;  // the WorldBegin's
    int world_line_ = 0;

    // Camera and film, resolved at the end.
    std::optional<glm::dmat4> camera_from_world_;
    std::string camera_file_;
    int camera_line_ = 0;
    double fov_ = 90.0, lens_radius_ = 0.0, focal_distance_ = 1e6;
    bool focal_given_ = false;
    int xres_ = 1280, yres_ = 720;
    std::optional<int> max_depth_, spp_;

    const std::string& file_() const { return lexers_.empty() ? last_file_ : lexers_.back()->file(); }
    // pbrt-v4 resolves every relative filename (Include, Import, textures,
    // meshes, images) against the main file's directory.
    const std::string& dir_() const { return lexers_.front()->dir(); }
    // A file a directive names, relative to the main file's folder (as
    // pbrt-v4 resolves them) unless absolute.
    fs::path path_of(const std::string& name) const {
        return fs::path(name).is_absolute() ? fs::path(name) : fs::path(dir_()) / name;
    }

    // A file to read next: the main one, or one an Include at `line` of
    // the file being read names (an error there if it nests too deep).
    void push(std::string text, const std::string& file, const std::string& dir, int line = 0) {
        if (lexers_.size() >= kMaxIncludeDepth) {
            fail(line, "Include", "Include nests more than " + std::to_string(kMaxIncludeDepth) + " deep (a cycle?)");
        }
        lexers_.push_back(std::make_unique<Lexer>(std::move(text), file, dir));
    }

    Token raw_next() {
        while (!lexers_.empty()) {
            Token t = lexers_.back()->next();
            if (t.kind != Token::End) return t;
            last_file_ = lexers_.back()->file();
            if (lexers_.size() == 1) return t;
            lexers_.pop_back();
        }
        return Token{};
    }
    Token next() {
        if (peeked_) {
            Token t = std::move(*peeked_);
            peeked_.reset();
            return t;
        }
        return raw_next();
    }
    const Token& peek() {
        if (!peeked_) peeked_ = raw_next();
        return *peeked_;
    }

    void warn(int line, const std::string& what) { warn_at(file_(), line, what); }
    // "file:line: what", or "file: what" for a file as a whole (line 0).
    void warn_at(const std::string& file, int line, const std::string& what) {
        out_.warnings.push_back(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + what);
    }

    [[noreturn]] void fail(int line, const std::string& key, const std::string& message) {
        throw InputError(file_(), line, key, message);
    }

    double number_token(const std::string& directive) {
        const Token t = next();
        if (t.kind != Token::Number) fail(t.line, directive, "expected a number, found \"" + t.text + "\"");
        return t.number;
    }
    std::string string_token(const std::string& directive) {
        const Token t = next();
        if (t.kind != Token::String) fail(t.line, directive, "expected a quoted string, found \"" + t.text + "\"");
        return t.text;
    }
    // n numbers, bare or in brackets.
    std::vector<double> numbers(const std::string& directive, size_t n) {
        std::vector<double> v;
        const bool bracket = peek().kind == Token::Open;
        if (bracket) next();
        for (size_t i = 0; i < n; ++i) v.push_back(number_token(directive));
        if (bracket) {
            const Token t = next();
            if (t.kind != Token::Close) fail(t.line, directive, "expected ] after " + std::to_string(n) + " numbers");
        }
        return v;
    }

    Params params(const std::string& directive) {
        Params ps;
        ps.directive = directive;
        while (peek().kind == Token::String && peek().text.find_first_of(" \t") != std::string::npos) {
            const Token decl = next();
            std::istringstream in(decl.text);
            Param p;
            p.file = file_();
            p.line = decl.line;
            if (!(in >> p.type >> p.name)) fail(decl.line, directive, "a parameter needs \"type name\", found \"" + decl.text + "\"");
            std::string extra;
            if (in >> extra) fail(decl.line, p.name, "a parameter needs \"type name\", found \"" + decl.text + "\"");
            const auto value = [&](const Token& v) {
                if (v.kind == Token::Number) {
                    p.numbers.push_back(v.number);
                } else if (v.kind == Token::String) {
                    if (p.type == "bool" && (v.text == "true" || v.text == "false")) {
                        p.bools.push_back(v.text == "true");
                    } else {
                        p.strings.push_back(v.text);
                    }
                } else if (v.kind == Token::Word && (v.text == "true" || v.text == "false")) {
                    p.bools.push_back(v.text == "true");
                } else {
                    fail(v.line, p.name, "unexpected \"" + v.text + "\" in a parameter's value");
                }
            };
            if (peek().kind == Token::Open) {
                next();
                for (;;) {
                    const Token v = next();
                    if (v.kind == Token::Close) break;
                    if (v.kind == Token::End) fail(decl.line, p.name, "a [ without its ]");
                    value(v);
                }
            } else {
                const Token v = next();
                if (v.kind == Token::End) fail(decl.line, p.name, "the parameter has no value");
                value(v);
            }
            if (p.type == "bool" && p.bools.empty()) fail(decl.line, p.name, "expected true or false");
            ps.list.push_back(std::move(p));
        }
        return ps;
    }

    // Every parameter not read: one warning each.
    void unused(const Params& ps) {
        for (size_t i = 0; i < ps.list.size(); ++i) {
            const Param& p = ps.list[i];
            if (p.used) continue;
            // The one used is the last of the name (pbrt-v4 reads a
            // directive's parameters from the end).
            const auto last = std::find_if(ps.list.rbegin(), ps.list.rend(), [&](const Param& q) { return q.name == p.name; });
            const auto later = &*last != &p ? std::optional<const Param*>(&*last) : std::nullopt;
            if (later) {
                warn_at(p.file, p.line, ps.directive + ": parameter \"" + p.name + "\" is given twice; the later one (\"" + (*later)->type + " " +
                                            (*later)->name + "\" at line " + std::to_string((*later)->line) + ") is used, as pbrt-v4 does");
            } else {
                warn_at(p.file, p.line, ps.directive + ": parameter \"" + p.type + " " + p.name + "\" is not supported; ignored");
            }
        }
    }
    void ignore(const Params& ps, std::initializer_list<const char*> names) {
        for (const char* n : names) ps.find(n);
    }

    void directive(const Token& t) {
        const std::string& d = t.text;
        const int line = t.line;
        if (world_ && (d == "Camera" || d == "Film" || d == "Sampler" || d == "Integrator" || d == "PixelFilter" ||
                       d == "Accelerator" || d == "WorldBegin")) {
            // pbrt-v4 stops at these ("options cannot be set inside the
            // world block"): the camera, image and renderer are fixed at
            // WorldBegin.
            fail(line, d, "options directive " + d + " inside the world block (after the WorldBegin at " + world_file_ + ":" +
                              std::to_string(world_line_) + "); pbrt-v4 refuses it: options go before WorldBegin");
        }
        if (d == "Translate") {
            const auto v = numbers(d, 3);
            state_.ctm = state_.ctm * glm::translate(glm::dmat4(1.0), DVec3(v[0], v[1], v[2]));
        } else if (d == "Scale") {
            const auto v = numbers(d, 3);
            state_.ctm = state_.ctm * glm::scale(glm::dmat4(1.0), DVec3(v[0], v[1], v[2]));
        } else if (d == "Rotate") {
            const auto v = numbers(d, 4);
            const DVec3 axis(v[1], v[2], v[3]);
            if (!(glm::length(axis) > 0.0)) fail(line, d, "the rotation axis must not be zero");
            state_.ctm = state_.ctm * glm::rotate(glm::dmat4(1.0), std::fmod(v[0], 360.0) * kPiDouble / 180.0, glm::normalize(axis));
        } else if (d == "LookAt") {
            const auto v = numbers(d, 9);
            state_.ctm = state_.ctm * look_at(line, DVec3(v[0], v[1], v[2]), DVec3(v[3], v[4], v[5]), DVec3(v[6], v[7], v[8]));
        } else if (d == "Transform" || d == "ConcatTransform") {
            const auto v = numbers(d, 16);
            glm::dmat4 m;
            for (int c = 0; c < 4; ++c) {
                for (int r = 0; r < 4; ++r) m[c][r] = v[4 * c + r];  // pbrt: column by column
            }
            if (std::abs(glm::determinant(m)) < 1e-300) fail(line, d, "the matrix is singular");
            state_.ctm = d == "Transform" ? m : state_.ctm * m;
        } else if (d == "Identity") {
            state_.ctm = glm::dmat4(1.0);
        } else if (d == "CoordinateSystem") {
            coordinate_systems_[string_token(d)] = state_.ctm;
        } else if (d == "CoordSysTransform") {
            const std::string name = string_token(d);
            const auto it = coordinate_systems_.find(name);
            if (it == coordinate_systems_.end()) fail(line, d, "no coordinate system named \"" + name + "\"");
            state_.ctm = it->second;
        } else if (d == "ReverseOrientation") {
            state_.reverse = !state_.reverse;
        } else if (d == "AttributeBegin") {
            stack_.push_back(state_);
            attribute_begins_.emplace_back(file_(), line);
        } else if (d == "AttributeEnd") {
            if (stack_.empty()) fail(line, d, "AttributeEnd without AttributeBegin");
            state_ = stack_.back();
            stack_.pop_back();
            if (!attribute_begins_.empty()) attribute_begins_.pop_back();
        } else if (d == "TransformBegin") {
            transform_stack_.push_back(state_.ctm);
        } else if (d == "TransformEnd") {
            if (transform_stack_.empty()) fail(line, d, "TransformEnd without TransformBegin");
            state_.ctm = transform_stack_.back();
            transform_stack_.pop_back();
        } else if (d == "WorldBegin") {
            world_ = true;
            world_file_ = file_();
            world_line_ = line;
            state_.ctm = glm::dmat4(1.0);
            coordinate_systems_["world"] = state_.ctm;
        } else if (d == "WorldEnd") {
            // pbrt-v3's end of the file; nothing to do.
        } else if (d == "Camera") {
            camera(line, string_token(d));
        } else if (d == "Film") {
            film(string_token(d));
        } else if (d == "Sampler") {
            const std::string type = string_token(d);
            Params ps = params("Sampler \"" + type + "\"");
            const double spp = ps.number("pixelsamples", 16);
            if (!(spp >= 1 && spp <= 1e7)) ps.fail(*ps.find("pixelsamples"), "must be in [1, 10^7]");
            if (ps.find("pixelsamples")) spp_ = int(spp);
            ignore(ps, {"seed"});
            unused(ps);
        } else if (d == "Integrator") {
            const std::string type = string_token(d);
            Params ps = params("Integrator \"" + type + "\"");
            const double depth = ps.number("maxdepth", 5);
            if (!(depth >= 1 && depth <= 1024)) ps.fail(*ps.find("maxdepth"), "must be in [1, 1024]");
            max_depth_ = int(depth);
            // caustica's own passes replace any integrator; these only tune pbrt's.
            ignore(ps, {"regularize", "lightsampler", "radius", "photonsperiteration", "iterations", "seed",
                        "visualizestrategies", "visualizeweights", "maxcomponentvalue"});
            unused(ps);
        } else if (d == "PixelFilter") {
            const std::string type = string_token(d);
            Params ps = params("PixelFilter \"" + type + "\"");
            const double xr = ps.number("xradius", 0.5), yr = ps.number("yradius", 0.5);
            if (type != "box" || xr != 0.5 || yr != 0.5) {
                warn(line, "PixelFilter \"" + type + "\": caustica's pixel filter is a one-pixel box; the filter is ignored");
            }
            for (Param& p : ps.list) p.used = true;
        } else if (d == "Accelerator" || d == "ColorSpace" || d == "Option" || d == "Attribute" ||
                   d == "MakeNamedMedium" || d == "MediumInterface" || d == "TransformTimes" || d == "ActiveTransform") {
            skip_directive(line, d);
        } else if (d == "Material") {
            const std::string type = string_token(d);
            Params ps = params("Material \"" + type + "\"");
            state_.material = material(line, type, ps, "");
        } else if (d == "MakeNamedMaterial") {
            const std::string name = string_token(d);
            Params ps = params("MakeNamedMaterial \"" + name + "\"");
            const auto type = ps.string("type");
            if (!type) fail(line, d, "a named material needs \"string type\"");
            named_materials_[name] = material(line, *type, ps, name);
        } else if (d == "NamedMaterial") {
            const std::string name = string_token(d);
            const auto it = named_materials_.find(name);
            if (it == named_materials_.end()) fail(line, d, "no material named \"" + name + "\"");
            state_.material = it->second;
        } else if (d == "Texture") {
            texture(line);
        } else if (d == "LightSource") {
            const std::string type = string_token(d);
            Params ps = params("LightSource \"" + type + "\"");
            light(line, type, ps);
        } else if (d == "AreaLightSource") {
            const std::string type = string_token(d);
            Params ps = params("AreaLightSource \"" + type + "\"");
            area_light(line, type, ps);
        } else if (d == "Shape") {
            const std::string type = string_token(d);
            Params ps = params("Shape \"" + type + "\"");
            shape(line, type, ps);
        } else if (d == "ObjectBegin") {
            if (object_) fail(line, d, "ObjectBegin inside the definition of \"" + object_name_ + "\"");
            object_name_ = string_token(d);
            object_file_ = file_();
            object_line_ = line;
            if (const auto it = object_begins_.find(object_name_); it != object_begins_.end()) {
                // pbrt-v4 refuses a redefinition; caustica takes the later
                // one for the instances after it, as their file reads.
                warn(line, "ObjectBegin \"" + object_name_ + "\": the object is defined again (first at " + it->second.first + ":" +
                               std::to_string(it->second.second) + "); the instances after this use this definition, those before it the earlier one");
            }
            object_begins_.try_emplace(object_name_, object_file_, object_line_);
            stack_.push_back(state_);  // an AttributeBegin too, as in pbrt-v4
            attribute_begins_.emplace_back(file_(), line);
            object_ = &objects_[object_name_];
            object_->clear();
            object_generation_[object_name_] = ++object_definitions_;
        } else if (d == "ObjectEnd") {
            if (!object_) fail(line, d, "ObjectEnd without ObjectBegin");
            object_ = nullptr;
            if (stack_.empty()) fail(line, d, "ObjectEnd without ObjectBegin");
            state_ = stack_.back();
            stack_.pop_back();
            if (!attribute_begins_.empty()) attribute_begins_.pop_back();
        } else if (d == "ObjectInstance") {
            const std::string name = string_token(d);
            const auto it = objects_.find(name);
            if (it == objects_.end()) fail(line, d, "no object named \"" + name + "\"");
            if (object_) fail(line, d, "ObjectInstance inside an object definition");
            for (size_t k = 0; k < it->second.size(); ++k) {
                const ShapeEntry& e = it->second[k];
                ShapeEntry placed = e;
                placed.m = state_.ctm;
                placed.file = file_();
                placed.line = line;
                // A mesh, or an analytic shape the instance's transform
                // makes an ellipse or an ellipsoid: an instance of a shared
                // mesh. Another analytic shape: copied, in a frame of its
                // own where the transform scales it along its normal or axis.
                std::optional<ShapeEntry> copied = analytic_placed(e, state_.ctm * e.m);
                std::optional<ShapeEntry> tessellated;
                if (!copied && !is_mesh(e)) tessellated = tessellate_in_instance(name, k, e, line);
                if (instanced_mesh(name, k, tessellated ? *tessellated : e, placed.shape)) {
                    count_shape(line, d);
                    // Its table here and its shape in the scene.
                    instance_bytes_ += kInstanceTableBytes;
                    if (instance_bytes_ > input_memory_budget()) {
                        fail(line, d, "the instances would take more than the " +
                                          std::to_string(input_memory_budget() >> 20) +
                                          " MiB a scene's input may take (half the physical memory)");
                    }
                } else {
                    charge(copied->shape, line, d);
                    placed.shape = copied->shape;
                    placed.m = copied->m;
                }
                shapes_.push_back(std::move(placed));
            }
        } else if (d == "Include" || d == "Import") {
            const std::string rel = string_token(d);
            const fs::path p = path_of(rel);
            std::string text;
            try {
                text = read_input_file(p.string(), "pbrt file");
            } catch (const InputError& e) {
                fail(line, d, e.what());
            }
            push(std::move(text), p.string(), p.parent_path().string(), line);
        } else {
            fail(line, "", "unknown directive \"" + d + "\"");
        }
    }

    // A directive caustica has no use for: its arguments and parameters
    // skipped, one warning.
    void skip_directive(int line, const std::string& d) {
        std::string what = d;
        if (d == "ActiveTransform" && peek().kind == Token::Word) what += " " + next().text;  // StartTime, EndTime, All
        while (peek().kind == Token::String || peek().kind == Token::Number || peek().kind == Token::Open) {
            if (peek().kind == Token::String && peek().text.find(' ') != std::string::npos) break;
            const Token a = next();
            if (a.kind == Token::Open) {
                while (peek().kind != Token::Close && peek().kind != Token::End) next();
                next();
            } else if (a.kind == Token::String && what == d) {
                what += " \"" + a.text + "\"";
            }
        }
        Params ps = params(d);
        for (Param& p : ps.list) p.used = true;
        if (d == "ColorSpace" && what.find("\"srgb\"") != std::string::npos) return;
        warn(line, what + " is not supported; ignored");
    }

    glm::dmat4 look_at(int line, const DVec3& pos, const DVec3& look, const DVec3& up) {
        // The camera-from-world matrix of pbrt's LookAt (left-handed: +x
        // is cross(up, dir)).
        const DVec3 dir = look - pos;
        if (!(glm::length(dir) > 0.0)) fail(line, "LookAt", "the eye and the target are the same point");
        const DVec3 d = glm::normalize(dir);
        const DVec3 r = glm::cross(glm::normalize(up), d);
        if (!(glm::length(r) > 1e-12)) fail(line, "LookAt", "the up vector is parallel to the viewing direction");
        const DVec3 right = glm::normalize(r);
        const DVec3 new_up = glm::cross(d, right);
        glm::dmat4 world_from_camera(1.0);
        world_from_camera[0] = glm::dvec4(right, 0.0);
        world_from_camera[1] = glm::dvec4(new_up, 0.0);
        world_from_camera[2] = glm::dvec4(d, 0.0);
        world_from_camera[3] = glm::dvec4(pos, 1.0);
        return glm::inverse(world_from_camera);
    }

    void camera(int line, const std::string& type) {
        Params ps = params("Camera \"" + type + "\"");
        if (type != "perspective") warn(line, "Camera \"" + type + "\" is not supported; a perspective camera is used");
        fov_ = ps.number("fov", 90.0);
        if (!(fov_ > 0.0 && fov_ < 180.0)) ps.fail(*ps.find("fov"), "must be in (0, 180) degrees");
        lens_radius_ = ps.number("lensradius", 0.0);
        if (lens_radius_ < 0.0) ps.fail(*ps.find("lensradius"), "must be >= 0");
        focal_given_ = ps.find("focaldistance") != nullptr;
        focal_distance_ = ps.number("focaldistance", 1e6);
        if (!(focal_distance_ > 0.0)) ps.fail(*ps.find("focaldistance"), "must be > 0");
        ignore(ps, {"shutteropen", "shutterclose"});
        unused(ps);
        camera_from_world_ = state_.ctm;
        camera_file_ = file_();
        camera_line_ = line;
        coordinate_systems_["camera"] = glm::inverse(state_.ctm);
    }

    void film(const std::string& type) {
        Params ps = params("Film \"" + type + "\"");
        const double x = ps.number("xresolution", 1280), y = ps.number("yresolution", 720);
        if (!(x >= 1 && x <= 32768)) ps.fail(*ps.find("xresolution"), "must be in [1, 32768]");
        if (!(y >= 1 && y <= 32768)) ps.fail(*ps.find("yresolution"), "must be in [1, 32768]");
        xres_ = int(x);
        yres_ = int(y);
        // Where and how pbrt writes its image: nothing caustica renders depends on them.
        ignore(ps, {"filename", "savefp16", "diagonal"});
        unused(ps);
    }

    // ------------------------------------------------------------ colours

    // The RGB of a reflectance-like value (texture: its constant, or an
    // image's average).
    Color reflectance_rgb(const Params& ps, const std::string& name, Color fallback) {
        const auto s = ps.spectrum(name);
        if (!s) return fallback;
        const Param& p = *ps.find(name);
        switch (s->kind) {
            case SpectrumValue::Rgb:
                return s->rgb;
            case SpectrumValue::Texture: {
                const auto it = textures_.find(s->name);
                if (it == textures_.end()) ps.fail(p, "no texture named \"" + s->name + "\"");
                return it->second.value;
            }
            case SpectrumValue::Samples: {
                // The values as they are (rgb_under_d65), not normalised
                // as a light's spectrum is.
                warn_at(p.file, p.line, ps.directive + ": \"" + p.name + "\": a sampled reflectance becomes its RGB under D65");
                return rgb_under_d65(sampled(s->samples, p, ps, Outside::Zero));
            }
            default:
                warn_at(p.file, p.line, ps.directive + ": \"" + p.name + "\": only RGB, constant or texture reflectances are read; 0.5 is used");
                return Color(0.5f);
        }
    }

    // A reflectance into material table m under `key`: a colour, or where
    // the parameter names an image texture, its texture table (times
    // `factor`).
    void insert_reflectance(toml::table& m, const std::string& key, const Params& ps, const std::string& name,
                            Color fallback, int line, float factor) {
        const auto s = ps.spectrum(name);
        if (s && s->kind == SpectrumValue::Texture) {
            const auto it = textures_.find(s->name);
            if (it != textures_.end() && !it->second.image.empty()) {
                toml::table t = it->second.image;
                const double scale = t["scale"].value_or(1.0) * factor;
                if (scale > 1.0) {
                    warn(line, ps.directive + ": texture \"" + s->name + "\" scaled above 1 as a reflectance; clamped to 1");
                }
                if (scale != 1.0) t.insert_or_assign("scale", std::min(scale, 1.0));
                m.insert_or_assign(key, std::move(t));
                return;
            }
        }
        m.insert_or_assign(key, color_array(checked_reflectance(reflectance_rgb(ps, name, fallback), ps, name) * factor));
    }

    // A reflectance clamped to [0, 1] per channel, warned at its parameter
    // where it is outside (pbrt-v4 refuses an RGB albedo outside [0, 1]).
    Color checked_reflectance(const Color& c, const Params& ps, const std::string& name) {
        const Color k = clamp_reflectance(c);
        if (!(k == c)) {
            const Param& p = *ps.find(name);
            const auto text = [](const Color& x) {
                std::string t = "[";
                for (int i = 0; i < 3; ++i) t.append(i ? ", " : "").append(toml_float(x[i]));
                return t.append("]");
            };
            warn_at(p.file, p.line, ps.directive + ": \"" + p.name + "\" " + text(c) + " is outside [0, 1] as a reflectance; clamped to " + text(k));
        }
        return k;
    }

    // A spectrum's colour under D65 as the project takes a reflectance's
    // (core/spectrum.h), per channel over D65's own, so that a constant
    // keeps its value.
    static Color rgb_under_d65(const std::function<double(double)>& f) {
        const auto c = reflectance_to_linear_srgb(f);
        const auto white = reflectance_to_linear_srgb([](double) { return 1.0; });
        return Color(float(c[0] / white[0]), float(c[1] / white[1]), float(c[2] / white[2]));
    }

    // (wavelength, value) pairs as a function of the wavelength, linear
    // between them. Outside them a reflectance's or an emission's is 0, as
    // pbrt-v4's PiecewiseLinear spectrum is (`Outside::Zero`); an index's
    // and a conductor's eta and k hold their end values (`Outside::Hold`),
    // where pbrt-v4's 0 would be no refraction, or no Fresnel term at all.
    enum class Outside { Zero, Hold };
    std::function<double(double)> sampled(const std::vector<double>& v, const Param& p, const Params& ps,
                                          Outside outside = Outside::Hold) {
        std::vector<std::pair<double, double>> pts;
        for (size_t i = 0; i + 1 < v.size(); i += 2) {
            if (!pts.empty() && !(v[i] > pts.back().first)) ps.fail(p, "wavelengths must increase");
            pts.emplace_back(v[i], v[i + 1]);
        }
        const bool zero = outside == Outside::Zero;
        return [pts, zero](double l) {
            if (l <= pts.front().first) return zero && l < pts.front().first ? 0.0 : pts.front().second;
            if (l >= pts.back().first) return zero && l > pts.back().first ? 0.0 : pts.back().second;
            auto it = std::lower_bound(pts.begin(), pts.end(), l, [](const auto& a, double x) { return a.first < x; });
            const auto& b = *it;
            const auto& a = *(it - 1);
            return a.second + (b.second - a.second) * (l - a.first) / (b.first - a.first);
        };
    }

    // An emitted quantity into `t`: RGB under `key` times `scale`, or a
    // spectrum (temperature or a CIE illuminant) with `key` its integral
    // over 360-830 nm such that the luminance is `scale`, pbrt-v4's
    // normalisation of a light's spectrum.
    void emission(toml::table& t, const std::string& key, const std::optional<SpectrumValue>& s, double scale,
                  const Params& ps, const std::string& name) {
        const auto by_spectrum = [&](const std::function<double(double)>& f) {
            const double y = rgb_of_spectrum(f, 1.0).luminance();
            t.insert_or_assign(key, y > 0.0 ? scale / y : 0.0);
        };
        if (!s) {
            // pbrt's default: the colour space's illuminant (D65) of luminance 1.
            t.insert_or_assign("spectrum", "D65");
            by_spectrum([d = *cie_illuminant("D65")](double l) { return d(l); });
            return;
        }
        const Param& p = *ps.find(name);
        switch (s->kind) {
            case SpectrumValue::Rgb:
                t.insert_or_assign(key, color_array(s->rgb * float(scale)));
                return;
            case SpectrumValue::Blackbody:
                t.insert_or_assign("temperature", s->temperature);
                by_spectrum([T = s->temperature](double l) { return blackbody(T, l); });
                return;
            case SpectrumValue::Named: {
                std::string n = s->name;
                if (n.rfind("stdillum-", 0) == 0) n = n.substr(9);
                if (const auto ill = cie_illuminant(n)) {
                    t.insert_or_assign("spectrum", n);
                    by_spectrum([d = *ill](double l) { return d(l); });
                    return;
                }
                warn_at(p.file, p.line, ps.directive + ": spectrum \"" + s->name + "\" is not known; D65 is used");
                t.insert_or_assign("spectrum", "D65");
                by_spectrum([d = *cie_illuminant("D65")](double l) { return d(l); });
                return;
            }
            case SpectrumValue::Samples: {
                const auto f = sampled(s->samples, p, ps, Outside::Zero);
                const double y = rgb_of_spectrum(f, 1.0).luminance();
                const Color c = y > 0.0 ? rgb_of_spectrum(f, scale / y) : Color(0.0f);
                warn_at(p.file, p.line, ps.directive + ": a sampled emission spectrum becomes its RGB");
                t.insert_or_assign(key, color_array(Color(std::max(c.r, 0.0f), std::max(c.g, 0.0f), std::max(c.b, 0.0f))));
                return;
            }
            case SpectrumValue::Texture:
                ps.fail(p, "an emitted quantity cannot be a texture");
        }
    }

    // ------------------------------------------------------------ materials

    std::string material(int line, const std::string& type, const Params& ps, const std::string& name) {
        toml::table m;
        const std::string where = (name.empty() ? "Material \"" : "MakeNamedMaterial \"") + (name.empty() ? type : name) + "\"";
        const auto nearest = [&](const std::string& what) {
            warn(line, where + ": " + what);
        };
        ignore(ps, {"type"});
        const auto warn_rough = [&] {
            for (const char* r : {"roughness", "uroughness", "vroughness"}) {
                if (roughness_value(ps, r, line) > 0.0) nearest(std::string("\"") + r + "\" > 0: caustica's " + type + " is smooth");
            }
            ignore(ps, {"remaproughness"});
        };
        if (type == "diffuse") {
            m.insert_or_assign("type", "diffuse");
            insert_reflectance(m, "albedo", ps, "reflectance", Color(0.5f), line, 1.0f);
        } else if (type == "coateddiffuse") {
            const double rough = roughness_value(ps, "roughness", line);
            // pbrt-v4's alpha: sqrt(roughness) unless remaproughness is false.
            const double alpha = std::max(ps.boolean("remaproughness", true) ? std::sqrt(rough) : rough, 1e-3);
            const double exponent = std::clamp(2.0 / (alpha * alpha) - 2.0, 1.0, 10000.0);
            m.insert_or_assign("type", "phong");
            insert_reflectance(m, "diffuse", ps, "reflectance", Color(0.5f), line, 0.96f);
            m.insert_or_assign("specular", toml::array{0.04, 0.04, 0.04});
            m.insert_or_assign("exponent", exponent);
            ignore(ps, {"thickness", "interface.eta", "eta", "g", "albedo", "maxdepth", "nsamples", "uroughness", "vroughness"});
            nearest("coateddiffuse becomes its nearest caustica material, phong (diffuse: the reflectance times 0.96; specular 0.04, the coat's Fresnel at normal incidence)");
        } else if (type == "conductor" || type == "coatedconductor") {
            if (type == "coatedconductor") nearest("coatedconductor becomes a smooth conductor (no coat)");
            warn_rough();
            m.insert_or_assign("type", "conductor");
            const auto metal_of = [](const std::string& n) -> std::string {
                static const std::map<std::string, std::string> metals = {
                    {"metal-Au", "gold"}, {"metal-Ag", "silver"}, {"metal-Cu", "copper"}, {"metal-Al", "aluminium"}};
                for (const auto& [k, v] : metals) {
                    if (n == k + "-eta" || n == k + "-k") return v;
                }
                return "";
            };
            const std::string eta_key = type == "coatedconductor" ? "conductor.eta" : "eta";
            const std::string k_key = type == "coatedconductor" ? "conductor.k" : "k";
            const std::string refl_key = type == "coatedconductor" ? "reflectance" : "reflectance";
            const auto eta = ps.spectrum(eta_key), k = ps.spectrum(k_key);
            if (const auto r = ps.spectrum(refl_key)) {
                const Color c = checked_reflectance(r->kind == SpectrumValue::Rgb ? r->rgb : reflectance_rgb(ps, refl_key, Color(0.9f)), ps, refl_key);
                if (c.max_component() >= 1.0f) m.insert_or_assign("type", "mirror");
                m.insert_or_assign("reflectance", color_array(c));
            } else if (eta && eta->kind == SpectrumValue::Named && !metal_of(eta->name).empty() && k &&
                       k->kind == SpectrumValue::Named && metal_of(k->name) == metal_of(eta->name)) {
                // Both of one named metal (with one of them alone, the other
                // is pbrt's default, copper's: below).
                m.insert_or_assign("metal", metal_of(eta->name));
            } else if (!eta && !k) {
                m.insert_or_assign("metal", "copper");  // pbrt's default conductor
            } else {
                // Each as RGB: given so, a named metal's, or a spectrum
                // (pairs, or a file) reduced to RGB; the one not given is
                // pbrt's default, copper's.
                const auto rgb_of = [&](const std::optional<SpectrumValue>& v, const std::string& key, bool is_k) -> std::optional<Color> {
                    Color e, kk;
                    if (!v) {
                        named_metal("copper", &e, &kk);
                        return is_k ? kk : e;
                    }
                    return conductor_rgb(*v, *ps.find(key), ps, metal_of, is_k);
                };
                const auto e = rgb_of(eta, eta_key, false), kk = rgb_of(k, k_key, true);
                if (e && kk) {
                    m.insert_or_assign("eta", color_array(*e));
                    m.insert_or_assign("k", color_array(*kk));
                } else {
                    const auto& unknown = e ? *k : *eta;
                    const std::string which = e ? k_key : eta_key;
                    nearest(unknown.kind == SpectrumValue::Named
                                ? "spectrum \"" + unknown.name + "\" is neither a known metal nor a spectrum file; copper is used"
                                : "a " + std::string(unknown.kind == SpectrumValue::Blackbody ? "blackbody"
                                               : unknown.kind == SpectrumValue::Texture ? "texture"
                                                                                         : "spectrum") +
                                      " \"" + which + "\" is not read for a conductor; copper is used");
                    m.insert_or_assign("metal", "copper");
                }
            }
            if (type == "coatedconductor") ignore(ps, {"interface.eta", "interface.roughness", "interface.uroughness",
                                                        "interface.vroughness", "thickness", "g", "albedo", "maxdepth", "nsamples"});
        } else if (type == "dielectric" || type == "thindielectric") {
            if (type == "thindielectric") nearest("thindielectric becomes a solid dielectric (caustica has no thin sheets)");
            warn_rough();
            m.insert_or_assign("type", "dielectric");
            const Param* p = ps.find("eta");
            if (p && p->type == "spectrum") {
                const auto s = ps.spectrum("eta");
                // pbrt-v4's named glasses (its F5, F10, F11 are SF5, SF10, SF11):
                // caustica's, N-SF5 and N-SF10 standing for the lead glasses
                // (within 3e-5 of their n_d and 0.12 of their Abbe number).
                static const std::map<std::string, std::string> glasses = {
                    {"glass-BK7", "BK7"},         {"glass-BAF10", "BAF10"}, {"glass-FK51A", "N-FK51A"},
                    {"glass-LASF9", "N-LASF9"}, {"glass-F5", "N-SF5"},    {"glass-F10", "N-SF10"},
                    {"glass-F11", "SF11"}};
                const auto it = s->kind == SpectrumValue::Named ? glasses.find(s->name) : glasses.end();
                if (it != glasses.end()) {
                    m.insert_or_assign("glass", it->second);
                } else if (s->kind == SpectrumValue::Samples) {
                    sampled_index(m, sampled(s->samples, *p, ps), *p, ps);
                } else if (std::error_code ec; s->kind == SpectrumValue::Named && fs::is_regular_file(path_of(s->name), ec)) {
                    // A spectrum file, relative to the main file's folder.
                    sampled_index(m, sampled(spectrum_file(path_of(s->name).string(), *p, ps), *p, ps), *p, ps);
                } else {
                    nearest("index spectrum \"" + (s->kind == SpectrumValue::Named ? s->name : std::string("(sampled)")) +
                            "\" is neither in caustica's catalogue nor a spectrum file; ior 1.5 is used");
                    m.insert_or_assign("ior", 1.5);
                }
            } else {
                const double eta = ps.number("eta", 1.5);
                if (!(eta >= 1.0 / 10 && eta <= 10)) ps.fail(*ps.find("eta"), "must be in [0.1, 10]");
                m.insert_or_assign("ior", eta < 1.0 ? 1.0 / eta : eta);
                if (eta < 1.0) nearest("eta < 1 (inside out) becomes 1 / eta");
            }
        } else if (type == "interface") {
            nearest("interface (a medium boundary) is not modelled; its shapes are left out");
            unused(ps);
            return kInterface;
        } else {
            m.insert_or_assign("type", "diffuse");
            m.insert_or_assign("albedo", 0.5);
            nearest("material \"" + type + "\" is not supported; a grey diffuse (0.5) is used");
            for (const Param& q : ps.list) q.used = true;
        }
        for (const char* n : {"displacement", "normalmap"}) {
            if (const Param* q = ps.find(n)) warn_at(q->file, q->line, where + ": \"" + n + "\" is not supported; ignored");
        }
        unused(ps);
        // A key of its own: generated ones and named ones never collide, and
        // a redefined name gets a new key (shapes made before keep the old).
        std::string key = name.empty() ? "pbrt" + std::to_string(material_count_++) : name;
        for (int k = 2; materials_.contains(key); ++k) {
            key = (name.empty() ? "pbrt" + std::to_string(material_count_++) : name + "#" + std::to_string(k));
        }
        materials_.insert_or_assign(key, std::move(m));
        out_.origins.push_back({"materials." + key, file_(), line});
        return key;
    }

    // An index of refraction given as (wavelength, value) pairs: its value
    // at the d line (587.56 nm) is the dielectric's ior; where it varies
    // over 400-700 nm, its dispersion as caustica's dielectric expresses
    // one, the Abbe number V_d = (n_d - 1) / (n_F - n_C) (F 486.13 nm, C
    // 656.27 nm) of the Cauchy curve through n_d (scenes/README.md,
    // "Dispersion"), warned as approximated.
    void sampled_index(toml::table& m, const std::function<double(double)>& n, const Param& p, const Params& ps) {
        const double nd = n(587.56), nF = n(486.13), nC = n(656.27);
        if (!(nd >= 0.1 && nd <= 10.0)) ps.fail(p, "the index at 587.56 nm is " + toml_double(nd) + ", not in [0.1, 10]");
        double lo = nd, hi = nd;
        for (double l = 400.0; l <= 700.0; l += 1.0) {
            lo = std::min(lo, n(l));
            hi = std::max(hi, n(l));
        }
        const std::string what = ps.directive + ": the sampled \"" + p.name + "\"";
        if (nd < 1.0) {
            m.insert_or_assign("ior", 1.0 / nd);
            warn_at(p.file, p.line, what + ": n_d < 1 (inside out) becomes 1 / n_d" +
                                        std::string(hi - lo > 1e-6 * nd ? ", without its dispersion" : ""));
            return;
        }
        m.insert_or_assign("ior", nd);
        if (!(hi - lo > 1e-6 * nd)) return;  // constant over the visible: exact
        const double v = nF > nC ? (nd - 1.0) / (nF - nC) : 0.0;
        if (!(v > 0.0)) {
            warn_at(p.file, p.line, what + " does not fall from blue to red (n_F <= n_C): its value at 587.56 nm is used, without dispersion");
            return;
        }
        const double abbe = std::clamp(v, 1.0, 1000.0);
        m.insert_or_assign("abbe", abbe);
        const auto brief = [](double x) {
            char text[32];
            std::snprintf(text, sizeof text, "%.6g", x);
            return std::string(text);
        };
        warn_at(p.file, p.line, what + " becomes n_d " + brief(nd) + " and the Abbe number " + brief(abbe) +
                                    (abbe != v ? " (its own, " + brief(v) + ", clamped to [1, 1000])" : "") +
                                    ": caustica's Cauchy curve through n_d, an approximation of the spectrum");
    }

    // A conductor's eta or k (`is_k`) as RGB: as given, a named metal's
    // (core/bsdf.h), or a spectrum — (wavelength, value) pairs, or a file of
    // them relative to the main file's folder, as pbrt-v4 reads one —
    // reduced to RGB as a reflectance is (reflectance_rgb), warned. None for
    // a name that is neither a metal nor a file, or a texture.
    std::optional<Color> conductor_rgb(const SpectrumValue& v, const Param& p, const Params& ps,
                                       const std::function<std::string(const std::string&)>& metal_of, bool is_k) {
        std::vector<double> samples;
        std::string from;
        switch (v.kind) {
            case SpectrumValue::Rgb:
                return v.rgb;
            case SpectrumValue::Samples:
                samples = v.samples;
                from = "(wavelength, value) pairs";
                break;
            case SpectrumValue::Named: {
                Color e, k;
                const std::string metal = metal_of(v.name);
                if (!metal.empty() && named_metal(metal, &e, &k)) return is_k ? k : e;
                const fs::path path = path_of(v.name);
                std::error_code ec;
                if (!fs::is_regular_file(path, ec)) return std::nullopt;
                samples = spectrum_file(path.string(), p, ps);
                from = "the file \"" + v.name + "\"";
                break;
            }
            default:
                return std::nullopt;
        }
        Color rgb = rgb_under_d65(sampled(samples, p, ps));
        for (int i = 0; i < 3; ++i) rgb[i] = std::clamp(rgb[i], 0.0f, 1000.0f);
        warn_at(p.file, p.line, ps.directive + ": \"" + p.name + "\" from " + from +
                                    " becomes its RGB under D65 (caustica's conductors take eta and k per RGB channel)");
        return rgb;
    }

    // A pbrt-v4 spectrum file: (wavelength, value) pairs, numbers
    // separated by white space, '#' to the end of a line a comment.
    std::vector<double> spectrum_file(const std::string& path, const Param& p, const Params& ps) {
        std::string text;
        try {
            text = read_input_file(path, "spectrum file");
        } catch (const InputError& e) {
            ps.fail(p, e.what());
        }
        std::vector<double> v;
        int line = 1;
        for (size_t i = 0; i < text.size();) {
            const char c = text[i];
            if (c == '\n') ++line;
            if (std::isspace(static_cast<unsigned char>(c))) {
                ++i;
            } else if (c == '#') {
                while (i < text.size() && text[i] != '\n') ++i;
            } else {
                size_t j = i;
                while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j])) && text[j] != '#') ++j;
                const std::string token = text.substr(i, j - i);
                char* end = nullptr;
                const double x = std::strtod(token.c_str(), &end);
                if (token.empty() || end != token.c_str() + token.size() || !std::isfinite(x)) {
                    throw InputError(path, line, "", "\"" + token.substr(0, 40) + "\" is not a finite number");
                }
                v.push_back(x);
                i = j;
            }
        }
        if (v.size() < 4 || v.size() % 2 != 0) {
            throw InputError(path, 0, "", "a spectrum file holds (wavelength, value) pairs, at least two; this one has " +
                                              std::to_string(v.size()) + " numbers");
        }
        return v;
    }

    // A roughness: a number, or a texture's (constant) value, warned.
    double roughness_value(const Params& ps, const std::string& name, int line) {
        const Param* p = ps.find(name);
        if (!p) return 0.0;
        if (p->type == "texture") {
            const auto it = float_textures_.find(p->strings.empty() ? "" : p->strings[0]);
            warn(line, ps.directive + ": a textured \"" + name + "\" is not supported; " +
                           (it != float_textures_.end() ? "its constant or average value" : "0") + " is used");
            return it != float_textures_.end() ? it->second.value.luminance() : 0.0;
        }
        return ps.number(name, 0.0);
    }

    static Color clamp_reflectance(Color c) {
        for (int k = 0; k < 3; ++k) c[k] = std::clamp(c[k], 0.0f, 1.0f);
        return c;
    }

    // pbrt's default material (diffuse 0.5), under a key no named
    // material has taken.
    std::string default_material() {
        if (default_key_.empty()) {
            default_key_ = "pbrt_default";
            for (int k = 2; materials_.contains(default_key_); ++k) default_key_ = "pbrt_default#" + std::to_string(k);
            toml::table m;
            m.insert_or_assign("type", "diffuse");
            m.insert_or_assign("albedo", 0.5);
            materials_.insert_or_assign(default_key_, std::move(m));
        }
        return default_key_;
    }
    std::string default_key_;

    void texture(int line) {
        const std::string name = string_token("Texture");
        const std::string kind = string_token("Texture");
        const std::string cls = string_token("Texture");
        Params ps = params("Texture \"" + name + "\"");
        Texture tex;
        if (cls == "constant") {
            tex.value = reflectance_rgb(ps, "value", Color(1.0f));
        } else if (cls == "imagemap") {
            const auto file = ps.string("filename");
            if (!file) fail(line, "Texture", "an imagemap needs \"string filename\"");
            const fs::path p = path_of(*file);
            Color avg(0.5f);
            try {
                const LayeredImage img = read_image(p.string());
                const ImageLayer* layer = img.find("");
                if (!layer && !img.layers.empty()) layer = &img.layers.front();
                if (layer) {
                    double sum[3] = {0, 0, 0};
                    const size_t n = size_t(img.width) * img.height;
                    for (size_t i = 0; i < n; ++i) {
                        for (int k = 0; k < 3; ++k) sum[k] += layer->rgb[3 * i + k];
                    }
                    // The raw average: only what a parameter that cannot be
                    // textured (a conductor's reflectance) falls back to.
                    avg = Color(float(sum[0] / n), float(sum[1] / n), float(sum[2] / n));
                }
            } catch (const std::exception& e) {
                fail(line, "Texture", std::string("imagemap \"") + *file + "\": " + e.what());
            }
            const double scale = ps.number("scale", 1.0);
            if (!(scale >= 0.0)) ps.fail(*ps.find("scale"), "must be >= 0");
            tex.value = avg * float(scale);
            // pbrt-v4's (s, t) = (uscale u + udelta, vscale v + vdelta), t = 0 at the image's bottom: caustica's uv.
            toml::table t;
            t.insert_or_assign("texture", fs::absolute(p).lexically_normal().string());
            if (scale != 1.0) t.insert_or_assign("scale", scale);
            const double su = ps.number("uscale", 1.0), sv = ps.number("vscale", 1.0);
            const double du = ps.number("udelta", 0.0), dv = ps.number("vdelta", 0.0);
            if (su != 1.0 || sv != 1.0) t.insert_or_assign("uv_scale", toml::array{su, sv});
            if (du != 0.0 || dv != 0.0) t.insert_or_assign("uv_offset", toml::array{du, dv});
            const std::string wrap = ps.string("wrap").value_or("repeat");
            if (wrap == "clamp") {
                t.insert_or_assign("wrap", "clamp");
            } else if (wrap != "repeat") {
                warn(line, "Texture \"" + name + "\": wrap \"" + wrap + "\" is not supported; repeat is used");
            }
            const std::string encoding = ps.string("encoding").value_or("");
            if (encoding == "sRGB") {
                t.insert_or_assign("encoding", "srgb");
            } else if (encoding == "linear") {
                t.insert_or_assign("encoding", "linear");
            } else if (!encoding.empty()) {
                warn(line, "Texture \"" + name + "\": encoding \"" + encoding + "\" is not supported; the file's own is used");
            }
            if (ps.boolean("invert", false)) warn(line, "Texture \"" + name + "\": invert is not supported; ignored");
            const std::string mapping = ps.string("mapping").value_or("uv");
            if (mapping != "uv") warn(line, "Texture \"" + name + "\": mapping \"" + mapping + "\" is not supported; the surface's uv is used");
            ignore(ps, {"filter", "maxanisotropy"});
            tex.image = std::move(t);
        } else if (cls == "scale" || cls == "mix") {
            warn(line, "Texture \"" + name + "\": class \"" + cls + "\" is not supported; 0.5 is used");
            for (const Param& p : ps.list) p.used = true;
        } else {
            warn(line, "Texture \"" + name + "\": class \"" + cls + "\" is not supported; 0.5 is used");
            for (const Param& p : ps.list) p.used = true;
        }
        unused(ps);
        (kind == "float" ? float_textures_ : textures_)[name] = tex;
    }

    // ------------------------------------------------------------ lights

    DVec3 vector_of(const glm::dmat4& m, const DVec3& v) { return glm::dmat3(m) * v; }

    void light(int line, const std::string& type, const Params& ps) {
        if (object_) fail(line, "LightSource", "lights inside an object definition are not supported");
        toml::table l;
        const double scale = ps.number("scale", 1.0);
        if (!(scale >= 0.0)) ps.fail(*ps.find("scale"), "must be >= 0");
        const double power = ps.number("power", -1.0);
        if (type == "point" || type == "spot") {
            const DVec3 from = point_of(state_.ctm, ps.point("from").value_or(DVec3(0.0)));
            l.insert_or_assign("type", type);
            l.insert_or_assign("position", vec3_array(from));
            const auto I = ps.spectrum("I");
            double s = scale;
            double k_e = 4.0 * kPiDouble;
            if (type == "spot") {
                const DVec3 to = point_of(state_.ctm, ps.point("to").value_or(DVec3(0, 0, 1)));
                const double cone = ps.number("coneangle", 30.0), delta = ps.number("conedeltaangle", 5.0);
                if (!(cone > 0.0 && cone < 180.0)) ps.fail(*ps.find("coneangle"), "must be in (0, 180) degrees");
                l.insert_or_assign("look_at", vec3_array(to));
                l.insert_or_assign("cone_angle", 2.0 * cone);
                l.insert_or_assign("falloff", std::clamp(delta, 0.0, cone));
                const double cos_end = std::cos(cone * kPiDouble / 180.0);
                const double cos_start = std::cos(std::max(0.0, cone - delta) * kPiDouble / 180.0);
                k_e = 2.0 * kPiDouble * ((1.0 - cos_start) + (cos_start - cos_end) / 2.0);
            }
            // pbrt-v4's "power": scale times power / k_e, the spectrum
            // normalised to luminance 1 (an RGB multiplier is kept, as pbrt
            // keeps it); its units are the RGB ones, no 683.
            if (power > 0.0) s = scale * power / k_e;
            emission(l, "intensity", I, s, ps, "I");
        } else if (type == "goniometric") {
            // pbrt-v4: an equal-area square of intensities at the CTM's
            // origin, one channel (the average of R, G, B), in the light's
            // frame with y and z swapped (the square's pole is the light's +y).
            const auto file = ps.string("filename");
            if (!file) fail(line, "filename", "a goniometric light needs its image (filename)");
            const fs::path p = path_of(*file);
            l.insert_or_assign("type", "goniometric");
            l.insert_or_assign("file", fs::absolute(p).lexically_normal().string());
            l.insert_or_assign("mapping", "equal-area");
            l.insert_or_assign("monochrome", true);
            l.insert_or_assign("position", vec3_array(point_of(state_.ctm, DVec3(0.0))));
            const glm::dmat3 swap_yz(1, 0, 0, 0, 0, 1, 0, 1, 0);
            // The CTM's rotation: pbrt-v4 normalises the light-space
            // direction of a scaled CTM; caustica's frame is a rotation
            // (the loader takes a uniform scale out; anything else is
            // replaced by Gram-Schmidt of the CTM's columns, warned).
            glm::dmat3 c = glm::dmat3(state_.ctm);
            if (!similarity_scale(c)) {
                warn(line, "LightSource \"goniometric\" under a non-uniform scale or shear: its rotation is used");
                const glm::dvec3 x = glm::normalize(c[0]);
                const glm::dvec3 y = glm::normalize(c[1] - glm::dot(c[1], x) * x);
                const glm::dvec3 z = glm::cross(x, y) * (glm::determinant(c) < 0.0 ? -1.0 : 1.0);
                c = glm::dmat3(x, y, z);
            }
            const glm::dmat3 r = c * swap_yz;
            l.insert_or_assign("transform", matrix_table(glm::dmat4(r)));
            // "power": pbrt-v4 divides by the integral of the image over the
            // sphere, as caustica's power does.
            const auto I = ps.spectrum("I");
            if (power > 0.0) {
                emission(l, "power", I, scale * power, ps, "I");
            } else {
                emission(l, "intensity", I, scale, ps, "I");
            }
        } else if (type == "distant") {
            const DVec3 from = ps.point("from").value_or(DVec3(0.0)), to = ps.point("to").value_or(DVec3(0, 0, 1));
            const DVec3 d = vector_of(state_.ctm, to - from);
            if (!(glm::length(d) > 0.0)) fail(line, "to", "from and to must differ");
            l.insert_or_assign("type", "sun");
            l.insert_or_assign("direction", vec3_array(glm::normalize(d)));
            l.insert_or_assign("angular_diameter", 0.0);
            const auto L = ps.spectrum("L");
            const double lux = ps.number("illuminance", -1.0);
            double s = scale;
            if (lux > 0.0) s = scale * lux;  // pbrt-v4: k_e = 1, RGB units
            emission(l, "irradiance", L, s, ps, "L");
        } else if (type == "infinite") {
            l.insert_or_assign("type", "environment");
            if (const auto file = ps.string("filename")) {
                // pbrt-v4's image environments are equal-area squares in the
                // light's frame (+z up), which the CTM turns.
                const fs::path p = path_of(*file);
                l.insert_or_assign("file", fs::absolute(p).lexically_normal().string());
                l.insert_or_assign("mapping", "equal-area");
                if (state_.ctm != glm::dmat4(1.0)) l.insert_or_assign("transform", matrix_table(glm::dmat4(glm::dmat3(state_.ctm))));
                const double lux = ps.number("illuminance", -1.0);
                if (lux > 0.0) {
                    // pbrt-v4's illuminance is in RGB units (no 683); the
                    // scene.toml key is in lux.
                    l.insert_or_assign("illuminance", lux * scale * kLumensPerWattD);
                } else if (scale != 1.0) {
                    l.insert_or_assign("scale", scale);
                }
                if (ps.find("L")) warn(line, "LightSource \"infinite\": L with filename; the image is used");
                if (const Param* q = ps.find("portal")) warn_at(q->file, q->line, "LightSource \"infinite\": portals are not supported; ignored");
                unused(ps);
                out_.origins.push_back({"lights[" + std::to_string(lights_.size()) + "]", file_(), line});
                lights_.push_back(std::move(l));
                return;
            }
            const auto L = ps.spectrum("L");
            Color c(1.0f);
            if (L && L->kind == SpectrumValue::Rgb) {
                c = L->rgb;
            } else if (L) {
                warn(line, "LightSource \"infinite\": a spectral L becomes RGB white of the same luminance");
            }
            double s = scale;
            const double lux = ps.number("illuminance", -1.0);
            if (lux > 0.0) s = scale * lux / kPiDouble;  // pbrt-v4: k_e = pi over the upper hemisphere
            l.insert_or_assign("radiance", color_array(c * float(s)));
            if (const Param* p = ps.find("portal")) warn_at(p->file, p->line, "LightSource \"infinite\": portals are not supported; ignored");
        } else {
            warn(line, "LightSource \"" + type + "\" is not supported; the light is left out");
            for (const Param& p : ps.list) p.used = true;
            return;
        }
        unused(ps);
        out_.origins.push_back({"lights[" + std::to_string(lights_.size()) + "]", file_(), line});
        lights_.push_back(std::move(l));
    }

    static constexpr double kLumensPerWattD = 683.0;
    static inline const std::string kInterface = "\x01interface";  // no material: the shapes are left out

    void area_light(int line, const std::string& type, const Params& ps) {
        if (type != "diffuse") {
            warn(line, "AreaLightSource \"" + type + "\" is not supported; shapes after it do not emit");
            for (const Param& p : ps.list) p.used = true;
            state_.area.reset();
            return;
        }
        AreaLightState a;
        const double scale = ps.number("scale", 1.0);
        if (!(scale >= 0.0)) ps.fail(*ps.find("scale"), "must be >= 0");
        const bool two_sided = ps.boolean("twosided", false);
        const auto L = ps.spectrum("L");
        const double power = ps.number("power", -1.0);
        if (power > 0.0) {
            // pbrt scales the radiance so that the shape emits `power`; the
            // loader does that from the shape's area (key `power`).
            emission(a.emitter, "power", L, scale * power, ps, "L");
            a.power_given = true;
        } else {
            emission(a.emitter, "radiance", L, scale, ps, "L");
        }
        if (two_sided) a.emitter.insert_or_assign("two_sided", true);
        if (const Param* p = ps.find("filename")) warn_at(p->file, p->line, "AreaLightSource: image emission is not supported; ignored");
        unused(ps);
        state_.area = std::move(a);
    }

    // ------------------------------------------------------------ shapes

    void count_shape(int line, const std::string& directive) {
        if (++shape_count_ > kMaxShapes) {
            fail(line, directive, "more than " + std::to_string(kMaxShapes) + " shapes (with each instance's copies)");
        }
    }

    // Counts a shape's inline mesh against kMaxInlineNumbers.
    void charge(const toml::table& s, int line, const std::string& directive) {
        count_shape(line, directive);
        charge_numbers(s, line, directive);
    }
    void charge_numbers(const toml::table& s, int line, const std::string& directive) {
        for (const char* k : {"positions", "indices", "normals", "uvs"}) {
            if (const auto* a = s[k].as_array()) inline_numbers_ += a->size();
        }
        if (inline_numbers_ > kMaxInlineNumbers) {
            fail(line, directive, "the inline meshes hold more than " + std::to_string(kMaxInlineNumbers) +
                                    " numbers in all (with each instance's copies); give large meshes as plymesh files");
        }
    }

    // Entry e of an object placed by `m` (the instance's transform times
    // the entry's own frame), as the loader takes it: as it is where m is a
    // similarity or e no analytic shape; a disk or cylinder that m keeps
    // round in a frame of its own, as outside an object. None where m makes
    // the shape an ellipsoid, an ellipse or an elliptic cylinder.
    static std::optional<ShapeEntry> analytic_placed(const ShapeEntry& e, const glm::dmat4& m) {
        if (is_mesh(e)) return std::nullopt;
        ShapeEntry out = e;
        out.m = m;
        const std::string type = e.shape["type"].value_or(std::string());
        if ((type != "sphere" && type != "disk" && type != "cylinder") || is_similarity(m)) return out;
        const auto z_of = [&](const char* key) { return axis_z(e.shape, key); };
        if (type == "disk") {
            const auto frame = round_disk_frame(m, z_of("center"));
            if (!frame) return std::nullopt;
            out.m = *frame;
            out.shape.insert_or_assign("center", toml::array{0.0, 0.0, 0.0});
            return out;
        }
        if (type == "cylinder") {
            double k = 1.0;
            const auto frame = round_cylinder_frame(m, &k);
            if (!frame) return std::nullopt;
            out.m = *frame;
            out.shape.insert_or_assign("base", toml::array{0.0, 0.0, z_of("base") * k});
            out.shape.insert_or_assign("height", e.shape["height"].value_or(0.0) * k);
            return out;
        }
        return std::nullopt;
    }

    static bool is_mesh(const ShapeEntry& e) { return e.shape["type"].value_or(std::string()) == "mesh"; }

    // The z of an analytic shape's point or direction `key` (written in its
    // own frame: on its z axis).
    static double axis_z(const toml::table& shape, const char* key) {
        const auto* v = shape[key].as_array();
        return v && v->size() == 3 ? v->get(2)->value_or(0.0) : 0.0;
    }

    // Entry k of object `name`, analytic, as the mesh the same shape becomes
    // outside an object under a non-uniform scale (an ellipsoid, an ellipse,
    // an elliptic or oblique cylinder), in the entry's own frame: defined
    // once with the object's meshes, so that each instance places it.
    // Warned once per entry, at the first instance that needs it.
    ShapeEntry tessellate_in_instance(const std::string& name, size_t k, const ShapeEntry& e, int line) {
        const toml::table& a = e.shape;
        const std::string type = a["type"].value_or(std::string());
        const auto z_of = [&](const char* key) { return axis_z(a, key); };
        const double r = a["radius"].value_or(1.0);
        toml::table m;
        std::string what;
        // As shape() makes each outside an object: a sphere facing out (no
        // emitter is in an object), a disk and a cylinder turned round by
        // ReverseOrientation, an elliptic annulus kept.
        if (type == "sphere") {
            m = sphere_mesh(r, false);
            what = "an ellipsoid";
        } else if (type == "disk") {
            m = disk_mesh(r, e.inner_radius, z_of("center"), e.reverse);
            what = "an ellipse";
        } else {
            const double z0 = z_of("base");
            m = cylinder_mesh(r, z0, z0 + a["height"].value_or(0.0), e.reverse);
            what = "an elliptic cylinder";
        }
        if (const toml::node* material = a.get("material")) m.insert_or_assign("material", *material);
        const std::string key = "object" + std::to_string(object_generation_[name]) + "_shape" + std::to_string(k);
        if (!meshes_.contains(key)) {
            charge_numbers(m, line, "ObjectInstance");
            warn_at(e.file, e.line, "Shape \"" + type + "\" of object \"" + name + "\": the ObjectInstance at " + file_() +
                                        ":" + std::to_string(line) + " makes it " + what +
                                        ", approximated by " + std::to_string(m["indices"].as_array()->size() / 3) +
                                        " triangles (the instances that need it share one mesh)");
        }
        ShapeEntry out = e;
        out.shape = std::move(m);
        return out;
    }

    // Entry k of object `name` as an instance (`out`: type "instance", its
    // material and name) of a mesh of the scene's [meshes], which holds the
    // entry's geometry and its transform within the object, defined at the
    // object's first instance. False for a shape that is not a mesh (copied
    // instead).
    bool instanced_mesh(const std::string& name, size_t k, const ShapeEntry& e, toml::table& out) {
        if (e.shape["type"].value_or(std::string()) != "mesh") return false;
        // A bare key (the object's name may hold anything), its errors
        // reported at the Shape directive (origins).
        const std::string key = "object" + std::to_string(object_generation_[name]) + "_shape" + std::to_string(k);
        if (!meshes_.contains(key)) {
            out_.origins.push_back({"meshes." + key, e.file, e.line});
            toml::table m;
            for (const char* g : {"file", "positions", "indices", "normals", "uvs", "winding", "reverse"}) {
                if (const toml::node* v = e.shape.get(g)) m.insert_or_assign(g, *v);
            }
            if (e.m != glm::dmat4(1.0)) m.insert_or_assign("transform", matrix_table(e.m));
            meshes_.insert_or_assign(key, std::move(m));
        }
        out = toml::table{};
        out.insert_or_assign("type", "instance");
        out.insert_or_assign("mesh", key);
        for (const char* c : {"material", "name"}) {
            if (const toml::node* v = e.shape.get(c)) out.insert_or_assign(c, *v);
        }
        return true;
    }

    // A shape placed by the CTM, or by `m` where the shape is written in a
    // frame of its own (a disk or cylinder whose CTM is not a similarity).
    void add_shape(toml::table s, int line, const std::optional<glm::dmat4>& m = std::nullopt,
                   double inner_radius = 0.0) {
        if (state_.material == kInterface) return;  // warned where the material was made
        charge(s, line, "Shape");
        s.insert_or_assign("material", state_.material.empty() ? default_material() : state_.material);
        ShapeEntry e{std::move(s), m.value_or(state_.ctm), file_(), line, state_.reverse, inner_radius};
        if (state_.area && !object_) {
            e.shape.insert_or_assign("emitter", state_.area->emitter);
            const auto* idx = e.shape["indices"].as_array();
            if (state_.area->power_given && (e.shape.contains("file") || (idx && idx->size() > 3))) {
                warn(line, "AreaLightSource \"power\" on a mesh: pbrt-v4 gives that power to each triangle, "
                           "caustica to the whole mesh");
            }
        } else if (state_.area && object_) {
            warn(line, "an area light inside an object definition is not supported; the instance does not emit");
        }
        if (object_) {
            object_->push_back(std::move(e));
        } else {
            shapes_.push_back(std::move(e));
        }
    }

    void shape(int line, const std::string& type, const Params& ps) {
        toml::table s;
        std::optional<glm::dmat4> frame;  // where the shape is written in a frame of its own
        const bool one_sided_emitter = state_.area && !state_.area->emitter.contains("two_sided");
        if (type == "sphere" || type == "disk" || type == "cylinder") {
            // A transform that flattens the shape (a Scale of 0) has no
            // frame for it: nothing of it is seen, as in pbrt-v4.
            const glm::dmat3 a(state_.ctm);
            const double size = glm::length(a[0]) * glm::length(a[1]) * glm::length(a[2]);
            if (!(std::abs(glm::determinant(a)) > 1e-12 * size) || !(size > 0.0)) {
                warn(line, "Shape \"" + type + "\": the current transform flattens it (a scale of 0, or a singular matrix); left out");
                return;
            }
        }
        if (type == "sphere") {
            const double r = ps.number("radius", 1.0);
            if (!(r > 0.0)) ps.fail(*ps.find("radius"), "must be > 0");
            // All three read (and so marked used) before the one warning.
            const double zmin = ps.number("zmin", -r), zmax = ps.number("zmax", r), phimax = ps.number("phimax", 360.0);
            if (zmin > -r || zmax < r || phimax < 360.0) {
                warn(line, "Shape \"sphere\": partial spheres (zmin, zmax, phimax) are not supported; the whole sphere is used");
            }
            // Emitting inward (ReverseOrientation: pbrt-v4's way of
            // lighting a scene from a sphere around it), or an ellipsoid: a
            // mesh, its triangles facing in where it emits inward.
            const bool inward = state_.reverse && one_sided_emitter;
            if (inward || !is_similarity(state_.ctm)) {
                warn(line, std::string("Shape \"sphere\": ") +
                               (inward ? "an emitting sphere under ReverseOrientation emits inward, as a mesh"
                                       : "a non-uniform scale makes it an ellipsoid") +
                               ", approximated by 16,128 triangles");
                // Not emitting, it faces out as an analytic sphere does
                // (caustica's spheres have no inside-out).
                add_mesh_shape(sphere_mesh(r, inward), line);
                unused(ps);
                return;
            }
            s.insert_or_assign("type", "sphere");
            s.insert_or_assign("center", toml::array{0.0, 0.0, 0.0});
            s.insert_or_assign("radius", r);
        } else if (type == "disk") {
            const double h = ps.number("height", 0.0), r = ps.number("radius", 1.0);
            if (!(r > 0.0)) ps.fail(*ps.find("radius"), "must be > 0");
            const double ri = ps.number("innerradius", 0.0);
            const bool partial = ps.number("phimax", 360.0) < 360.0;
            const std::optional<glm::dmat4> round = round_disk_frame(state_.ctm, h);
            if (!round) {
                // An ellipse (or an elliptic annulus): a mesh in the disk's
                // own space, placed by the CTM.
                const bool annulus = ri > 0.0 && ri < r;
                if (partial || (ri > 0.0 && !annulus)) {
                    warn(line, "Shape \"disk\": partial disks (phimax) and an innerradius not below the radius are not supported; the whole disk is used");
                }
                toml::table m = disk_mesh(r, ri, h, state_.reverse);
                warn(line, "Shape \"disk\": a non-uniform scale in its plane makes it an ellipse, approximated by " +
                               std::to_string(m["indices"].as_array()->size() / 3) + " triangles");
                unused(ps);
                add_shape(std::move(m), line);
                return;
            }
            if (ri > 0.0 || partial) {
                warn(line, "Shape \"disk\": annuli and partial disks (innerradius, phimax) are not supported; the whole disk is used");
            }
            s.insert_or_assign("type", "disk");
            s.insert_or_assign("radius", r);
            s.insert_or_assign("normal", toml::array{0.0, 0.0, state_.reverse ? -1.0 : 1.0});
            if (is_similarity(state_.ctm)) {
                s.insert_or_assign("center", toml::array{0.0, 0.0, h});
            } else {
                // Round in its plane, scaled or sheared along its normal only.
                frame = round;
                s.insert_or_assign("center", toml::array{0.0, 0.0, 0.0});
            }
        } else if (type == "cylinder") {
            const double r = ps.number("radius", 1.0), z0 = ps.number("zmin", -1.0), z1 = ps.number("zmax", 1.0);
            if (!(r > 0.0)) ps.fail(*ps.find("radius"), "must be > 0");
            if (!(z1 != z0)) {
                // One of the two is given (the defaults, -1 and 1, differ): the error names it.
                const Param* given = ps.find("zmax");
                ps.fail(given ? *given : *ps.find("zmin"), "zmin and zmax must differ");
            }
            if (ps.number("phimax", 360.0) < 360.0) warn(line, "Shape \"cylinder\": partial cylinders (phimax) are not supported; the whole cylinder is used");
            double k = 1.0;
            const std::optional<glm::dmat4> round = round_cylinder_frame(state_.ctm, &k);
            const bool inward = state_.reverse && one_sided_emitter;
            if (!round || inward) {
                // An elliptic (or oblique) cylinder, or one emitting inward
                // (ReverseOrientation): a mesh in the cylinder's own space,
                // placed by the CTM.
                toml::table m = cylinder_mesh(r, std::min(z0, z1), std::max(z0, z1), state_.reverse);
                warn(line, std::string("Shape \"cylinder\": ") +
                               (round ? "an emitting cylinder under ReverseOrientation emits inward, as a mesh"
                                      : "a non-uniform scale across its axis (or a shear) makes it an elliptic cylinder") +
                               ", approximated by " + std::to_string(m["indices"].as_array()->size() / 3) + " triangles");
                unused(ps);
                add_shape(std::move(m), line);
                return;
            }
            s.insert_or_assign("type", "cylinder");
            s.insert_or_assign("axis", toml::array{0.0, 0.0, 1.0});
            s.insert_or_assign("radius", r);
            // Round across its axis, scaled along it only: in a frame of
            // its own, its heights scaled.
            if (!is_similarity(state_.ctm)) frame = round;
            const double zs = frame ? k : 1.0;
            s.insert_or_assign("base", toml::array{0.0, 0.0, std::min(z0, z1) * zs});
            s.insert_or_assign("height", std::abs(z1 - z0) * zs);
        } else if (type == "trianglemesh" || type == "bilinearmesh") {
            const auto P = ps.numbers("P", {"point3", "point"}, 3);
            if (P.empty()) fail(line, "P", "a " + type + " needs \"point3 P\"");
            const size_t n = P.size() / 3;
            std::vector<double> idx = ps.numbers("indices", {"integer"}, 1);
            const size_t per = type == "trianglemesh" ? 3 : 4;
            if (idx.empty()) {
                if (n != per) fail(line, "indices", "without \"integer indices\" the mesh must have exactly " + std::to_string(per) + " vertices");
                for (size_t i = 0; i < per; ++i) idx.push_back(double(i));
            }
            if (idx.size() % per != 0) ps.fail(*ps.find("indices"), "expected " + std::to_string(per) + " indices per " + (per == 3 ? "triangle" : "patch"));
            for (double i : idx) {
                if (!(i >= 0 && i < double(n))) ps.fail(*ps.find("indices"), "index " + (i == std::floor(i) && std::abs(i) < 1e15 ? std::to_string(static_cast<long long>(i)) : toml_double(i)) + " is not a vertex (there are " + std::to_string(n) + ")");
            }
            std::vector<double> tri;
            if (per == 4) {
                // Patch corners p00, p10, p01, p11: two triangles.
                for (size_t i = 0; i < idx.size(); i += 4) {
                    const double a = idx[i], b = idx[i + 1], c = idx[i + 2], d = idx[i + 3];
                    tri.insert(tri.end(), {a, b, d, a, d, c});
                }
                warn(line, "Shape \"bilinearmesh\": each patch becomes two triangles (exact where it is planar)");
            } else {
                tri = idx;
            }
            if (state_.reverse) reverse_winding(tri);
            s.insert_or_assign("type", "mesh");
            s.insert_or_assign("positions", number_array(P));
            const auto N = ps.numbers("N", {"normal", "normal3"}, 3);
            if (!N.empty()) {
                if (N.size() != P.size()) ps.fail(*ps.find("N"), "expected one normal per vertex");
                std::vector<double> nn = N;
                if (state_.reverse) {
                    for (double& x : nn) x = -x;
                }
                s.insert_or_assign("normals", number_array(nn));
                // Wound the other way and N negated above: the emitting side
                // is -N's, or without N the clockwise one, as pbrt-v4's.
                if (state_.area) s.insert_or_assign("winding", "normals");
            }
            s.insert_or_assign("indices", number_array(tri));
            const auto uv = ps.numbers("uv", {"point2", "float"}, 2);
            if (!uv.empty()) {
                if (uv.size() != 2 * n) ps.fail(*ps.find("uv"), "expected one (u, v) per vertex");
                s.insert_or_assign("uvs", number_array(uv));
            }
            ignore(ps, {"faceIndices"});
        } else if (type == "plymesh") {
            const auto file = ps.string("filename");
            if (!file) fail(line, "filename", "a plymesh needs \"string filename\"");
            const fs::path p = path_of(*file);
            s.insert_or_assign("type", "mesh");
            s.insert_or_assign("file", fs::absolute(p).lexically_normal().string());
            // pbrt-v4's mesh faces its N where it has them (the file's),
            // else its winding's side; ReverseOrientation turns either.
            if (state_.area) s.insert_or_assign("winding", "normals");
            if (state_.reverse) s.insert_or_assign("reverse", true);
            if (const Param* d = ps.find("displacement")) warn_at(d->file, d->line, "Shape \"plymesh\": displacement is not supported; ignored");
            ignore(ps, {"edgelength"});
        } else {
            warn(line, "Shape \"" + type + "\" is not supported; the shape is left out");
            for (const Param& p : ps.list) p.used = true;
            return;
        }
        for (const char* a : {"alpha", "emissionfilename"}) {
            if (const Param* q = ps.find(a)) warn_at(q->file, q->line, "Shape \"" + type + "\": \"" + a + "\" is not supported; ignored");
        }
        unused(ps);
        add_shape(std::move(s), line, frame, type == "disk" ? ps.number("innerradius", 0.0) : 0.0);
    }

    // A UV sphere of radius r (128 x 64 quads, the poles' rows triangles:
    // 16,128 triangles) facing out, or in where `reverse`, for a sphere
    // under a non-uniform scale or one emitting inward.
    toml::table sphere_mesh(double r, bool reverse) {
        const int nu = 128, nv = 64;
        // One vertex at each pole (index 0 the north, +z; the last the
        // south), rows 1 to nv - 1 between: a closed surface, whose glass
        // check finds no boundary.
        std::vector<double> P{0.0, 0.0, r}, idx;
        for (int j = 1; j < nv; ++j) {
            const double th = kPiDouble * j / nv;
            for (int i = 0; i < nu; ++i) {
                const double ph = 2 * kPiDouble * i / nu;
                P.insert(P.end(), {r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th)});
            }
        }
        const double south = 1.0 + double(nu) * (nv - 1);
        P.insert(P.end(), {0.0, 0.0, -r});
        const auto at = [&](int j, int i) { return 1.0 + double(j - 1) * nu + double(i % nu); };
        for (int i = 0; i < nu; ++i) {
            idx.insert(idx.end(), {0.0, at(1, i), at(1, i + 1)});
            for (int j = 1; j + 1 < nv; ++j) {
                const double a = at(j, i), b = at(j, i + 1), c = at(j + 1, i), d = at(j + 1, i + 1);
                idx.insert(idx.end(), {a, c, b, b, c, d});
            }
            idx.insert(idx.end(), {at(nv - 1, i), south, at(nv - 1, i + 1)});
        }
        return tessellated_mesh(P, idx, {}, reverse);
    }
    void add_mesh_shape(toml::table s, int line) { add_shape(std::move(s), line); }

    static constexpr int kRoundSegments = 128;  // a tessellated disk's and cylinder's, around

    // pbrt's disk at height h (radius r, inner radius ri) as triangles,
    // counter-clockwise seen from +z (from -z under ReverseOrientation):
    // a fan of 128, or 256 between two rings for an annulus.
    toml::table disk_mesh(double r, double ri, double h, bool reverse) const {
        if (!(ri < r)) ri = 0.0;  // an inner radius not below the radius: the whole disk
        std::vector<double> P, idx;
        const int n = kRoundSegments;
        for (int i = 0; i < n; ++i) {
            const double ph = 2 * kPiDouble * i / n;
            P.insert(P.end(), {r * std::cos(ph), r * std::sin(ph), h});
        }
        if (ri > 0.0) {
            for (int i = 0; i < n; ++i) {
                const double ph = 2 * kPiDouble * i / n;
                P.insert(P.end(), {ri * std::cos(ph), ri * std::sin(ph), h});
            }
        } else {
            P.insert(P.end(), {0.0, 0.0, h});
        }
        for (int i = 0; i < n; ++i) {
            const double o0 = i, o1 = (i + 1) % n;
            if (ri > 0.0) {
                const double i0 = n + i, i1 = n + (i + 1) % n;
                idx.insert(idx.end(), {i0, o0, o1, i0, o1, i1});
            } else {
                idx.insert(idx.end(), {double(n), o0, o1});
            }
        }
        return tessellated_mesh(P, idx, {}, reverse);
    }

    // pbrt's cylinder (open, radius r, from z0 to z1) as 256 triangles
    // with its normals, facing away from the axis (towards it under
    // ReverseOrientation).
    toml::table cylinder_mesh(double r, double z0, double z1, bool reverse) const {
        std::vector<double> P, N, idx;
        const int n = kRoundSegments;
        const double side = reverse ? -1.0 : 1.0;
        for (const double z : {z0, z1}) {
            for (int i = 0; i < n; ++i) {
                const double ph = 2 * kPiDouble * i / n;
                P.insert(P.end(), {r * std::cos(ph), r * std::sin(ph), z});
                N.insert(N.end(), {side * std::cos(ph), side * std::sin(ph), 0.0});
            }
        }
        for (int i = 0; i < n; ++i) {
            const double b0 = i, b1 = (i + 1) % n, t0 = n + i, t1 = n + (i + 1) % n;
            idx.insert(idx.end(), {b0, b1, t1, b0, t1, t0});
        }
        return tessellated_mesh(P, idx, N, reverse);
    }

    // A tessellated shape's mesh table, its triangles wound the other way
    // where `reverse` (ReverseOrientation; `normals` empty: flat).
    toml::table tessellated_mesh(const std::vector<double>& P, std::vector<double> idx,
                                 const std::vector<double>& normals, bool reverse) const {
        if (reverse) reverse_winding(idx);
        toml::table s;
        s.insert_or_assign("type", "mesh");
        s.insert_or_assign("positions", number_array(P));
        s.insert_or_assign("indices", number_array(idx));
        if (!normals.empty()) s.insert_or_assign("normals", number_array(normals));
        return s;
    }

    // ------------------------------------------------------------ the end

    void finish() {
        if (!stack_.empty()) {
            // Where the innermost one not ended began (not the file that
            // happened to be read last, at line 0).
            const auto [file, at] = attribute_begins_.empty() ? std::pair<std::string, int>(last_file_, 0)
                                                               : attribute_begins_.back();
            warn_at(file, at, "this AttributeBegin is not ended before the end of the scene (" +
                                  std::to_string(stack_.size()) + " not ended)");
        }
        if (object_) {
            throw InputError(object_file_, object_line_, "ObjectBegin",
                             "the file ends inside the definition of \"" + object_name_ + "\" (no ObjectEnd)");
        }
        const std::string& main_file = lexers_.front()->file();
        if (!world_) warn_at(main_file, 0, "the file has no WorldBegin");
        toml::table& scene = out_.scene;
        // The camera: pbrt's camera space looks down +z with +y up and +x
        // to the image's right.
        toml::table cam;
        const glm::dmat4 world_from_camera = glm::inverse(camera_from_world_.value_or(glm::dmat4(1.0)));
        const DVec3 pos = point_of(world_from_camera, DVec3(0.0));
        const DVec3 fwd = glm::normalize(vector_of(world_from_camera, DVec3(0, 0, 1)));
        const DVec3 up = glm::normalize(vector_of(world_from_camera, DVec3(0, 1, 0)));
        const DVec3 right = glm::normalize(vector_of(world_from_camera, DVec3(1, 0, 0)));
        const double aspect = double(xres_) / yres_;
        const double fov_y = aspect >= 1.0 ? fov_ : 2.0 * std::atan(std::tan(fov_ * kPiDouble / 360.0) / aspect) * 180.0 / kPiDouble;
        cam.insert_or_assign("position", vec3_array(pos));
        cam.insert_or_assign("look_at", vec3_array(pos + fwd));
        cam.insert_or_assign("up", vec3_array(up));
        cam.insert_or_assign("fov_y", fov_y);
        cam.insert_or_assign("resolution", toml::array{xres_, yres_});
        if (lens_radius_ > 0.0) {
            cam.insert_or_assign("lens_radius", lens_radius_);
            cam.insert_or_assign("focus_distance", focal_distance_);
        }
        if (glm::dot(glm::cross(fwd, up), right) < 0.0) cam.insert_or_assign("mirror", true);
        scene.insert_or_assign("camera", std::move(cam));
        if (!camera_from_world_) {
            // Where the camera would have been given: before WorldBegin.
            camera_file_ = world_ ? world_file_ : main_file;
            camera_line_ = world_ ? world_line_ : 0;
            warn_at(camera_file_, camera_line_, std::string(world_ ? "WorldBegin without a Camera before it" : "the file has no Camera") +
                                                    "; pbrt's default (at the origin, looking down +z) is used");
        }
        out_.origins.push_back({"camera", camera_file_, camera_line_});
        scene.insert_or_assign("materials", std::move(materials_));
        toml::array shapes;
        for (ShapeEntry& e : shapes_) {
            const bool identity = e.m == glm::dmat4(1.0);
            if (!identity) e.shape.insert_or_assign("transform", matrix_table(e.m));
            out_.origins.push_back({"shapes[" + std::to_string(shapes.size()) + "]", e.file, e.line});
            shapes.push_back(std::move(e.shape));
        }
        scene.insert_or_assign("shapes", std::move(shapes));
        if (!meshes_.empty()) scene.insert_or_assign("meshes", std::move(meshes_));
        scene.insert_or_assign("lights", std::move(lights_));
        std::ostringstream passes;
        const int depth = max_depth_.value_or(5);  // pbrt's default integrator's
        passes << "# From the pbrt file's Integrator and Sampler.\n[gather]\nmax_depth = " << depth << "\n";
        if (spp_) passes << "spp = " << *spp_ << "\n";
        passes << "\n[shoot]\nmax_depth = " << std::max(1, depth - 1) << "\n";
        out_.passes = passes.str();
    }
};

}  // namespace

PbrtImport import_pbrt_string(const std::string& text, const std::string& source_name, const std::string& base_dir) {
    PbrtImport out;
    Importer(out).run(text, source_name, base_dir);
    return out;
}

PbrtImport import_pbrt(const std::string& path) {
    const std::string text = read_input_file(path, "pbrt file");
    return import_pbrt_string(text, path, fs::absolute(path).parent_path().string());
}

}  // namespace caustica
