// IES LM-63 reader and the goniometric distribution built from it.
//
// File format: ANSI/IESNA LM-63-2002, "IESNA Standard File Format for the
// Electronic Transfer of Photometric Data and Related Information" (with its
// predecessors LM-63-1986, -1991 and -1995, which share the data layout).
// Label and [KEYWORD] lines come first, then a TILT= line, then free-format
// numbers separated by white space or commas over any number of lines:
//   TILT=INCLUDE only: <lamp-to-luminaire geometry> <# tilt angles N>
//                      <N angles> <N multiplying factors>
//   <# lamps> <lumens per lamp> <candela multiplier> <# vertical angles>
//   <# horizontal angles> <photometric type> <units type> <width> <length> <height>
//   <ballast factor> <ballast-lamp photometric factor (1986, 1991) | future use (1995+)>
//   <input watts>
//   <vertical angles> <horizontal angles>
//   <candela: one set of vertical values per horizontal angle>
// Type C horizontal-angle conventions (LM-63-2002 and -1995): a single angle 0
// is axially symmetric, 0..90 symmetric in each quadrant, 0..180 bilaterally
// symmetric about the 0-180 plane, 0..360 without symmetry; the older 90..270
// form is bilaterally symmetric about the 90-270 plane.
#include "core/ies.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <optional>
#include <sstream>
#include <string_view>

#include "core/error.h"
#include "core/file_read.h"
#include "core/log.h"

namespace caustica {

namespace {

constexpr double kPiD = 3.14159265358979323846;
constexpr double kDegToRad = kPiD / 180.0;
constexpr float kRadToDeg = 180.0f / kPi;
constexpr float kAngleEps = 1e-3f;  // degrees: tolerance when classifying angle ranges
constexpr int kMaxAngles = 100000;  // guards allocations against garbage counts
// No luminaire comes near this (the brightest searchlights reach about 10^9
// cd); larger values, summed in float over a table, would overflow.
constexpr double kMaxCandela = 1e15;
// A 1-degree table over the whole sphere (181 x 361 values) is about 500 kB.
constexpr uint64_t kMaxIesBytes = uint64_t(16) << 20;

bool near(float a, float b) { return std::abs(a - b) < kAngleEps; }

// Angle in degrees wrapped into [0, 360).
float wrap360(float a) {
    float r = std::fmod(a, 360.0f);
    if (r < 0.0f) r += 360.0f;
    return r >= 360.0f ? 0.0f : r;
}

bool is_space(char ch) {
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n' || ch == '\f' || ch == '\v';
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

std::string upper(std::string_view s) {
    std::string out(s);
    for (char& ch : out) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    return out;
}

std::optional<double> to_number(std::string_view s) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    double x = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
    if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(x)) return std::nullopt;
    return x;
}

std::string to_text(double x) {
    std::ostringstream out;
    out << x;
    return out.str();
}

// The free-format numbers after the TILT= line, with the line each came from.
class NumberReader {
public:
    NumberReader(std::string_view text, size_t pos, int line, const std::string& file)
        : text_(text), pos_(pos), line_(line), last_line_(line - 1), file_(file) {}

    int line() const { return last_line_; }  // line of the last number read
    // At most this many more numbers: each but the last needs a separator.
    size_t numbers_left() const { return (text_.size() - pos_ + 1) / 2; }
    bool at_end() {
        skip_separators();
        return pos_ >= text_.size();
    }

    [[noreturn]] void fail(const std::string& key, const std::string& message) const {
        throw InputError(file_, last_line_, key, message);
    }

    double number(const std::string& key, const std::string& what = "a number") {
        if (at_end()) fail(key, "unexpected end of file: expected " + what);
        const size_t start = pos_;
        while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != ',') ++pos_;
        const std::string_view token = text_.substr(start, pos_ - start);
        last_line_ = line_;
        const std::optional<double> x = to_number(token);
        if (!x) fail(key, "expected " + what + ", found '" + std::string(token) + "'");
        return *x;
    }

