#pragma once

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/pose.h"
#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"
#include "relock/core/trajectory.h"

namespace relock::eval {

/// The noise model the bound assumes: a differential drive whose wheels
/// err independently by `wheel_std` per odometry sample, and reference-tag
/// phases with white noise `phase_std` and a free offset per gap-free piece
/// of one link (tag, antenna port, channel), split as the segment estimator
/// splits them.
struct CausalBoundOptions {
  double wheel_std = 0.002;     // m per wheel per sample
  double wheel_base = 0.35;     // m
  double phase_std = 0.1;       // rad, white
  double max_gap_s = 0.5;       // a longer pause in a link's reads starts a new piece
  double max_gap_m = 0.04;      // so does more antenna travel
  double initial_std_xy = 0.05; // m, around the true start
  double initial_std_yaw = 2.0 * M_PI / 180;
};

/// The posterior Cramer-Rao bound of a causal tracker: at each pose of
/// `truth` (one per odometry sample), the covariance of (x, y, yaw) that
/// no estimator using the odometry and the reference reads up to that
/// time can beat under the model of `options` (an information filter
/// linearized at the truth; phase offsets eliminated as they appear).
/// Each gap-free piece of a link has its own free offset, as in every
/// relock estimator: a tracker that remembers a link's offset across its
/// gaps (the simulator keeps it for the whole run) could do better.
/// Why: to tell what the data allow a live track from what an estimator's
/// structure throws away. Reads of non-reference tags or unknown ports are
/// ignored. Exact for white phase noise; multipath (correlated along the
/// path) carries less information than white noise of its variance, so
/// with `phase_std` set to the multipath's it is optimistic.
std::vector<Eigen::Matrix3d> causal_pose_bound(const core::Trajectory& truth, const std::vector<core::RfidRead>& reads,
                                               const core::TagMap& tags, const core::AntennaMounts& mounts,
                                               const CausalBoundOptions& options);

}  // namespace relock::eval
