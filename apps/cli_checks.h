// The checks every command applies to its command-line values, so that a
// number, a seed, a thread count, a list or an input file is accepted or
// refused the same way by each: finite, in a range the code can honour, and
// named in the error with the value given. The CLI11 validators report
// "OPTION: message" (main prints them as command-line errors, exit status 2);
// the list and image checks throw InputError.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/io/image_io.h"

namespace caustica::cli {

// The longest time budget (--time-limit, converge --times): 10^6 s, about
// 11.6 days. Any real render ends far sooner; a larger value is a typing
// mistake, and with it every estimate made from the budget (passes, ETA,
// totals) stays an ordinary number.
inline constexpr double kMaxSeconds = 1e6;

// Seeds are 0 .. 2^63 - 1: a render with output.noise_estimate also uses
// seed + 1, converge's repeats seed + 1 .. seed + 999, and stats.json and
// the CSVs carry them to readers that take signed 64-bit integers.
inline constexpr uint64_t kMaxSeed = uint64_t(std::numeric_limits<int64_t>::max());

// The most worker threads --threads accepts: 256, or the machine's hardware
// threads if it has more. More cannot run at once and the thread pool would
// quietly use fewer than asked.
int max_threads();
inline constexpr const char* kThreadsHelp =
    "worker threads, 0 = all cores; at most 256, or the hardware threads if more";

// The whole of `text` as a decimal number (strtod syntax, which also reads
// "nan" and "inf"), or nothing when there is anything else in it.
std::optional<double> parse_number(const std::string& text);
// The whole of `text` as a decimal integer with an optional sign, or nothing
// (also when it does not fit in 64 bits).
std::optional<int64_t> parse_integer(const std::string& text);
// A number for messages: %g, "nan" for every NaN.
std::string number_text(double v);
// `text` quoted for a message, control characters written as \n, \xHH.
std::string quote_text(const std::string& text);

// A finite number in [lo, hi] (in (lo, hi] with `lo_open`).
CLI::Validator number_in(double lo, double hi, bool lo_open = false);
// A decimal integer in [lo, hi]. The integer validators hand CLI11 the
// value in canonical decimal (it would read 010 as octal): add them with
// ->transform(), not ->check(), which gives validators a copy.
CLI::Validator integer_in(int64_t lo, int64_t hi);
// --time-limit: a finite number of seconds in [0, kMaxSeconds] (0: none).
CLI::Validator time_limit();
// --seed: a decimal integer in [0, kMaxSeed].
CLI::Validator seed_value();
// --threads: a decimal integer in [0, max_threads()] (0: all cores).
CLI::Validator thread_count();
// --set: SECTION.KEY=VALUE without control characters (a newline would end
// the TOML value early and drop the rest silently).
CLI::Validator config_override();
// An existing regular file (also behind a symlink): never a directory, a
// FIFO or a device, which would be ignored or block the read. `what` names
// the file in the message ("scene file", "pass configuration").
CLI::Validator regular_file(const std::string& what);

// The items of a comma-separated list given as one or more arguments
// (--times 1,2 --times 4): refuses an empty item and a repeated one, naming
// `option`, the item's position and the whole argument.
std::vector<std::string> list_items(const std::vector<std::string>& arguments,
                                    const std::string& option);

// An image a command reads (compare's, view's): the file must exist and be a
// regular file (a FIFO or a device would block the image library or feed it
// without end) holding at least one R,G,B layer; each failure is an
// InputError naming the path.
LayeredImage load_image(const std::string& path);

// Throws InputError(path, 0, "", ...) unless every pixel of `layer` is
// finite, naming the layer, how many values are NaN or infinite and the
// first such pixel: an image metric over them would only print nan.
void require_finite_layer(const std::string& path, const LayeredImage& image,
                          const ImageLayer& layer);

}  // namespace caustica::cli
