// IES LM-63 reader: the file into the IesProfile of core/goniometric.h.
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
#include "core/io/ies.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <optional>
#include <sstream>
#include <string_view>

#include "core/error.h"
#include "core/io/file_read.h"
#include "core/log.h"

namespace caustica {

namespace {

// Degrees: tolerance when classifying angle ranges.
constexpr float kAngleEps = kIesAngleToleranceDeg;
constexpr int kMaxAngles = 100000;  // guards allocations against garbage counts
constexpr double kMaxCandela = kMaxIesCandela;
// A 1-degree table over the whole sphere (181 x 361 values) is about 500 kB.
constexpr uint64_t kMaxIesBytes = uint64_t(16) << 20;

bool near(float a, float b) { return std::abs(a - b) < kAngleEps; }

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
// `vertical`: type C's vertical angles, which start at 0 (nadir) or, for
// a luminaire lighting only upward, at 90 (the horizontal): a table
// starting elsewhere would leave a dark hole around nadir that the
// luminaire does not have. Said at the first angle's line.
std::vector<float> read_angles(NumberReader& in, const std::string& key, int n, float lo,
                               float hi, bool vertical = false) {
    std::vector<float> angles(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        const std::string what = "angle " + std::to_string(i + 1) + " of " + std::to_string(n);
        const float a = static_cast<float>(in.number(key, what));
        if (vertical && i == 0 && !near(a, 0.0f) && !near(a, 90.0f)) {
            in.fail(key, "the first is " + to_text(a) + ": type C starts at 0 (nadir) or 90 (the horizontal)");
        }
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
        // No symmetry, the last angle at most a step short of 360 (0, 10,
        // ..., 350; or 359.9, 360 badly rounded): it wraps around to 360 =
        // 0. A gap wider than any of the table's steps (0..270 in steps of
        // 10) is a table cut short, not a grid.
        float widest = 0.0f;
        for (size_t i = 1; i < h.size(); ++i) widest = std::max(widest, h[i] - h[i - 1]);
        const float gap = 360.0f - back;
        if (gap > widest + kAngleEps) {
            in.fail("horizontal angles",
                    "the range 0.." + to_text(back) + " leaves " + to_text(gap) +
                        " degrees before 360, more than its widest step (" + to_text(widest) +
                        "): type C expects 0, 0..90, 0..180, 0..360 (or up to a step short of 360), 90..270 or a "
                        "360-degree span");
        }
        front = 0.0f;
        p.symmetry = IesSymmetry::Full;
    } else {
        in.fail("horizontal angles",
                "unsupported range " + to_text(front) + ".." + to_text(back) +
                    " (type C expects 0, 0..90, 0..180, 0..360 (or up to a step short of 360), 90..270 or a "
                    "360-degree span)");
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

}  // namespace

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
    p.vertical_deg = read_angles(in, "vertical angles", nv, 0.0f, 180.0f, true);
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

}  // namespace caustica
