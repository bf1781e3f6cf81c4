// Known-answer tests of the robot pose fits on noiseless synthetic phase:
// the single-anchor fit (segments, global start), its gradient, and the
// joint window of segment poses.
#include "relock/rfid/pose_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "relock/core/odometry.h"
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

// Five anchors 0.2 m apart on a gentle curve, started off by a few
// centimetres; each carries the noiseless reads of its own stretch in its
// frame; odometry exact between them (1 cm, ~1.8 deg std).
WindowProblem curve_window(std::vector<core::Pose2D>& truth) {
  std::mt19937 rng(7);
  truth.clear();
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
  return pb;
}

TEST(WindowSmoother, NoiselessSegmentsAreRecoveredFromAWrongStart) {
  std::vector<core::Pose2D> truth;
  const WindowProblem pb = curve_window(truth);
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

// One odometry link slips: it says more travel than the wheels made, by 6
// and by 20 std of its weight (odometry 1 mm, 0.18 deg: as sharp as the
// phases here, so that it pulls). Quadratic, the window spreads the slip
// over the poses against the exact phases, in proportion to it; with the
// Huber link (odometry_huber = 3) the link's pull is bounded: beyond 3 std
// it costs linearly, and a larger slip moves the poses no further.
TEST(WindowSmoother, AHuberOdometryLinkBoundsWhatASlipMovesThePoses) {
  std::vector<core::Pose2D> truth;
  WindowProblem pb = curve_window(truth);
  for (auto& w : pb.odometry_information) w *= 100.0;
  const core::Pose2D exact = pb.odometry[2];
  const auto worst = [&](double slip, double huber) {
    pb.odometry[2] = exact;
    pb.odometry[2].x += slip;
    pb.odometry_huber = huber;
    const WindowSolution s = smooth_window(pb, 30);
    double e = 0;
    for (std::size_t j = 0; j < truth.size(); ++j) e = std::max(e, std::hypot(s.poses[j].x - truth[j].x, s.poses[j].y - truth[j].y));
    return e;
  };
  const double q6 = worst(0.006, 0.0), q20 = worst(0.020, 0.0), h6 = worst(0.006, 3.0), h20 = worst(0.020, 3.0);
  EXPECT_GT(q6, 0.001);
  EXPECT_NEAR(q20 / q6, 20.0 / 6.0, 0.3);  // quadratic: the pull grows with the slip
  EXPECT_LT(h6, q6);
  EXPECT_LT(h20, 1.3 * h6);                // Huber: bounded
  EXPECT_LT(h20, 0.4 * q20);
  // Beyond k the cost is 2 k m - k^2: continuous with the quadratic at m = k.
  pb.odometry[2] = exact;
  pb.odometry[2].x += 0.006;
  pb.odometry_huber = 3.0;
  EXPECT_NEAR(window_cost(pb, truth), 2 * 3.0 * 6.0 - 9.0, 1e-6);
}

// A wheel slip of known factor over the whole window: the odometry says
// 1.3 times the travel the robot made (both wheels spin, a wet floor), so
// the true travel scale is 1 / 1.3, in the links between the anchors and in
// each read's offset from its anchor alike. Phase noise 0.1 rad (as the
// pieces weigh), odometry noise as its information says (1 cm, 1.8 deg per
// link), the prior on the first anchor noisy as its information says. Over
// 30 draws the estimated scale is within 4 of its own reported std of the
// truth, and its error's spread is what that std claims (its RMS over the
// draws within 0.6-1.5 of the mean reported std: 30 draws put the ratio
// within ~0.13 of 1 at one sigma). Without the unknown the window spreads
// the slip over its poses and the newest one is off several times more;
// without a slip the scale comes out 1 within the same 4 std, and the
// score test (travel_scale_min_chi2, 99.9 %) leaves it out of the window.
TEST(WindowSmoother, AWheelSlipOfKnownFactorIsRecoveredAsTheTravelScale) {
  std::vector<core::Pose2D> truth;
  const WindowProblem exact = curve_window(truth);
  const double phase_std = 0.1, odo_xy = 0.01, odo_yaw = std::sqrt(1e-3), overstated = 1.3;
  const auto slipping = [&](double factor, std::mt19937& rng, double scale_std) {
    WindowProblem pb = exact;
    std::normal_distribution<double> n01(0.0, 1.0);
    for (std::size_t j = 1; j < truth.size(); ++j) {
      pb.odometry[j] = scale_travel(core::relative(truth[j], truth[j - 1]), factor);
      pb.odometry[j].x += odo_xy * n01(rng);
      pb.odometry[j].y += odo_xy * n01(rng);
      pb.odometry[j].yaw += odo_yaw * n01(rng);
    }
    pb.prior = {truth[0].x + odo_xy * n01(rng), truth[0].y + odo_xy * n01(rng), truth[0].yaw + odo_yaw * n01(rng)};
    pb.read_travel.clear();
    for (auto& r : pb.reads) {
      // The truth's offset (x, side) as the slipping odometry reports it;
      // the phases stay the truth's, plus noise.
      r.antenna.x() *= factor;
      pb.read_travel.emplace_back(r.antenna.x(), 0.0);
      r.phase += phase_std * n01(rng);
    }
    pb.travel_scale_std = scale_std;
    return pb;
  };
  std::mt19937 rng(11);
  double err2 = 0, claimed = 0, newest_with = 0, newest_without = 0;
  const int draws = 30;
  for (int k = 0; k < draws; ++k) {
    const WindowProblem pb = slipping(overstated, rng, 0.3);
    const WindowSolution s = smooth_window(pb, 30);
    ASSERT_GT(s.travel_scale_std, 0.0) << "the score test should have asked for the scale (chi2 " << s.travel_scale_chi2 << ")";
    EXPECT_NEAR(s.travel_scale, 1.0 / overstated, 4 * s.travel_scale_std) << "draw " << k;
    err2 += std::pow(s.travel_scale - 1.0 / overstated, 2);
    claimed += s.travel_scale_std / draws;
    newest_with += std::hypot(s.poses.back().x - truth.back().x, s.poses.back().y - truth.back().y) / draws;
    WindowProblem fixed = pb;
    fixed.travel_scale_std = 0.0;
    const WindowSolution f = smooth_window(fixed, 30);
    EXPECT_EQ(f.travel_scale, 1.0);
    newest_without += std::hypot(f.poses.back().x - truth.back().x, f.poses.back().y - truth.back().y) / draws;
  }
  const double spread = std::sqrt(err2 / draws);
  EXPECT_GT(spread, 0.6 * claimed) << "claimed " << claimed;
  EXPECT_LT(spread, 1.5 * claimed) << "claimed " << claimed;
  EXPECT_GT(newest_without, 3 * newest_with) << "with the scale " << newest_with;
  int estimated = 0;
  for (int k = 0; k < 10; ++k) {
    WindowProblem pb = slipping(1.0, rng, 0.3);
    const WindowSolution tested = smooth_window(pb, 30);
    estimated += tested.travel_scale_std > 0;
    pb.travel_scale_min_chi2 = 0.0;  // always estimated
    const WindowSolution s = smooth_window(pb, 30);
    ASSERT_GT(s.travel_scale_std, 0.0);
    EXPECT_NEAR(s.travel_scale, 1.0, 4 * s.travel_scale_std) << "no slip, draw " << k;
    if (tested.travel_scale_std == 0) {
      EXPECT_EQ(tested.travel_scale, 1.0);
      EXPECT_LT(tested.travel_scale_chi2, pb.travel_scale_min_chi2 + WindowProblem{}.travel_scale_min_chi2);
    }
  }
  EXPECT_LE(estimated, 1) << "of 10 windows without a slip (a false alarm is 0.1 % each)";
}

// Variance components, known answer: the window's odometry links, prior and
// phases noisy exactly as their weights say, except the phases, whose noise
// is sqrt(f) times what their weight claims. Helmert's equation of the
// odometry group (phase_variance_factor) recovers f, and so does the
// phases' own (chi^2 over redundancy): with white noise both see it (with
// multipath only the odometry's does, docs/DESIGN.md). Tolerance from the
// redundancy: a group's chi^2 spreads as sqrt(2 r) times its mean over r,
// so one window's f has the std sqrt(2 r_o) (E[chi2_o] / r_o) / c (2-4
// here: one window says little, hence the estimator's pooling); the mean
// of 200 windows must be within 4 of that over sqrt(200). The spread found is
// what that claims, within a factor 2 (the chi^2's terms are not equally
// weighted, so the claim is approximate).
TEST(WindowSmoother, HelmertRecoversAPhaseVarianceFactorFromTheOdometryLinks) {
  std::vector<core::Pose2D> truth;
  WindowProblem exact = curve_window(truth);
  // Odometry as sharp as the phases here (1 mm, 0.18 deg per link), so that
  // it sees them: the coupling is what the estimate divides by.
  for (auto& w : exact.odometry_information) w *= 100.0;
  exact.prior_information *= 100.0;
  exact.variance_components = true;
  const double weighed_std = 0.1;  // curve_window's piece weights
  for (const double factor : {1.0, 4.0}) {
    std::mt19937 rng(23);
    std::normal_distribution<double> n01(0.0, 1.0);
    const int draws = 200;
    double sum_f = 0, sum_f2 = 0, claimed_var = 0, phase_f = 0;
    for (int k = 0; k < draws; ++k) {
      WindowProblem pb = exact;
      const auto noisy = [&](const core::Pose2D& p, const Eigen::Matrix3d& info) {  // info diagonal here
        return core::Pose2D{p.x + n01(rng) / std::sqrt(info(0, 0)), p.y + n01(rng) / std::sqrt(info(1, 1)),
                            p.yaw + n01(rng) / std::sqrt(info(2, 2))};
      };
      for (std::size_t j = 1; j < truth.size(); ++j) pb.odometry[j] = noisy(exact.odometry[j], exact.odometry_information[j]);
      pb.prior = noisy(exact.prior, exact.prior_information);
      for (auto& r : pb.reads) r.phase += std::sqrt(factor) * weighed_std * n01(rng);
      const WindowSolution s = smooth_window(pb, 30);
      ASSERT_GT(s.odometry_phase_coupling, 0.0);
      const double f = phase_variance_factor(s);
      sum_f += f, sum_f2 += f * f;
      const double mean_chi2 = s.odometry_redundancy + (factor - 1.0) * s.odometry_phase_coupling;
      claimed_var += 2.0 * s.odometry_redundancy * std::pow(mean_chi2 / s.odometry_redundancy / s.odometry_phase_coupling, 2) / draws;
      phase_f += s.phase_chi2 / s.phase_redundancy / draws;
    }
    const double mean_f = sum_f / draws, spread = std::sqrt(std::max(sum_f2 / draws - mean_f * mean_f, 0.0));
    const double claimed = std::sqrt(claimed_var);
    EXPECT_NEAR(mean_f, factor, 4.0 * claimed / std::sqrt(draws)) << "claimed std per window " << claimed;
    EXPECT_GT(spread, 0.5 * claimed);
    EXPECT_LT(spread, 2.0 * claimed);
    // The phases' own chi^2 per redundancy: ~ 2 n_reads dof, a tight estimate.
    EXPECT_NEAR(phase_f, factor, 0.1 * factor);
  }
}

// The travel scale stretches each read's offset from its anchor: a problem
// that asks for it without those offsets is refused, not read past its end.
TEST(WindowSmoother, ATravelScaleWithoutTheReadsTravelIsRefused) {
  std::vector<core::Pose2D> truth;
  WindowProblem pb = curve_window(truth);
  pb.travel_scale_std = 0.3;
  pb.read_travel.clear();
  EXPECT_THROW(smooth_window(pb), std::invalid_argument);
  EXPECT_THROW(window_cost(pb, truth, 1.1), std::invalid_argument);
  pb.travel_scale_std = 0.0;
  EXPECT_NO_THROW(smooth_window(pb));
  EXPECT_NO_THROW(window_cost(pb, truth, 1.0));
}

// A straight run of N steps of d with heading noise only: the heading
// error is a random walk, and the sideways error its sum over the steps,
// each step taken along its mid heading (core::integrate_wheels). In closed
// form: var(yaw) = q N d, var(y) = q d^3 (N^3 / 3 - N / 12) (-> q L^3 / 3),
// cov(y, yaw) = q d^2 N^2 / 2; the along-track error alone: var(x) = q_s N d.
TEST(OdometryCovariance, StraightRunMatchesTheClosedForm) {
  const int N = 15;
  const double d = 0.01;
  std::vector<core::Pose2D> path;
  std::vector<double> travel;
  for (int k = 0; k <= N; ++k) path.push_back({0.3 + d * k, -1.0, 0.0}), travel.push_back(k ? d : 0.0);
  // The same run seen from another frame: the covariance is the increment's, in path[0]'s frame.
  std::vector<core::Pose2D> turned;
  for (const auto& p : path) turned.push_back(core::compose({2.0, 1.0, 2.0}, p));
  OdometryNoise noise;
  noise.along = 0.0;
  noise.yaw = 0.08;
  noise.lateral = 0.0;
  const double q = noise.yaw * noise.yaw;
  for (const auto* p : {&path, &turned}) {
    const Eigen::Matrix3d P = odometry_increment_covariance(*p, travel, noise);
    EXPECT_NEAR(P(2, 2), q * N * d, 1e-12);
    EXPECT_NEAR(P(1, 1), q * d * d * d * (N * N * N / 3.0 - N / 12.0), 1e-12);
    EXPECT_NEAR(P(1, 2), q * d * d * N * N / 2.0, 1e-12);
    EXPECT_NEAR(P(0, 0), 0.0, 1e-12);
  }
  noise.along = 0.014, noise.yaw = 0.0;
  const Eigen::Matrix3d A = odometry_increment_covariance(path, travel, noise);
  EXPECT_NEAR(A(0, 0), 0.014 * 0.014 * N * d, 1e-12);
  EXPECT_NEAR(A(1, 1), 0.0, 1e-12);
  noise.along = 0.0, noise.lateral = 0.003;
  EXPECT_NEAR(odometry_increment_covariance(path, travel, noise)(1, 1), 0.003 * 0.003 * N * d, 1e-12);
}

// Against the simulator's noise model: wheels of a differential drive with
// independent Gaussian errors per sample, integrated by
// core::integrate_wheels along a curve. The propagated covariance must be
// the sampled one; the tolerance is the sampling error of a variance over
// n runs (relative sqrt(2 / n) = 2.2 % for n = 4000) times 4.5.
TEST(OdometryCovariance, MatchesMonteCarloOfNoisyWheelsOnACurve) {
  const double b = 0.35, sigma = 0.002, d = 0.01;  // wheel base, per wheel per step, step length
  const int N = 20;
  const double curvature = 0.6;  // 1 / m
  std::vector<core::Pose2D> path{{0.0, 0.0, 0.3}};
  std::vector<double> travel{0.0};
  for (int k = 1; k <= N; ++k) {
    path.push_back(core::integrate_wheels(path.back(), d - curvature * d * b / 2, d + curvature * d * b / 2, b));
    travel.push_back(d);
  }
  // Per step: along variance sigma^2 / 2, heading 2 sigma^2 / b^2; per metre of travel:
  OdometryNoise noise;
  noise.along = std::sqrt(sigma * sigma / 2 / d);
  noise.yaw = std::sqrt(2 * sigma * sigma / (b * b) / d);
  noise.lateral = 0.0;
  const Eigen::Matrix3d P = odometry_increment_covariance(path, travel, noise);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> wheel(0.0, sigma);
  const int runs = 4000;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  const core::Pose2D end = core::relative(path.back(), path.front());
  for (int r = 0; r < runs; ++r) {
    core::Pose2D p = path.front();
    for (int k = 1; k <= N; ++k)
      p = core::integrate_wheels(p, d - curvature * d * b / 2 + wheel(rng), d + curvature * d * b / 2 + wheel(rng), b);
    const core::Pose2D e = core::relative(p, path.front());
    const Eigen::Vector3d v(e.x - end.x, e.y - end.y, core::wrap_to_pi(e.yaw - end.yaw));
    S += v * v.transpose();
    sum += v;
  }
  S = S / runs - (sum / runs) * (sum / runs).transpose();
  const double tol = 4.5 * std::sqrt(2.0 / runs);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(S(i, i) / P(i, i), 1.0, tol) << i;
  // The sideways error goes with the heading error (about sqrt(3) / 2 on a
  // line); an independent xy random walk would say 0.
  const double corr = P(1, 2) / std::sqrt(P(1, 1) * P(2, 2)), sampled = S(1, 2) / std::sqrt(S(1, 1) * S(2, 2));
  EXPECT_GT(corr, 0.8);
  EXPECT_NEAR(sampled, corr, 4.5 * (1 - corr * corr) / std::sqrt(runs));
}

}  // namespace
}  // namespace relock::rfid
