#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <deque>
#include <map>
#include <tuple>

#include "relock/core/pose.h"
#include "relock/rfid/multipath.h"

namespace relock::rfid {

/// One reference-tag read as the phase filter takes it.
struct PhaseObservation {
  std::size_t tag = 0;       // the link: tag, antenna port, channel
  int port = 1;
  double freq = 0.0;
  double t = 0.0;
  // The antenna in the frame of the filter's current pose (the read's own
  // pose by the odometry from it, then the mount), and its height.
  Eigen::Vector2d lever = Eigen::Vector2d::Zero();
  double antenna_z = 0.0;
  Eigen::Vector3d tag_position = Eigen::Vector3d::Zero();
  double wavenumber = 0.0;   // round trip, rad per m
  double phase = 0.0;        // rad, wrapped
  double variance = 0.01;    // rad^2
};

/// The causal per-read filter over the robot's pose and one phase offset per
/// gap-free piece of a link: odometry steps between reads, each read an
/// update (extended Kalman filter; the offsets enter with the first read of
/// their piece, which fixes them, and leave once their gap has passed).
/// Why: the segment estimator's newest pose rests on a rigid, odometry-shaped
/// segment and its window; a filter that updates the pose with every read
/// keeps what the phases say about the motion's direction as it happens
/// (docs/DESIGN.md, "RFID tracking": the causal bound).
class PhaseFilter {
 public:
  /// Pieces split as the segment estimator splits them (`max_gap_s`,
  /// `max_gap_m`). Multipath, a phase error that changes smoothly along the
  /// path, either as each piece's offset wandering by `offset_walk` rad^2
  /// per m of the antenna's travel (> 0; the reads' own noise is then
  /// white), or (0) as reads of a piece closer than `correlation_m` of
  /// antenna travel sharing their error, each weighing as the fraction of
  /// an independent read its travel since the last one is (0: white).
  PhaseFilter(double max_gap_s, double max_gap_m, double correlation_m = 0.0, double offset_walk = 0.0)
      : max_gap_s_(max_gap_s), max_gap_m_(max_gap_m), correlation_m_(correlation_m), offset_walk_(offset_walk) {}

  /// Each link's reads weighed by at least their own error as the link's
  /// innovations over `window_m` (> 0; 0: off) of its antenna's travel
  /// measure it (LinkResiduals), shrunk to the read's variance by
  /// `prior_reads` reads of it, shared over the link's own correlation
  /// length (LinkResiduals::correlation_m at `lag_m`): a read never weighs
  /// more than without it. The links' records outlive reset().
  void set_link_weighting(double window_m, double prior_reads, double lag_m) {
    link_window_m_ = window_m;
    link_prior_reads_ = prior_reads;
    link_lag_m_ = lag_m;
  }

  void reset(const core::Pose2D& pose, const Eigen::Matrix3d& covariance);
  /// One odometry step (its increment in the robot's frame, taken along the
  /// mid heading) with the variances of its travel, turn and sideways slip.
  void predict(const core::Pose2D& step, double var_along, double var_yaw, double var_lateral = 0.0);
  /// One read. `measured` false: the covariance only (a bound linearized at
  /// `pose()`). Returns false when the innovation fails `gate_chi2` (> 0;
  /// the read is then left out).
  bool update(const PhaseObservation& read, bool measured = true, double gate_chi2 = 0.0);
  /// Offsets whose piece cannot continue at time t (their gap has passed) leave the state.
  void drop_stale(double t);
  /// Moves the pose (the bound: to the truth); the covariance stays.
  void set_pose(const core::Pose2D& pose) { pose_ = pose; }

  const core::Pose2D& pose() const { return pose_; }
  Eigen::Matrix3d covariance() const { return P_.topLeftCorner<3, 3>(); }
  std::size_t pieces() const { return pieces_.size(); }
  /// The last update's innovation squared over its variance (0 for a piece's first read or an unmeasured update).
  double last_nis() const { return last_nis_; }
  /// The same innovation^2 over its variance with the read's own variance
  /// (the one it is given) in place of the shared one: what the read's
  /// error is claimed to be, not how much it is weighed. Its expectation is
  /// 1 where the filter's model holds, whatever the read rate.
  double last_own_nis() const { return last_own_nis_; }
  /// The last measured update as the fraction of an independent read it is
  /// (its travel since its piece's last read over correlation_m, at most 1;
  /// 1 without correlation_m): the weight the filter's sharing gives it.
  double last_independence() const { return last_independence_; }

 private:
  struct Piece {
    Eigen::Index slot;
    double t;
    Eigen::Vector2d where;  // the antenna in the world at its last read
    double offset;
  };
  using Key = std::tuple<std::size_t, int, double>;
  void remove(std::map<Key, Piece>::iterator it);

  double max_gap_s_, max_gap_m_, correlation_m_, offset_walk_;
  double link_window_m_ = 0.0, link_prior_reads_ = 0.0, link_lag_m_ = 0.0;
  struct Link {
    LinkResiduals residuals;
    double travel = 0.0;
    Eigen::Vector2d last = Eigen::Vector2d::Zero();
    bool seen = false;
  };
  std::map<Key, Link> links_;
  double last_nis_ = 0.0, last_own_nis_ = 0.0, last_independence_ = 0.0;
  core::Pose2D pose_;
  Eigen::MatrixXd P_ = Eigen::Matrix3d::Identity();
  std::map<Key, Piece> pieces_;
};

/// The phase filter's consistency from its own reads over the last
/// `window_m` of travel: the mean of their innovation^2 over the read's own
/// variance (PhaseFilter::last_own_nis), each weighing as the fraction of an
/// independent read it is (PhaseFilter::last_independence). Why this: each
/// read's own-variance innovation^2 has expectation 1 where the filter's
/// model holds (its error as given, the pose and offsets as uncertain as
/// P), and weights fixed by the travel alone leave a weighted mean's
/// expectation at 1, at any read rate; a stop's reads, weightless, neither
/// dilute nor shift it (the mean innovation^2 over the shared variance
/// falls with the read rate: 0.09 at lab_desks' 1 cm between reads, 0.34
/// at 4 cm). `dof()`: the weights' sum, the independent reads it amounts to.
/// Reads sharing one error count once, so the mean is at most a chi^2 with
/// that many dof over itself (independent reads make it tighter): above its
/// 99.9 % quantile the reads contradict the filter. Judged from one
/// independent read on.
class FilterHealth {
 public:
  explicit FilterHealth(double window_m) : window_m_(window_m) {}
  /// A measured read at `travel` (the robot's, growing), its weight and own innovation^2.
  void add(double travel, double independence, double own_nis);
  /// The reads before the window ending at `travel` leave.
  void advance(double travel);
  void clear() { reads_.clear(); }

  double dof() const;
  double statistic() const;  // 0 without reads
  double threshold() const;  // chi^2_dof(99.9 %) / dof; 0 when not judged
  bool judged() const { return dof() >= 1.0; }
  bool consistent() const { return !judged() || statistic() <= threshold(); }

 private:
  struct Read {
    double travel, weight, weighted_nis;
  };
  double window_m_;
  std::deque<Read> reads_;
};

}  // namespace relock::rfid
