#include "apps/cli_checks.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <thread>

#include "core/error.h"
#include "core/io/file_read.h"

namespace caustica::cli {

int max_threads() {
    const unsigned hardware = std::thread::hardware_concurrency();
    return std::max(256, static_cast<int>(std::min(hardware, 1u << 20)));
}

std::optional<double> parse_number(const std::string& text) {
    if (text.empty() || std::isspace(static_cast<unsigned char>(text.front()))) return std::nullopt;
    // Decimal only: strtod reads "0x10" as 16, a typing mistake taken as a
    // number.
    if (text.find_first_of("xX") != std::string::npos) return std::nullopt;
    const char* begin = text.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    if (end != begin + text.size()) return std::nullopt;
    // strtod gives +-HUGE_VAL with ERANGE for 1e999: an infinity, refused
    // as such by the range checks.
    return v;
}

std::optional<int64_t> parse_integer(const std::string& text) {
    size_t i = 0;
    const bool negative = !text.empty() && text[0] == '-';
    if (!text.empty() && (text[0] == '-' || text[0] == '+')) i = 1;
    if (i == text.size()) return std::nullopt;
    uint64_t magnitude = 0;
    constexpr uint64_t kLimit = uint64_t(std::numeric_limits<int64_t>::max());
    for (; i < text.size(); ++i) {
        const char c = text[i];
        if (c < '0' || c > '9') return std::nullopt;
        const uint64_t digit = uint64_t(c - '0');
        if (magnitude > (kLimit + 1 - digit) / 10) return std::nullopt;  // beyond 2^63
        magnitude = magnitude * 10 + digit;
    }
    if (!negative && magnitude > kLimit) return std::nullopt;
    return negative ? static_cast<int64_t>(0 - magnitude) : static_cast<int64_t>(magnitude);
}

std::string number_text(double v) {
    if (std::isnan(v)) return "nan";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    // 1e+06 -> 1e6, 1e-05 -> 1e-5
    std::string text = buf;
    const size_t e = text.find('e');
    if (e != std::string::npos) {
        size_t digits = e + 1;
        if (text[digits] == '+') {
            text.erase(digits, 1);
        } else if (text[digits] == '-') {
            ++digits;
        }
        while (digits + 1 < text.size() && text[digits] == '0') text.erase(digits, 1);
    }
    return text;
}

std::string quote_text(const std::string& text) {
    std::string out = "\"";
    for (const char ch : text) {
        const unsigned char c = static_cast<unsigned char>(ch);
        if (c == '\n') {
            out += "\\n";
        } else if (c == '\t') {
            out += "\\t";
        } else if (c == '\r') {
            out += "\\r";
        } else if (c < 0x20 || c == 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", c);
            out += buf;
        } else {
            out += ch;
        }
    }
    return out + "\"";
}

namespace {

std::string interval(double lo, double hi, bool lo_open) {
    return (lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + "]";
}

}  // namespace

CLI::Validator number_in(double lo, double hi, bool lo_open) {
    const std::string range = interval(lo, hi, lo_open);
    return CLI::Validator(
        [lo, hi, lo_open, range](std::string& text) -> std::string {
            const std::optional<double> v = parse_number(text);
            if (!v) return "expected a number in " + range + ", got " + quote_text(text);
            const bool above_lo = lo_open ? *v > lo : *v >= lo;
            if (!std::isfinite(*v) || !above_lo || !(*v <= hi)) {
                return "expected a finite number in " + range + ", got " + quote_text(text);
            }
            return "";
        },
        "in " + range);
}

CLI::Validator integer_in(int64_t lo, int64_t hi) {
    const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    return CLI::Validator(
        [lo, hi, range](std::string& text) -> std::string {
            const std::optional<int64_t> v = parse_integer(text);
            if (!v || *v < lo || *v > hi) {
                return "expected an integer in " + range + ", got " + quote_text(text);
            }
            // CLI11 reads integers with base 0 (010 is 8, 0x10 16): hand it
            // the decimal value checked here.
            text = std::to_string(*v);
            return "";
        },
        "in " + range);
}

// Strictly positive: a limit of 0 was taken for no limit, silently.
CLI::Validator time_limit() { return number_in(0.0, kMaxSeconds, true); }

CLI::Validator seed_value() {
    const std::string range = "[0, " + std::to_string(kMaxSeed) + "]";
    return CLI::Validator(
        [range](std::string& text) -> std::string {
            const std::optional<int64_t> v = parse_integer(text);
            // parse_integer refuses what does not fit in int64_t, so every
            // value it gives is at most kMaxSeed.
            if (!v || *v < 0) return "expected an integer in " + range + ", got " + quote_text(text);
            text = std::to_string(*v);
            return "";
        },
        "in " + range);
}

CLI::Validator thread_count() { return integer_in(0, max_threads()); }

CLI::Validator config_override() {
    return CLI::Validator(
        [](std::string& text) -> std::string {
            for (size_t i = 0; i < text.size(); ++i) {
                const unsigned char c = static_cast<unsigned char>(text[i]);
                if (c < 0x20 || c == 0x7f) {
                    char buf[96];
                    std::snprintf(buf, sizeof buf,
                                  "control character 0x%02x at position %zu of ", c, i + 1);
                    return buf + quote_text(text) +
                           ": a --set holds one key and one value on a single line";
                }
            }
            return "";
        },
        "");
}

CLI::Validator regular_file(const std::string& what) {
    return CLI::Validator(
        [what](std::string& path) -> std::string {
            try {
                require_regular_file(path, what);
            } catch (const InputError& e) {
                return e.what();
            }
            return "";
        },
        "");
}

std::vector<std::string> list_items(const std::vector<std::string>& arguments,
                                    const std::string& option) {
    std::vector<std::string> items;
    std::set<std::string> seen;
    for (const std::string& argument : arguments) {
        size_t start = 0, position = 0;
        while (true) {
            const size_t comma = argument.find(',', start);
            const std::string item =
                argument.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
            ++position;
            const std::string where =
                "item " + std::to_string(position) + " of " + quote_text(argument);
            if (item.empty()) throw InputError("command line", 0, option, where + " is empty");
            if (!seen.insert(item).second) {
                throw InputError("command line", 0, option, where + " repeats " + quote_text(item));
            }
            items.push_back(item);
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
    }
    return items;
}

LayeredImage load_image(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw InputError(path, 0, "", "no such file");
    require_regular_file(path, "image");
    LayeredImage image;
    try {
        image = read_image(path);
    } catch (const InputError&) {
        throw;  // names the file already
    } catch (const std::runtime_error& e) {
        // read_image's message names the path again; keep only its detail.
        std::string detail = e.what();
        const std::string prefix = "cannot read image '" + path + "': ";
        if (detail.starts_with(prefix)) detail.erase(0, prefix.size());
        throw InputError(path, 0, "", "cannot read image: " + detail);
    }
    if (image.layers.empty()) throw InputError(path, 0, "", "has no R,G,B layer");
    return image;
}

void require_finite_layer(const std::string& path, const LayeredImage& image,
                          const ImageLayer& layer) {
    uint64_t bad = 0;
    size_t first = 0;
    for (size_t i = 0; i < layer.rgb.size(); ++i) {
        if (!std::isfinite(layer.rgb[i])) {
            if (bad == 0) first = i;
            ++bad;
        }
    }
    if (bad == 0) return;
    const size_t pixel = first / 3;
    const size_t w = image.width > 0 ? static_cast<size_t>(image.width) : 1;
    const std::string name = layer.name.empty() ? "combined" : layer.name;
    throw InputError(path, 0, "",
                     "layer \"" + name + "\" has " + std::to_string(bad) +
                         " NaN or infinite values (the first at pixel " +
                         std::to_string(pixel % w) + "," + std::to_string(pixel / w) + ", " +
                         "RGB"[first % 3] + " = " + number_text(layer.rgb[first]) +
                         "): it cannot be compared");
}

}  // namespace caustica::cli
