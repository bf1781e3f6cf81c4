#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <vector>

#include "relock/core/pose.h"

namespace relock::rfid {

/// One reference-tag read taking part in a robot pose fit. The unknown is
/// the pose of an anchor (the robot at the newest odometry sample of the
/// fitted stretch); a read that `moves` has its antenna position given in
/// the anchor's frame and follows the anchor rigidly, the others stay where
/// an earlier estimate put them (world frame).
struct PoseFitRead {
  Eigen::Vector2d antenna = Eigen::Vector2d::Zero();  // xy: anchor frame if `moves`, else world
  double antenna_z = 0.0;
  Eigen::Vector3d tag = Eigen::Vector3d::Zero();      // the surveyed tag position
  double wavenumber = 0.0;  // 4 pi / lambda
  double phase = 0.0;       // unwrapped, rad
  int piece = 0;            // reads of one piece share a phase offset (a gap-free stretch of one link)
  bool moves = true;
};

struct PoseFitOptions {
  int max_evaluations = 200;
  double min_phase_std = 0.02;  // rad, floor of the residual std in the covariance
  // Reads closer than this along the antenna's path carry correlated errors
  // (multipath varies smoothly): the covariance counts one read per this
  // much travel of each piece, not every read.
  double read_correlation_m = 0.05;
};

struct PoseFit {
  core::Pose2D pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // x, y, yaw
  double cost = 0.0;          // sum of squared residuals, rad^2
  double rms = 0.0;           // rad
  std::size_t n_reads = 0;
  std::size_t n_pieces = 0;   // offsets fitted
};

/// Fits the anchor pose to the reads' unwrapped phases,
///   min over (x, y, yaw, c_piece) of sum_i (k_i |a_i(x, y, yaw) - t_i| + c_piece(i) - phi_i)^2,
/// with the offsets in closed form (for a pose, the best offset of a piece
/// is its mean residual, negated) and NLopt's L-BFGS with the analytic
/// gradient over the three pose coordinates. `travel[p]` is the antenna
/// travel of piece p (m), for the correlation-aware covariance; empty: no
/// inflation.
PoseFit fit_pose(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& start,
                 const PoseFitOptions& options, const std::vector<double>& travel = {});

/// How many independent reads `n` reads evenly spread over `travel` m of a
/// piece stand for, multipath erring alike within `correlation_m`: each
/// stands for travel / (n - 1) of the path and the piece covers n of those
/// (else the same path read 4 times as sparsely, 4 reads instead of 16,
/// would count a quarter less); between 1 and n.
double independent_reads(double travel, double n, double correlation_m);

/// The Fisher information on the anchor pose (x, y, yaw; m^-2, m^-1,
/// rad^-2) of the reads that move, each of phase std `phase_std`, the
/// reads of a piece closer than `correlation_m` along the antenna's path
/// counted as one (multipath errs alike over them). Each piece's offset is
/// eliminated over its moving reads and, when `offset_variance` is given,
/// a prior of that variance (rad^2; infinite: none) on it: what the
/// piece's reads outside these (the window's older ones) say of it. Why
/// (the segment acceptance, [segment] min_information): a count of reads
/// grows with the reader's rate and falls with the robot's speed; this
/// grows with the links read, their aperture and their continuity, and
/// with the read rate only while the reads are sparser than one per
/// correlation length. Reads that do not move are ignored here.
Eigen::Matrix3d moving_information(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& pose,
                                   double phase_std, double correlation_m,
                                   const std::vector<double>* offset_variance = nullptr);

/// The cost (sum of squared residuals with the best offsets) and its
/// gradient over (x, y, yaw) at `pose`; for tests and scoring.
double pose_cost(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& pose,
                 Eigen::Vector3d* gradient = nullptr);

/// An anchor pose with its heading's cosine and sine, computed once for all
/// the reads placed from it (they were a third of a fit's time, per read).
struct AnchorFrame {
  explicit AnchorFrame(const core::Pose2D& p) : pose(p), cos_yaw(std::cos(p.yaw)), sin_yaw(std::sin(p.yaw)) {}
  core::Pose2D pose;
  double cos_yaw, sin_yaw;
};

/// phase_residual with the anchor's frame given.
double phase_residual(const PoseFitRead& read, const AnchorFrame& anchor, Eigen::Vector3d* d_pose = nullptr);

/// One read's phase residual k |a - t| - phi with the anchor at `pose`,
/// before its piece's offset; `d_pose` (when given) gets its derivative over
/// (x, y, yaw), zero for a read that does not move.
double phase_residual(const PoseFitRead& read, const core::Pose2D& pose, Eigen::Vector3d* d_pose = nullptr);

/// Subtracts from each residual its piece's mean: the residuals with each
/// piece's best offset.
void remove_piece_offsets(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, std::vector<double>& residual);

/// Each read's residual with the best offsets at `pose`, rad.
std::vector<double> pose_residuals(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& pose);

/// Where read `r`'s antenna is in the world when the anchor is at `pose`.
Eigen::Vector2d antenna_in_world(const PoseFitRead& r, const core::Pose2D& pose);

}  // namespace relock::rfid
