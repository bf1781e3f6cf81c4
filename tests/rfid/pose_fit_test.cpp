// Known-answer tests of the robot pose fits on noiseless synthetic phase:
// the single-anchor fit (segments, global start), its gradient, and the
// joint window of segment poses.
#include "relock/rfid/pose_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "relock/rfid/phase_model.h"
#include "relock/rfid/window_smoother.h"

namespace relock::rfid {
namespace {

const double kWavenumber = 4.0 * M_PI / wavelength(866.9e6);

// Tags around a 1 m straight pass; two side antennas at +-0.2 m.
std::vector<Eigen::Vector3d> tags() {
  return {{0.2, 1.0, 0.8}, {0.9, 1.2, 0.8}, {0.5, -1.1, 0.8}, {1.4, -0.9, 0.8}, {-0.3, 1.5, 0.8}};
}

// Reads of the anchor-frame path x in [-length, 0] (the anchor is the
// newest pose), with a random offset per piece (one piece per tag and
// antenna), phases noiseless and unwrapped.
std::vector<PoseFitRead> reads_along(const core::Pose2D& truth, double length, std::size_t& pieces, std::mt19937& rng) {
  std::uniform_real_distribution<double> offset(0, 2 * M_PI);
  std::vector<PoseFitRead> out;
  pieces = 0;
  for (const auto& t : tags())
    for (double side : {0.2, -0.2}) {
      const double c = offset(rng);
      for (double x = -length; x <= 1e-9; x += 0.01) {
        PoseFitRead r;
        r.antenna = {x, side};
        r.antenna_z = 0.8;
        r.tag = t;
        r.wavenumber = kWavenumber;
        r.piece = static_cast<int>(pieces);
        const Eigen::Vector2d a = antenna_in_world(r, truth);
        r.phase = kWavenumber * (Eigen::Vector3d(a.x(), a.y(), 0.8) - t).norm() + c;
        out.push_back(r);
      }
      ++pieces;
    }
  return out;
}

TEST(PoseFit, NoiselessPhaseGivesThePoseWithinAMillimetre) {
  std::mt19937 rng(3);
  const core::Pose2D truth{0.7, 0.1, 0.15};
  std::size_t pieces = 0;
  const auto reads = reads_along(truth, 1.0, pieces, rng);
  const PoseFit f = fit_pose(reads, pieces, {0.78, 0.05, 0.05}, PoseFitOptions{});
  EXPECT_NEAR(f.pose.x, truth.x, 1e-3);
  EXPECT_NEAR(f.pose.y, truth.y, 1e-3);
  EXPECT_NEAR(f.pose.yaw, truth.yaw, 1e-3);
  EXPECT_LT(f.rms, 1e-4);
  EXPECT_EQ(f.n_pieces, pieces);
  // With a noise floor of 0.02 rad, the covariance is that of 0.02 rad noise: small but not zero.
  EXPECT_GT(f.covariance(0, 0), 0.0);
  EXPECT_LT(std::sqrt(f.covariance(0, 0)), 0.01);
}

TEST(PoseFit, AnalyticGradientMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  std::size_t pieces = 0;
  auto reads = reads_along({0.7, 0.1, 0.15}, 0.6, pieces, rng);
  for (std::size_t i = 0; i < reads.size(); i += 3) reads[i].moves = false;  // some fixed, as in a window
  const core::Pose2D at{0.65, 0.13, 0.1};
  Eigen::Vector3d g;
  pose_cost(reads, pieces, at, &g);
  const double h = 1e-6;
  for (int k = 0; k < 3; ++k) {
    core::Pose2D a = at, b = at;
    (k == 0 ? a.x : k == 1 ? a.y : a.yaw) -= h;
    (k == 0 ? b.x : k == 1 ? b.y : b.yaw) += h;
    const double numeric = (pose_cost(reads, pieces, b) - pose_cost(reads, pieces, a)) / (2 * h);
    EXPECT_NEAR(g[k], numeric, 1e-4 * (1 + std::abs(numeric))) << "coordinate " << k;
  }
}

TEST(PoseFit, FixedReadsDoNotMoveAndAnUnconstrainedDirectionShowsAsHugeVariance) {
  // One tag, one antenna, reads at one place: the pose is not observable.
  PoseFitRead r;
  r.antenna = {0, 0.2};
  r.antenna_z = 0.8;
  r.tag = {0, 1, 0.8};
  r.wavenumber = kWavenumber;
  r.phase = 1.0;
  std::vector<PoseFitRead> reads(10, r);
  const PoseFit f = fit_pose(reads, 1, {0, 0, 0}, PoseFitOptions{});
  EXPECT_GT(f.covariance.trace(), 1e6);
  PoseFitRead fixed = r;
  fixed.moves = false;
  EXPECT_EQ(antenna_in_world(fixed, {5, 5, 1}), fixed.antenna);
}

TEST(WindowSmoother, NoiselessSegmentsAreRecoveredFromAWrongStart) {
  // Five anchors 0.2 m apart on a gentle curve; each carries the reads of
  // its own stretch in its frame.
  std::mt19937 rng(7);
  std::vector<core::Pose2D> truth;
  for (int j = 0; j < 5; ++j) truth.push_back({0.2 * j, 0.02 * j * j, 0.05 * j});
  WindowProblem pb;
  pb.poses = truth;
  std::normal_distribution<double> jitter(0.0, 0.03);
  for (std::size_t j = 1; j < truth.size(); ++j) pb.poses[j] = {truth[j].x + jitter(rng), truth[j].y + jitter(rng), truth[j].yaw + 0.5 * jitter(rng)};
  pb.odometry.resize(truth.size());
  pb.odometry_information.resize(truth.size());
  for (std::size_t j = 1; j < truth.size(); ++j) {
    pb.odometry[j] = core::relative(truth[j], truth[j - 1]);
    pb.odometry_information[j] = Eigen::Vector3d(1e4, 1e4, 1e3).asDiagonal();
  }
  pb.prior = truth[0];
  pb.prior_information = Eigen::Vector3d(1e4, 1e4, 1e3).asDiagonal();
  std::uniform_real_distribution<double> offset(0, 2 * M_PI);
  int piece = 0;
  for (const auto& t : tags())
    for (double side : {0.2, -0.2}) {
      const double c = offset(rng);
      for (std::size_t j = 1; j < truth.size(); ++j)
        for (double x = -0.19; x <= 1e-9; x += 0.01) {
          PoseFitRead r;
          r.antenna = {x, side};
          r.antenna_z = 0.8;
          r.tag = t;
          r.wavenumber = kWavenumber;
          r.piece = piece;  // one offset over the whole window, as one unwrapped piece
          const Eigen::Vector2d a = antenna_in_world(r, truth[j]);
          r.phase = kWavenumber * (Eigen::Vector3d(a.x(), a.y(), 0.8) - t).norm() + c;
          pb.reads.push_back(r);
          pb.segment.push_back(static_cast<int>(j));
        }
      ++piece;
    }
  pb.n_pieces = static_cast<std::size_t>(piece);
  pb.piece_weight.assign(pb.n_pieces, 1.0 / (0.1 * 0.1));
  EXPECT_NEAR(window_cost(pb, truth), 0.0, 1e-9);
  const WindowSolution s = smooth_window(pb, 30);
  for (std::size_t j = 0; j < truth.size(); ++j) {
    EXPECT_NEAR(s.poses[j].x, truth[j].x, 1e-3) << j;
    EXPECT_NEAR(s.poses[j].y, truth[j].y, 1e-3) << j;
    EXPECT_NEAR(s.poses[j].yaw, truth[j].yaw, 1e-3) << j;
  }
  EXPECT_LT(s.rms, 1e-3);
  EXPECT_EQ(s.covariance.rows(), 15);
}

}  // namespace
}  // namespace relock::rfid
