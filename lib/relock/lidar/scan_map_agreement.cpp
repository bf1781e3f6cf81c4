#include "relock/lidar/scan_map_agreement.h"

#include "relock/lidar/distance_transform.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace relock::lidar {

namespace {
// MRPT's cells hold the probability of being free.
constexpr float kOccupiedBelow = 0.45f, kFreeAbove = 0.55f;
// A ray seen through an obstacle crossed it this deep, in cells (15 cm at
// 5 cm): a shelf, a cabinet, a closed door with its frame; not the corner
// cells of a desk a ray clips (the simulator's rays and these step
// differently round a corner: 1-2 cells of "through" at a desk's corner,
// scan after scan, on lab_desks).
constexpr double kMinCrossingCells = 3.0;
}  // namespace

ScanMapAgreement::ScanMapAgreement(const mrpt::maps::COccupancyGridMap2D& grid, double tolerance)
    : grid_(grid), tolerance_(tolerance) {
  const int nx = static_cast<int>(grid.getSizeX()), ny = static_cast<int>(grid.getSizeY());
  nx_ = nx, ny_ = ny;
  cell_class_.assign(static_cast<std::size_t>(nx) * ny, 0);
  near_occupied_.assign(cell_class_.size(), 0);
  for (int cy = 0; cy < ny; ++cy)
    for (int cx = 0; cx < nx; ++cx) {
      const float p = grid.getCell(cx, cy);
      cell_class_[index(cx, cy)] = p < kOccupiedBelow ? kOccupied : p > kFreeAbove ? kFree : kUnknown;
    }
  // Cells within `tolerance` of an occupied one (centre to centre): a ray
  // ending there ends on the mapped obstacle, as the likelihood field sees it.
  const double reach_sq = (tolerance / grid.getResolution()) * (tolerance / grid.getResolution());
  squared_distance_transform(
      nx, ny,
      [&](int y, std::uint8_t* marks) {
        for (int x = 0; x < nx; ++x) marks[x] = cell_class_[index(x, y)] == kOccupied;
      },
      [&](int y, const float* d_sq) {
        for (int x = 0; x < nx; ++x) near_occupied_[index(x, y)] = d_sq[x] <= reach_sq;
      });
}

void ScanMapAgreement::add(const mrpt::obs::CObservation2DRangeScan& scan, const core::Pose2D& pose) {
  const core::Pose2D sensor = core::compose(pose, {scan.sensorPose.x(), scan.sensorPose.y(), scan.sensorPose.yaw()});
  const double res = grid_.getResolution(), x_min = grid_.getXMin(), y_min = grid_.getYMin();
  const double step = res / 2;
  // World position -> cell, or false outside the grid.
  const auto cell_of = [&](double x, double y, int& cx, int& cy) {
    cx = static_cast<int>(std::floor((x - x_min) / res));
    cy = static_cast<int>(std::floor((y - y_min) / res));
    return cx >= 0 && cy >= 0 && cx < nx_ && cy < ny_;
  };
  std::set<std::pair<int, int>> through_now;
  ++counts_.scans;
  for (std::size_t i = 0; i < scan.getScanSize(); ++i) {
    if (!scan.getScanRangeValidity(i)) continue;
    const double r = scan.getScanRange(i), a = sensor.yaw + scan.getScanAngle(i);
    const double ux = std::cos(a), uy = std::sin(a);
    ++counts_.rays;
    // Through: the ray crosses a mapped obstacle, at least kMinCrossing
    // deep, and comes out into mapped free space, all more than `tolerance`
    // before it ends. Entering alone is not enough: a ray grazing a wall
    // enters its cells well before its end for a centimetre of pose error;
    // nor is clipping a corner cell (the simulator's and the map's rays
    // step differently round corners).
    bool through = false;
    unsigned inside = 0;  // samples in the current occupied stretch
    std::pair<int, int> entered{0, 0};
    for (double s = 0; s < r - tolerance_; s += step) {
      int cx = 0, cy = 0;
      if (!cell_of(sensor.x + s * ux, sensor.y + s * uy, cx, cy)) break;
      const std::int8_t c = cell_class_[index(cx, cy)];
      if (c == kOccupied) {
        if (inside++ == 0) entered = {cx, cy};
      } else if (c == kFree && inside) {
        if (inside * step >= kMinCrossingCells * res) {
          through = true;
          break;
        }
        inside = 0;
      }
    }
    if (through) {
      ++counts_.through_map;
      through_now.insert(entered);
      continue;
    }
    int cx = 0, cy = 0;
    if (cell_of(sensor.x + r * ux, sensor.y + r * uy, cx, cy) && near_occupied_[index(cx, cy)])
      ++counts_.matched;
    else
      ++counts_.short_of_map;
  }
  for (const auto& c : through_now) ++seen_through_[c];
}

ScanMapSummary ScanMapAgreement::summary(unsigned min_scans) const {
  ScanMapSummary s = counts_;
  s.min_scans = min_scans;
  std::set<std::pair<int, int>> cells;
  for (const auto& [c, n] : seen_through_)
    if (n >= min_scans) cells.insert(c);
  s.persistent_cells = cells.size();
  const double res = grid_.getResolution(), x_min = grid_.getXMin(), y_min = grid_.getYMin();
  // Clusters by flood fill, neighbours within two cells.
  while (!cells.empty()) {
    std::vector<std::pair<int, int>> cluster{*cells.begin()}, todo{*cells.begin()};
    cells.erase(cells.begin());
    while (!todo.empty()) {
      const auto [cx, cy] = todo.back();
      todo.pop_back();
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const auto it = cells.find({cx + dx, cy + dy});
          if (it == cells.end()) continue;
          cluster.push_back(*it), todo.push_back(*it);
          cells.erase(it);
        }
    }
    if (cluster.size() <= s.cluster_cells) continue;
    s.cluster_cells = cluster.size();
    std::array<double, 4> b{1e300, 1e300, -1e300, -1e300};
    for (const auto& [cx, cy] : cluster) {
      const double x0 = x_min + cx * res, y0 = y_min + cy * res;
      b = {std::min(b[0], x0), std::min(b[1], y0), std::max(b[2], x0 + res), std::max(b[3], y0 + res)};
    }
    s.cluster_box = b;
  }
  return s;
}

}  // namespace relock::lidar
