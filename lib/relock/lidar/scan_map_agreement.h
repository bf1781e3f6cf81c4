#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "relock/core/pose.h"

namespace mrpt::maps {
class COccupancyGridMap2D;
}
namespace mrpt::obs {
class CObservation2DRangeScan;
}

namespace relock::lidar {

/// Where the scans and the map disagree, from the poses a tracker put the
/// robot at. Each valid ray is, against the map from that pose:
/// * matched: it ends within `tolerance` of a cell the map has occupied;
/// * short: it ends in what the map has free, nothing mapped near its end
///   (the world has something the map does not: people, a new shelf);
/// * through: it passes a cell the map has occupied more than `tolerance`
///   before it ends (the map has something the world no longer has: a
///   shelf removed, a door open; or the pose is wrong).
/// A removed obstacle is seen through from many poses, scan after scan;
/// a wrong pose or a stray ray sees through scattered cells now and then.
/// Hence the summary names the cells seen through in several scans.
struct ScanMapSummary {
  std::size_t scans = 0;
  std::size_t rays = 0;  // valid rays classified
  std::size_t matched = 0, short_of_map = 0, through_map = 0;
  unsigned min_scans = 0;
  std::size_t persistent_cells = 0;  // map cells seen through in at least `min_scans` scans
  // The largest cluster of those (cells within two cells of each other):
  // its cell count and bounding box (x0, y0, x1, y1, m, cell edges); a
  // removed obstacle is one cluster, where it stood.
  std::size_t cluster_cells = 0;
  std::optional<std::array<double, 4>> cluster_box;
  double share(std::size_t n) const { return rays ? static_cast<double>(n) / static_cast<double>(rays) : 0.0; }
};

class ScanMapAgreement {
 public:
  /// `grid` must outlive this; `tolerance` in m (the likelihood field's
  /// reach: beyond it a ray's end does not belong to the wall).
  ScanMapAgreement(const mrpt::maps::COccupancyGridMap2D& grid, double tolerance);
  /// One scan taken at robot pose `pose` (the scan's sensorPose on top).
  void add(const mrpt::obs::CObservation2DRangeScan& scan, const core::Pose2D& pose);
  /// Counts so far; cells seen through in at least `min_scans` scans persist.
  ScanMapSummary summary(unsigned min_scans) const;

 private:
  enum : std::int8_t { kFree = -1, kUnknown = 0, kOccupied = 1 };
  std::size_t index(int cx, int cy) const { return static_cast<std::size_t>(cy) * nx_ + cx; }

  const mrpt::maps::COccupancyGridMap2D& grid_;
  double tolerance_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::int8_t> cell_class_;   // kFree / kUnknown / kOccupied, row by row
  std::vector<std::uint8_t> near_occupied_;  // within `tolerance` of an occupied cell
  ScanMapSummary counts_;
  // Map cell (cx, cy) -> the number of scans that saw through it.
  std::map<std::pair<int, int>, unsigned> seen_through_;
};

}  // namespace relock::lidar
