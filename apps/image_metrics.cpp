// Image comparison metrics and the relative-error diagram (see image_metrics.h
// and docs/compare.md for the formulas).
#include "apps/image_metrics.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/error.h"

namespace caustica {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_layer(const ImageLayer& layer, int width, int height) {
    CHECK(layer.rgb.size() == size_t(width) * size_t(height) * 3);
}

// The two layers fit the domain and its region lies inside the image.
void check_domain(const ImageLayer& image, const ImageLayer& reference,
                  const CompareDomain& domain) {
    check_layer(image, domain.width, domain.height);
    check_layer(reference, domain.width, domain.height);
    CHECK(region_problem(domain.region, domain.width, domain.height).empty());
    CHECK(domain.excluded.empty() ||
          domain.excluded.size() == size_t(domain.width) * size_t(domain.height));
}

const float* pixel(const ImageLayer& layer, int width, int x, int y) {
    return layer.rgb.data() + (size_t(y) * size_t(width) + size_t(x)) * 3;
}

// Calls f(a's pixel, b's pixel) for every pixel the domain includes, row by
// row; returns how many.
template <class F>
uint64_t for_each_included(const ImageLayer& a, const ImageLayer& b, const CompareDomain& domain, F f) {
    uint64_t n = 0;
    for (int y = domain.region.y0; y < domain.region.y1; ++y) {
        for (int x = domain.region.x0; x < domain.region.x1; ++x) {
            if (!domain.includes(x, y)) continue;
            f(pixel(a, domain.width, x, y), pixel(b, domain.width, x, y));
            ++n;
        }
    }
    return n;
}

std::string format_double(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

}  // namespace

// ---- regions and masks ------------------------------------------------------

std::optional<PixelRect> PixelRect::parse(const std::string& text) {
    // Each a whole int: a number beyond it is refused, not wrapped into
    // another region (4294967297 read as 1).
    int v[4];
    const char* at = text.data();
    const char* const end = text.data() + text.size();
    for (int i = 0; i < 4; ++i) {
        if (i > 0) {
            if (at == end || *at != ',') return std::nullopt;
            ++at;
        }
        while (at != end && (*at == ' ' || *at == '\t')) ++at;
        if (at != end && *at == '+') {
            ++at;
            if (at != end && *at == '-') return std::nullopt;  // "+-5"
        }
        const auto [next, error] = std::from_chars(at, end, v[i]);
        if (error != std::errc()) return std::nullopt;
        at = next;
    }
    if (at != end) return std::nullopt;
    return PixelRect{v[0], v[1], v[2], v[3]};
}

std::string PixelRect::to_string() const {
    return std::to_string(x0) + "," + std::to_string(y0) + "," + std::to_string(x1) + "," +
           std::to_string(y1);
}

std::string region_problem(const PixelRect& rect, int width, int height) {
    if (rect.x0 >= rect.x1 || rect.y0 >= rect.y1) {
        return "region " + rect.to_string() + " is empty: it needs x0 < x1 and y0 < y1";
    }
    if (rect.x0 < 0 || rect.y0 < 0 || rect.x1 > width || rect.y1 > height) {
        return "region " + rect.to_string() + " reaches outside the " + std::to_string(width) +
               "x" + std::to_string(height) +
               " image (it needs 0 <= x0 < x1 <= " + std::to_string(width) +
               " and 0 <= y0 < y1 <= " + std::to_string(height) + ")";
    }
    return "";
}

CompareDomain CompareDomain::whole(int width, int height) {
    CompareDomain d;
    d.width = width;
    d.height = height;
    d.region = {0, 0, width, height};
    return d;
}

uint64_t CompareDomain::pixel_count() const {
    return uint64_t(region.width()) * uint64_t(region.height()) - excluded_count();
}

uint64_t CompareDomain::excluded_count() const {
    if (excluded.empty()) return 0;
    uint64_t n = 0;
    for (int y = region.y0; y < region.y1; ++y) {
        for (int x = region.x0; x < region.x1; ++x) {
            n += excluded[size_t(y) * size_t(width) + size_t(x)] ? 1 : 0;
        }
    }
    return n;
}

std::string CompareDomain::to_string() const {
    return "CompareDomain{" + std::to_string(width) + "x" + std::to_string(height) + ", region " +
           region.to_string() + ", " + std::to_string(excluded_count()) + " pixels left out}";
}

double luminance(const float* rgb) {
    return 0.2126 * double(rgb[0]) + 0.7152 * double(rgb[1]) + 0.0722 * double(rgb[2]);
}

std::vector<uint8_t> emitter_mask(const ImageLayer& reference, int width, int height,
                                  double threshold, int grow) {
    check_layer(reference, width, height);
    CHECK(grow >= 0);
    std::vector<uint8_t> mask(size_t(width) * size_t(height), 0);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            if (!(luminance(pixel(reference, width, x, y)) > threshold)) continue;
            for (int yy = std::max(0, y - grow); yy <= std::min(height - 1, y + grow); ++yy) {
                for (int xx = std::max(0, x - grow); xx <= std::min(width - 1, x + grow); ++xx) {
                    mask[size_t(yy) * size_t(width) + size_t(xx)] = 1;
                }
            }
        }
    }
    return mask;
}

