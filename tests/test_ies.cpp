// Tests of core/io/ies: LM-63 parsing (every symmetry, TILT=INCLUDE, free-format
// numbers, multipliers), error reports with file and line, total lumens
// against analytic and brute-force integrals, and the goniometric sampler
// (chi-square against its pdf, unbiased Monte Carlo power, conservative
// table). Real luminaire files are used when CAUSTICA_SHARED_DIR (or
// CAUSTICA_SOURCE_DIR/../shared) holds them, and skipped otherwise.
#include "core/io/ies.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numeric>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/rng.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;

constexpr double kPiD = 3.14159265358979323846;

// A type C table; candela[j * vertical.size() + i] for horizontal j, vertical i.
struct Table {
    std::vector<double> vertical, horizontal, candela;
};

struct FileOptions {
    std::string header = "IESNA:LM-63-2002\n[TEST]caustica unit test\n[MANUFAC]none\n";
    std::string tilt = "TILT=NONE\n";
    double multiplier = 1.0;
    double ballast = 1.0;
    double second = 1.0;  // ballast-lamp factor (1986/1991) or future use
    int type = 1;
};

std::string join(const std::vector<double>& values, size_t begin, size_t end) {
    std::ostringstream out;
    out << std::setprecision(10);
    for (size_t i = begin; i < end; ++i) out << (i > begin ? " " : "") << values[i];
    return out.str();
}

// Lines: header..., TILT, lamp line, ballast line, vertical, horizontal, then
// one candela line per horizontal angle.
std::string ies_text(const Table& t, const FileOptions& o = {}) {
    std::ostringstream out;
    out << std::setprecision(10);
    out << o.header << o.tilt;
    out << "1 -1 " << o.multiplier << " " << t.vertical.size() << " " << t.horizontal.size() << " "
        << o.type << " 2 0.1 0.2 0.05\n";
    out << o.ballast << " " << o.second << " 12.5\n";
    out << join(t.vertical, 0, t.vertical.size()) << "\n";
    out << join(t.horizontal, 0, t.horizontal.size()) << "\n";
    const size_t nv = t.vertical.size();
    for (size_t j = 0; j < t.horizontal.size(); ++j) {
        out << join(t.candela, j * nv, (j + 1) * nv) << "\n";
    }
    return out.str();
}

int count_lines(const std::string& text) {
    return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

Table axial_table() { return {{0, 30, 60, 90}, {0}, {100, 80, 40, 0}}; }
Table quadrilateral_table() {
    return {{0, 45, 90}, {0, 30, 90}, {100, 60, 10, 100, 70, 20, 100, 90, 50}};
}
Table bilateral_table() {
    return {{0, 60, 120, 180}, {0, 90, 180}, {10, 20, 30, 40, 10, 50, 60, 5, 10, 0, 0, 0}};
}
Table full_table() {
    return {{0, 90}, {0, 90, 180, 270, 360}, {100, 20, 100, 40, 100, 60, 100, 80, 100, 20}};
}
Table bilateral_90_270_table() { return {{0, 90}, {90, 180, 270}, {50, 10, 50, 30, 50, 70}}; }
// No symmetry, C from -180 to 180, unequal vertical steps over the whole sphere.
Table full_signed_table() {
    return {{0, 10, 35, 90, 150, 180},
            {-180, -90, -20, 0, 90, 180},
            {5, 8, 30, 12, 2, 0, 9, 10, 25, 40, 3, 1, 2, 7, 33, 22, 6, 0,
             4, 4, 20, 18, 1, 1, 6, 9,  15, 31, 0, 0, 5, 8, 30, 12, 2, 0}};
}
// No symmetry with the last angle short of 360: wraps from 270 back to 0.
Table full_gap_table() {
    return {{0, 45, 90, 180},
            {0, 90, 180, 270},
            {10, 30, 0, 0, 20, 15, 5, 0, 40, 10, 0, 0, 8, 60, 20, 0}};
}
// I0 cos(gamma) sampled every half degree over the lower (or upper) hemisphere.
Table cosine_table(double i0, bool upper) {
    Table t;
    for (int k = 0; k <= 180; ++k) {
        const double gamma = (upper ? 90.0 : 0.0) + 0.5 * k;
        t.vertical.push_back(gamma);
        t.candela.push_back(i0 * std::abs(std::cos(gamma * kPiD / 180.0)));
    }
    t.horizontal = {0};
    return t;
}
// Light only between 0 and 5 degrees: a spike between table points.
Table spike_table() { return {{0, 2.5, 5, 90}, {0}, {0, 1000, 0, 0}}; }

IesProfile parse(const Table& t, const FileOptions& o = {}) {
    return parse_ies(ies_text(t, o), "test.ies");
}

// Integral of intensity() over the sphere by the midpoint rule on a fine
// (gamma, C) grid whose lines fall on 0.1-degree and 0.5-degree multiples.
double brute_force_lumens(const IesProfile& p) {
    const int n_gamma = 1800, n_c = 720;
    const double dg = kPiD / n_gamma, dc = 2.0 * kPiD / n_c;
    double sum = 0.0;
    for (int k = 0; k < n_gamma; ++k) {
        const double gamma = (k + 0.5) * dg;
        double row = 0.0;
        for (int l = 0; l < n_c; ++l) {
            const double c = (l + 0.5) * dc;
            row += p.intensity(static_cast<float>(gamma * 180.0 / kPiD),
                               static_cast<float>(c * 180.0 / kPiD));
        }
        sum += row * std::sin(gamma) * dg * dc;
    }
    return sum;
}

// A fresh directory per test, removed afterwards.
class IesFileTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("caustica_ies_" + std::to_string(::getpid()) + "_" + info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string write(const std::string& name, const std::string& text) const {
        const std::string path = (dir_ / name).string();
        std::ofstream(path, std::ios::binary) << text;
        return path;
    }

    fs::path dir_;
};

// Expects `f` to throw an InputError naming `file` and `line`.
template <typename F>
void expect_input_error(F f, const std::string& file, int line, const std::string& fragment = "") {
    try {
        f();
        ADD_FAILURE() << "no InputError thrown";
    } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.file(), file) << what;
        EXPECT_EQ(e.line(), line) << what;
        if (line > 0) {
            EXPECT_NE(what.find(file + ":" + std::to_string(line) + ":"), std::string::npos)
                << what;
        } else {
            EXPECT_NE(what.find(file), std::string::npos) << what;
        }
        if (!fragment.empty()) {
            EXPECT_NE(what.find(fragment), std::string::npos) << what;
        }
    }
}