    // A number that must be an integer in [lo, hi].
    int integer(const std::string& key, int lo, int hi) {
        const double x = number(key, "an integer");
        if (x != std::floor(x) || x < lo || x > hi) {
            fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                          "], found " + to_text(x));
        }
        return static_cast<int>(x);
    }

    std::vector<double> numbers(const std::string& key, size_t n) {
        std::vector<double> out(n);
        for (size_t i = 0; i < n; ++i) {
            const std::string what = "value " + std::to_string(i + 1) + " of " + std::to_string(n);
            out[i] = number(key, what);
        }
        return out;
    }

private:
    void skip_separators() {
        while (pos_ < text_.size() && (is_space(text_[pos_]) || text_[pos_] == ',')) {
            if (text_[pos_] == '\n') ++line_;
            ++pos_;
        }
    }

    std::string_view text_;
    size_t pos_;
    int line_;       // line of text_[pos_]
    int last_line_;  // line of the last token read
    const std::string& file_;
};

// What precedes the numbers: the format generation and the TILT= line.
struct Preamble {
    bool has_ballast_lamp_factor = false;  // LM-63-1986/-1991: line 10 field 2 is a factor
    std::string tilt;                      // text after "TILT=", upper-cased
    int tilt_line = 0;
    size_t data_offset = 0;  // first character after the TILT= line
};

// LM-63-1995 and later name themselves "IESNA:LM-63-<year>" (LM-63-2019:
// "IES:LM-63-2019"); LM-63-1991 starts with "IESNA91"; LM-63-1986 has no
// identification line.
bool names_1995_or_later(std::string_view first_line) {
    const size_t at = first_line.find("LM-63-");
    if (at == std::string_view::npos) return false;
    const std::optional<double> year = to_number(first_line.substr(at + 6, 4));
    return year && *year >= 1995;
}

Preamble read_preamble(const std::string& text, const std::string& file) {
    Preamble pre;
    size_t pos = 0;
    int line = 0;
    while (pos < text.size()) {
        const size_t eol = std::min(text.find('\n', pos), text.size());
        const std::string_view raw(text.data() + pos, eol - pos);
        ++line;
        pos = eol + 1;
        std::string_view s = trim(raw);
        if (line == 1) {
            if (s.starts_with("\xEF\xBB\xBF")) s.remove_prefix(3);  // UTF-8 byte-order mark
            pre.has_ballast_lamp_factor = !names_1995_or_later(upper(s));
        }
        if (s.size() < 4 || upper(s.substr(0, 4)) != "TILT") continue;
        const std::string_view rest = trim(s.substr(4));
        if (rest.empty() || rest.front() != '=') continue;
        pre.tilt = upper(trim(rest.substr(1)));
        pre.tilt_line = line;
        pre.data_offset = std::min(pos, text.size());
        return pre;
    }
    throw InputError(file, line, "TILT", "no TILT= line found (not an IES LM-63 file?)");
}

// The tilt block describes how output changes when the lamp is tilted away
// from its test position; a renderer keeps the lamp as measured, so the block
// is read (to find where the photometry starts) and dropped.
void skip_tilt_block(NumberReader& in) {
    in.number("TILT lamp-to-luminaire geometry");
    const int n = in.integer("number of TILT angles", 0, kMaxAngles);
    in.numbers("TILT angles", static_cast<size_t>(n));
    in.numbers("TILT multiplying factors", static_cast<size_t>(n));
}

// Strictly ascending angles within [lo, hi].
std::vector<float> read_angles(NumberReader& in, const std::string& key, int n, float lo,
                               float hi) {
    std::vector<float> angles(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        const std::string what = "angle " + std::to_string(i + 1) + " of " + std::to_string(n);
        const float a = static_cast<float>(in.number(key, what));
        if (a < lo - kAngleEps || a > hi + kAngleEps) {
            in.fail(key,
                    "angle " + to_text(a) + " outside [" + to_text(lo) + ", " + to_text(hi) + "]");
        }
        if (i > 0 && a <= angles[i - 1]) {
            in.fail(key, "angles must be strictly ascending: " + to_text(a) + " after " +
                             to_text(angles[i - 1]));
        }
        angles[i] = std::clamp(a, lo, hi);
    }
    return angles;
}

