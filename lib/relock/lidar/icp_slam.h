#pragma once

#include <functional>
#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "relock/core/trajectory.h"

namespace mrpt::maps {
class COccupancyGridMap2D;
}
namespace mrpt::obs {
class CObservation2DRangeScan;
}

namespace relock::lidar {

struct IcpSlamOptions {
  double resolution = 0.05;          // m, of the occupancy grid built at the end
  double insertion_distance = 0.5;   // m of travel between keyframes
  double insertion_angle = 15.0 * M_PI / 180;
  double min_goodness = 0.4;         // ICP matches below this keep the odometry
  double max_range = 30.0;           // m; longer rays are left out of the map
};

struct IcpSlamResult {
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;
  core::Trajectory path;             // the corrected pose at every scan
  std::size_t keyframes = 0;
  std::size_t loop_closures = 0;     // graph: closure edges in the final graph
  std::size_t loop_rejected = 0;     // graph: candidates verified and refused
};

/// A copy of the scan with the rays longer than `max_range` marked invalid:
/// far walls are seen too sparsely to match or map.
std::shared_ptr<mrpt::obs::CObservation2DRangeScan> limit_range(const mrpt::obs::CObservation2DRangeScan& scan,
                                                                double max_range);

/// Calls `visit(t, scan, motion)` for every 2D scan of the rawlog, in order:
/// the scan with its rays longer than `max_range` invalid, and the
/// odometry's motion since the previous scan (nullopt before any odometry).
/// `progress` (may be empty) gets the share of scans done. Throws
/// relock::Error when the rawlog has no scan.
using ScanVisitor = std::function<void(double t, const std::shared_ptr<mrpt::obs::CObservation2DRangeScan>& scan,
                                       const std::optional<core::Pose2D>& motion)>;
void for_each_scan(const std::string& rawlog, double max_range, const ScanVisitor& visit,
                   const std::function<void(double)>& progress);

/// Builds an occupancy grid from a mapping run with MRPT's ICP-SLAM
/// (CMetricMapBuilderICP, scans matched against a points map of the
/// keyframes so far), the first phase of a deployment: map the site, then
/// localize on the map. `progress` (may be empty) gets the share of scans done.
IcpSlamResult build_map_icp_slam(const std::string& rawlog, const IcpSlamOptions& options,
                                 const std::function<void(double)>& progress = {});

}  // namespace relock::lidar
