// The segment estimator's prediction between fixes ([segment]
// prediction_covariance = propagated): a heading error turns sideways as
// the robot drives, so after an aisle without references the prediction
// says it may be metres off, and the relocal search is as wide.
#include <gtest/gtest.h>

#include <cmath>

#include "relock/rfid/global_start.h"
#include "relock/rfid/segment_pose_estimator.h"
#include "relock/rfid/window_smoother.h"

namespace relock::rfid {
namespace {

constexpr double kHeading = 0.7;  // rad: not along an axis, so that the frames matter

// The sideways variance of `P` for a robot heading `yaw`.
double lateral_variance(const Eigen::Matrix3d& P, double yaw) {
  const Eigen::Vector2d n(-std::sin(yaw), std::cos(yaw));
  return n.dot(P.topLeftCorner<2, 2>() * n);
}

// Known answer: a straight drive of L m with a heading std s and no further
// noise ends with a sideways variance (L s)^2, whatever the step length.
TEST(PredictionCovariance, AStraightDriveTurnsTheHeadingVarianceSideways) {
  const double L = 17.0, s = 25.0 * M_PI / 180;
  OdometryNoise none;
  none.along = none.yaw = none.lateral = 0.0;
  for (const int n : {1, 100, 1700}) {
    const double step = L / n;
    Eigen::Matrix3d P = Eigen::Vector3d(0.0, 0.0, s * s).asDiagonal();
    core::Pose2D from{1.0, -2.0, kHeading};
    for (int k = 0; k < n; ++k) {
      const core::Pose2D to{from.x + step * std::cos(kHeading), from.y + step * std::sin(kHeading), kHeading};
      propagate_odometry_step(P, from, to, step, none);
      from = to;
    }
    EXPECT_NEAR(lateral_variance(P, kHeading), (L * s) * (L * s), 1e-9) << n << " steps";
    EXPECT_NEAR(P(2, 2), s * s, 1e-12);
  }
}

// The estimator's prediction is that propagation: from a known start with
// heading std s and noiseless odometry options, after L m its covariance
// holds (L s)^2 sideways (plus the start's own position variance); the
// "diagonal" prediction keeps the heading out of the position.
TEST(PredictionCovariance, TheEstimatorsPredictionCarriesItsHeadingSideways) {
  const double L = 17.0, s = 25.0 * M_PI / 180, s0 = 1e-4;
  const int n = 1000;
  const auto covariance_after = [&](const std::string& model) {
    SegmentOptions so;
    so.prediction_covariance = model;
    so.odometry_std_xy = so.odometry_std_yaw = 0.0;
    so.initial_std_xy = s0;
    so.initial_std_yaw = s;
    WindowOptions wo;
    wo.odometry_std_lateral = 0.0;
    const core::Pose2D start{3.0, 1.0, kHeading};
    SegmentPoseEstimator e({}, {}, so, wo, {}, start);
    for (int k = 0; k <= n; ++k) e.add_odometry(0.05 * k, {L * k / n, 0.0, 0.0});
    EXPECT_TRUE(e.localized());
    EXPECT_NEAR(e.pose().x, start.x + L * std::cos(kHeading), 1e-9);
    return e.covariance();
  };
  EXPECT_NEAR(lateral_variance(covariance_after("propagated"), kHeading), (L * s) * (L * s) + s0 * s0, 1e-9);
  EXPECT_NEAR(lateral_variance(covariance_after("diagonal"), kHeading), s0 * s0, 1e-9);
}

// [global_start] relocal_sigma: the search covers the prior's k-sigma
// ellipse within relocal_max_radius_m, and relocal_radius_m around it at
// least; without it, relocal_radius_m alone.
TEST(PredictionCovariance, TheRelocalSearchCoversTheEllipseWithinItsBounds) {
  GlobalStartOptions o;
  o.relocal_radius_m = 1.5;
  o.relocal_max_radius_m = 5.0;
  // An aisle along x: 2 m sideways (y), 0.1 m along, 10 deg of heading.
  const Eigen::Matrix3d P = Eigen::Vector3d(0.01, 4.0, std::pow(10.0 * M_PI / 180, 2)).asDiagonal();
  EXPECT_DOUBLE_EQ(o.relocal_radius(&P), 1.5);
  EXPECT_FALSE(o.relocal_covers(&P, 0.0, 4.0, 0.0));
  o.relocal_sigma = 3.0;
  EXPECT_DOUBLE_EQ(o.relocal_radius(&P), 5.0);  // 3 x 2 m, capped
  EXPECT_TRUE(o.relocal_covers(&P, 0.0, 4.0, 0.0));
  EXPECT_TRUE(o.relocal_covers(&P, 1.4, 0.0, 0.0));   // the floor
  EXPECT_FALSE(o.relocal_covers(&P, 2.0, 0.0, 0.0));  // 20 sigma along: outside
  EXPECT_TRUE(o.relocal_covers(&P, 2.0, 0.0, 1.0));   // within the margin of the floor
  EXPECT_FALSE(o.relocal_covers(&P, 0.0, 5.5, 0.0));  // beyond the cap
  EXPECT_NEAR(o.relocal_half_yaw(&P), 30.0 * M_PI / 180, 1e-12);  // 3 x 10 deg: the floor
  const Eigen::Matrix3d Q = Eigen::Vector3d(0.01, 0.01, std::pow(20.0 * M_PI / 180, 2)).asDiagonal();
  EXPECT_NEAR(o.relocal_half_yaw(&Q), 60.0 * M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(o.relocal_radius(&Q), 1.5);
}

}  // namespace
}  // namespace relock::rfid
