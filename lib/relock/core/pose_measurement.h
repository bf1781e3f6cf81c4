#pragma once

#include <Eigen/Core>

#include "relock/core/pose.h"

namespace relock::core {

/// A measured robot pose with its covariance over (x, y, yaw), at a time.
/// ICP (lidar) and the RFID segment fit both produce one; the particle
/// filter's pose sensor model consumes it. It lives in core so that the
/// producers need not know the filter.
struct PoseMeasurement {
  double t = 0.0;
  Pose2D pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
};

}  // namespace relock::core
