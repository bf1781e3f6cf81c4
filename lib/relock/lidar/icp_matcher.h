#pragma once

#include <memory>
#include <cmath>
#include <optional>

#include <Eigen/Core>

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
  // The likelihood's curvature at the ICP pose (see likelihood_covariance).
  double curvature_step_xy = 0.1;                 // m, finite-difference step (two 5 cm cells)
  double curvature_step_yaw = 2.0 * M_PI / 180;
  double min_information = 1e-4;                  // below: a direction without information (variance 1e4)
};

/// The covariance of a scan's pose on the grid from the curvature of the
/// likelihood field at `at` (central differences over x, y, yaw): a
/// direction in which the scan's likelihood does not change (along a
/// featureless corridor) gets a huge variance.
Eigen::Matrix3d likelihood_covariance(const mrpt::maps::COccupancyGridMap2D& grid,
                                      const mrpt::obs::CObservation2DRangeScan& scan, const core::Pose2D& at,
                                      const IcpOptions& options);

/// Scan-to-map alignment with MRPT's CICP: the occupied cells of the grid
/// form the reference point cloud.
class IcpMatcher {
 public:
  IcpMatcher(const mrpt::maps::COccupancyGridMap2D& grid, IcpOptions options);
  ~IcpMatcher();
  /// The scan's pose in the map from `guess`, with a covariance (MRPT's
  /// plus the likelihood's curvature, floored), and the share of matched
  /// points; nullopt if the fit is poor. The grid must outlive the matcher.
  std::optional<core::PoseMeasurement> align(const mrpt::obs::CObservation2DRangeScan& scan,
                                                 const core::Pose2D& guess, double* goodness = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relock::lidar