// ---------------------------------------------------------------------------
// Parsing and interpolation

TEST_F(IesFileTest, ParsesAxial) {
    const IesProfile p = load_ies(write("axial.ies", ies_text(axial_table())));
    EXPECT_EQ(p.symmetry, IesSymmetry::Axial);
    EXPECT_EQ(p.photometric_type, 1);
    EXPECT_EQ(p.num_lamps, 1);
    EXPECT_FLOAT_EQ(p.lumens_per_lamp, -1.0f);
    ASSERT_EQ(p.vertical_deg.size(), 4u);
    ASSERT_EQ(p.horizontal_deg.size(), 1u);
    for (float c : {0.0f, 37.0f, 180.0f, -90.0f, 359.0f}) {
        EXPECT_FLOAT_EQ(p.intensity(0.0f, c), 100.0f);
        EXPECT_FLOAT_EQ(p.intensity(30.0f, c), 80.0f);
        EXPECT_FLOAT_EQ(p.intensity(45.0f, c), 60.0f);
        EXPECT_FLOAT_EQ(p.intensity(90.0f, c), 0.0f);
        EXPECT_FLOAT_EQ(p.intensity(120.0f, c), 0.0f);  // outside the vertical range
    }
}

TEST_F(IesFileTest, ParsesQuadrilateral) {
    const IesProfile p = load_ies(write("quad.ies", ies_text(quadrilateral_table())));
    EXPECT_EQ(p.symmetry, IesSymmetry::Quadrilateral);
    EXPECT_FLOAT_EQ(p.intensity(45.0f, 30.0f), 70.0f);
    EXPECT_FLOAT_EQ(p.intensity(90.0f, 90.0f), 50.0f);
    // (22.5, 60): columns 30 (85) and 90 (95) halfway.
    for (float c : {60.0f, 120.0f, 240.0f, 300.0f, -60.0f, 420.0f}) {
        EXPECT_NEAR(p.intensity(22.5f, c), 90.0f, 1e-4f) << c;
    }
    for (float c : {30.0f, 150.0f, 210.0f, 330.0f}) {
        EXPECT_NEAR(p.intensity(45.0f, c), 70.0f, 1e-4f) << c;
    }
    EXPECT_FLOAT_EQ(p.intensity(100.0f, 0.0f), 0.0f);
}

