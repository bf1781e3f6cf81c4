#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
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

/// A pose measurement that one wrong value cannot capture the filter with:
/// the Gaussian mixed with a floor, log((1 - eps) exp(-d^2 / 2) + eps exp(-gate / 2)),
/// so that a particle far from it keeps a share of its weight (the RFID
/// segment pose in fused tracking).
class RobustPoseMeasurementModel : public SensorModel {
 public:
  RobustPoseMeasurementModel(std::string name, PoseMeasurement m, double gate_chi2, double outlier_weight);
  std::string name() const override { return name_; }
  void weigh(const std::vector<core::Pose2D>& particles, std::vector<double>& log_w) const override;
  /// Mahalanobis^2 of a pose against the measurement.
  double distance2(const core::Pose2D& p) const;

 private:
  std::string name_;
  PoseMeasurement m_;
  Eigen::Matrix3d information_;
  double log_inlier_, log_floor_;
};

/// The optimal proposal for a Gaussian pose measurement (Doucet et al.
/// 2000): a particle whose motion prior is N(prior_mean, Q) is drawn from
/// that prior updated by the measurement, N(prior_mean + K d, (I - K) Q)
/// with d = z - prior_mean (heading wrapped), K = Q (Q + R)^-1, and weighs
/// with the predictive likelihood of the measurement, N(z; prior_mean,
/// Q + R), mixed with RobustPoseMeasurementModel's floor; the draw is
/// mixed alike (from the prior unchanged with the floor's share: an
/// outlier measurement moves no particle). The normalizer |Q + R|^-1/2 is
/// left out: particles' Q differ by their heading's rotation only, which
/// leaves it unchanged where R is isotropic in x, y and changes it
/// negligibly at a cloud's degree of heading spread otherwise.
class OptimalPoseProposal {
 public:
  OptimalPoseProposal(PoseMeasurement m, double gate_chi2, double outlier_weight);
  /// `normal`: three independent standard normal draws, `uniform` one in
  /// [0, 1) (inlier or outlier). Returns the drawn pose and the
  /// log-likelihood to add to the particle's log-weight.
  std::pair<core::Pose2D, double> draw(const core::Pose2D& prior_mean, const Eigen::Matrix3d& Q,
                                       const Eigen::Vector3d& normal, double uniform) const;

 private:
  PoseMeasurement m_;
  double log_inlier_, log_floor_;
};

/// What one estimate of a recursive estimator adds to its own prediction:
/// the equivalent measurement whose Gaussian update of `prior` gives
/// `posterior` (information P_post^-1 - P_prior^-1, the information vector
/// alike; Drummond's tracklet). Successive RFID segment poses share their
/// window and their chain, so fusing each whole posterior counts the same
/// phases many times over; their increments are independent. Directions
/// where the estimate gained no information (P_post not sharper than the
/// prior, a window refit) get the variances `unmeasured_std_*` around the
/// posterior: measured nothing there, the pull is negligible.
PoseMeasurement information_increment(const PoseMeasurement& posterior, const core::Pose2D& prior_pose,
                                      const Eigen::Matrix3d& prior_covariance, double unmeasured_std_xy,
                                      double unmeasured_std_yaw);

}  // namespace relock::tracking