// Symmetry from the horizontal angles. Snaps the end angles onto the exact
// values the symmetry folds to. Returns false for the 90..270 form.
bool classify_horizontal(NumberReader& in, IesProfile& p) {
    std::vector<float>& h = p.horizontal_deg;
    if (h.size() == 1) {
        p.symmetry = IesSymmetry::Axial;
        return true;
    }
    float& front = h.front();
    float& back = h.back();
    if (near(front, 0.0f) && near(back, 90.0f)) {
        front = 0.0f;
        back = 90.0f;
        p.symmetry = IesSymmetry::Quadrilateral;
    } else if (near(front, 0.0f) && near(back, 180.0f)) {
        front = 0.0f;
        back = 180.0f;
        p.symmetry = IesSymmetry::Bilateral;
    } else if (near(front, 90.0f) && near(back, 270.0f)) {
        front = 90.0f;
        back = 270.0f;
        return false;
    } else if (near(back - front, 360.0f)) {
        back = front + 360.0f;
        p.symmetry = IesSymmetry::Full;
    } else if (near(front, 0.0f) && back > 180.0f && back < 360.0f) {
        front = 0.0f;  // no symmetry; the last angle wraps around to 360 = 0
        p.symmetry = IesSymmetry::Full;
    } else {
        in.fail("horizontal angles",
                "unsupported range " + to_text(front) + ".." + to_text(back) +
                    " (type C expects 0, 0..90, 0..180, 0..360, 90..270 or a 360-degree span)");
    }
    return true;
}

// A 90..270 table is symmetric about the 90-270 plane, I(C) = I(180 - C):
// mirrored into an equivalent table without symmetry covering 0..360.
void unfold_90_270(IesProfile& p) {
    const size_t nv = p.vertical_deg.size();
    const std::vector<float>& h = p.horizontal_deg;
    std::vector<float> angles, candela;
    auto add = [&](float angle, size_t j) {
        angles.push_back(angle);
        candela.insert(candela.end(), p.candela.begin() + j * nv, p.candela.begin() + (j + 1) * nv);
    };
    for (size_t j = h.size(); j-- > 0;) {
        if (h[j] > 90.0f && h[j] <= 180.0f) add(180.0f - h[j], j);
    }
    for (size_t j = 0; j < h.size(); ++j) add(h[j], j);
    for (size_t j = h.size(); j-- > 0;) {
        if (h[j] >= 180.0f && h[j] < 270.0f) add(540.0f - h[j], j);
    }
    p.horizontal_deg = std::move(angles);
    p.candela = std::move(candela);
    p.symmetry = IesSymmetry::Full;
}

// Lines 10 and 11 of the format (after the tilt block), into `p`. Returns the
// total factor on candela: multiplier x ballast factor (x ballast-lamp
// photometric factor for LM-63-1986/-1991).
double read_lamp_lines(NumberReader& in, const Preamble& pre, IesProfile& p, int* nv, int* nh) {
    p.num_lamps = in.integer("number of lamps", 0, 1000000);
    p.lumens_per_lamp = static_cast<float>(in.number("lumens per lamp"));
    const double multiplier = in.number("candela multiplier");
    if (multiplier < 0.0) in.fail("candela multiplier", "must not be negative");
    p.multiplier = static_cast<float>(multiplier);
    *nv = in.integer("number of vertical angles", 2, kMaxAngles);
    *nh = in.integer("number of horizontal angles", 1, kMaxAngles);
    p.photometric_type = in.integer("photometric type", 1, 3);
    if (p.photometric_type != 1) {
        in.fail("photometric type",
                std::string("type ") + (p.photometric_type == 2 ? "B" : "A") +
                    " photometry is not supported (only type C, photometric type 1)");
    }
    in.number("units type");  // feet or metres: only the luminous dimensions use it
    in.number("width");
    in.number("length");
    in.number("height");
    const double ballast = in.number("ballast factor");
    if (ballast < 0.0) in.fail("ballast factor", "must not be negative");
    const char* second =
        pre.has_ballast_lamp_factor ? "ballast-lamp photometric factor" : "future use";
    const double ballast_lamp = in.number(second);
    if (pre.has_ballast_lamp_factor && ballast_lamp < 0.0) in.fail(second, "must not be negative");
    in.number("input watts");
    return multiplier * ballast * (pre.has_ballast_lamp_factor ? ballast_lamp : 1.0);
}