TEST_F(IesFileTest, ParsesBilateral) {
    const IesProfile p = load_ies(write("bilateral.ies", ies_text(bilateral_table())));
    EXPECT_EQ(p.symmetry, IesSymmetry::Bilateral);
    EXPECT_FLOAT_EQ(p.intensity(60.0f, 90.0f), 50.0f);
    EXPECT_FLOAT_EQ(p.intensity(60.0f, 270.0f), 50.0f);
    EXPECT_FLOAT_EQ(p.intensity(180.0f, 0.0f), 40.0f);
    for (float c : {45.0f, 315.0f, -45.0f}) EXPECT_NEAR(p.intensity(60.0f, c), 35.0f, 1e-4f) << c;
    // (90, 135): vertical halfway between 60 and 120, columns 90 (55) and 180 (0).
    for (float c : {135.0f, 225.0f}) EXPECT_NEAR(p.intensity(90.0f, c), 27.5f, 1e-4f) << c;
}

TEST_F(IesFileTest, ParsesFull) {
    const IesProfile p = load_ies(write("full.ies", ies_text(full_table())));
    EXPECT_EQ(p.symmetry, IesSymmetry::Full);
    EXPECT_FLOAT_EQ(p.intensity(90.0f, 180.0f), 60.0f);
    EXPECT_NEAR(p.intensity(90.0f, 45.0f), 30.0f, 1e-4f);
    EXPECT_NEAR(p.intensity(90.0f, 405.0f), 30.0f, 1e-4f);
    EXPECT_NEAR(p.intensity(90.0f, -45.0f), 50.0f, 1e-4f);  // between 270 (80) and 360 (20)
    EXPECT_NEAR(p.intensity(45.0f, 270.0f), 90.0f, 1e-4f);
    EXPECT_FLOAT_EQ(p.intensity(95.0f, 0.0f), 0.0f);
}

TEST_F(IesFileTest, ParsesFullSignedAndWrappingRanges) {
    const IesProfile s = load_ies(write("signed.ies", ies_text(full_signed_table())));
    EXPECT_EQ(s.symmetry, IesSymmetry::Full);
    EXPECT_FLOAT_EQ(s.intensity(35.0f, -90.0f), 25.0f);
    EXPECT_FLOAT_EQ(s.intensity(35.0f, 270.0f), 25.0f);
    EXPECT_FLOAT_EQ(s.intensity(90.0f, 180.0f), s.intensity(90.0f, -180.0f));
    const IesProfile g = load_ies(write("gap.ies", ies_text(full_gap_table())));
    EXPECT_EQ(g.symmetry, IesSymmetry::Full);
    // Between 270 (column 8 60 20 0) and 360 = 0 (column 10 30 0 0).
    EXPECT_NEAR(g.intensity(45.0f, 315.0f), 45.0f, 1e-4f);
    EXPECT_NEAR(g.intensity(45.0f, -45.0f), 45.0f, 1e-4f);
    EXPECT_FLOAT_EQ(g.intensity(45.0f, 270.0f), 60.0f);
}

TEST_F(IesFileTest, Parses90To270AsBilateralAbout90Plane) {
    const IesProfile p = load_ies(write("old.ies", ies_text(bilateral_90_270_table())));
    EXPECT_EQ(p.symmetry, IesSymmetry::Full);
    EXPECT_FLOAT_EQ(p.horizontal_deg.front(), 0.0f);
    EXPECT_FLOAT_EQ(p.horizontal_deg.back(), 360.0f);
    // I(C) = I(180 - C).
    EXPECT_FLOAT_EQ(p.intensity(90.0f, 0.0f), 30.0f);
    EXPECT_FLOAT_EQ(p.intensity(90.0f, 90.0f), 10.0f);
    EXPECT_FLOAT_EQ(p.intensity(90.0f, 270.0f), 70.0f);
    EXPECT_NEAR(p.intensity(90.0f, 45.0f), 20.0f, 1e-4f);
    EXPECT_NEAR(p.intensity(90.0f, 135.0f), 20.0f, 1e-4f);
    EXPECT_NEAR(p.intensity(90.0f, 315.0f), 50.0f, 1e-4f);
    EXPECT_NEAR(p.intensity(90.0f, 225.0f), 50.0f, 1e-4f);
    EXPECT_NEAR(p.intensity(45.0f, 300.0f), p.intensity(45.0f, -120.0f), 1e-4f);
}

TEST(IesParse, TiltIncludeIsSkipped) {
    FileOptions o;
    o.tilt = "TILT=INCLUDE\n1\n7\n0, 15, 30,\n45 60 75 90\n1.0 .95 .9\n .85,.8,.75,.7\n";
    const IesProfile a = parse(quadrilateral_table(), o);
    const IesProfile b = parse(quadrilateral_table());
    EXPECT_EQ(a.vertical_deg, b.vertical_deg);
    EXPECT_EQ(a.horizontal_deg, b.horizontal_deg);
    EXPECT_EQ(a.candela, b.candela);
    EXPECT_EQ(a.symmetry, IesSymmetry::Quadrilateral);
}

