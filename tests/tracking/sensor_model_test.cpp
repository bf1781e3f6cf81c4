// The pose sensor models and the information increment that fused tracking
// takes from each RFID segment pose: known answers from a Kalman update.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <functional>
#include <random>
#include <vector>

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
  o = FusionOptions{};
  o.scan_independence = "rays";
  EXPECT_THROW(o.validate("x.ini"), Error);
  o.scan_independence = "none";
  EXPECT_NO_THROW(o.validate("x.ini"));
  // The phase filter's poses weigh with their own increment: the
  // estimator's on top would not be of the same filter.
  o = FusionOptions{};
  EXPECT_NO_THROW(o.validate("x.ini"));
  o.segment_information = "increment";
  EXPECT_THROW(o.validate("x.ini"), Error);
  o.rfid_source = "segments";
  EXPECT_NO_THROW(o.validate("x.ini"));
  // How the phase filter's poses are taken.
  const auto refused = [](const std::function<void(FusionOptions&)>& set) {
    FusionOptions f;
    set(f);
    EXPECT_THROW(f.validate("x.ini"), Error);
  };
  const auto accepted = [](const std::function<void(FusionOptions&)>& set) {
    FusionOptions f;
    set(f);
    EXPECT_NO_THROW(f.validate("x.ini"));
    return f;
  };
  refused([](FusionOptions& f) { f.filter_pose_at = "scans"; });
  refused([](FusionOptions& f) { f.rfid_proposal = "kalman"; });
  refused([](FusionOptions& f) { f.between_updates = "segments"; });
  refused([](FusionOptions& f) { f.filter_covariance_scale = 0; });
  // The defaults are the phase filter's mode with the optimal proposal.
  EXPECT_TRUE(accepted([](FusionOptions&) {}).optimal_proposal());
  // One key set leaves that mode, the keys of the mode at their defaults
  // then not acting: no run has to unset four keys to leave it.
  EXPECT_FALSE(accepted([](FusionOptions& f) { f.rfid_source = "segments"; }).optimal_proposal());
  EXPECT_FALSE(accepted([](FusionOptions& f) { f.filter_pose_at = "segments"; }).optimal_proposal());
  EXPECT_FALSE(accepted([](FusionOptions& f) { f.rfid_proposal = "weights"; }).optimal_proposal());
  EXPECT_FALSE(accepted([](FusionOptions& f) { f.segment_information = "channel"; }).optimal_proposal());
  accepted([](FusionOptions& f) { f.between_updates = "filter"; });
  accepted([](FusionOptions& f) {
    f.rfid_source = "segments";
    f.segment_information = "channel";
  });
  // A key set off its default outside the mode it acts in is refused: the
  // run would be the one without it, unsaid.
  refused([](FusionOptions& f) {
    f.rfid_source = "segments";
    f.filter_pose_at = "segments";
  });
  // Between updates the segment poses' track follows the odometry, which
  // it may say (the default, filter, needs the phase filter and does not
  // act without it).
  accepted([](FusionOptions& f) {
    f.rfid_source = "segments";
    f.between_updates = "odometry";
  });
  for (const auto& leave : std::vector<std::function<void(FusionOptions&)>>{
           [](FusionOptions& f) { f.rfid_source = "segments"; }, [](FusionOptions& f) { f.filter_pose_at = "segments"; },
           [](FusionOptions& f) { f.rfid_proposal = "weights"; },
           [](FusionOptions& f) { f.segment_information = "channel"; }}) {
    refused([&](FusionOptions& f) {
      leave(f);
      f.proposal_motion = "model";
    });
    refused([&](FusionOptions& f) {
      leave(f);
      f.proposal_kld_bin_xy = 0.005;
    });
    refused([&](FusionOptions& f) {
      leave(f);
      f.proposal_kld_bin_yaw = 0.25 * M_PI / 180;
    });
  }
  FusionOptions together;
  together.proposal_kld_bin_xy = 0.005;
  together.proposal_motion = "model";
  EXPECT_NO_THROW(together.validate("x.ini"));
}