// ---- error statistics -------------------------------------------------------

std::string ImageMetrics::to_string() const {
    return "ImageMetrics{rmse " + format_double(rmse) + ", relmse " + format_double(relmse) +
           ", mae " + format_double(mae) + ", mean_ratio " + format_double(mean_ratio) + ", ssim " +
           format_double(ssim) + ", pixels " + std::to_string(pixels) + "}";
}

double noise_relmse(const ImageLayer& noise, const ImageLayer& reference,
                    const CompareDomain& domain) {
    check_domain(noise, reference, domain);
    double sum = 0.0;
    const uint64_t n = for_each_included(noise, reference, domain, [&](const float* pn, const float* pr) {
        for (int c = 0; c < 3; ++c) sum += relative_squared_error(pn[c], pr[c]);
    });
    return n > 0 ? sum / (3.0 * static_cast<double>(n)) : kNaN;
}

ImageMetrics compare_layers(const ImageLayer& image, const ImageLayer& reference,
                            const CompareDomain& domain) {
    check_domain(image, reference, domain);
    double squared = 0.0, relative = 0.0, absolute = 0.0, sum_x = 0.0, sum_r = 0.0;
    const uint64_t n = for_each_included(image, reference, domain, [&](const float* px, const float* pr) {
        for (int c = 0; c < 3; ++c) {
            const double xv = px[c], r = pr[c], d = xv - r;
            squared += d * d;
            relative += relative_squared_error(d, r);
            absolute += std::abs(d);
            sum_x += xv;
            sum_r += r;
        }
    });
    ImageMetrics m;
    m.pixels = n;
    if (n == 0) {
        m.rmse = m.relmse = m.mae = m.mean_ratio = m.ssim = kNaN;
        return m;
    }
    const double values = 3.0 * double(n);
    m.rmse = std::sqrt(squared / values);
    m.relmse = relative / values;
    m.mae = absolute / values;
    m.mean_ratio = sum_x == 0.0 && sum_r == 0.0 ? 1.0 : sum_x / sum_r;  // black == black
    m.ssim = structural_similarity(image, reference, domain);
    return m;
}

// ---- SSIM -------------------------------------------------------------------

double ssim_luma(const float* rgb) {
    auto tone = [](float v) {
        const double clamped = !(v > 0.0f) ? 0.0 : std::min(double(v), 1.0);  // NaN -> 0
        return std::pow(clamped, 1.0 / 2.2);
    };
    return 0.2126 * tone(rgb[0]) + 0.7152 * tone(rgb[1]) + 0.0722 * tone(rgb[2]);
}

