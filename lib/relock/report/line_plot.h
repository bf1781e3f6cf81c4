#pragma once

#include <string>
#include <utility>
#include <vector>

#include "relock/report/map_canvas.h"

namespace relock::report {

/// One line of a plot: (x, y) points in order, a name for the legend.
struct Series {
  std::string name;
  Color color;
  std::vector<std::pair<double, double>> points;
};

/// A line chart drawn off-screen (OpenCV) and written as PNG, completely
/// or not at all: axes with round ticks and labels, a title, a legend. The
/// y axis starts at 0 and ends at the largest value, or at `y_max` when
/// given (> 0), values above it drawn at the top edge (so that one tracker
/// gone astray does not flatten the others).
void write_line_plot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series, double y_max = 0.0);

/// Round tick spacing (1, 2 or 5 x 10^k) for about `n` ticks over `range`.
double tick_step(double range, int n = 6);

}  // namespace relock::report
