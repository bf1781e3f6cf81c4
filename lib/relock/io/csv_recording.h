#pragma once

#include <string>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/odometry.h"
#include "relock/core/rfid_read.h"
#include "relock/io/rawlog_writer.h"
#include "relock/io/scans_csv.h"

namespace relock::io {

/// A recording as the CSV files of docs/FORMATS.md hold it; what `relock
/// import` turns into a rawlog and `relock export` gets back out of one.
struct CsvRecording {
  std::vector<core::OdometrySample> odometry;
  std::vector<core::RfidRead> reads;
  std::vector<ScanRow> scans;
  core::AntennaMounts antennas;
  LidarMount lidar;
};

/// What write_rawlog() wrote (the actions-observations format).
struct WrittenCounts {
  std::size_t actions = 0;
  std::size_t steps_merged = 0;           // odometry samples merged into a later action
  std::size_t odometry_interpolated = 0;  // samples added at scan times (ActionOptions::one_step_per_frame)
  std::size_t trailing_odometry_dropped = 0;  // after the last observation (one_step_per_frame)
};

/// Writes a rawlog with all streams merged in time order. RFID reads whose
/// times lie within `rfid_report_s` of the report's first read form one
/// CObservationRFIDPhase, which carries the antenna mounts. With
/// `actions.one_step_per_frame` (actions-observations format), each scan's
/// action ends at the odometry interpolated at the scan's time. `note`, when
/// not empty, is stored as the rawlog's note (RawlogWriter::set_note).
WrittenCounts write_rawlog(const CsvRecording& rec, const std::string& path, RawlogFormat format,
                           double rfid_report_s = 0.05, int compression_level = 1, const ActionOptions& actions = {},
                           const std::string& note = {});

/// Reads every odometry, scan and RFID event of a rawlog. Scan angles are
/// expressed in the robot frame (lidar yaw 0), the lidar position taken from
/// the first scan's mount.
CsvRecording read_recording(const std::string& rawlog_path);

/// Writes odo.csv, reads.csv, and where there is data scans.csv + lidar.ini
/// and antennas.ini, into `dir`.
void write_csv_files(const CsvRecording& rec, const std::string& dir);

}  // namespace relock::io
