#pragma once

#include <string>
#include <utility>
#include <vector>

#include "relock/report/map_canvas.h"

namespace relock::report {

/// Values on a regular grid in the plane: `values[iy * nx + ix]` at the
/// centre of the cell (x0 + (ix + 0.5) cell, y0 + (iy + 0.5) cell).
struct ScalarGrid {
  double x0 = 0.0, y0 = 0.0, cell = 0.01;
  int nx = 0, ny = 0;
  std::vector<double> values;
};

/// A point drawn on the heat map, named in its legend.
struct HeatMarker {
  std::string name;
  double x = 0.0, y = 0.0;
  Color color;
  bool cross = true;  // a cross; else a ring
};

/// A heat map (OpenCV's viridis, from the grid's smallest to its largest
/// value) with metric axes, a colour bar labelled `value_label`, an
/// optional polyline (an antenna's path) and markers; written as PNG,
/// completely or not at all.
void write_heat_map(const std::string& path, const std::string& title, const std::string& value_label,
                    const ScalarGrid& grid, const std::vector<std::pair<double, double>>& polyline,
                    const std::vector<HeatMarker>& markers);

}  // namespace relock::report