TEST(IesParse, NumbersMaySpreadOverLinesAndCommas) {
    const Table t = bilateral_table();
    std::string text = ies_text(t);
    const size_t data = text.find("TILT=NONE\n") + 10;
    std::string numbers = text.substr(data);
    std::string spread;
    for (char ch : numbers) spread += ch == ' ' ? std::string(",\n  \t") : std::string(1, ch);
    const IesProfile a = parse_ies(text.substr(0, data) + spread, "spread.ies");
    std::string one_line = numbers;
    std::replace(one_line.begin(), one_line.end(), '\n', ',');
    const IesProfile b = parse_ies(text.substr(0, data) + one_line, "one_line.ies");
    std::string crlf;
    for (char ch : text) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
    const IesProfile c = parse_ies(crlf, "crlf.ies");
    const IesProfile ref = parse(t);
    for (const IesProfile* p : {&a, &b, &c}) {
        EXPECT_EQ(p->vertical_deg, ref.vertical_deg);
        EXPECT_EQ(p->horizontal_deg, ref.horizontal_deg);
        EXPECT_EQ(p->candela, ref.candela);
    }
}

TEST(IesParse, AppliesMultiplierAndBallastFactor) {
    FileOptions o;
    o.multiplier = 2.0;
    o.ballast = 0.9;
    o.second = 0.5;  // LM-63-2002: "future use", not a factor
    const IesProfile p = parse(axial_table(), o);
    EXPECT_FLOAT_EQ(p.multiplier, 2.0f);
    EXPECT_NEAR(p.intensity(30.0f, 0.0f), 80.0f * 1.8f, 1e-3f);
    // LM-63-1991 and -1986: the second field is the ballast-lamp photometric factor.
    o.header = "IESNA91\n[TEST]old\n";
    EXPECT_NEAR(parse(axial_table(), o).intensity(30.0f, 0.0f), 80.0f * 0.9f, 1e-3f);
    o.header = "Some 1986 free-form label\nanother label line\n";
    EXPECT_NEAR(parse(axial_table(), o).intensity(30.0f, 0.0f), 80.0f * 0.9f, 1e-3f);
    EXPECT_NEAR(parse(axial_table(), o).total_lumens(), parse(axial_table()).total_lumens() * 0.9,
                1e-6 * parse(axial_table()).total_lumens());
}

// ---------------------------------------------------------------------------
// Errors

TEST_F(IesFileTest, MissingFileNamesTheFile) {
    const std::string path = (dir_ / "no_such.ies").string();
    expect_input_error([&] { load_ies(path); }, path, 0, "cannot open");
}

TEST_F(IesFileTest, TruncatedTableReportsLastLine) {
    std::string text = ies_text(quadrilateral_table());
    text = text.substr(0, text.rfind("100"));  // drop the last candela line
    const std::string path = write("truncated.ies", text);
    expect_input_error([&] { load_ies(path); }, path, count_lines(text), "end of file");
}

TEST_F(IesFileTest, BadTokenReportsItsLine) {
    std::string text = ies_text(bilateral_table());
    const size_t at = text.find("10 50 60 5");
    text.replace(at, 2, "1O");
    const int line = count_lines(text.substr(0, at)) + 1;
    const std::string path = write("bad.ies", text);
    expect_input_error([&] { load_ies(path); }, path, line, "'1O'");
}

TEST_F(IesFileTest, BadTokenAfterTiltBlockReportsItsLine) {
    FileOptions o;
    o.tilt = "TILT=INCLUDE\n1\n3\n0 45\n90\n1 1 1\n";
    std::string text = ies_text(axial_table(), o);
    const size_t at = text.find("0 30 60 90");
    text.replace(at + 2, 2, "3x");
    const int line = count_lines(text.substr(0, at)) + 1;
    const std::string path = write("bad_tilt.ies", text);
    expect_input_error([&] { load_ies(path); }, path, line, "'3x'");
}

TEST(IesParse, RejectsDescendingAngles) {
    Table t = quadrilateral_table();
    t.vertical = {0, 50, 45};
    const std::string text = ies_text(t);
    const int line = count_lines(text.substr(0, text.find("0 50 45"))) + 1;
    expect_input_error([&] { parse_ies(text, "desc.ies"); }, "desc.ies", line, "ascending");
    t = quadrilateral_table();
    t.horizontal = {0, 90, 30};
    const std::string text2 = ies_text(t);
    const int line2 = count_lines(text2.substr(0, text2.find("0 90 30"))) + 1;
    expect_input_error([&] { parse_ies(text2, "desc.ies"); }, "desc.ies", line2, "ascending");
}

