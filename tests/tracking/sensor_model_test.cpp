// The pose sensor models and the information increment that fused tracking
// takes from each RFID segment pose: known answers from a Kalman update.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "relock/core/error.h"
#include "relock/tracking/fusion_options.h"
#include "relock/tracking/sensor_model.h"

namespace relock::tracking {
namespace {

// A linear Gaussian update of `prior` by the measurement (z, R), as the
// segment estimator does with one segment's phases.
PoseMeasurement kalman_update(const core::Pose2D& prior, const Eigen::Matrix3d& P, const core::Pose2D& z,
                              const Eigen::Matrix3d& R) {
  const Eigen::Matrix3d K = P * (P + R).inverse();
  const Eigen::Vector3d innovation(z.x - prior.x, z.y - prior.y, core::wrap_to_pi(z.yaw - prior.yaw));
  const Eigen::Vector3d x = Eigen::Vector3d(prior.x, prior.y, prior.yaw) + K * innovation;
  PoseMeasurement post;
  post.pose = {x.x(), x.y(), core::wrap_to_pi(x.z())};
  post.covariance = (Eigen::Matrix3d::Identity() - K) * P;
  post.covariance = 0.5 * (post.covariance + post.covariance.transpose());
  return post;
}

TEST(SensorModel, InformationIncrementRecoversTheMeasurementOfAKalmanUpdate) {
  const core::Pose2D prior{2.0, -1.0, 3.1};  // near +pi: the heading wraps in the update
  Eigen::Matrix3d P;
  P << 0.04 * 0.04, 0.0004, 0.0, 0.0004, 0.03 * 0.03, 0.0001, 0.0, 0.0001, 0.05 * 0.05;
  const core::Pose2D z{2.05, -0.98, -3.1};
  Eigen::Matrix3d R;
  R << 0.02 * 0.02, -0.0001, 0.0, -0.0001, 0.025 * 0.025, 0.0, 0.0, 0.0, 0.03 * 0.03;
  const PoseMeasurement post = kalman_update(prior, P, z, R);
  const PoseMeasurement inc = information_increment(post, prior, P, 1.0, 0.5);
  EXPECT_NEAR(inc.pose.x, z.x, 1e-9);
  EXPECT_NEAR(inc.pose.y, z.y, 1e-9);
  EXPECT_NEAR(core::wrap_to_pi(inc.pose.yaw - z.yaw), 0.0, 1e-9);
  EXPECT_LT((inc.covariance - R).norm() / R.norm(), 1e-8);  // round-off of inverting ~1e-4 covariances
}

TEST(SensorModel, AnIncrementWithoutInformationAlongADirectionDoesNotPullThere) {
  // The segment measured x and the heading only (a corridor's tags ahead):
  // y's variance in the increment is the unmeasured one, and its y stays at
  // the posterior's, however far the prior was.
  const core::Pose2D prior{0.0, 0.3, 0.0};
  const Eigen::Matrix3d P = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.05 * 0.05).asDiagonal();
  const core::Pose2D z{0.04, 0.0, 0.01};
  const Eigen::Matrix3d R = Eigen::Vector3d(0.02 * 0.02, 1e8, 0.02 * 0.02).asDiagonal();
  const PoseMeasurement post = kalman_update(prior, P, z, R);
  const PoseMeasurement inc = information_increment(post, prior, P, 1.0, 0.5);
  EXPECT_NEAR(inc.pose.x, z.x, 1e-6);
  EXPECT_NEAR(inc.pose.yaw, z.yaw, 1e-6);
  EXPECT_NEAR(inc.pose.y, post.pose.y, 1e-6);
  EXPECT_NEAR(inc.covariance(1, 1), 1.0, 1e-6);
  EXPECT_NEAR(inc.covariance(0, 0), R(0, 0), 1e-9);
}

TEST(SensorModel, APosteriorNoSharperThanItsPriorAddsNothing) {
  // A window refit can leave the covariance as it was: no information, no pull.
  const core::Pose2D prior{1.0, 1.0, 0.2};
  const Eigen::Matrix3d P = Eigen::Vector3d(0.03 * 0.03, 0.03 * 0.03, 0.02 * 0.02).asDiagonal();
  PoseMeasurement post{0.0, {1.02, 0.99, 0.21}, P};
  const PoseMeasurement inc = information_increment(post, prior, P, 1.0, 0.5);
  EXPECT_NEAR(inc.covariance(0, 0), 1.0, 1e-9);
  EXPECT_NEAR(inc.covariance(1, 1), 1.0, 1e-9);
  EXPECT_NEAR(inc.covariance(2, 2), 0.25, 1e-9);
  EXPECT_NEAR(inc.pose.x, post.pose.x, 1e-12);
}

TEST(SensorModel, FusionOptionsRejectUnknownWaysToTakeASegmentPose) {
  FusionOptions o;
  EXPECT_NO_THROW(o.validate("x.ini"));
  o.segment_information = "whole";
  try {
    o.validate("x.ini");
    FAIL() << "accepted segment_information = whole";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("segment_information"), std::string::npos) << e.what();
  }
  o = FusionOptions{};
  o.inject_shape = "uniform";
  EXPECT_THROW(o.validate("x.ini"), Error);
  o = FusionOptions{};
  o.unmeasured_std_xy = 0;
  EXPECT_THROW(o.validate("x.ini"), Error);
  o = FusionOptions{};
  o.rfid_source = "chain";
  EXPECT_THROW(o.validate("x.ini"), Error);
  // The phase filter's poses weigh with their own increment: the
  // estimator's on top would not be of the same filter.
  o.rfid_source = "filter";
  EXPECT_NO_THROW(o.validate("x.ini"));
  o.segment_information = "increment";
  EXPECT_THROW(o.validate("x.ini"), Error);
}

}  // namespace
}  // namespace relock::tracking
