// The TOML reader (core/io/toml_reader.h) on its own: every error an
// InputError naming file, line and key; range checks before any narrowing;
// unread keys rejected with the nearest valid one; floats printed so they
// read back the same. The configurations and the scene loader that use it
// are tested through it in their own files.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>

#include "core/io/number_text.h"
#include "core/io/toml_reader.h"

namespace caustica {
namespace {

// The InputError `f` throws, or nullopt.
std::optional<InputError> input_error(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e;
    }
    return std::nullopt;
}

TEST(TomlReader, SyntaxErrorNamesFileAndLine) {
    const auto e = input_error([] { parse_toml_string("a = 1\n[b\nc = 2\n", "t.toml"); });
    ASSERT_TRUE(e);
    EXPECT_EQ(e->file(), "t.toml");
    EXPECT_EQ(e->line(), 2);
    EXPECT_NE(std::string(e->what()).find("t.toml:2: TOML syntax error"), std::string::npos)
        << e->what();
}

TEST(TomlReader, GettersNameFileLineAndKey) {
    const toml::table root = parse_toml_string("[s]\nx = 1.5\nname = 3\nv = [1, 2]\n", "t.toml");
    const TomlTable s(*root["s"].as_table(), "s", "t.toml");
    EXPECT_EQ(s.number("x", 0.0), 1.5);
    EXPECT_EQ(s.number("missing", 7.0), 7.0);
    const auto name = input_error([&] { s.string("name"); });
    ASSERT_TRUE(name);
    EXPECT_STREQ(name->what(), "t.toml:3: s.name: expected a string, found an integer");
    const auto v = input_error([&] { s.vec3("v"); });
    ASSERT_TRUE(v);
    EXPECT_STREQ(v->what(), "t.toml:4: s.v: expected 3 numbers, found 2");
    const auto required = input_error([&] { s.required_number("r"); });
    ASSERT_TRUE(required);
    EXPECT_EQ(required->key(), "s.r");
}

TEST(TomlReader, RangesAreCheckedBeforeNarrowing) {
    const toml::table root =
        parse_toml_string("big = 4294967297\nzero = 0.0\nhalf = 2.5\n", "t.toml");
    const TomlTable t(root, "", "t.toml");
    const auto big = input_error([&] { t.integer_in("big", 1, 1, 100); });
    ASSERT_TRUE(big) << "2^32 + 1 must not wrap into [1, 100]";
    EXPECT_STREQ(big->what(), "t.toml:1: big: must be in [1, 100]");
    const auto zero =
        input_error([&] { t.number_in("zero", 1.0, 0.0, 1.0, TomlTable::Bound::Open); });
    ASSERT_TRUE(zero);
    EXPECT_STREQ(zero->what(), "t.toml:2: zero: must be in (0, 1]");
    EXPECT_EQ(t.number_in("zero", 1.0, 0.0, 1.0), 0.0) << "a closed bound takes 0";
    const auto half = input_error([&] { t.integer("half"); });
    ASSERT_TRUE(half);
    EXPECT_EQ(half->line(), 3);
}

TEST(TomlReader, FinishRejectsAnUnreadKeyWithTheNearestReadOne) {
    const toml::table root = parse_toml_string("[g]\nspp = 4\nmax_dept = 3\n", "t.toml");
    const TomlTable g(*root["g"].as_table(), "g", "t.toml");
    g.integer("spp", 1);
    g.integer("max_depth", 16);
    const auto typo = input_error([&] { g.finish(); });
    ASSERT_TRUE(typo);
    EXPECT_STREQ(typo->what(), "t.toml:3: g.max_dept: unknown key; did you mean \"max_depth\"?");
    g.accept("max_dept");
    EXPECT_NO_THROW(g.finish());
    EXPECT_EQ(edit_distance("max_dept", "max_depth"), 1u);
    EXPECT_EQ(edit_distance("", "abc"), 3u);
}

TEST(TomlReader, FloatsPrintAsTomlFloatsThatReadBackTheSame) {
    EXPECT_EQ(toml_float(256.0f), "256.0");
    EXPECT_EQ(toml_double(0.1), "0.1");
    for (const float v : {0.1f, 1.0f / 3.0f, 1e-20f, 3.4e38f, std::numeric_limits<float>::min()}) {
        const std::string text = "v = " + toml_float(v) + "\n";
        const toml::table root = parse_toml_string(text, "t.toml");
        ASSERT_TRUE(root["v"].is_floating_point()) << text;
        EXPECT_EQ(static_cast<float>(*root["v"].value<double>()), v) << text;
    }
}

}  // namespace
}  // namespace caustica
