#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "relock/core/ini_section.h"
#include "relock/core/trajectory.h"
#include "relock/correction/trajectory_refinement.h"
#include "relock/rfid/tag_localization.h"

namespace relock::correction {

/// [correction]: reference-tag drift correction of the target estimates.
struct CorrectionOptions {
  // mean | local | trajectory: the one error_corrected_m reports; none: no correction
  std::string method = "trajectory";
  bool enabled() const { return method != "none"; }
  double radius_m = 2.0;         // local: weight exp(-d^2 / 2 r^2) by distance between estimates
  double path_scale_m = 3.0;     // local: and exp(-ds^2 / 2 s^2) by distance along the path
  double prior_weight = 0.05;    // local: the mean error's weight, where no reference is near
  double outlier_m = 0.4;        // a reference whose error differs this much from its neighbours' is left out
  RefinementOptions refine;      // trajectory: refine_* keys
  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// One located reference tag: where it was surveyed, where the trajectory
/// put it, and where along the path the robot passed it.
struct ReferenceError {
  std::string epc;
  Eigen::Vector3d surveyed = Eigen::Vector3d::Zero();
  Eigen::Vector3d estimated = Eigen::Vector3d::Zero();
  double path_s = 0.0;  // arclength of the trajectory's closest approach, m
  Eigen::Vector3d error() const { return estimated - surveyed; }
};

/// A located reference's error (estimate - survey; an assumed height is no
/// error), without its path position; nullopt for a target or a tag not located.
std::optional<ReferenceError> reference_error(const rfid::TagResult& result);

/// Leave-one-out over the references: each one corrected by the others and
/// compared with its survey; the measure of the correction on data without
/// target ground truth.
struct LeaveOneOut {
  std::size_t n = 0;
  double raw_m = 0.0, mean_m = 0.0, local_m = 0.0;  // mean error of the held-out references
  std::map<std::string, double> local_by_epc;         // each reference's held-out local error, m
};

/// A reference left out of the correction: its error disagrees with what
/// the others predict for it (a tag moved after its survey, a wrong survey).
struct RejectedReference {
  ReferenceError reference;
  double residual_m = 0.0;  // |its error - the local correction of the others at it|
};

struct CorrectionResult {
  std::vector<ReferenceError> references;  // the ones the correction uses
  std::vector<RejectedReference> rejected;
  Eigen::Vector3d mean_error = Eigen::Vector3d::Zero();
  /// The local field's rotation prior (m², see correct_drift); infinite:
  /// the field is a constant around each estimate (a weighted mean).
  double rotation_prior_m2 = std::numeric_limits<double>::infinity();
  bool local_rotation() const { return std::isfinite(rotation_prior_m2); }
  std::map<std::string, Eigen::Vector3d> mean_corrected, local_corrected;  // per located tag (targets and references)
  std::optional<TrajectoryCorrection> trajectory;  // method = trajectory (correct_trajectory)
  bool refined() const { return trajectory && trajectory->used; }
  /// The estimates of one correction: "mean", "local" or "trajectory" (the
  /// local one where the trajectory was not refined).
  const std::map<std::string, Eigen::Vector3d>& corrected(const std::string& method) const {
    if (method == "trajectory" && refined()) return trajectory->corrected;
    return method == "mean" ? mean_corrected : local_corrected;
  }
  std::optional<LeaveOneOut> leave_one_out;  // needs at least 2 references
};

/// Trajectory error is local, not global: the published correction
/// subtracts the mean reference error from every target ("Phase ReLock",
/// IV-D); the local one subtracts the errors of the references near the
/// target in space and along the path, weighted by both distances and
/// shrunk towards the mean where none is near: a constant field around the
/// target, or, where the references' leave-one-out shows it predicts
/// better, a translation plus a rotation about the target (a heading
/// drift). Only located (reliable)
/// references count; nullopt when there is none. With 3 or more, the one
/// whose error differs most from the others' local correction at it, by
/// more than outlier_m, is left out, and so on until none does: trajectory
/// error is smooth along the path, a moved tag's is not.
std::optional<CorrectionResult> correct_drift(const std::vector<rfid::TagResult>& results,
                                              const core::Trajectory& trajectory, const CorrectionOptions& options);

/// method = trajectory: refines `trajectory` on the reference phases
/// (refine_trajectory; `shape`: the odometry, whose local increments it
/// keeps), without the references `drift` left out, and localizes every target
/// from the refined path; the held-out score refits without each fold.
TrajectoryCorrection correct_trajectory(const CorrectionResult& drift, const core::Trajectory& trajectory,
                                        const core::Trajectory& shape, const std::vector<core::RfidRead>& reads,
                                        const core::AntennaMounts& mounts, const core::TagMap& tags,
                                        const OdometryNoiseModel& noise, const CorrectionOptions& options,
                                        const rfid::TagLocalizationOptions& localization,
                                        const std::vector<rfid::TagResult>& results);

/// Arclength of the trajectory's point closest (in the plane) to `p`.
double path_position(const core::Trajectory& trajectory, const Eigen::Vector2d& p);

}  // namespace relock::correction
