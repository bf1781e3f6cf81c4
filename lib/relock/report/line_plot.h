#pragma once

#include <string>
#include <utility>
#include <vector>

#include "relock/report/map_canvas.h"

namespace relock::report {

enum class LineStyle { kSolid, kDashed, kDots };

/// One line of a plot: (x, y) points in order, a name for the legend.
struct Series {
  std::string name;
  Color color;
  std::vector<std::pair<double, double>> points;
  LineStyle style = LineStyle::kSolid;
};

/// What frames a plot. The axes start at 0 unless `from_zero` is off
/// (then at the smallest value); the y axis ends at the largest value, or
/// at `y_max` rounded up to a tick when given (> 0), values above `y_max`
/// drawn at `y_max`.
struct PlotAxes {
  std::string title, x_label, y_label;
  double y_max = 0.0;
  bool x_from_zero = true, y_from_zero = true;
};

/// A chart drawn off-screen (OpenCV) and written as PNG, completely or not
/// at all: axes with round ticks and labels, a title, a legend.
void write_plot(const std::string& path, const PlotAxes& axes, const std::vector<Series>& series);

/// write_plot with axes from 0 (so that one tracker gone astray does not
/// flatten the others, clip with `y_max`).
void write_line_plot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series, double y_max = 0.0);

/// Round tick spacing (1, 2 or 5 x 10^k) for about `n` ticks over `range`.
double tick_step(double range, int n = 6);

}  // namespace relock::report
