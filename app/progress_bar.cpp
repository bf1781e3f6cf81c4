#include "progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace relock::app {

ProgressBar::ProgressBar(bool quiet) : enabled_(!quiet && isatty(fileno(stderr))) {}

ProgressBar::~ProgressBar() { clear(); }

void ProgressBar::clear() {
  if (!shown_) return;
  std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
  shown_ = false;
}

void ProgressBar::update(const std::string& stage, double fraction, double done, const std::string& unit) {
  if (!enabled_) return;
  const auto now = Clock::now();
  const bool new_stage = stage != stage_;
  if (new_stage) stage_ = stage, stage_start_ = now;
  // Redraw at most 10 times a second, but always on a new stage or at the end.
  if (!new_stage && fraction < 1.0 && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
  char line[160];
  int n = std::snprintf(line, sizeof line, "%-9s", stage.c_str());
  if (std::isfinite(fraction)) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(std::lround(std::clamp(fraction, 0.0, 1.0) * kWidth));
    n += std::snprintf(line + n, sizeof line - n, " [%.*s%*s] %3.0f%%", filled, "##############################",
                       kWidth - filled, "", 100.0 * fraction);
  }
  if (elapsed > 0.2 && done > 0) {
    if (unit == "s")
      n += std::snprintf(line + n, sizeof line - n, "  %.0fx real time", done / elapsed);
    else if (!unit.empty())
      n += std::snprintf(line + n, sizeof line - n, "  %.0f %s/s", done / elapsed, unit.c_str());
    if (std::isfinite(fraction) && fraction > 0.01 && fraction < 1.0) {
      const long left = std::lround(elapsed * (1.0 - fraction) / fraction);
      n += std::snprintf(line + n, sizeof line - n, "  ETA %ld:%02ld", left / 60, left % 60);
    }
  }
  std::fprintf(stderr, "\r\033[K%s", line);
  std::fflush(stderr);
  shown_ = true;
}

}  // namespace relock::app
