// The batch refinement of a trajectory on the reference tags' phases, on a
// simulated straight pass whose trajectory has a known error.
#include "relock/correction/trajectory_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "relock/core/error.h"
#include "relock/rfid/phase_model.h"

namespace relock::correction {
namespace {

constexpr double kFreq = 866.9e6;
constexpr double kPhaseStd = 0.1;  // rad, the reads' noise
constexpr double kDt = 0.05, kSpeed = 0.3;  // 20 Hz odometry, m/s

// A straight pass along x at y = 0 (8 m at 0.3 m/s), the antenna on the
// robot's left looking left; reference tags every metre, 1 m to the side.
struct Pass {
  core::Trajectory truth;
  core::AntennaMounts mounts{{1, 0.0, 0.1, 0.5, M_PI / 2}};
  core::TagMap tags;
  std::vector<core::RfidRead> reads;
};

// `moved`: a reference (by number) that stands `shift` m from its survey.
Pass pass(std::size_t n_references = 8, int moved = -1, double shift = 0.0, std::uint64_t seed = 7) {
  Pass p;
  for (int i = 0; i * kDt * kSpeed <= 8.0 + 1e-9; ++i) p.truth.push_back({i * kDt, {i * kDt * kSpeed, 0.0, 0.0}});
  std::vector<Eigen::Vector3d> where;  // where each tag really is
  for (std::size_t k = 0; k < n_references; ++k) {
    core::Tag t;
    t.epc = "R" + std::to_string(k);
    t.x = 0.5 + static_cast<double>(k), t.y = 1.0, t.z = 0.5;
    t.role = core::TagRole::kReference;
    p.tags.add(t);
    where.emplace_back(*t.x, *t.y + (static_cast<int>(k) == moved ? shift : 0.0), *t.z);
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, kPhaseStd);
  std::uniform_real_distribution<double> offset(0.0, 2 * M_PI);
  std::vector<double> offsets;
  for (std::size_t k = 0; k < where.size(); ++k) offsets.push_back(offset(rng));
  const auto& m = p.mounts[0];
  for (const auto& q : p.truth.poses()) {
    const core::Pose2D a = core::compose(q.pose, {m.x, m.y, m.yaw});
    for (std::size_t k = 0; k < where.size(); ++k) {
      const Eigen::Vector3d d(where[k].x() - a.x, where[k].y() - a.y, where[k].z() - m.z);
      if (std::abs(d.x()) > 1.2) continue;  // the antenna's beam
      p.reads.push_back({q.t, p.tags.tags()[k].epc, 1,
                         rfid::wrap_phase(rfid::round_trip_phase(d.norm(), kFreq) + offsets[k] + noise(rng)), -50.0, kFreq});
    }
  }
  return p;
}

// The truth with an error that grows along the path: each pose moved by
// `error(t)` about the start (a heading drift turns the path, an
// along-track scale stretches it).
core::Trajectory distorted(const core::Trajectory& truth, const std::function<core::Pose2D(const core::Pose2D&, double)>& f) {
  core::Trajectory out;
  for (const auto& q : truth.poses()) out.push_back({q.t, f(q.pose, q.t)});
  return out;
}

// The robot's odometry noise as in the simulated run configurations.
OdometryNoiseModel robot_noise() { return {0.0063, 2.0 * M_PI / 180, 0.0, 0.0}; }

// RMS distance to the truth where the references are in view (x in 0.5 .. 7.5).
double rms_error(const core::Trajectory& tr, const core::Trajectory& truth) {
  double ss = 0;
  int n = 0;
  for (const auto& q : truth.poses()) {
    if (q.pose.x < 0.5 || q.pose.x > 7.5) continue;
    const auto p = tr.interpolate(q.t);
    ss += std::pow(p->x - q.pose.x, 2) + std::pow(p->y - q.pose.y, 2), ++n;
  }
  return std::sqrt(ss / n);
}

// The tolerance from the phase noise: a read's range error is
// kPhaseStd / (4 pi / lambda) = 2.8 mm; a reference's piece of ~160 reads
// fixes the antenna's range and its rate to a few tenths of that, and the
// robot's pose from two or three references in view to about a millimetre
// (geometry: the tags 1 m to the side, 2.4 m of aperture). 1 cm is ten
// times that: room for the odometry's shape between the knots, not for a
// path left turned or stretched (the distortions below are 10-35 cm).
constexpr double kTolerance = 0.01;

TEST(TrajectoryRefinement, RecoversAHeadingDrift) {
  const Pass p = pass();
  // The heading drifts by 5 deg over the pass; the path turns with it.
  const double rate = 5.0 * M_PI / 180 / p.truth.end_time();
  const core::Trajectory input = distorted(p.truth, [&](const core::Pose2D& q, double t) {
    const double a = rate * t / 2;  // the mean heading error so far
    return core::Pose2D{q.x * std::cos(a), q.x * std::sin(a), rate * t};
  });
  ASSERT_GT(rms_error(input, p.truth), 0.1);
  const RefinedTrajectory r = refine_trajectory(input, input, p.reads, p.mounts, p.tags, robot_noise(), {});
  ASSERT_TRUE(r.refined) << r.reason;
  EXPECT_EQ(r.references.size(), 8u);
  EXPECT_TRUE(r.rejected.empty());
  EXPECT_LT(rms_error(r.trajectory, p.truth), kTolerance);
  // The phases fitted to their noise: offsets and shape agree with them.
  EXPECT_LT(r.rms_after, 1.5 * kPhaseStd);
  EXPECT_GT(r.rms_before, 3 * kPhaseStd);
}

TEST(TrajectoryRefinement, RecoversAnAlongTrackScale) {
  const Pass p = pass();
  // The wheels overstate the travel by 3 %, and the path starts 5 cm off.
  const core::Trajectory input =
      distorted(p.truth, [](const core::Pose2D& q, double) { return core::Pose2D{1.03 * q.x + 0.05, q.y, q.yaw}; });
  ASSERT_GT(rms_error(input, p.truth), 0.1);
  const RefinedTrajectory r = refine_trajectory(input, input, p.reads, p.mounts, p.tags, robot_noise(), {});
  ASSERT_TRUE(r.refined) << r.reason;
  EXPECT_LT(rms_error(r.trajectory, p.truth), kTolerance);
}

// Reference 3 stands 0.5 m from its survey: the path does not bend to it;
// the reference is left out by its phases' misfit, and the others pin the
// path as well as without it.
TEST(TrajectoryRefinement, AMovedReferenceDoesNotBendThePath) {
  const Pass p = pass(8, 3, 0.5);
  const double rate = 3.0 * M_PI / 180 / p.truth.end_time();
  const core::Trajectory input = distorted(p.truth, [&](const core::Pose2D& q, double t) {
    const double a = rate * t / 2;
    return core::Pose2D{q.x * std::cos(a), q.x * std::sin(a), rate * t};
  });
  const RefinedTrajectory r = refine_trajectory(input, input, p.reads, p.mounts, p.tags, robot_noise(), {});
  ASSERT_TRUE(r.refined) << r.reason;
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0].first, "R3");
  EXPECT_GT(r.rejected[0].second, RefinementOptions{}.max_tag_rms);
  EXPECT_EQ(r.references.size(), 7u);
  EXPECT_LT(rms_error(r.trajectory, p.truth), kTolerance);
  // Left out by the caller (the correction's own outlier test), the same.
  const RefinedTrajectory e = refine_trajectory(input, input, p.reads, p.mounts, p.tags, robot_noise(), {}, {"R3"});
  ASSERT_TRUE(e.refined);
  EXPECT_TRUE(e.rejected.empty());
  EXPECT_LT(rms_error(e.trajectory, p.truth), kTolerance);
}

