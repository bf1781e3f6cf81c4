#include "relock/tracking/sensor_model.h"

#include <Eigen/Dense>
#include <cmath>

namespace relock::tracking {

PoseMeasurementModel::PoseMeasurementModel(std::string name, PoseMeasurement m)
    : name_(std::move(name)), m_(m), information_(m.covariance.inverse()) {}

void PoseMeasurementModel::weigh(const std::vector<core::Pose2D>& particles, std::vector<double>& log_w) const {
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const Eigen::Vector3d d(particles[i].x - m_.pose.x, particles[i].y - m_.pose.y,
                            core::wrap_to_pi(particles[i].yaw - m_.pose.yaw));
    log_w[i] += -0.5 * d.dot(information_ * d);
  }
}

RobustPoseMeasurementModel::RobustPoseMeasurementModel(std::string name, PoseMeasurement m, double gate_chi2,
                                                       double outlier_weight)
    : name_(std::move(name)),
      m_(m),
      information_(m.covariance.inverse()),
      log_inlier_(std::log1p(-outlier_weight)),
      log_floor_(std::log(outlier_weight) - 0.5 * gate_chi2) {}

double RobustPoseMeasurementModel::distance2(const core::Pose2D& p) const {
  const Eigen::Vector3d d(p.x - m_.pose.x, p.y - m_.pose.y, core::wrap_to_pi(p.yaw - m_.pose.yaw));
  return d.dot(information_ * d);
}

void RobustPoseMeasurementModel::weigh(const std::vector<core::Pose2D>& particles, std::vector<double>& log_w) const {
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const double a = log_inlier_ - 0.5 * distance2(particles[i]), b = log_floor_;
    // log(e^a + e^b), without overflow
    log_w[i] += std::max(a, b) + std::log1p(std::exp(-std::abs(a - b)));
  }
}

}  // namespace relock::tracking
