#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "relock/core/pose.h"
#include "relock/core/pose_measurement.h"

namespace relock::tracking {

/// A sensor model weighs particles: it adds each particle's log-likelihood
/// of one measurement to its log-weight. The lidar likelihood field (MRPT's,
/// inside the filter's update), the ICP scan-to-map pose and the RFID
/// segment pose are siblings that one particle filter combines.
class SensorModel {
 public:
  virtual ~SensorModel() = default;
  virtual std::string name() const = 0;
  virtual void weigh(const std::vector<core::Pose2D>& particles, std::vector<double>& log_w) const = 0;
};

using core::PoseMeasurement;

/// Gaussian likelihood of a pose measurement: -0.5 d^T C^-1 d, yaw wrapped.
class PoseMeasurementModel : public SensorModel {
 public:
  PoseMeasurementModel(std::string name, PoseMeasurement m);
  std::string name() const override { return name_; }
  void weigh(const std::vector<core::Pose2D>& particles, std::vector<double>& log_w) const override;

 private:
  std::string name_;
  PoseMeasurement m_;
  Eigen::Matrix3d information_;
};

}  // namespace relock::tracking