TEST(TrajectoryRefinement, TooFewReferencesFallBackAndSayWhy) {
  const Pass p = pass(1);
  const core::Trajectory input =
      distorted(p.truth, [](const core::Pose2D& q, double) { return core::Pose2D{1.03 * q.x, q.y, q.yaw}; });
  const RefinedTrajectory r = refine_trajectory(input, input, p.reads, p.mounts, p.tags, robot_noise(), {});
  EXPECT_FALSE(r.refined);
  EXPECT_NE(r.reason.find("fewer than refine_min_references"), std::string::npos) << r.reason;
  // The input comes back as it was.
  ASSERT_EQ(r.trajectory.size(), input.size());
  EXPECT_EQ(r.trajectory.poses().back().pose.x, input.poses().back().pose.x);
  // No reads at all: the same.
  const RefinedTrajectory none = refine_trajectory(input, input, {}, p.mounts, p.tags, robot_noise(), {});
  EXPECT_FALSE(none.refined);
}

// The options load and save symmetrically and reject nonsense by key.
TEST(TrajectoryRefinement, OptionsValidate) {
  RefinementOptions o;
  EXPECT_NO_THROW(o.validate("x.ini"));
  o.prior_min_std_xy = 1.0;
  EXPECT_THROW(o.validate("x.ini"), Error);
  o = {};
  o.folds = 1;
  EXPECT_THROW(o.validate("x.ini"), Error);
}

}  // namespace
}  // namespace relock::correction