// The optimal proposal against the Kalman update it must sample: a
// correlated motion prior near the heading's wrap, a sharper measurement.
// Over N draws the sample mean lies within 4 standard errors (sd / sqrt N)
// of the posterior mean, each sample variance within 4 of its standard
// errors (variance x sqrt(2 / N)); the log-weight is the predictive
// likelihood's, whatever the draw.
TEST(SensorModel, TheOptimalProposalDrawsFromTheKalmanPosteriorAndWeighsByThePrediction) {
  const core::Pose2D prior{1.0, 2.0, 3.1};
  Eigen::Matrix3d Q;
  Q << 4e-5, 1e-5, 2e-5, 1e-5, 2e-5, -1e-5, 2e-5, -1e-5, 1e-4;  // a few mm, about 0.6 deg
  const Eigen::Matrix3d R = Eigen::Vector3d(9e-6, 1.6e-5, 3e-5).asDiagonal();
  PoseMeasurement z;
  z.pose = {1.004, 1.997, -3.12};  // across the wrap from the prior
  z.covariance = R;
  const PoseMeasurement post = kalman_update(prior, Q, z.pose, R);
  // No outliers in play: the floor far below any inlier's likelihood here.
  const OptimalPoseProposal proposal(z, 1e3, 1e-12);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  constexpr int N = 20000;
  std::vector<Eigen::Vector3d> x;
  std::vector<double> log_w;
  for (int i = 0; i < N; ++i) {
    const auto [q, lw] = proposal.draw(prior, Q, Eigen::Vector3d(n01(rng), n01(rng), n01(rng)), u01(rng));
    x.emplace_back(q.x - post.pose.x, q.y - post.pose.y, core::wrap_to_pi(q.yaw - post.pose.yaw));
    log_w.push_back(lw);
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : x) mean += v / N;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& v : x) cov += (v - mean) * (v - mean).transpose() / (N - 1);
  for (int k = 0; k < 3; ++k) {
    const double var = post.covariance(k, k);
    EXPECT_LE(std::abs(mean(k)), 4 * std::sqrt(var / N)) << "axis " << k;
    EXPECT_NEAR(cov(k, k), var, 4 * var * std::sqrt(2.0 / N)) << "axis " << k;
  }
  // The correlations too (a sample covariance's std: sqrt((P_ii P_jj + P_ij^2) / N)).
  const Eigen::Matrix3d& P = post.covariance;
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j)
      EXPECT_NEAR(cov(i, j), P(i, j), 4 * std::sqrt((P(i, i) * P(j, j) + P(i, j) * P(i, j)) / N)) << i << ", " << j;
  // The predictive likelihood, N(z; prior, Q + R), the same for every draw.
  const Eigen::Vector3d d(z.pose.x - prior.x, z.pose.y - prior.y, core::wrap_to_pi(z.pose.yaw - prior.yaw));
  const double expected = std::log1p(-1e-12) - 0.5 * d.dot((Q + R).inverse() * d);
  for (const double lw : log_w) ASSERT_NEAR(lw, expected, 1e-9);
  // A prior far beyond the gate keeps the floor's share, not less, and the
  // measurement, an outlier to it, does not move it (its inlier share is
  // e^-(1 m)^2/2(Q+R) against the floor's: nil).
  const OptimalPoseProposal robust(z, 16.27, 0.05);
  const core::Pose2D far_prior{prior.x + 1.0, prior.y, prior.yaw};
  const auto far = robust.draw(far_prior, Q, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_NEAR(far.second, std::log(0.05) - 0.5 * 16.27, 1e-6);
  EXPECT_DOUBLE_EQ(far.first.x, far_prior.x);
  EXPECT_DOUBLE_EQ(far.first.y, far_prior.y);
}

}  // namespace
}  // namespace relock::tracking