void read_candela(NumberReader& in, IesProfile& p, double factor) {
    const size_t nv = p.vertical_deg.size(), nh = p.horizontal_deg.size();
    // Counted against the file before anything is allocated: a short file
    // cannot make the table gigabytes large.
    if (nv * nh > in.numbers_left()) {
        in.fail("candela", std::to_string(nv) + " x " + std::to_string(nh) + " = " +
                               std::to_string(nv * nh) +
                               " values expected, more than the rest of the file holds");
    }
    p.candela.resize(nv * nh);
    for (size_t i = 0; i < nv * nh; ++i) {
        const std::string what = "candela value " + std::to_string(i % nv + 1) + " of " +
                                 std::to_string(nv) + " for horizontal angle " +
                                 to_text(p.horizontal_deg[i / nv]);
        const double cd = in.number("candela", what);
        if (cd < 0.0) in.fail("candela", "negative value " + to_text(cd));
        if (!(cd * factor <= kMaxCandela)) {
            in.fail("candela", to_text(cd) + " times the multipliers (" + to_text(factor) +
                                   ") exceeds " + to_text(kMaxCandela) + " cd");
        }
        p.candela[i] = static_cast<float>(cd * factor);
    }
}

// Interpolation between two columns of the table for a horizontal angle.
struct ColumnLerp {
    size_t j0 = 0, j1 = 0;
    float t = 0.0f;  // weight of j1
};

// Folds C (degrees, any value) into the table's horizontal range by its
// symmetry and finds the bracketing columns. A Full table shorter than 360
// degrees interpolates between its last and first columns across the gap.
ColumnLerp horizontal_lerp(const IesProfile& p, float c) {
    const std::vector<float>& h = p.horizontal_deg;
    if (h.size() < 2 || p.symmetry == IesSymmetry::Axial) return {};
    float x = wrap360(c);
    switch (p.symmetry) {
        case IesSymmetry::Quadrilateral:
            if (x > 180.0f) x = 360.0f - x;
            if (x > 90.0f) x = 180.0f - x;
            break;
        case IesSymmetry::Bilateral:
            if (x > 180.0f) x = 360.0f - x;
            break;
        default:
            x = h.front() + wrap360(c - h.front());
            break;
    }
    const size_t n = h.size();
    if (x >= h.back()) {
        const float end = h.front() + 360.0f;
        if (p.symmetry == IesSymmetry::Full && end > h.back()) {
            return {n - 1, 0, std::clamp((x - h.back()) / (end - h.back()), 0.0f, 1.0f)};
        }
        return {n - 1, n - 1, 0.0f};
    }
    const size_t j =
        std::clamp<size_t>(std::upper_bound(h.begin(), h.end(), x) - h.begin(), 1, n - 1);
    const float t = (x - h[j - 1]) / (h[j] - h[j - 1]);
    return {j - 1, j, std::clamp(t, 0.0f, 1.0f)};
}

// Integral of a column's piecewise-linear I(gamma) times sin(gamma) over the
// vertical range, exactly: on [a, b] (h = b - a, radians) the hat functions
// give int (b - g)/h sin g dg = cos a - (sin b - sin a)/h and
// int (g - a)/h sin g dg = (sin b - sin a)/h - cos b.
std::vector<double> vertical_weights(const std::vector<float>& v) {
    std::vector<double> w(v.size(), 0.0);
    for (size_t i = 0; i + 1 < v.size(); ++i) {
        const double a = v[i] * kDegToRad, b = v[i + 1] * kDegToRad, h = b - a;
        const double slope = (std::sin(b) - std::sin(a)) / h;
        w[i] += std::cos(a) - slope;
        w[i + 1] += slope - std::cos(b);
    }
    return w;
}

// Horizontal knots of the unfolded interpolant in [-360, 720]: where
// intensity() may have a kink in C.
std::vector<float> horizontal_knots(const IesProfile& p) {
    std::vector<float> knots;
    if (p.symmetry == IesSymmetry::Axial) return knots;
    for (float c : p.horizontal_deg) {
        std::vector<float> images{c};
        if (p.symmetry == IesSymmetry::Quadrilateral) images = {c, 180 - c, 180 + c, 360 - c};
        if (p.symmetry == IesSymmetry::Bilateral) images = {c, 360 - c};
        for (float x : images) {
            const float w = wrap360(x);
            knots.insert(knots.end(), {w - 360.0f, w, w + 360.0f});
        }
    }
    std::sort(knots.begin(), knots.end());
    return knots;
}