namespace {

// Window-weighted sums of the two luma images a, b: weight w, then w a, w b,
// w a^2, w b^2, w a b.
struct Moments {
    double w = 0, a = 0, b = 0, aa = 0, bb = 0, ab = 0;

    void add(double g, const Moments& m) {
        w += g * m.w, a += g * m.a, b += g * m.b;
        aa += g * m.aa, bb += g * m.bb, ab += g * m.ab;
    }
};

constexpr int kSsimRadius = 5;  // 11x11 window
constexpr double kSsimSigma = 1.5;

enum class Axis { X, Y };

// One pass of the separable Gaussian window over a rw x rh grid; terms
// outside the grid are dropped. The 2-D weights g(dx) g(dy) m(p + d) (m = 1
// on included pixels, 0 on left-out ones) are a product times a pointwise
// factor, so blurring the m-weighted values and m itself along x, then y,
// and dividing, gives the window clipped to the region and renormalised.
std::vector<Moments> blur(const std::vector<Moments>& in, int rw, int rh, Axis axis) {
    std::array<double, 2 * kSsimRadius + 1> g{};
    for (int d = -kSsimRadius; d <= kSsimRadius; ++d) {
        g[size_t(d + kSsimRadius)] = std::exp(-double(d * d) / (2.0 * kSsimSigma * kSsimSigma));
    }
    std::vector<Moments> out(in.size());
    const int extent = axis == Axis::X ? rw : rh;
    for (int y = 0; y < rh; ++y) {
        for (int x = 0; x < rw; ++x) {
            const int at = axis == Axis::X ? x : y;
            Moments& sum = out[size_t(y) * size_t(rw) + size_t(x)];
            for (int d = std::max(-kSsimRadius, -at); d <= std::min(kSsimRadius, extent - 1 - at);
                 ++d) {
                const int xx = axis == Axis::X ? x + d : x, yy = axis == Axis::X ? y : y + d;
                sum.add(g[size_t(d + kSsimRadius)], in[size_t(yy) * size_t(rw) + size_t(xx)]);
            }
        }
    }
    return out;
}

// Wang et al. 2004, eq. 13, from the window sums of one pixel.
double ssim_index(const Moments& s) {
    constexpr double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;  // (K L)^2, K1 = 0.01, K2 = 0.03, L = 1
    const double mu_a = s.a / s.w, mu_b = s.b / s.w;
    const double var_a = s.aa / s.w - mu_a * mu_a, var_b = s.bb / s.w - mu_b * mu_b;
    const double cov = s.ab / s.w - mu_a * mu_b;
    return ((2.0 * mu_a * mu_b + C1) * (2.0 * cov + C2)) /
           ((mu_a * mu_a + mu_b * mu_b + C1) * (var_a + var_b + C2));
}

}  // namespace

double structural_similarity(const ImageLayer& image, const ImageLayer& reference,
                             const CompareDomain& domain) {
    check_domain(image, reference, domain);
    const PixelRect& region = domain.region;
    const int rw = region.width(), rh = region.height();
    if (domain.pixel_count() == 0) return kNaN;
    std::vector<Moments> m(size_t(rw) * size_t(rh));  // left-out pixels stay all zero
    for (int y = 0; y < rh; ++y) {
        for (int x = 0; x < rw; ++x) {
            const int px = region.x0 + x, py = region.y0 + y;
            if (!domain.includes(px, py)) continue;
            const double a = ssim_luma(pixel(image, domain.width, px, py));
            const double b = ssim_luma(pixel(reference, domain.width, px, py));
            m[size_t(y) * size_t(rw) + size_t(x)] = {1.0, a, b, a * a, b * b, a * b};
        }
    }
    m = blur(blur(m, rw, rh, Axis::X), rw, rh, Axis::Y);

    double sum = 0.0;
    uint64_t n = 0;
    for (int y = 0; y < rh; ++y) {
        for (int x = 0; x < rw; ++x) {
            if (!domain.includes(region.x0 + x, region.y0 + y)) continue;
            sum += ssim_index(m[size_t(y) * size_t(rw) + size_t(x)]);
            ++n;
        }
    }
    return sum / double(n);
}