TEST(IesParse, RejectsUnsupportedInput) {
    FileOptions o;
    o.type = 2;
    const std::string text = ies_text(axial_table(), o);
    const int lamp_line = count_lines(text.substr(0, text.find("TILT="))) + 2;
    expect_input_error([&] { parse_ies(text, "b.ies"); }, "b.ies", lamp_line, "type B");

    o = {};
    o.tilt = "TILT=lamp.tlt\n";
    const std::string tilt = ies_text(axial_table(), o);
    const int tilt_line = count_lines(tilt.substr(0, tilt.find("TILT="))) + 1;
    expect_input_error([&] { parse_ies(tilt, "t.ies"); }, "t.ies", tilt_line, "TILT");

    Table t = quadrilateral_table();
    t.horizontal = {0, 30, 120};
    const std::string range = ies_text(t);
    const int h_line = count_lines(range.substr(0, range.find("0 30 120"))) + 1;
    expect_input_error([&] { parse_ies(range, "r.ies"); }, "r.ies", h_line, "unsupported range");

    t = axial_table();
    t.vertical = {0, 30, 60, 190};
    const std::string vrange = ies_text(t);
    const int v_line = count_lines(vrange.substr(0, vrange.find("0 30 60 190"))) + 1;
    expect_input_error([&] { parse_ies(vrange, "v.ies"); }, "v.ies", v_line, "outside");

    // Type C measures from nadir (or, upward only, the horizontal): a table
    // from 10 degrees would leave a dark hole at nadir.
    // Said at the first angle's line, the angles spread over two.
    t = axial_table();
    t.vertical = {10, 30, 60, 90};
    std::string hole = ies_text(t);
    const size_t at = hole.find("10 30 60 90");
    hole.replace(at, 11, "10 30\n60 90");
    const int hole_line = count_lines(hole.substr(0, at)) + 1;
    expect_input_error([&] { parse_ies(hole, "hole.ies"); }, "hole.ies", hole_line, "type C starts at 0 (nadir) or 90");

    // A table of steps of 10 up to 270 is cut short, not a grid one step
    // short of 360 (which 0..350 is, and is read; 0..359.9 too).
    for (const int last : {270, 350, 359}) {
        Table cut{{0, 90}, {}, {}};
        for (int c = 0; c <= last; c += 10) {
            cut.horizontal.push_back(c);
            cut.candela.insert(cut.candela.end(), {100, 50});
        }
        if (last == 359) {
            cut.horizontal.push_back(359.9);
            cut.candela.insert(cut.candela.end(), {100, 50});
        }
        const std::string text_cut = ies_text(cut);
        if (last != 270) {
            EXPECT_EQ(parse_ies(text_cut, "grid.ies").symmetry, IesSymmetry::Full);
            continue;
        }
        const int cut_line = count_lines(text_cut.substr(0, text_cut.find("0 10 20"))) + 1;
        expect_input_error([&] { parse_ies(text_cut, "cut.ies"); }, "cut.ies", cut_line,
                           "leaves 90 degrees before 360, more than its widest step (10)");
    }

    EXPECT_THROW(parse_ies("IESNA:LM-63-2002\n[TEST] no tilt\n", "x.ies"), InputError);
    EXPECT_THROW(parse_ies("", "empty.ies"), InputError);
}

// ---------------------------------------------------------------------------
// Total lumens

TEST(IesLumens, ConstantOverSphereIs4PiI) {
    const double i0 = 7.0;
    const IesProfile axial = parse({{0, 45, 90, 135, 180}, {0}, std::vector<double>(5, i0)});
    EXPECT_NEAR(axial.total_lumens(), 4.0 * kPiD * i0, 1e-9 * i0);
    const IesProfile quad = parse({{0, 90, 180}, {0, 45, 90}, std::vector<double>(9, i0)});
    EXPECT_NEAR(quad.total_lumens(), 4.0 * kPiD * i0, 1e-9 * i0);
    const IesProfile full = parse({{0, 180}, {0, 120, 360}, std::vector<double>(6, i0)});
    EXPECT_NEAR(full.total_lumens(), 4.0 * kPiD * i0, 1e-9 * i0);
}

TEST(IesLumens, CosineLobeIsPiI0) {
    const double i0 = 250.0;
    // Piecewise-linear interpolation of cos over 0.5-degree steps: relative
    // error about h^2 / 12 = 6e-6.
    EXPECT_NEAR(parse(cosine_table(i0, false)).total_lumens(), kPiD * i0, 1e-4 * kPiD * i0);
    EXPECT_NEAR(parse(cosine_table(i0, true)).total_lumens(), kPiD * i0, 1e-4 * kPiD * i0);
}

