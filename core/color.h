// The one colour type of caustica. All radiometric arithmetic (radiance,
// irradiance, power, throughput, reflectance) goes through Color, so that a
// spectral representation can replace linear Rec.709 RGB without touching the
// passes.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

namespace caustica {

struct Color {
    float r = 0.0f, g = 0.0f, b = 0.0f;

    constexpr Color() = default;
    constexpr explicit Color(float v) : r(v), g(v), b(v) {}
    constexpr Color(float r_, float g_, float b_) : r(r_), g(g_), b(b_) {}

    float operator[](int i) const { return i == 0 ? r : (i == 1 ? g : b); }
    float& operator[](int i) { return i == 0 ? r : (i == 1 ? g : b); }

    Color& operator+=(const Color& o) { r += o.r; g += o.g; b += o.b; return *this; }
    Color& operator-=(const Color& o) { r -= o.r; g -= o.g; b -= o.b; return *this; }
    Color& operator*=(const Color& o) { r *= o.r; g *= o.g; b *= o.b; return *this; }
    Color& operator*=(float s) { r *= s; g *= s; b *= s; return *this; }
    Color& operator/=(float s) { const float inv = 1.0f / s; return *this *= inv; }

    bool is_black() const { return r == 0.0f && g == 0.0f && b == 0.0f; }
    bool is_finite() const { return std::isfinite(r) && std::isfinite(g) && std::isfinite(b); }
    bool has_negative() const { return r < 0.0f || g < 0.0f || b < 0.0f; }
    float max_component() const { return std::max(r, std::max(g, b)); }
    float average() const { return (r + g + b) * (1.0f / 3.0f); }
    // Relative luminance Y of linear Rec.709 RGB (ITU-R BT.709).
    float luminance() const { return 0.2126f * r + 0.7152f * g + 0.0722f * b; }

    std::string to_string() const;
};

inline Color operator+(Color a, const Color& b) { return a += b; }
inline Color operator-(Color a, const Color& b) { return a -= b; }
inline Color operator*(Color a, const Color& b) { return a *= b; }
inline Color operator*(Color a, float s) { return a *= s; }
inline Color operator*(float s, Color a) { return a *= s; }
inline Color operator/(Color a, float s) { return a /= s; }
inline Color operator/(const Color& a, const Color& b) {
    return {b.r != 0 ? a.r / b.r : 0.0f, b.g != 0 ? a.g / b.g : 0.0f, b.b != 0 ? a.b / b.b : 0.0f};
}
inline bool operator==(const Color& a, const Color& b) {
    return a.r == b.r && a.g == b.g && a.b == b.b;
}
inline Color exp(const Color& c) { return {std::exp(c.r), std::exp(c.g), std::exp(c.b)}; }
inline Color sqrt(const Color& c) {
    return {std::sqrt(std::max(0.f, c.r)), std::sqrt(std::max(0.f, c.g)),
            std::sqrt(std::max(0.f, c.b))};
}

}  // namespace caustica
