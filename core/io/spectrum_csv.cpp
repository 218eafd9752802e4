#include "core/io/spectrum_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "core/error.h"
#include "core/io/file_read.h"

namespace caustica {

namespace {

constexpr uint64_t kMaxSpectrumBytes = uint64_t{16} << 20;
constexpr double kMinLambda = 200.0, kMaxLambda = 2000.0;

bool is_separator(char c) { return c == ',' || c == ';' || c == ' ' || c == '\t'; }

// The two numbers of a line, or false when it is not exactly two numbers.
bool two_numbers(std::string_view line, double* a, double* b) {
    double v[2];
    size_t i = 0;
    for (int k = 0; k < 2; ++k) {
        while (i < line.size() && (is_separator(line[i]) || (k == 1 && line[i] == ','))) ++i;
        if (i == line.size()) return false;
        const char* begin = line.data() + i;
        const auto [end, ec] = std::from_chars(begin, line.data() + line.size(), v[k]);
        if (ec != std::errc() || end == begin) return false;
        i = static_cast<size_t>(end - line.data());
        if (k == 0 && i < line.size() && !is_separator(line[i])) return false;
    }
    while (i < line.size() && is_separator(line[i])) ++i;
    if (i != line.size()) return false;
    *a = v[0];
    *b = v[1];
    return true;
}

}  // namespace

double MeasuredSpectrum::operator()(double l) const {
    if (lambda.size() < 2 || !(l >= lambda.front()) || l > lambda.back()) return 0.0;
    const size_t i = std::min(static_cast<size_t>(std::upper_bound(lambda.begin(), lambda.end(), l) -
                                                  lambda.begin()),
                              lambda.size() - 1);
    const size_t k = i == 0 ? 0 : i - 1;
    const double t = (l - lambda[k]) / (lambda[k + 1] - lambda[k]);
    return value[k] * (1.0 - t) + value[k + 1] * t;
}

MeasuredSpectrum parse_spectrum_csv(std::string_view text, const std::string& file) {
    MeasuredSpectrum s;
    int line_no = 0;
    bool seen_data_or_header = false;
    size_t pos = 0;
    while (pos <= text.size()) {
        const size_t nl = text.find('\n', pos);
        std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
        pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        while (!line.empty() && is_separator(line.front()) && line.front() != ',') line.remove_prefix(1);
        if (line.empty() || line.front() == '#') continue;
        double l = 0.0, v = 0.0;
        if (!two_numbers(line, &l, &v)) {
            if (!seen_data_or_header) {
                seen_data_or_header = true;  // a header
                continue;
            }
            throw InputError(file, line_no, "", "expected `wavelength, value` (two numbers)");
        }
        seen_data_or_header = true;
        if (!std::isfinite(l) || l < kMinLambda || l > kMaxLambda) {
            throw InputError(file, line_no, "", "the wavelength must be in [200, 2000] nm");
        }
        if (!std::isfinite(v) || v < 0.0 || v > 3.4e38) {
            throw InputError(file, line_no, "", "the value must be finite and >= 0");
        }
        if (!s.lambda.empty() && !(l > s.lambda.back())) {
            throw InputError(file, line_no, "", "wavelengths must increase from line to line");
        }
        s.lambda.push_back(l);
        s.value.push_back(v);
    }
    if (s.lambda.size() < 2) throw InputError(file, 0, "", "a spectrum needs at least two samples");
    if (s.lambda.back() < 360.0 || s.lambda.front() > 830.0) {
        throw InputError(file, 0, "", "no sample lies in the visible range, 360-830 nm");
    }
    return s;
}

MeasuredSpectrum load_spectrum_csv(const std::string& path) {
    return parse_spectrum_csv(read_input_file(path, "spectrum file", kMaxSpectrumBytes), path);
}

}  // namespace caustica
