#pragma once

#include <cstddef>
#include <string>

#include "relock/io/csv_recording.h"

namespace relock::io {

/// How `relock import --carmen` reads a CARMEN log.
struct CarmenOptions {
  /// Ranges at or above this (m) mean "no return" and are dropped. 0: the
  /// log says it, in this order: the ROBOTLASER1 line's maximum_range, a
  /// front-laser maximum-range PARAM line, or a single largest value that
  /// many readings repeat exactly (a sensor's no-return mark).
  double no_return_m = 0.0;
  /// Stamps may go back by up to this much (s) within a stream and are
  /// then put in order; a stamp further back is an error naming its line.
  double reorder_window_s = 3.0;
  /// Where the odometry comes from: "flaser" (the laser lines' odometry
  /// pose, one per scan) or "odom" (the ODOM lines).
  std::string odometry = "flaser";

  void validate() const;  // throws relock::Error naming the option
};

/// What the import found and did, for `relock info` (written into the
/// rawlog as the `[import]` section of its import note, docs/FORMATS.md).
struct CarmenReport {
  std::string source;
  std::string laser_lines;       // "FLASER" or "ROBOTLASER1"
  std::string odometry;          // as CarmenOptions::odometry
  double no_return_m = 0.0;      // 0: none found, only ranges <= 0 dropped
  std::string no_return_from;    // "option", "ROBOTLASER1", "PARAM <name>", "readings", "none"
  std::size_t no_return_readings = 0;  // readings dropped as no return
  std::size_t scans_reordered = 0;     // scans older than an earlier scan line, put in order
  std::size_t odometry_reordered = 0;  // the same for the odometry lines used
  double largest_step_back_s = 0.0;    // the largest of those steps back
  std::size_t duplicate_stamps = 0;    // lines of a stream with a stamp already seen: dropped
  std::size_t lines_ignored = 0;       // laser or odometry lines of the source not used
  double reorder_window_s = 0.0;

  /// The `[import]` section as `.ini` text.
  std::string ini() const;
};

/// Reads a CARMEN log (`.clf`, or gzip-compressed `.clf.gz`). Scans come
/// from FLASER lines (180 degrees, beam i at -90 + i 180/(n-1) degrees) or
/// ROBOTLASER1 lines (their own start angle and resolution; preferred when a
/// log holds both); odometry from the laser lines' odometry pose or from
/// ODOM lines (`options.odometry`). Times are the messages' ipc_timestamp,
/// kept as they are (MRPT's carmen2rawlog stamps with the conversion time
/// instead). The laser's mount is the offset between a laser line's laser
/// pose and its odometry pose. Comment (`#`), PARAM and other lines are
/// skipped. Throws relock::Error naming the file and line.
CsvRecording read_carmen(const std::string& path, const CarmenOptions& options = {},
                         CarmenReport* report = nullptr);

}  // namespace relock::io