// Angles to evaluate for a cell [lo, hi]: its ends and the knots within it.
std::vector<float> cell_candidates(double lo, double hi, const std::vector<float>& knots) {
    std::vector<float> out{static_cast<float>(lo), static_cast<float>(hi)};
    const auto first = std::lower_bound(knots.begin(), knots.end(), lo - kAngleEps);
    for (auto it = first; it != knots.end() && *it <= hi + kAngleEps; ++it) out.push_back(*it);
    return out;
}

}  // namespace

float IesProfile::intensity(float gamma_deg, float c_deg) const {
    const size_t nv = vertical_deg.size();
    if (nv < 2 || candela.size() != nv * horizontal_deg.size()) return 0.0f;
    if (!(gamma_deg >= vertical_deg.front() && gamma_deg <= vertical_deg.back())) return 0.0f;
    const size_t i =
        std::clamp<size_t>(std::upper_bound(vertical_deg.begin(), vertical_deg.end(), gamma_deg) -
                               vertical_deg.begin(),
                           1, nv - 1);
    const float s = std::clamp(
        (gamma_deg - vertical_deg[i - 1]) / (vertical_deg[i] - vertical_deg[i - 1]), 0.0f, 1.0f);
    const ColumnLerp h = horizontal_lerp(*this, c_deg);
    auto column = [&](size_t j) {
        const float* cd = candela.data() + j * nv;
        return (1.0f - s) * cd[i - 1] + s * cd[i];
    };
    return (1.0f - h.t) * column(h.j0) + h.t * column(h.j1);
}

double IesProfile::total_lumens() const {
    const size_t nv = vertical_deg.size(), nh = horizontal_deg.size();
    if (nv < 2 || nh == 0 || candela.size() != nv * nh) return 0.0;
    // Bilinear cells integrate separably: the C hat functions each give
    // half the interval, so Phi = sum over C intervals of dC/2 (G_j + G_j+1)
    // with G_j = int I_j(gamma) sin(gamma) dgamma.
    const std::vector<double> wv = vertical_weights(vertical_deg);
    std::vector<double> g(nh, 0.0);
    for (size_t j = 0; j < nh; ++j) {
        for (size_t i = 0; i < nv; ++i) g[j] += wv[i] * candela[j * nv + i];
    }
    if (symmetry == IesSymmetry::Axial || nh == 1) return 2.0 * kPiD * g[0];
    double sum = 0.0;
    for (size_t j = 0; j + 1 < nh; ++j) {
        sum += 0.5 * (horizontal_deg[j + 1] - horizontal_deg[j]) * kDegToRad * (g[j] + g[j + 1]);
    }
    switch (symmetry) {
        case IesSymmetry::Quadrilateral:
            return 4.0 * sum;
        case IesSymmetry::Bilateral:
            return 2.0 * sum;
        default: {
            const double gap = horizontal_deg.front() + 360.0 - horizontal_deg.back();
            return sum + 0.5 * std::max(0.0, gap) * kDegToRad * (g[nh - 1] + g[0]);
        }
    }
}

IesProfile parse_ies(const std::string& text, const std::string& file_name) {
    IesProfile p;
    p.file = file_name;
    const Preamble pre = read_preamble(text, file_name);
    NumberReader in(text, pre.data_offset, pre.tilt_line + 1, file_name);
    if (pre.tilt == "INCLUDE") {
        skip_tilt_block(in);
    } else if (pre.tilt != "NONE") {
        throw InputError(file_name, pre.tilt_line, "TILT",
                         "TILT=" + pre.tilt +
                             ": tilt data in a separate file is not supported (use TILT=NONE "
                             "or TILT=INCLUDE)");
    }
    int nv = 0, nh = 0;
    const double factor = read_lamp_lines(in, pre, p, &nv, &nh);
    p.vertical_deg = read_angles(in, "vertical angles", nv, 0.0f, 180.0f);
    p.horizontal_deg = read_angles(in, "horizontal angles", nh, -360.0f, 360.0f);
    const bool standard_form = classify_horizontal(in, p);
    read_candela(in, p, factor);
    if (!standard_form) unfold_90_270(p);
    if (!in.at_end()) {
        log_warning(file_name + ":" + std::to_string(in.line()) +
                    ": ignoring data after the candela table");
    }
    return p;
}

