#include "relock/tracking/sensor_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace relock::tracking {
namespace {

// log(e^a + e^b), without overflow: a Gaussian's log-likelihood mixed with
// the heavy tail's floor.
double log_sum_exp(double a, double b) { return std::max(a, b) + std::log1p(std::exp(-std::abs(a - b))); }

}  // namespace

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
    log_w[i] += log_sum_exp(log_inlier_ - 0.5 * distance2(particles[i]), log_floor_);
  }
}

OptimalPoseProposal::OptimalPoseProposal(PoseMeasurement m, double gate_chi2, double outlier_weight)
    : m_(m), log_inlier_(std::log1p(-outlier_weight)), log_floor_(std::log(outlier_weight) - 0.5 * gate_chi2) {}

std::pair<core::Pose2D, double> OptimalPoseProposal::draw(const core::Pose2D& prior_mean, const Eigen::Matrix3d& Q,
                                                          const Eigen::Vector3d& normal, double uniform) const {
  const Eigen::LDLT<Eigen::Matrix3d> S(Q + m_.covariance);
  const Eigen::Vector3d d(m_.pose.x - prior_mean.x, m_.pose.y - prior_mean.y, core::wrap_to_pi(m_.pose.yaw - prior_mean.yaw));
  const double a = log_inlier_ - 0.5 * d.dot(S.solve(d));
  // The posterior is a mixture too: the Kalman update's share e^a, the
  // prior's (an outlier measurement says nothing) the floor's.
  const bool inlier = uniform < 1.0 / (1.0 + std::exp(log_floor_ - a));
  const Eigen::Matrix3d K = inlier ? Eigen::Matrix3d(S.solve(Q).transpose()) : Eigen::Matrix3d::Zero();  // Q S^-1
  Eigen::Matrix3d P = (Eigen::Matrix3d::Identity() - K) * Q;
  P = 0.5 * (P + P.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(P);
  const Eigen::Vector3d x =
      K * d + eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().cwiseProduct(normal);
  const core::Pose2D out{prior_mean.x + x.x(), prior_mean.y + x.y(), core::wrap_to_pi(prior_mean.yaw + x.z())};
  return {out, log_sum_exp(a, log_floor_)};
}

PoseMeasurement information_increment(const PoseMeasurement& posterior, const core::Pose2D& prior_pose,
                                      const Eigen::Matrix3d& prior_covariance, double unmeasured_std_xy,
                                      double unmeasured_std_yaw) {
  // In coordinates about the posterior (heading wrapped): the posterior's
  // information vector is 0 there, so I_inc z = -P_prior^-1 (prior - posterior).
  const Eigen::Matrix3d prior_information = prior_covariance.inverse();
  const Eigen::Matrix3d posterior_information = posterior.covariance.inverse();
  Eigen::Matrix3d gained = posterior_information - prior_information;
  gained = 0.5 * (gained + gained.transpose());
  const Eigen::Vector3d from_posterior(prior_pose.x - posterior.pose.x, prior_pose.y - posterior.pose.y,
                                       core::wrap_to_pi(prior_pose.yaw - posterior.pose.yaw));
  const Eigen::Vector3d info_vector = -prior_information * from_posterior;
  // Scale the axes so that one threshold fits metres and radians.
  const Eigen::Vector3d unit(unmeasured_std_xy, unmeasured_std_xy, unmeasured_std_yaw);
  const Eigen::Matrix3d scaled = unit.asDiagonal() * gained * unit.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scaled);
  Eigen::Vector3d z_scaled = Eigen::Vector3d::Zero(), variance_scaled;
  const Eigen::Vector3d v_scaled = unit.asDiagonal() * info_vector;
  for (int k = 0; k < 3; ++k) {
    const double lambda = eig.eigenvalues()(k);
    const Eigen::Vector3d u = eig.eigenvectors().col(k);
    if (lambda > 1.0) {  // sharper than the unmeasured std along this direction
      z_scaled += u * (u.dot(v_scaled) / lambda);
      variance_scaled(k) = 1.0 / lambda;
    } else {
      variance_scaled(k) = 1.0;
    }
  }
  PoseMeasurement out;
  out.t = posterior.t;
  const Eigen::Vector3d z = unit.asDiagonal() * z_scaled;
  out.pose = {posterior.pose.x + z.x(), posterior.pose.y + z.y(), core::wrap_to_pi(posterior.pose.yaw + z.z())};
  out.covariance =
      unit.asDiagonal() * (eig.eigenvectors() * variance_scaled.asDiagonal() * eig.eigenvectors().transpose()) * unit.asDiagonal();
  return out;
}

}  // namespace relock::tracking