// ---- relative-error diagram -------------------------------------------------

std::vector<float> relative_error_map(const ImageLayer& image, const ImageLayer& reference,
                                      int width, int height) {
    check_layer(image, width, height);
    check_layer(reference, width, height);
    std::vector<float> error(size_t(width) * size_t(height));
    for (size_t p = 0; p < error.size(); ++p) {
        double e = 0.0;
        for (size_t c = 0; c < 3; ++c) {
            const double x = image.rgb[3 * p + c], r = reference.rgb[3 * p + c];
            e += std::abs(x - r) / (std::abs(r) + 0.01);
        }
        error[p] = float(e / 3.0);
    }
    return error;
}

namespace {

using Rgb = std::array<uint8_t, 3>;

// matplotlib's viridis (CC0; van der Walt, Smith, Firing) sampled at t = k/10,
// linearly interpolated between the samples.
Rgb viridis(double t) {
    static constexpr double kSamples[11][3] = {
        {0.267004, 0.004874, 0.329415}, {0.282623, 0.140926, 0.457517},
        {0.253935, 0.265254, 0.529983}, {0.206756, 0.371758, 0.553117},
        {0.163625, 0.471133, 0.558148}, {0.127568, 0.566949, 0.550556},
        {0.134692, 0.658636, 0.517649}, {0.266941, 0.748751, 0.440573},
        {0.477504, 0.821444, 0.318195}, {0.741388, 0.873449, 0.149561},
        {0.993248, 0.906157, 0.143936}};
    const double s = std::clamp(t, 0.0, 1.0) * 10.0;
    const int i = std::min(9, int(s));
    const double f = s - i;
    Rgb out{};
    for (int c = 0; c < 3; ++c) {
        const double v = kSamples[i][c] + f * (kSamples[i + 1][c] - kSamples[i][c]);
        out[size_t(c)] = uint8_t(std::lround(v * 255.0));
    }
    return out;
}

// A 3x5 bitmap font for the scale labels: each row is 3 bits, MSB left.
struct Glyph {
    char c;
    int width;
    std::array<uint8_t, 5> rows;
};
constexpr Glyph kGlyphs[] = {
    {'0', 3, {7, 5, 5, 5, 7}}, {'1', 3, {2, 6, 2, 2, 7}}, {'2', 3, {7, 1, 7, 4, 7}},
    {'3', 3, {7, 1, 7, 1, 7}}, {'4', 3, {5, 5, 7, 1, 1}}, {'5', 3, {7, 4, 7, 1, 7}},
    {'6', 3, {7, 4, 7, 5, 7}}, {'7', 3, {7, 1, 1, 1, 1}}, {'8', 3, {7, 5, 7, 5, 7}},
    {'9', 3, {7, 5, 7, 1, 7}}, {'.', 1, {0, 0, 0, 0, 1}},
};

const Glyph& glyph(char c) {
    for (const Glyph& g : kGlyphs) {
        if (g.c == c) return g;
    }
    CHECK(false && "no glyph for this character");
    return kGlyphs[0];
}

// Width in font pixels, one blank column between glyphs.
int text_width(const std::string& text) {
    int w = 0;
    for (char c : text) w += glyph(c).width + 1;
    return text.empty() ? 0 : w - 1;
}

// "0.001", "0.01", "0.1", "1", "10", "100" for decades -3 .. 2.
std::string decade_label(int decade) {
    std::string label = decade >= 0 ? "1" : "0.";
    label.append(size_t(decade >= 0 ? decade : -decade - 1), '0');
    if (decade < 0) label.push_back('1');
    return label;
}

class Canvas {
  public:
    Canvas(int width, int height, Rgb background)
        : image_{width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 3)} {
        fill(0, 0, width, height, background);
    }

