#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "relock/core/pose.h"
#include "relock/lidar/icp_slam.h"
#include "relock/lidar/map_options.h"

namespace mrpt::obs {
class CObservation2DRangeScan;
}

namespace relock::lidar {

using Points2D = std::vector<Eigen::Vector2f>;

/// The scan's points in the robot frame (the sensor's mount applied), at
/// least `spacing` m apart.
Points2D scan_points(const mrpt::obs::CObservation2DRangeScan& scan, double spacing);

/// The verdict on one loop-closure candidate.
struct LoopCheck {
  bool accepted = false;
  core::Pose2D pose;        // the scan's pose on the reference (when accepted)
  double score = 0;         // mean point score of the best correlative pose, 0..1
  double ambiguity = 0;     // best score elsewhere (> loop_distinct away) / best
  double goodness = 0;      // ICP share of points matched after the search
  std::string why;          // why it was rejected
};

/// Verifies that `scan` (robot frame), thought to be near `guess`, was seen
/// on `reference` (world points, the candidate's submap): a correlative
/// search over a window of `window` m each side (and loop_search_yaw) finds
/// the best pose, which must score well, stand out (no rival pose scoring
/// nearly as well farther than loop_distinct: a corridor or a repeated
/// structure is refused) and then fit tightly by ICP.
LoopCheck verify_loop_closure(const Points2D& reference, const Points2D& scan, const core::Pose2D& guess, double window,
                              const MapOptions& options);

/// Builds an occupancy grid with ICP odometry between keyframes (each scan
/// matched to the points of the last keyframes), loop closures verified by
/// verify_loop_closure (a closure that moves the estimate by more than
/// loop_agree_xy / loop_agree_yaw is only taken when a second one, a few
/// keyframes later, agrees with it) and pose-graph optimisation with MRPT's
/// sparse Levenberg-Marquardt (SPA) after each accepted closure; closure
/// edges left with a large residual are dropped. The grid is then rebuilt
/// from the optimised keyframes; the path has one pose per scan (the
/// keyframe's optimised pose and the scan's offset from it).
IcpSlamResult build_map_graph_slam(const std::string& rawlog, const MapOptions& options,
                                   const std::function<void(double)>& progress = {});

}  // namespace relock::lidar
