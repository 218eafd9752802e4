#include "tests/test_util.h"

#include <algorithm>
#include <sstream>
#include <fstream>

#include <sys/wait.h>

#include <array>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <tbb/parallel_for.h>

namespace caustica::testing {

TempDir::TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("caustica-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& text) const {
    const std::string p = file(name);
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
}

Scene scene_from_string(const std::string& toml, const std::string& base_dir) {
    return load_scene_from_string(toml, "test.toml", base_dir);
}

void RegionEstimate::merge(const RegionEstimate& o) {
    total.merge(o.total);
    for (int k = 0; k < kPathClassCount; ++k) per_class[k].merge(o.per_class[k]);
    caustic_minus_photon_map.merge(o.caustic_minus_photon_map);
    caustic_minus_path_traced.merge(o.caustic_minus_path_traced);
}

RegionEstimate estimate_region(const Scene& scene, const GatherConfig& config, int x0, int y0,
                               int x1, int y1, int spp, uint64_t seed, int channel,
                               const CausticSetup& caustics) {
    const GatheringPass pass(scene, config, caustics, seed);
    auto value = [&](const Color& c) { return channel < 0 ? c.luminance() : c[channel]; };
    // Rows in parallel, merged in row order: the same numbers for any thread count.
    std::vector<RegionEstimate> rows(static_cast<size_t>(y1 - y0));
    tbb::parallel_for(y0, y1, [&](int y) {
        GatherScratch scratch;
        RegionEstimate& est = rows[y - y0];
        for (int x = x0; x < x1; ++x) {
            for (int s = 0; s < spp; ++s) {
                const PathContributions c =
                    pass.sample_pixel(x, y, static_cast<uint32_t>(s), scratch);
                est.total.add(value(c.total()));
                for (int k = 0; k < kPathClassCount; ++k) est.per_class[k].add(value(c.L[k]));
                const double caustic = value(c.L[static_cast<int>(PathClass::Caustic)]);
                est.caustic_minus_photon_map.add(
                    caustic -
                    value(c.L[static_cast<int>(caustic_layer(CausticEstimator::PhotonMap))]));
                est.caustic_minus_path_traced.add(
                    caustic -
                    value(c.L[static_cast<int>(caustic_layer(CausticEstimator::PathTraced))]));
            }
        }
    });
    RegionEstimate est;
    for (const RegionEstimate& r : rows) est.merge(r);
    return est;
}

RunResult run_caustica(const std::string& args) { return run_command(std::string(CAUSTICA_BINARY) + " " + args); }

RunResult run_command(const std::string& command) {
    const std::string cmd = command + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    std::string out;
    std::array<char, 4096> buf{};
    while (size_t n = fread(buf.data(), 1, buf.size(), pipe)) out.append(buf.data(), n);
    const int status = pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string test_name(const std::string& description) {
    std::string out;
    for (char c : description) {
        out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    }
    return out.empty() ? "case" : out;
}

std::string mirrored_light_scene(const std::string& camera, const std::string& floor_albedo) {
    return "[camera]\n" + camera + R"(
        [materials.floor]
        type = "diffuse"
        albedo = )" + floor_albedo + R"(
        [materials.mirror]
        type = "mirror"
        reflectance = 0.9
        [[shapes]]
        type = "quad"
        material = "floor"
        vertices = [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]]
        [[shapes]]
        type = "quad"
        material = "mirror"
        vertices = [[1, 0, -2], [1, 2, -2], [1, 2, 2], [1, 0, 2]]
        [[lights]]
        type = "point"
        position = [0.5, 1, 0]
        intensity = 10
    )";
}

double mirrored_irradiance(double x, double z) {
    if (x >= 1.0) return 0.0;
    const double dx = x - 1.5;
    const double d2 = dx * dx + 1.0 + z * z;
    return 0.9 * 10.0 / (d2 * std::sqrt(d2));
}

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream out;
    out << in.rdbuf();
    return out.str();
}

std::string source_path(const std::string& relative) {
    return std::string(CAUSTICA_SOURCE_DIR) + "/" + relative;
}

const char* const kPointLitRoom = R"([camera]
position = [0, 1, 3]
look_at = [0, 1, 0]
fov_y = 40
resolution = [16, 12]
[materials.white]
type = "diffuse"
albedo = 0.5
[[shapes]]
type = "quad"
material = "white"
vertices = [[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]]
[[lights]]
type = "point"
position = [0, 1, 0]
intensity = 1
)";

double fresnel(double cos_i, double eta) {
    const double sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0) return 1.0;
    const double cos_t = std::sqrt(1.0 - sin2_t);
    const double r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    const double r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5 * (r_par * r_par + r_perp * r_perp);
}

double slab_transmittance(double cos_i, double eta, double sigma, double d) {
    const double R = fresnel(cos_i, eta);
    const double cos_t = std::sqrt(1.0 - (1.0 - cos_i * cos_i) / (eta * eta));
    const double a = std::exp(-sigma * d / cos_t);
    return (1.0 - R) * (1.0 - R) * a / (1.0 - R * R * a * a);
}

double smoothstep_d(double a, double b, double x) {
    const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

std::string shared_dir() {
    if (const char* env = std::getenv("CAUSTICA_SHARED_DIR")) {
        return std::filesystem::is_directory(env) ? env : "";
    }
#ifdef CAUSTICA_SOURCE_DIR
    const auto p = std::filesystem::path(CAUSTICA_SOURCE_DIR) / ".." / "shared";
    if (std::filesystem::is_directory(p)) return p.string();
#endif
    return "";
}

std::string vec(const Vec3& v) {
    char s[96];
    std::snprintf(s, sizeof s, "[%.9g, %.9g, %.9g]", v.x, v.y, v.z);
    return s;
}

std::string quad(const std::string& material, const Vec3& a, const Vec3& b, const Vec3& c,
                 const Vec3& d) {
    return "[[shapes]]\ntype = \"quad\"\nmaterial = \"" + material + "\"\nvertices = [" + vec(a) +
           ", " + vec(b) + ", " + vec(c) + ", " + vec(d) + "]\n";
}

std::string box(const std::string& material, const Vec3& lo, const Vec3& hi) {
    const auto p = [&](int x, int y, int z) {
        return Vec3(x ? hi.x : lo.x, y ? hi.y : lo.y, z ? hi.z : lo.z);
    };
    return quad(material, p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0)) +  // +y
           quad(material, p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1)) +  // -y
           quad(material, p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1)) +  // +x
           quad(material, p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0)) +  // -x
           quad(material, p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1)) +  // +z
           quad(material, p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0));   // -z
}

}  // namespace caustica::testing
