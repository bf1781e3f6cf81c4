#pragma once

#include <memory>
#include <cmath>
#include <optional>

#include "relock/core/pose_measurement.h"

namespace mrpt::maps {
class COccupancyGridMap2D;
}
namespace mrpt::obs {
class CObservation2DRangeScan;
}

namespace relock::lidar {

struct IcpOptions {
  unsigned max_iterations = 40;
  double threshold_dist = 0.3;    // m, initial correspondence distance
  double threshold_ang = 5.0 * M_PI / 180;
  double min_std_xy = 0.02, min_std_yaw = 1.0 * M_PI / 180;
  double min_goodness = 0.5;
  double point_spacing = 0.05;    // m between scan points used
};

/// Scan-to-map alignment with MRPT's CICP: the occupied cells of the grid
/// form the reference point cloud.
class IcpMatcher {
 public:
  IcpMatcher(const mrpt::maps::COccupancyGridMap2D& grid, IcpOptions options);
  ~IcpMatcher();
  /// The scan's pose in the map from `guess`, with a covariance (floored),
  /// and the share of matched points; nullopt if the fit is poor.
  std::optional<core::PoseMeasurement> align(const mrpt::obs::CObservation2DRangeScan& scan,
                                                 const core::Pose2D& guess, double* goodness = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relock::lidar