// I(gamma, C) = A (gamma / pi) g(C) with g piecewise linear through
// g = 1, 3, 2, 0.5, 1 at C = 0, 90, 180, 270, 360: the bilinear table is this
// function exactly, int gamma sin(gamma) dgamma = pi and, by the trapezoid
// rule (exact for piecewise-linear g), int g dC = pi/2 (1/2 + 3 + 2 + 1/2 + 1/2)
// = 13 pi / 4, so Phi = (A / pi) pi (13 pi / 4) = 13 pi A / 4.
TEST(IesLumens, SeparableAsymmetricTable) {
    const double a = 40.0;
    const std::vector<double> g{1, 3, 2, 0.5, 1};
    const std::vector<double> vertical{0, 40, 180};
    Table t{vertical, {0, 90, 180, 270, 360}, {}};
    for (double gj : g) {
        for (double gamma : vertical) t.candela.push_back(a * gamma / 180.0 * gj);
    }
    EXPECT_NEAR(parse(t).total_lumens(), 13.0 / 4.0 * kPiD * a, 1e-6 * a);
    // The same without the 360 column: the table wraps from 270 to 0.
    t.horizontal.pop_back();
    t.candela.resize(t.candela.size() - vertical.size());
    EXPECT_NEAR(parse(t).total_lumens(), 13.0 / 4.0 * kPiD * a, 1e-6 * a);
}

TEST(IesLumens, MatchesBruteForceIntegralOfIntensity) {
    const std::vector<std::pair<const char*, Table>> tables{
        {"axial", axial_table()},
        {"quadrilateral", quadrilateral_table()},
        {"bilateral", bilateral_table()},
        {"full", full_table()},
        {"full signed", full_signed_table()},
        {"full gap", full_gap_table()},
        {"90-270", bilateral_90_270_table()},
    };
    for (const auto& [name, table] : tables) {
        const IesProfile p = parse(table);
        const double exact = p.total_lumens();
        EXPECT_GT(exact, 0.0) << name;
        EXPECT_NEAR(brute_force_lumens(p), exact, 1e-4 * exact) << name;
    }
}

// ---------------------------------------------------------------------------
// Sampling

// Regularized upper incomplete gamma Q(a, x): the power series of
// P = 1 - Q below x = a + 1 (Abramowitz and Stegun 6.5.29), the continued
// fraction of Q above (A&S 6.5.31), evaluated by the modified Lentz method.
double gamma_q(double a, double x) {
    if (x <= 0.0) return 1.0;
    const double prefix = std::exp(a * std::log(x) - x - std::lgamma(a));
    if (x < a + 1.0) {
        double term = 1.0 / a, sum = term;
        for (int n = 1; n < 100000 && term > sum * 1e-17; ++n) {
            term *= x / (a + n);
            sum += term;
        }
        return std::max(0.0, 1.0 - prefix * sum);
    }
    const double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int i = 1; i < 100000; ++i) {
        const double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (std::abs(d) < tiny) d = tiny;
        c = b + an / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1.0 / d;
        h *= d * c;
        if (std::abs(d * c - 1.0) < 1e-16) break;
    }
    return prefix * h;
}

TEST(IesChi2, IncompleteGammaMatchesClosedForms) {
    for (double x : {0.1, 0.7, 1.5, 4.0, 20.0}) {
        EXPECT_NEAR(gamma_q(1.0, x), std::exp(-x), 1e-12) << x;
        EXPECT_NEAR(gamma_q(0.5, x), std::erfc(std::sqrt(x)), 1e-12) << x;
        EXPECT_NEAR(gamma_q(2.0, x), (1.0 + x) * std::exp(-x), 1e-12) << x;
    }
}

struct Chi2 {
    double statistic = 0.0;
    int dof = 0;
    double p_value = 1.0;
    std::string problem;
};

// Pearson's test, pooling bins (smallest expected first) until each pooled
// bin expects at least `min_expected` samples.
Chi2 chi2_test(const std::vector<double>& observed, const std::vector<double>& expected,
               double min_expected = 5.0) {
    std::vector<size_t> order(expected.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return expected[a] < expected[b]; });
    Chi2 r;
    double pooled_obs = 0.0, pooled_exp = 0.0;
    int cells = 0;
    for (size_t i : order) {
        if (expected[i] == 0.0) {
            if (observed[i] > 0.0) {
                r.problem = "samples in bin " + std::to_string(i) + " of zero density";
                r.p_value = 0.0;
                return r;
            }
            continue;
        }
        if (expected[i] < min_expected || (pooled_exp > 0.0 && pooled_exp < min_expected)) {
            pooled_obs += observed[i];
            pooled_exp += expected[i];
        } else {
            const double d = observed[i] - expected[i];
            r.statistic += d * d / expected[i];
            ++cells;
        }
    }
    if (pooled_exp > 0.0) {
        r.statistic += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
        ++cells;
    }
    r.dof = cells - 1;
    r.p_value = r.dof > 0 ? gamma_q(0.5 * r.dof, 0.5 * r.statistic) : 1.0;
    return r;
}