    void set(int x, int y, Rgb c) {
        if (x < 0 || y < 0 || x >= image_.width || y >= image_.height) return;
        uint8_t* p = image_.rgb.data() + (size_t(y) * size_t(image_.width) + size_t(x)) * 3;
        p[0] = c[0], p[1] = c[1], p[2] = c[2];
    }
    void fill(int x0, int y0, int x1, int y1, Rgb c) {
        for (int y = y0; y < y1; ++y) {
            for (int x = x0; x < x1; ++x) set(x, y, c);
        }
    }
    // Text with its top-left corner at (x, y), each font pixel s x s.
    void text(int x, int y, const std::string& s, int scale, Rgb c) {
        for (char ch : s) {
            const Glyph& g = glyph(ch);
            for (int row = 0; row < 5; ++row) {
                for (int col = 0; col < g.width; ++col) {
                    if (!((g.rows[size_t(row)] >> (g.width - 1 - col)) & 1)) continue;
                    fill(x + col * scale, y + row * scale, x + (col + 1) * scale,
                         y + (row + 1) * scale, c);
                }
            }
            x += (g.width + 1) * scale;
        }
    }
    Rgb8Image take() { return std::move(image_); }

  private:
    Rgb8Image image_;
};

constexpr Rgb kBackground{24, 24, 24};
constexpr Rgb kInk{225, 225, 225};
constexpr Rgb kNonFinite{255, 0, 255};

Rgb error_colour(float e, const ErrorScale& scale) {
    if (!std::isfinite(e)) return kNonFinite;
    const double decades = double(scale.max_decade - scale.min_decade);
    const double t = e > 0.0f ? (std::log10(double(e)) - scale.min_decade) / decades : 0.0;
    return viridis(t);
}

Rgb darken(Rgb c) {
    for (uint8_t& v : c) v = uint8_t(v * 3 / 10);
    return c;
}

}  // namespace

Rgb8Image render_error_diagram(const std::vector<float>& error, const CompareDomain& domain,
                               const ErrorScale& scale) {
    const int w = domain.width, h = domain.height;
    CHECK(error.size() == size_t(w) * size_t(h));
    CHECK(scale.max_decade > scale.min_decade);
    const int decades = scale.max_decade - scale.min_decade;

    // Layout of the bar panel, in units of the font pixel s.
    const int s = std::max(1, h / 192);
    const int pad = 4 * s, bar_w = 8 * s, tick = 2 * s, gap = 2 * s, label_h = 5 * s;
    int label_w = 0;
    for (int k = scale.min_decade; k <= scale.max_decade; ++k) {
        label_w = std::max(label_w, text_width(decade_label(k)) * s);
    }
    const int margin = pad + 3 * s;  // half a label above the top and below the bottom
    const int width = w + pad + bar_w + tick + gap + label_w + pad;
    const int height = std::max(h, decades * (label_h + 3 * s) + 2 * margin);
    Canvas canvas(width, height, kBackground);

    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const Rgb c = error_colour(error[size_t(y) * size_t(w) + size_t(x)], scale);
            canvas.set(x, y, domain.includes(x, y) ? c : darken(c));
        }
    }

    const int bar_x = w + pad, bar_top = margin, bar_bottom = height - 1 - margin;
    const int bar_len = bar_bottom - bar_top;
    for (int y = bar_top; y <= bar_bottom; ++y) {
        canvas.fill(bar_x, y, bar_x + bar_w, y + 1, viridis(double(bar_bottom - y) / bar_len));
    }
    for (int k = scale.min_decade; k <= scale.max_decade; ++k) {
        const int y =
            bar_bottom - int(std::lround(double(k - scale.min_decade) / decades * bar_len));
        canvas.fill(bar_x + bar_w, y - s / 2, bar_x + bar_w + tick, y - s / 2 + s, kInk);
        canvas.text(bar_x + bar_w + tick + gap, y - label_h / 2, decade_label(k), s, kInk);
    }
    return canvas.take();
}

}  // namespace caustica
