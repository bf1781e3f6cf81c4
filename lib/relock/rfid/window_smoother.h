#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "relock/core/pose.h"
#include "relock/rfid/pose_fit.h"

namespace relock::rfid {

/// The window of segments as one joint problem: a pose per segment anchor
/// X_0 .. X_M, odometry between consecutive anchors, a prior on X_0 (what
/// earlier windows knew of it), and the reference-tag phase reads, each
/// hanging off its segment's anchor by the odometry inside that segment
/// (a short stretch, where odometry is good).
struct WindowProblem {
  std::vector<core::Pose2D> poses;      // initial X_0 .. X_M
  std::vector<core::Pose2D> odometry;   // [j]: X_j in X_{j-1}'s frame by odometry, j = 1..M ([0] unused)
  std::vector<Eigen::Matrix3d> odometry_information;  // [j], j = 1..M
  core::Pose2D prior;                   // on X_0
  Eigen::Matrix3d prior_information = Eigen::Matrix3d::Identity();
  std::vector<PoseFitRead> reads;       // `antenna` in the frame of segment[i]'s anchor
  std::vector<int> segment;             // per read: its anchor's index in poses
  std::size_t n_pieces = 0;
  std::vector<double> piece_weight;     // 1 / (phase variance x reads per independent read)
  // > 0: an odometry link whose Mahalanobis distance exceeds this costs
  // linearly beyond it (Huber): a slip is an outlier of the wheel model,
  // not a random walk to be spread over the window.
  double odometry_huber = 0.0;
  // > 0: one further unknown, the window's travel scale s (true travel over
  // the odometry's), with the prior N(1, travel_scale_std^2): every
  // odometry link's translation and every read's offset from its anchor is
  // s times the odometry's. A wheel slip (a wet floor: both wheels spin) is
  // a scale on the travel that lasts, not a random walk; the phases measure
  // the along-track motion and so the scale, where tags are in view.
  // 0: no scale unknown (s = 1).
  double travel_scale_std = 0.0;
  // The scale is estimated only where the data ask for it: its score test
  // at the solution without it (the cost its step would save, a
  // likelihood ratio, chi^2 with 1 dof) must reach this; 0: always.
  double travel_scale_min_chi2 = 10.83;
  // Per read (with travel_scale_std > 0): the robot's translation from its
  // anchor by the odometry, in the anchor's frame (the part of `antenna`
  // that the scale stretches; the mount's offset does not stretch).
  std::vector<Eigen::Vector2d> read_travel;
  // The groups' statistics of the solution (WindowSolution's phase_chi2 ...
  // odometry_phase_coupling), for a variance-component estimate: a few
  // products of the window's full matrices, so only when asked.
  bool variance_components = false;
};

struct WindowSolution {
  std::vector<core::Pose2D> poses;
  Eigen::MatrixXd covariance;  // over all poses, 3 per anchor
  double rms = 0.0;            // phase residual, rad
  int iterations = 0;
  double travel_scale = 1.0;   // the window's travel scale (1 without the unknown)
  double travel_scale_std = 0.0;  // its marginal std (0 without the unknown)
  double travel_scale_chi2 = 0.0;  // the score test's statistic (travel_scale_std > 0 in the problem)
  // The two groups' residuals at the solution, for a variance-component
  // estimate (phase_variance_factor; WindowProblem::variance_components,
  // else 0): each group's chi^2 (sum of its terms'
  // squared Mahalanobis distances at the weights used) and redundancy
  // (its terms less what the solution took from them: n - tr(H^-1 H_group);
  // the phases' n less one offset per piece), and how strongly a phase
  // variance factor moves the odometry's expected chi^2: tr(Q H_o Q H_p).
  double phase_chi2 = 0.0, phase_redundancy = 0.0;
  double odometry_chi2 = 0.0, odometry_redundancy = 0.0;
  double odometry_phase_coupling = 0.0;
};

/// Helmert's variance-component equation of the odometry group, solved for
/// the phases' variance factor (true phase variance over the one the
/// pieces weighed with) with the odometry's (and the prior's) held at 1:
/// E[odometry_chi2] = odometry_redundancy + (factor - 1) coupling. Why the
/// odometry's equation: a smooth multipath error is partly absorbed by the
/// poses and the piece offsets, so the phases' own residuals understate it
/// (their equation sees white noise only), while the poses it bends pull
/// the odometry links beyond what the wheels' stated noise allows. Not
/// floored or bounded here (a single window's estimate is noisy; the
/// caller pools and bounds it); 1 where the odometry does not see the
/// phases (no coupling).
double phase_variance_factor(const WindowSolution& solution);

/// A differential drive's odometry noise as random walks over the travel,
/// each a standard deviation per sqrt(m): along the path (the wheels'
/// mean), the heading (their difference), and sideways (slip; the wheels
/// themselves do not move the robot sideways).
struct OdometryNoise {
  double along = 0.02;    // m per sqrt(m)
  double yaw = 0.1;       // rad per sqrt(m)
  double lateral = 0.0;   // m per sqrt(m)
};

/// One odometry step's first-order propagation of a pose covariance `P`
/// (x, y, yaw in the frame `from` and `to` are given in, to = the pose after
/// the step, `travel` its length): the heading's variance turns into a
/// sideways one as the step carries it. odometry_increment_covariance's
/// step, and the segment estimator's prediction ([segment]
/// prediction_covariance = propagated).
void propagate_odometry_step(Eigen::Matrix3d& P, const core::Pose2D& from, const core::Pose2D& to, double travel,
                             const OdometryNoise& noise);

/// The covariance of the odometry's increment from path[0] to path.back(),
/// in path[0]'s frame, propagated step by step along the odometry's own
/// poses (`travel[k]`: the travel of the step into path[k]; [0] unused).
/// Why not independent x, y, yaw: the sideways error of an increment is the
/// heading error integrated over its travel, so it grows as travel^3 / 3
/// and goes with the heading error (correlation sqrt(3) / 2 on a line),
/// where an independent xy random walk lets the window slide the path
/// sideways without turning it.
Eigen::Matrix3d odometry_increment_covariance(const std::vector<core::Pose2D>& path, const std::vector<double>& travel,
                                              const OdometryNoise& noise);

/// Levenberg-Marquardt over the anchors' poses; the phase offsets are
/// eliminated in closed form as in fit_pose (each piece's Jacobian rows
/// centred on their mean: the Schur complement).
WindowSolution smooth_window(const WindowProblem& problem, int max_iterations = 15);

/// An odometry link's residual: b in a's frame against the measured
/// increment z (heading wrapped); `ja`, `jb` (when given) its derivative
/// over a's and b's poses. The joint window's and the batch trajectory
/// refinement's (correction/trajectory_refinement) odometry term.
Eigen::Vector3d odometry_link_residual(const core::Pose2D& a, const core::Pose2D& b, const core::Pose2D& z,
                                       Eigen::Matrix3d* ja = nullptr, Eigen::Matrix3d* jb = nullptr);

/// The cost smooth_window minimizes (for tests), at a travel scale.
double window_cost(const WindowProblem& problem, const std::vector<core::Pose2D>& poses, double travel_scale = 1.0);

/// A relative pose's translation stretched by a travel scale (its heading kept).
inline core::Pose2D scale_travel(const core::Pose2D& p, double scale) { return {scale * p.x, scale * p.y, p.yaw}; }

}  // namespace relock::rfid