Vec3 direction(double cos_gamma, double c) {
    const double sin_gamma = std::sqrt(std::max(0.0, 1.0 - cos_gamma * cos_gamma));
    return Vec3(static_cast<float>(sin_gamma * std::cos(c)),
                static_cast<float>(sin_gamma * std::sin(c)), static_cast<float>(cos_gamma));
}

std::vector<std::pair<const char*, Table>> sampling_tables() {
    return {{"axial", axial_table()},
            {"quadrilateral", quadrilateral_table()},
            {"bilateral", bilateral_table()},
            {"full signed", full_signed_table()},
            {"90-270", bilateral_90_270_table()},
            {"cosine", cosine_table(100.0, false)},
            {"spike", spike_table()}};
}

// Directions binned on a (cos gamma, C) grid twice as fine as the sampling
// table, so each bin lies inside one table cell; expected counts integrate
// pdf() over each bin by the midpoint rule on 4 x 4 points.
TEST(IesSampling, Chi2AgainstPdf) {
    const auto tables = sampling_tables();
    const double alpha = 1.0 - std::pow(1.0 - 0.01, 1.0 / static_cast<double>(tables.size()));
    const int n_gamma = 24, n_c = 48, bins_z = 2 * n_gamma, bins_c = 2 * n_c, sub = 4;
    const int n_samples = 1000000;
    for (size_t t = 0; t < tables.size(); ++t) {
        const GoniometricDistribution dist(parse(tables[t].second), n_gamma, n_c);
        std::vector<double> expected(bins_z * bins_c, 0.0), observed(bins_z * bins_c, 0.0);
        const double dz = 2.0 / bins_z, dc = 2.0 * kPiD / bins_c;
        double mass = 0.0;
        for (int r = 0; r < bins_z; ++r) {
            for (int s = 0; s < bins_c; ++s) {
                double sum = 0.0;
                for (int a = 0; a < sub; ++a) {
                    for (int b = 0; b < sub; ++b) {
                        const double z = 1.0 - (r + (a + 0.5) / sub) * dz;
                        const double c = (s + (b + 0.5) / sub) * dc;
                        sum += dist.pdf(direction(z, c));
                    }
                }
                const double bin_mass = sum * dz * dc / (sub * sub);
                expected[r * bins_c + s] = bin_mass * n_samples;
                mass += bin_mass;
            }
        }
        EXPECT_NEAR(mass, 1.0, 1e-4) << tables[t].first;
        Rng rng(hash_values(0x1e5, t));
        for (int i = 0; i < n_samples; ++i) {
            float pdf = 0.0f;
            const Vec3 w = dist.sample(rng.uniform2(), &pdf);
            float c = std::atan2(w.y, w.x);
            if (c < 0.0f) c += 2.0f * kPi;
            const int r = std::clamp(static_cast<int>((1.0f - w.z) * 0.5f * bins_z), 0, bins_z - 1);
            const int s = std::clamp(static_cast<int>(c / (2.0f * kPi) * bins_c), 0, bins_c - 1);
            observed[r * bins_c + s] += 1.0;
        }
        const Chi2 result = chi2_test(observed, expected);
        EXPECT_TRUE(result.problem.empty()) << tables[t].first << ": " << result.problem;
        EXPECT_GE(result.p_value, alpha)
            << tables[t].first << ": chi2 = " << result.statistic << " with " << result.dof
            << " degrees of freedom, p = " << result.p_value << " < " << alpha;
    }
}

// Mean of I(w) / pdf(w) against integral(), within 4 standard errors
// estimated from the samples (plus 1e-5 relative for float rounding, for
// profiles the table samples with zero variance).
void expect_unbiased_power(const GoniometricDistribution& dist, const std::string& name,
                           int n_samples, uint64_t seed) {
    Rng rng(seed);
    double sum = 0.0, sum2 = 0.0;
    int mismatches = 0;
    for (int i = 0; i < n_samples; ++i) {
        float pdf = 0.0f;
        const Vec3 w = dist.sample(rng.uniform2(), &pdf);
        ASSERT_GT(pdf, 0.0f) << name;
        ASSERT_NEAR(glm::length(w), 1.0f, 1e-5f) << name;
        if (std::abs(dist.pdf(w) - pdf) > 1e-4f * pdf) ++mismatches;
        const double f = dist.intensity(w) / pdf;
        sum += f;
        sum2 += f * f;
    }
    const double mean = sum / n_samples;
    const double variance = std::max(0.0, sum2 / n_samples - mean * mean);
    const double standard_error = std::sqrt(variance / (n_samples - 1));
    EXPECT_NEAR(mean, dist.integral(), 4.0 * standard_error + 1e-5 * dist.integral())
        << name << ": standard error " << standard_error;
    // sample() and pdf() may disagree only for directions rounded across a cell edge.
    EXPECT_LE(mismatches, n_samples / 10000) << name;
}