IesProfile load_ies(const std::string& path) {
    return parse_ies(read_input_file(path, "IES file", kMaxIesBytes), path);
}

GoniometricDistribution::GoniometricDistribution(const IesProfile& profile, int n_gamma, int n_c)
    : profile_(profile), n_gamma_(n_gamma), n_c_(n_c) {
    CHECK(n_gamma > 0 && n_c > 0);
    // Row k spans cos(gamma) in [1 - 2 (k+1)/n, 1 - 2 k/n]; column l spans
    // C in [360 l/n, 360 (l+1)/n]. Both map to rectangles in (gamma, C), where
    // the interpolant is bilinear between knots, so its maximum over a cell
    // is attained at the cell's corners, at knots on its edges or inside it:
    // evaluating there gives each cell the exact supremum of intensity().
    std::vector<std::vector<float>> gammas(n_gamma), cs(n_c);
    for (int k = 0; k < n_gamma; ++k) {
        auto angle = [&](int row) {
            return std::acos(std::clamp(1.0 - 2.0 * row / n_gamma, -1.0, 1.0)) / kDegToRad;
        };
        gammas[k] = cell_candidates(angle(k), angle(k + 1), profile.vertical_deg);
    }
    const std::vector<float> c_knots = horizontal_knots(profile);
    for (int l = 0; l < n_c; ++l) {
        cs[l] = cell_candidates(360.0 * l / n_c, 360.0 * (l + 1) / n_c, c_knots);
    }
    std::vector<float> weights(static_cast<size_t>(n_gamma) * n_c, 0.0f);
    for (int k = 0; k < n_gamma; ++k) {
        for (int l = 0; l < n_c; ++l) {
            float w = 0.0f;
            for (float g : gammas[k]) {
                for (float c : cs[l]) w = std::max(w, profile.intensity(g, c));
            }
            weights[static_cast<size_t>(k) * n_c + l] = w;
        }
    }
    distribution_ = Distribution2D(weights, n_c, n_gamma);
    integral_ = profile.total_lumens();
    for (float cd : profile.candela) max_intensity_ = std::max(max_intensity_, cd);
}

float GoniometricDistribution::intensity(const Vec3& w) const {
    const float gamma = std::atan2(std::sqrt(w.x * w.x + w.y * w.y), w.z) * kRadToDeg;
    const float c = std::atan2(w.y, w.x) * kRadToDeg;
    return profile_.intensity(gamma, c);
}

// (u, v) in [0,1)^2 maps to C = 2 pi u, cos(gamma) = 1 - 2 v, so
// d(omega) = d(cos gamma) dC = 4 pi du dv and pdf_omega = pdf_uv / (4 pi).
Vec3 GoniometricDistribution::sample(Vec2 u, float* pdf) const {
    if (n_gamma_ == 0 || distribution_.integral() == 0.0) {
        if (pdf) *pdf = 0.0f;
        return {0.0f, 0.0f, 1.0f};
    }
    float pdf_uv = 0.0f;
    const Vec2 p = distribution_.sample_continuous(u, &pdf_uv);
    const float cos_gamma = 1.0f - 2.0f * p.y;
    const float sin_gamma = safe_sqrt(1.0f - cos_gamma * cos_gamma);
    if (pdf) *pdf = pdf_uv * kInv4Pi;
    return spherical_direction(sin_gamma, cos_gamma, 2.0f * kPi * p.x);
}

float GoniometricDistribution::pdf(const Vec3& w) const {
    if (n_gamma_ == 0) return 0.0f;
    float phi = std::atan2(w.y, w.x);
    if (phi < 0.0f) phi += 2.0f * kPi;
    const Vec2 p(std::min(phi * kInv2Pi, kOneMinusEpsilon),
                 clamp01(0.5f * (1.0f - std::clamp(w.z, -1.0f, 1.0f))));
    return distribution_.pdf(p) * kInv4Pi;
}

}  // namespace caustica
