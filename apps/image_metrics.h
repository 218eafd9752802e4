// Image comparison: error metrics of an image against a reference over a
// pixel region (optionally without the pixels that show an emitter), SSIM,
// and a false-colour diagram of the per-pixel relative error. Pure functions
// over ImageLayer data; no file I/O. docs/compare.md states every formula.
//
// Layers are width * height interleaved linear RGB, rows top to bottom, as
// read by read_image(). Sums are accumulated in double.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/io/image_io.h"
#include "core/math.h"

namespace caustica {

// Pixels x0 <= x < x1, y0 <= y < y1, rows counted from the top.
struct PixelRect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;

    int width() const { return x1 - x0; }
    int height() const { return y1 - y0; }
    bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
    std::string to_string() const;  // "x0,y0,x1,y1"
    // "x0,y0,x1,y1" (four integers), or nullopt.
    static std::optional<PixelRect> parse(const std::string& text);
};

// "" when `rect` is a non-empty rectangle inside a width x height image,
// else a sentence saying what is wrong with it.
std::string region_problem(const PixelRect& rect, int width, int height);

// The pixels of a width x height image that take part in a comparison: those
// inside `region` and not flagged in `excluded`.
struct CompareDomain {
    int width = 0, height = 0;
    PixelRect region;               // must lie inside the image
    std::vector<uint8_t> excluded;  // width * height flags, 1 = left out; empty = none

    // The whole image, nothing left out.
    static CompareDomain whole(int width, int height);

    bool includes(int x, int y) const {
        return region.contains(x, y) &&
               (excluded.empty() || !excluded[size_t(y) * size_t(width) + size_t(x)]);
    }
    uint64_t pixel_count() const;     // pixels included
    uint64_t excluded_count() const;  // pixels of the region left out by `excluded`
    std::string to_string() const;
};

// Relative luminance of linear Rec.709 RGB: 0.2126 R + 0.7152 G + 0.0722 B.
double luminance(const float* rgb);

// Flags (1) the pixels whose luminance in `reference` is above `threshold`,
// grown by `grow` pixels in each direction: a (2 grow + 1)^2 square dilation,
// clipped at the image border. compare and converge grow it by
// kEmitterMaskGrow; with threshold 20 it is cornell-glass's usual mask.
constexpr int kEmitterMaskGrow = 2;
std::vector<uint8_t> emitter_mask(const ImageLayer& reference, int width, int height,
                                  double threshold, int grow = kEmitterMaskGrow);

// Error of `image` (x) against `reference` (r) over the domain's pixels p and
// the three channels c (N = pixels included):
//   rmse       = sqrt( sum (x - r)^2 / 3N )
//   relmse     = sum (x - r)^2 / (r^2 + 0.01) / 3N
//   mae        = sum |x - r| / 3N
//   mean_ratio = sum x / sum r   (1 when both sums are 0; +-inf or NaN when
//                                 only the reference's is)
//   ssim       = structural_similarity(image, reference, domain)
// With no pixel included every value is NaN and pixels is 0.
struct ImageMetrics {
    double rmse = 0.0;
    double relmse = 0.0;
    double mae = 0.0;
    double mean_ratio = 0.0;
    double ssim = 0.0;
    uint64_t pixels = 0;

    std::string to_string() const;
};

ImageMetrics compare_layers(const ImageLayer& image, const ImageLayer& reference,
                            const CompareDomain& domain);

// One term of relmse is relative_squared_error (core/math.h).

// The own relative MSE of an image that carries a "noise" layer n (|a - b| / 2
// of two independent halves a, b, so E[n^2] is its variance): the mean of
// n^2 / (r^2 + 0.01) over the domain's pixels and channels, in relmse's units,
// r being the reference the image is measured against. NaN with no pixel.
double noise_relmse(const ImageLayer& noise, const ImageLayer& reference,
                    const CompareDomain& domain);

// The value SSIM is computed on: luma of tone-mapped RGB,
// 0.2126 t(R) + 0.7152 t(G) + 0.0722 t(B) with t(v) = clamp(v, 0, 1)^(1/2.2).
double ssim_luma(const float* rgb);

// Mean structural similarity (Wang, Bovik, Sheikh, Simoncelli 2004, eq. 13)
// of ssim_luma values: local means, variances and covariance under an 11x11
// Gaussian window (sigma 1.5) restricted to the included pixels and
// renormalised, C1 = (0.01)^2, C2 = (0.03)^2 (dynamic range L = 1); the
// per-pixel index averaged over the included pixels. Left-out pixels take no
// part at all, so a region's SSIM is that of the cropped images, and what a
// mask hides cannot lower it. 1 for identical images.
double structural_similarity(const ImageLayer& image, const ImageLayer& reference,
                             const CompareDomain& domain);

// Per-pixel relative error, width * height values:
//   e = (1/3) sum_c |x_c - r_c| / (|r_c| + 0.01).
std::vector<float> relative_error_map(const ImageLayer& image, const ImageLayer& reference,
                                      int width, int height);

// An 8-bit RGB picture, rows top to bottom.
struct Rgb8Image {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;
};

// The log-scaled colour scale of error diagrams: e maps to
// (log10 e - min_decade) / (max_decade - min_decade), clamped to [0, 1].
struct ErrorScale {
    int min_decade = -3;  // 0.001
    int max_decade = 1;   // 10
};

// False-colour diagram of `error` (width * height values, e.g. from
// relative_error_map) on a viridis-like map, log scale, with a colour bar
// and decade labels at its right. Pixels the domain leaves out are drawn
// darkened; non-finite errors in magenta. The picture is at least as large
// as the image; the bar and label size grow with the image height.
Rgb8Image render_error_diagram(const std::vector<float>& error, const CompareDomain& domain,
                               const ErrorScale& scale = {});

}  // namespace caustica