TEST(IesSampling, MonteCarloPowerMatchesIntegral) {
    const auto tables = sampling_tables();
    for (size_t t = 0; t < tables.size(); ++t) {
        const IesProfile p = parse(tables[t].second);
        const GoniometricDistribution dist(p);
        EXPECT_DOUBLE_EQ(dist.integral(), p.total_lumens());
        expect_unbiased_power(dist, tables[t].first, 200000, hash_values(0xca5, t));
        const GoniometricDistribution coarse(p, 8, 16);
        expect_unbiased_power(coarse, std::string(tables[t].first) + " coarse", 200000,
                              hash_values(0xc0a, t));
    }
}

TEST(IesSampling, TableIsConservativeAndIntensityMatchesProfile) {
    for (const auto& [name, table] : sampling_tables()) {
        const IesProfile p = parse(table);
        const GoniometricDistribution dist(p, 16, 32);
        Rng rng(hash_values(0xc05, p.candela.size()));
        for (int i = 0; i < 100000; ++i) {
            const Vec3 w = sample_uniform_sphere(rng.uniform2());
            const float gamma = std::atan2(std::hypot(w.x, w.y), w.z) * 180.0f / kPi;
            const float c = std::atan2(w.y, w.x) * 180.0f / kPi;
            const float intensity = dist.intensity(w);
            ASSERT_NEAR(intensity, p.intensity(gamma, c), 1e-3f * (1.0f + intensity)) << name;
            if (intensity > 0.0f) {
                ASSERT_GT(dist.pdf(w), 0.0f) << name << " at " << w.z;
            }
        }
        EXPECT_FLOAT_EQ(dist.max_intensity(),
                        *std::max_element(p.candela.begin(), p.candela.end()));
    }
}

// Local frame: +z is nadir (gamma = 0), C = 0 toward +x, C = 90 toward +y.
TEST(IesSampling, LocalFrameConvention) {
    const GoniometricDistribution dist(parse(full_table()));
    EXPECT_NEAR(dist.intensity(Vec3(0, 0, 1)), 100.0f, 1e-3f);
    EXPECT_NEAR(dist.intensity(Vec3(1, 0, 0)), 20.0f, 1e-3f);
    EXPECT_NEAR(dist.intensity(Vec3(0, 1, 0)), 40.0f, 1e-3f);
    EXPECT_NEAR(dist.intensity(Vec3(-1, 0, 0)), 60.0f, 1e-3f);
    EXPECT_NEAR(dist.intensity(Vec3(0, -1, 0)), 80.0f, 1e-3f);
    EXPECT_FLOAT_EQ(dist.intensity(Vec3(0, 0, -1)), 0.0f);
}

// ---------------------------------------------------------------------------
// Real luminaire files

std::optional<fs::path> shared_dir() {
    if (const char* env = std::getenv("CAUSTICA_SHARED_DIR"); env && *env) return fs::path(env);
#ifdef CAUSTICA_SOURCE_DIR
    return fs::path(CAUSTICA_SOURCE_DIR) / ".." / "shared";
#else
    return std::nullopt;
#endif
}

TEST(IesRealFiles, TotalLumensMatchPublished) {
    const std::optional<fs::path> dir = shared_dir();
    if (!dir || !fs::exists(*dir / "ies")) GTEST_SKIP() << "no shared IES folder";
    const std::vector<std::pair<const char*, double>> files{
        {"1.ies", 9217.18}, {"3.ies", 13359.57}, {"7.ies", 531.98}};
    for (size_t i = 0; i < files.size(); ++i) {
        const auto& [name, published] = files[i];
        const fs::path path = *dir / "ies" / name;
        if (!fs::exists(path)) GTEST_SKIP() << path << " missing";
        const IesProfile p = load_ies(path.string());
        const double lumens = p.total_lumens();
        const double deviation = (lumens - published) / published;
        std::printf("  %s: %.2f lm, published %.2f lm, deviation %+.4f%%\n", name, lumens,
                    published, 100.0 * deviation);
        EXPECT_LT(std::abs(deviation), 0.01) << name << ": " << lumens << " lm";
        const GoniometricDistribution dist(p);
        expect_unbiased_power(dist, name, 200000, hash_values(0x5ea1, i));
    }
}

}  // namespace
}  // namespace caustica
