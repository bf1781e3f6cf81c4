#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "relock/core/tag.h"
#include "relock/rfid/isar_sar.h"
#include "relock/tracking/rfid_tracker.h"
#include "relock/tracking/tracker.h"

namespace relock::tracking {

/// ISAR-SAR RFID-only tracking (rfid::IsarSar) in the Tracker interface.
/// The method needs a known start: the given one, or, for a global start,
/// the segment estimator's first global fix (rfid::SegmentPoseEstimator with
/// the [segment], [window], [global_start] options), whose placed path then
/// begins the trajectory. The odometry prior's noise is [segment]'s
/// odometry_std_xy / odometry_std_yaw_deg. Until finish() the trajectory is
/// the ISAR-SAR loop's first candidate; finish() makes it the chosen one.
class IsarTracker : public Tracker {
 public:
  /// `mounts` may be empty when the recording carries them.
  IsarTracker(const core::TagMap& tags, core::AntennaMounts mounts, const rfid::IsarOptions& isar,
              const RfidTrackingOptions& rfid, std::optional<core::Pose2D> start);
  std::string name() const override { return "isar"; }
  void process(const io::RawlogEvent& event) override;
  void finish() override;
  const core::Trajectory& trajectory() const override { return traj_; }
  const TrackerReport& report() const override { return report_; }

  const rfid::IsarSar& isar() const { return isar_; }
  /// The global start's counts when the start was unknown (its segment
  /// estimator runs until the first fix), else nullopt.
  const std::optional<rfid::EstimatorCounts>& global_start() const { return global_counts_; }

 private:
  void sync();

  rfid::IsarSar isar_;
  std::unique_ptr<rfid::SegmentPoseEstimator> global_;
  std::optional<rfid::EstimatorCounts> global_counts_;
  std::optional<core::Pose2D> start_;
  std::vector<core::TimedPose2D> prefix_;  // the global fix's path before the ISAR starts
  core::Trajectory traj_;
  TrackerReport report_;
  double last_odo_t_ = -1e300;
  bool finished_ = false;
};

}  // namespace relock::tracking
