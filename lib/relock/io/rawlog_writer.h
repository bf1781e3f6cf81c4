#pragma once

#include <cmath>
#include <cstddef>
#include <memory>
#include <string>

#include "relock/core/ini_section.h"
#include "relock/core/odometry.h"

namespace mrpt::obs {
class CObservation;
}

namespace relock::io {

/// The first line of the note RawlogWriter::set_note() stores (MRPT does
/// not serialize a comment's sensor label, so the text marks itself).
inline constexpr const char* kNoteMarker = "# relock_note (docs/FORMATS.md)\n";

enum class RawlogFormat {
  kObservationsOnly,     // a flat sequence of observations (CObservationOdometry for odometry)
  kActionsObservations,  // CActionCollection / CSensoryFrame pairs (CActionRobotMovement2D)
};

/// [motion_model]: the odometry noise written into each action of the
/// actions-observations format (MRPT's CActionRobotMovement2D). MRPT's SLAM
/// apps (rbpf-slam) draw their motion proposal from it and have no setting
/// of their own; relock reads only the odometry increments. The defaults
/// are for real wheeled robots (measured on MIT CSAIL, docs/BENCHMARKS.md);
/// MRPT's own defaults (a1 0.01, a2 0.001, a3 1, a4 0.05, min_std_xy 0.01,
/// min_std_yaw_deg 0.2) are far tighter than real wheel odometry.
struct MotionModelOptions {
  std::string model = "gaussian";  // gaussian | thrun
  // gaussian, per action of travel d (m) and turn |dyaw| (deg):
  //   std_xy = min_std_xy + a1 d + a2 |dyaw|,  std_yaw = min_std_yaw + a3 d + a4 |dyaw|
  double a1 = 0.10;         // m per m travelled
  double a2 = 0.002;        // m per deg turned
  double a3 = 5.0;          // deg per m travelled
  double a4 = 0.10;         // deg per deg turned
  double min_std_xy = 0.02;  // m
  double min_std_yaw = 1.0 * M_PI / 180;  // rad
  // thrun (Thrun et al., sample_motion_model_odometry; MRPT's defaults):
  double thrun_a1 = 0.05;    // rotation std per rotation (deg per deg)
  double thrun_a2 = 4.0;     // rotation std per translation (deg per m)
  double thrun_a3 = 0.01;    // translation std per translation (m per m)
  double thrun_a4 = 0.0001;  // translation std per rotation (m per deg)
  double thrun_std_xy = 0.001;             // m, added
  double thrun_std_yaw = 0.05 * M_PI / 180;  // rad, added
  unsigned thrun_samples = 300;            // particles stored per action

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// How the actions-observations format is written.
struct ActionOptions {
  MotionModelOptions motion;
  /// One step (action + sensory frame) per observation frame, as MRPT's SLAM
  /// apps expect: odometry samples without an observation after them are
  /// merged into the next action, and the odometry is interpolated at each
  /// scan's time (see write_rawlog). Off: every odometry sample is a step.
  bool one_step_per_frame = false;
};

/// Writes an MRPT rawlog, gzip-compressed as MRPT's tools write them, in
/// either format. Entries must be added in time order. The file appears
/// only on close(), complete; a writer destroyed before close() leaves
/// nothing behind.
class RawlogWriter {
 public:
  RawlogWriter(const std::string& path, RawlogFormat format, int compression_level = 1,
               const ActionOptions& actions = {});
  ~RawlogWriter();
  RawlogWriter(const RawlogWriter&) = delete;
  RawlogWriter& operator=(const RawlogWriter&) = delete;

  /// Odometry as an accumulated pose (and wheel travel, when known).
  void add_odometry(const core::OdometrySample& sample, const std::string& label = "ODOMETRY");
  /// Odometry the caller interpolated (counted in the note's [actions]).
  void add_interpolated_odometry(const core::OdometrySample& sample, const std::string& label = "ODOMETRY");
  /// Any observation (scans, RFID phase reads, ...); its timestamp must be set.
  void add_observation(const std::shared_ptr<mrpt::obs::CObservation>& obs);
  /// Text stored in the rawlog as a CObservationComment whose text starts
  /// with kNoteMarker, written at close() (in the last sensory frame of the
  /// actions-observations format, where MRPT's apps ignore it); the writer
  /// adds its own `[actions]` section. docs/FORMATS.md.
  void set_note(const std::string& text);
  /// Actions written, and odometry samples merged into a later action.
  std::size_t actions_written() const;
  std::size_t steps_merged() const;
  std::size_t odometry_interpolated() const;
  /// Odometry samples after the last observation frame, left out with
  /// ActionOptions::one_step_per_frame (known after close()).
  std::size_t trailing_odometry_dropped() const;
  /// Finishes the file and moves it into place.
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relock::io
