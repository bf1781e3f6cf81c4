#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/ini_section.h"
#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"
#include "relock/core/trajectory.h"
#include "relock/rfid/tag_localization.h"

namespace relock::correction {

/// [correction] refine_*: the batch refinement of a trajectory on the
/// reference tags' phases (method = trajectory).
struct RefinementOptions {
  double knot_spacing_m = 0.25;    // travel between two knots of the correction
  double knot_max_interval_s = 2.0;  // and at most this time (a slow robot's heading still walks)
  double phase_std = 0.15;         // rad: phase noise and multipath of one read
  double read_correlation_m = 0.05;  // reads closer than this along a piece share their error
  // m: the prior toward the input trajectory, per knot: the input's own
  // error at the references (RMS, in the plane), within these bounds.
  double prior_std_xy = 0.2, prior_min_std_xy = 0.01;
  double prior_std_yaw = 5.0 * M_PI / 180;
  // An input further than this from the references (RMS at them, in the
  // plane) is beyond the phases' reach: not refined (the local correction).
  // One closer than prior_min_std_xy has nothing to refine beyond the phase
  // fit's own noise: not refined either.
  double max_input_error_m = 1.0;
  // A knot interval where the input and the odometry disagree beyond this
  // (Mahalanobis^2 under the odometry's noise) has no odometry link: the
  // odometry does not describe that step (a kidnap, a slip, a re-acquired track).
  double link_gate_chi2 = 100.0;
  unsigned min_references = 2;     // fewer references with phase pieces: no refinement
  double max_tag_rms = 0.8;        // rad: a reference the refined path fits worse is left out, and refit
  // More references left out than this share of them: the path cannot be
  // refined (the input is wrong over a stretch), not refined.
  double max_rejected_share = 0.25;
  unsigned folds = 5;              // the held-out score: references refitted without, in this many folds
  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// The odometry's noise as random walks, for the prior on the knot
/// increments: with time (the [filter] motion_time_std_*; a wheel's encoder
/// noise turns the heading at every sample) and with travel.
struct OdometryNoiseModel {
  double time_xy = 0.0, time_yaw = 0.0;      // m, rad per sqrt(s)
  double travel_xy = 0.0, travel_yaw = 0.0;  // m, rad per sqrt(m)
};

struct RefinedTrajectory {
  bool refined = false;
  std::string reason;             // why not refined, when not
  core::Trajectory trajectory;    // refined (or the input, when not)
  std::size_t n_knots = 0, n_reads = 0, n_pieces = 0;
  std::size_t n_links_cut = 0;  // odometry links left out (link_gate_chi2)
  std::vector<std::string> references;  // the references whose phases pinned it
  std::vector<std::pair<std::string, double>> rejected;  // left out by their phase RMS (rad) on the refined path
  double rms_before = 0.0, rms_after = 0.0;  // rad, phase residual of the references' reads
  int iterations = 0;
  double prior_std_xy = 0.0;  // m, the prior toward the input it had
};

/// Refines `input` on the reference tags' unwrapped phases: knots every
/// knot_spacing_m of travel (X_j, unknown), between them the pose hung from
/// both neighbouring knots by `shape`'s local increments (the odometry, whose
/// short-range shape is good) and blended; cost = the references' phase
/// residuals at their surveys (each piece's offset in closed form, the phase
/// model of rfid/pose_fit) + the odometry increments between knots weighted
/// by `noise` + a weak prior toward `input`. Levenberg-Marquardt on the
/// sparse normal equations. References in `excluded` take no part (the
/// correction's outliers: a tag moved after its survey).
RefinedTrajectory refine_trajectory(const core::Trajectory& input, const core::Trajectory& shape,
                                    const std::vector<core::RfidRead>& reads, const core::AntennaMounts& mounts,
                                    const core::TagMap& tags, const OdometryNoiseModel& noise,
                                    const RefinementOptions& options, const std::set<std::string>& excluded = {});

/// The refinement's honest score: the references split into folds, each
/// fold's references localized from a refinement without them, compared
/// with their surveys (with as many folds as references: leave-one-out).
struct HeldOutScore {
  std::size_t n = 0, folds = 0;
  double raw_m = 0.0;      // the same references localized from the input trajectory
  double refined_m = 0.0;  // from the refinements without them
  std::map<std::string, double> refined_by_epc;  // each scored reference's error, m
  // The local correction's leave-one-out over the same references (those
  // both scored), the figure the refined path is chosen against; NaN when
  // none is in both.
  double local_m = std::numeric_limits<double>::quiet_NaN();
};

/// The trajectory correction of one trajectory: its refinement, the tags
/// localized from the refined path, and the held-out score.
struct TrajectoryCorrection {
  RefinedTrajectory refinement;
  // The refined path's targets are the correction's only where the held-out
  // score says it predicts the references better than the local correction
  // does (its leave-one-out); otherwise the local correction, and why.
  bool used = false;
  std::string reason;
  std::map<std::string, Eigen::Vector3d> corrected;  // located targets, from the refined path
  std::optional<HeldOutScore> held_out;
  double seconds = 0.0;  // all of it
  double refine_seconds = 0.0, locate_seconds = 0.0, held_out_seconds = 0.0;
};

}  // namespace relock::correction
