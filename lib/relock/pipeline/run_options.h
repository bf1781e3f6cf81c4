#pragma once

#include <string>
#include <vector>

#include "relock/core/ini_section.h"
#include "relock/core/pose.h"
#include "relock/correction/drift_correction.h"
#include "relock/tracking/filter_options.h"
#include "relock/rfid/isar_sar.h"
#include "relock/tracking/fusion_options.h"
#include "relock/tracking/rfid_tracker.h"

namespace relock::pipeline {

/// [input]: what a run reads. Paths are relative to the .ini file's folder
/// and stored resolved.
struct InputOptions {
  std::string rawlog;
  std::string map;
  std::string tags;
  std::string antennas;      // optional when the rawlog carries the mounts
  std::string ground_truth;  // optional; default <rawlog>.gt.tum if present
  std::string initial_pose = "global";  // "x y yaw_deg" or "global"
  double max_map_cells = 5e7;           // a larger map is refused before it is allocated (io::kDefaultMaxMapCells)
  double max_odometry_speed = 3.0;      // m/s: an odometry step faster than this is a jump, removed and counted
  double sensor_gap_s = 2.0;            // s: a sensor silent this long is a gap in summary.json "recording"

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
  /// The initial pose, or false for a global (unknown) start.
  bool parse_initial_pose(core::Pose2D& out) const;
};

/// [trackers]
struct TrackerOptions {
  std::vector<std::string> enabled{"odometry", "lidar", "rfid", "fused"};
  // m: a map-based track (lidar, fused) whose median distance from the RFID
  // tracker's accepted segment poses exceeds this disagrees with the
  // reference-tag survey (summary.json "agreement"). Both sides are good to
  // a few cm where they work (docs/BENCHMARKS.md): 0.25 m is several times
  // their combined error, and half the smallest map shift worth a warning.
  double map_agreement_m = 0.25;
  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};


/// [tags]
struct TagOptions {
  std::string method = "relock";  // relock | holographic | fingerprint
  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// [run]: how the run uses the machine, never what it computes (the same
/// outputs with any number of threads).
struct ExecutionOptions {
  unsigned threads = 0;  // trackers, tag localization and figures at once; 0: the machine's hardware concurrency
  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// The configuration of `relock run`.
struct RunOptions {
  InputOptions input;
  TrackerOptions trackers;
  tracking::FilterOptions filter;
  tracking::RfidTrackingOptions rfid;  // [segment], [window], [global_start]
  tracking::FusionOptions fusion;      // [fusion]
  rfid::IsarOptions isar;              // [isar]
  TagOptions tags;
  correction::CorrectionOptions correction;  // [correction]
  ExecutionOptions execution;                // [run]

  /// Loads `path`, applying `overrides` ("Section.key=value") on top, resolves
  /// relative paths against the file's folder and validates everything: one
  /// place, one relock::Error naming the file, section and key.
  static RunOptions load(const std::string& path, const std::vector<std::string>& overrides = {});
  /// Writes the effective configuration (a file `load` reads back to the same options).
  void save(const std::string& path) const;
  void validate(const std::string& source) const;
};

}  // namespace relock::pipeline
