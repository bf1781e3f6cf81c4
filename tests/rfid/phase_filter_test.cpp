// The per-read phase filter: its odometry step against the propagated
// covariance (itself pinned by a Monte Carlo of the wheels), and on a
// synthetic noisy run, an error as large as it claims.
#include "relock/rfid/phase_filter.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "relock/core/odometry.h"
#include "relock/core/trajectory.h"
#include "relock/eval/causal_bound.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/window_smoother.h"

namespace relock::rfid {
namespace {

constexpr double kBase = 0.35, kWheel = 0.002, kStep = 0.01, kCurvature = 0.6;  // m, m per wheel per step, m, 1/m

// One 1 cm step on the curve; `direction` -1 drives it backwards.
core::Pose2D drive(const core::Pose2D& p, double noise_left = 0.0, double noise_right = 0.0, double direction = 1.0) {
  const double d = direction * kStep;
  return core::integrate_wheels(p, d - kCurvature * d * kBase / 2 + noise_left, d + kCurvature * d * kBase / 2 + noise_right,
                                kBase);
}

// Without reads the filter is dead reckoning: its covariance must be the
// odometry's propagated one (rfid::odometry_increment_covariance, which
// tests/rfid/pose_fit_test.cpp checks against the sampled wheels), turned
// into the world. The two differ in the order of the step's turn (kappa d
// = 0.006 rad): the filter takes the travel's noise along the step's mid
// heading, the propagation along the heading it starts from.
TEST(PhaseFilter, WithoutReadsItsCovarianceIsTheOdometrysPropagated) {
  // Forwards and backwards: reversing turns the heading's lever on the
  // position the other way (SCOPED_TRACE says which failed).
  for (const double direction : {1.0, -1.0}) {
    SCOPED_TRACE(direction > 0 ? "forwards" : "backwards");
    std::vector<core::Pose2D> path{{1.0, 2.0, 0.3}};
    std::vector<double> travel{0.0};
    PhaseFilter f(0.5, 0.04);
    f.reset(path.front(), Eigen::Matrix3d::Zero());
    const double var_along = kWheel * kWheel / 2, var_yaw = 2 * kWheel * kWheel / (kBase * kBase);
    for (int k = 1; k <= 30; ++k) {
      path.push_back(drive(path.back(), 0.0, 0.0, direction));
      travel.push_back(kStep);
      f.predict(core::relative(path.back(), path[path.size() - 2]), var_along, var_yaw);
    }
    OdometryNoise noise;
    noise.along = std::sqrt(var_along / kStep);
    noise.yaw = std::sqrt(var_yaw / kStep);
    noise.lateral = 0.0;
    const Eigen::Matrix3d local = odometry_increment_covariance(path, travel, noise);
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    R.topLeftCorner<2, 2>() << std::cos(0.3), -std::sin(0.3), std::sin(0.3), std::cos(0.3);
    const Eigen::Matrix3d world = R * local * R.transpose();
    const double first_order = kCurvature * kStep * world.norm();
    EXPECT_LT((f.covariance() - world).norm(), first_order);
    EXPECT_LT(std::hypot(f.pose().x - path.back().x, f.pose().y - path.back().y), 1e-12);
    // The bound without reads is the same dead reckoning.
    std::vector<core::TimedPose2D> timed;
    for (std::size_t k = 0; k < path.size(); ++k) timed.push_back({0.05 * k, path[k]});
    eval::CausalBoundOptions bo;
    bo.wheel_std = kWheel;
    bo.wheel_base = kBase;
    bo.initial_std_xy = 0.0;
    bo.initial_std_yaw = 0.0;
    const auto bound = eval::causal_pose_bound(core::Trajectory(timed), {}, core::TagMap{}, {}, bo);
    EXPECT_LT((bound.back() - f.covariance()).norm(), 1e-12 * world.norm());
  }
}

// A robot on a curve (0.6 / m) with the simulator's wheel noise (2 mm per
// wheel per 1 cm step: 4.6 deg / sqrt(m)), six reference tags read by two
// side antennas every step with white phase noise of 0.1 rad, each link
// its own unknown offset, which wanders by `true_walk` rad^2 per m of the
// antenna's travel (multipath); the filter models `walk`. It starts at a
// draw from its initial covariance; over `runs` runs: the mean of e' P^-1 e
// of its pose error at the end, its heading's RMS error over the std it
// claims, and that std.
struct Consistency {
  double nees = 0.0, yaw_ratio = 0.0, claimed_yaw_deg = 0.0;
};

// The synthetic site: six reference tags around the curve, two side antennas.
const std::vector<Eigen::Vector3d> kTags{{0.0, -1.0, 0.5}, {2.0, -1.2, 0.5}, {3.5, 0.5, 0.5},
                                         {3.0, 3.0, 0.5},  {0.5, 3.5, 0.5},  {-1.5, 1.0, 0.5}};
const std::vector<Eigen::Vector2d> kMounts{{0.0, 0.2}, {0.0, -0.2}};
constexpr double kFreq = 866.9e6;

// Tag i's read by antenna a at the true pose, `error` rad off, the filter weighing it by `variance`.
PhaseObservation read_at(const core::Pose2D& truth, std::size_t a, std::size_t i, double t, double offset, double error,
                         double variance) {
  const double c = std::cos(truth.yaw), s = std::sin(truth.yaw), kw = round_trip_wavenumber(kFreq);
  const Eigen::Vector2d ant(truth.x + c * kMounts[a].x() - s * kMounts[a].y(), truth.y + s * kMounts[a].x() + c * kMounts[a].y());
  PhaseObservation r;
  r.tag = i;
  r.port = static_cast<int>(a) + 1;
  r.freq = kFreq;
  r.t = t;
  r.lever = kMounts[a];
  r.antenna_z = 0.5;
  r.tag_position = kTags[i];
  r.wavenumber = kw;
  r.variance = variance;
  r.phase = wrap_phase(kw * (ant - kTags[i].head<2>()).norm() + offset + error);
  return r;
}

// Each link's offset, uniform over the circle.
std::vector<double> random_offsets(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 2 * M_PI);
  std::vector<double> offset;
  for (std::size_t i = 0; i < kTags.size() * kMounts.size(); ++i) offset.push_back(uniform(rng));
  return offset;
}

// One 1 cm step of the truth; the filter predicts by the wheels as they
// turned, with their noise.
void noisy_step(core::Pose2D& truth, PhaseFilter& f, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double nl = kWheel * gauss(rng), nr = kWheel * gauss(rng);
  const core::Pose2D odo = core::relative(drive(truth, nl, nr), truth);
  truth = drive(truth);
  f.predict(odo, kWheel * kWheel / 2, 2 * kWheel * kWheel / (kBase * kBase));
}

// The filter's pose error at the end of each run against the covariance it states.
struct Tally {
  double nees = 0.0, yaw2 = 0.0, claimed_yaw2 = 0.0;
  int runs = 0;
  void add(const PhaseFilter& f, const core::Pose2D& truth) {
    const Eigen::Vector3d e(f.pose().x - truth.x, f.pose().y - truth.y, core::wrap_to_pi(f.pose().yaw - truth.yaw));
    nees += e.dot(f.covariance().ldlt().solve(e));
    yaw2 += e.z() * e.z();
    claimed_yaw2 += f.covariance()(2, 2);
    ++runs;
  }
  Consistency result() const {
    return {nees / runs, std::sqrt(yaw2 / claimed_yaw2), std::sqrt(claimed_yaw2 / runs) * 180 / M_PI};
  }
};

Consistency noisy_runs(double true_walk, double walk, int runs, double* mean_nis = nullptr) {
  const double sigma = 0.1;
  const int steps = 200;
  const double init_xy = 0.01, init_yaw = 1.0 * M_PI / 180;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Tally tally;
  double nis = 0.0;
  long nis_reads = 0;
  for (int run = 0; run < runs; ++run) {
    std::vector<double> offset = random_offsets(rng);
    std::vector<Eigen::Vector2d> last(offset.size());
    core::Pose2D truth{0.5, 0.0, 0.4};
    PhaseFilter f(0.5, 0.04, 0.0, walk);
    f.reset({truth.x + init_xy * gauss(rng), truth.y + init_xy * gauss(rng), truth.yaw + init_yaw * gauss(rng)},
            Eigen::Vector3d(init_xy * init_xy, init_xy * init_xy, init_yaw * init_yaw).asDiagonal());
    for (int k = 1; k <= steps; ++k) {
      noisy_step(truth, f, rng);
      for (std::size_t a = 0; a < kMounts.size(); ++a)
        for (std::size_t i = 0; i < kTags.size(); ++i) {
          const double c = std::cos(truth.yaw), s = std::sin(truth.yaw);
          const Eigen::Vector2d ant(truth.x + c * kMounts[a].x() - s * kMounts[a].y(), truth.y + s * kMounts[a].x() + c * kMounts[a].y());
          const std::size_t link = a * kTags.size() + i;
          if (k > 1) offset[link] += std::sqrt(true_walk * (ant - last[link]).norm()) * gauss(rng);
          last[link] = ant;
          f.update(read_at(truth, a, i, 0.05 * k, offset[link], sigma * gauss(rng), sigma * sigma));
          if (f.last_nis() > 0) nis += f.last_nis(), ++nis_reads;
        }
    }
    tally.add(f, truth);
  }
  if (mean_nis) *mean_nis = nis / static_cast<double>(nis_reads);
  return tally.result();
}

// The robot drives 0.5 m, every link read at each 1 cm step with an error
// of its own (white phase noise and a multipath of `mp` rad that changes
// from one step to the next), then stands for 10 s, each link read 200
// times more, all of them with one multipath error (the antenna does not
// move: the reflection's phase does not turn) and fresh white noise. The
// filter weighs each read by their sum of variances and, with
// `correlation_m`, as the fraction of an independent read its travel since
// the piece's last read is. Over `runs` runs, e' P^-1 e of its pose error
// at the end of the stop, and its heading's RMS error over the std it claims.
Consistency stop_runs(double correlation_m, int runs) {
  const double sigma = 0.1, mp = 0.3, variance = sigma * sigma + mp * mp;
  const int moving = 50, standing = 200;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Tally tally;
  for (int run = 0; run < runs; ++run) {
    const std::vector<double> offset = random_offsets(rng);
    core::Pose2D truth{0.5, 0.0, 0.4};
    PhaseFilter f(0.5, 0.04, correlation_m);
    f.reset(truth, Eigen::Matrix3d::Zero());
    std::vector<double> stop_mp;  // standing, a link's multipath is the one of its first read there
    for (int k = 1; k <= moving + standing; ++k) {
      if (k <= moving) noisy_step(truth, f, rng);
      if (k == moving + 1)
        for (std::size_t l = 0; l < offset.size(); ++l) stop_mp.push_back(mp * gauss(rng));
      for (std::size_t a = 0; a < kMounts.size(); ++a)
        for (std::size_t i = 0; i < kTags.size(); ++i) {
          const std::size_t link = a * kTags.size() + i;
          const double multipath = k <= moving ? mp * gauss(rng) : stop_mp[link];
          f.update(read_at(truth, a, i, 0.05 * k, offset[link], multipath + sigma * gauss(rng), variance));
        }
    }
    tally.add(f, truth);
  }
  return tally.result();
}

// White phase noise, no multipath: the error is what the filter claims.
// Tolerances: the mean of a chi^2 with 3 dof over 40 runs is 3 within 4 of
// its standard errors (sqrt(6 / 40)); an RMS over 40 draws is its std
// within 3 standard errors (1 / sqrt(2 * 40)). And the claimed heading std
// is well under the 4.6 deg / sqrt(2 m) = 3.3 deg the odometry alone leaves.
TEST(PhaseFilter, ANoisyRunIsTrackedAsCloselyAsItsCovarianceClaims) {
  const int runs = 40;
  double nis = 0.0;
  const Consistency c = noisy_runs(0.0, 0.0, runs, &nis);
  // Its reads' innovations too: the mean of innovation^2 over its variance
  // is 1 (what [window] filter_restart_nis compares with), within four
  // standard errors of the mean of a chi^2 with 1 dof over the 40 x 200 x
  // 11 reads that test the pose (sqrt(2 / n)).
  EXPECT_NEAR(nis, 1.0, 4 * std::sqrt(2.0 / (runs * 200 * 11)));
  EXPECT_NEAR(c.nees, 3.0, 4 * std::sqrt(6.0 / runs));
  EXPECT_NEAR(c.yaw_ratio, 1.0, 3 / std::sqrt(2.0 * runs));
  EXPECT_LT(c.claimed_yaw_deg, 1.5);
}

// Multipath as offsets that wander by 0.3 rad^2 per m of travel ([window]
// filter_offset_std_rad 0.55): modelled, the filter is as consistent as
// with white noise (same tolerances); not modelled, it claims less than
// its error (the mean NEES beyond 3 by more than 4 standard errors).
TEST(PhaseFilter, WanderingOffsetsAreTrackedAsClaimedOnlyWhenModelled) {
  const int runs = 40;
  const double walk = 0.3;
  const Consistency modelled = noisy_runs(walk, walk, runs);
  EXPECT_NEAR(modelled.nees, 3.0, 4 * std::sqrt(6.0 / runs));
  EXPECT_NEAR(modelled.yaw_ratio, 1.0, 3 / std::sqrt(2.0 * runs));
  const Consistency ignored = noisy_runs(walk, 0.0, runs);
  EXPECT_GT(ignored.nees, 3.0 + 4 * std::sqrt(6.0 / runs));
}

// A stop: 200 reads of each link sharing one multipath error. Weighed as
// the fraction of an independent read their travel is (correlation_m = 8
// mm, under the 0.88-1.12 cm an antenna moves between two moving reads,
// whose multipath is their own), the filter
// claims what its error is (tolerances as above); weighed as independent
// reads (0), its covariance shrinks by the stop's 200 reads while its error
// is the one multipath: the mean NEES far beyond 3.
TEST(PhaseFilter, AStopsReadsSharingOneMultipathCountAsOne) {
  const int runs = 40;
  const Consistency shared = stop_runs(0.008, runs);
  EXPECT_NEAR(shared.nees, 3.0, 4 * std::sqrt(6.0 / runs));
  EXPECT_NEAR(shared.yaw_ratio, 1.0, 3 / std::sqrt(2.0 * runs));
  const Consistency independent = stop_runs(0.0, runs);
  EXPECT_GT(independent.nees, 3.0 + 4 * std::sqrt(6.0 / runs));
}

// FilterHealth's arithmetic: the weighted mean, its bound (chi^2's 99.9 %
// quantile over dof: at 1 dof the exact 10.83 within the Wilson-Hilferty
// approximation's 3 % there (11.16); 1 + 3.09 sqrt(2 / dof) for many),
// weightless reads (a stop) that change nothing, and the window.
TEST(FilterHealth, AWeightedMeanOverTheWindowAgainstItsChiSquareBound) {
  FilterHealth h(1.0);
  h.add(0.0, 0.5, 2.0);
  EXPECT_FALSE(h.judged());
  EXPECT_TRUE(h.consistent()) << "not judged: no verdict";
  h.add(0.1, 0.5, 0.0);
  ASSERT_TRUE(h.judged());
  EXPECT_NEAR(h.statistic(), 1.0, 1e-12);
  EXPECT_NEAR(h.threshold(), 10.83, 0.035 * 10.83);
  for (int k = 0; k < 1000; ++k) h.add(0.2, 0.0, 50.0);  // a stop's reads: no weight
  EXPECT_NEAR(h.statistic(), 1.0, 1e-12);
  EXPECT_NEAR(h.dof(), 1.0, 1e-12);
  for (int k = 0; k < 999; ++k) h.add(0.3, 1.0, 1.0);
  EXPECT_NEAR(h.threshold(), 1.0 + 3.09 * std::sqrt(2.0 / 1000), 0.01);
  h.add(0.5, 1.0, 200.0);  // the mean 1.2 against a bound of 1.14
  EXPECT_FALSE(h.consistent());
  h.advance(1.35);  // the reads before 0.35 m leave
  EXPECT_NEAR(h.dof(), 1.0, 1e-12);
  EXPECT_NEAR(h.statistic(), 200.0, 1e-12);
}

}  // namespace
}  // namespace relock::rfid
