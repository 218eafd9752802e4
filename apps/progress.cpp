#include "apps/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/distributed.h"

namespace caustica {

ProgressReporter::ProgressReporter(std::string label, bool quiet)
    // Across ranks rank 0 reports for all.
    : label_(std::move(label)), quiet_(quiet || dist::rank() > 0), tty_(isatty(STDERR_FILENO) != 0) {}

void ProgressReporter::update(double fraction, double elapsed, const std::string& detail) {
    if (quiet_) return;
    // In [0, 1] before it becomes a bar width and a percentage (NaN: 0).
    fraction = fraction >= 0.0 ? std::min(fraction, 1.0) : 0.0;
    const double eta = fraction > 0.0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
    if (tty_) {
        constexpr int kWidth = 30;
        const int filled = static_cast<int>(std::round(fraction * kWidth));
        std::string bar(filled, '#');
        bar += std::string(kWidth - filled, ' ');
        std::fprintf(stderr, "\r%s [%s] %3d%%  %s  %.1fs, ETA %.1fs   ", label_.c_str(),
                     bar.c_str(), static_cast<int>(fraction * 100.0), detail.c_str(), elapsed, eta);
        std::fflush(stderr);
        return;
    }
    const int decile = static_cast<int>(fraction * 10.0);
    if (decile == last_decile_) return;
    last_decile_ = decile;
    std::fprintf(stderr, "caustica: %s %d%% (%s, %.1fs, ETA %.1fs)\n", label_.c_str(),
                 decile * 10, detail.c_str(), elapsed, eta);
}

void ProgressReporter::finish(double elapsed, const std::string& detail) {
    if (quiet_) return;
    if (tty_) std::fprintf(stderr, "\r%80s\r", "");
    std::fprintf(stderr, "caustica: %s done in %.2fs (%s)\n", label_.c_str(), elapsed,
                 detail.c_str());
}

}  // namespace caustica
