#pragma once

#include <cstddef>
#include <map>
#include <string>

#include "relock/core/trajectory.h"
#include "relock/io/rawlog_reader.h"

namespace relock::tracking {

/// What a tracker noticed on its input: counts behind warnings, never fatal.
struct TrackerReport {
  std::map<std::string, std::size_t> warnings;  // e.g. "scan with no valid ray" -> 3
  std::size_t updates = 0;                       // sensor updates applied
  std::size_t relocalizations = 0;               // lost and found: particles injected
  double seconds = 0.0;                          // processing time
};

/// Whether an odometry sample at `t` moves time on from `last_t` (then
/// updated); one that does not is counted in `report` and is to be skipped,
/// and a jump of over 1 s is counted.
inline bool odometry_time_advances(double t, double& last_t, TrackerReport& report) {
  if (!(t > last_t)) {
    report.warnings["odometry time not increasing"]++;
    return false;
  }
  if (last_t > -1e300 && t - last_t > 1.0) report.warnings["odometry time jumps over 1 s"]++;
  last_t = t;
  return true;
}

/// A tracker is fed the recording's time-ordered events and keeps a timed
/// trajectory of robot poses in the map frame. Odometry-only, lidar-only,
/// RFID-only and fused tracking are all Trackers, run side by side.
class Tracker {
 public:
  virtual ~Tracker() = default;
  virtual std::string name() const = 0;
  virtual void process(const io::RawlogEvent& event) = 0;
  /// The recording has ended: a tracker that chooses among whole
  /// trajectories (the ISAR-SAR loop) does it now. Called once, after the
  /// last event.
  virtual void finish() {}
  virtual const core::Trajectory& trajectory() const = 0;
  virtual const TrackerReport& report() const = 0;
};

}  // namespace relock::tracking
