#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/odometry.h"
#include "relock/core/rfid_read.h"

namespace mrpt::obs {
class CObservation2DRangeScan;
}

namespace relock::io {

struct OdometryEvent {
  core::OdometrySample sample;  // pose accumulated in the odometry frame
  std::string label;
};

struct ScanEvent {
  double t = 0.0;
  std::shared_ptr<const mrpt::obs::CObservation2DRangeScan> scan;
};

struct RfidEvent {
  double t = 0.0;  // the observation's time; each read has its own
  std::vector<core::RfidRead> reads;
  core::AntennaMounts antennas;  // as carried by the observation (may be empty)
  std::string label;
};

using RawlogEvent = std::variant<OdometryEvent, ScanEvent, RfidEvent>;

/// Double time (seconds) of an event.
double event_time(const RawlogEvent& e);

/// What a reader has seen so far.
struct RawlogStats {
  std::size_t entries = 0;  // top-level objects, as `rawlog-edit --info` counts them
  std::size_t action_entries = 0, sensory_frame_entries = 0, observation_entries = 0;
  std::map<std::string, std::size_t> per_class;   // every observation and action class
  std::map<std::string, std::size_t> per_label;   // observations by sensor label
  std::map<std::string, std::size_t> skipped;     // classes relock does not use
  // Sensory frames not preceded by an action collection (MRPT's own tools,
  // pairing actions with frames, skip them; relock reads their observations).
  std::size_t unpaired_sensory_frames = 0;
  std::size_t time_regressions = 0;
  std::size_t untimed_events = 0;  // without a timestamp; given their neighbour's               // events older than their stream's last
  // Texts of the notes relock wrote into the rawlog (RawlogWriter::set_note).
  std::vector<std::string> notes;
  double first_time = 0.0, last_time = 0.0;       // over all timestamps (valid when entries > 0)
  bool has_time = false;

  /// "actions-observations", "observations-only", "mixed" or "empty".
  std::string format() const;
};

/// Streams a rawlog (both formats, plain or gzip-compressed) as time-ordered
/// odometry, scan and RFID events, without loading it whole. Entries of
/// other classes are skipped and counted. A truncated or corrupt file is an
/// error (relock::Error naming the file, the entry and the byte offset),
/// never a silently partial result.
class RawlogReader {
 public:
  explicit RawlogReader(const std::string& path);
  ~RawlogReader();
  RawlogReader(const RawlogReader&) = delete;
  RawlogReader& operator=(const RawlogReader&) = delete;

  /// The next event; false at the (clean) end of the file.
  bool next(RawlogEvent& event);

  const RawlogStats& stats() const;
  const std::string& path() const;

  /// How much of the (uncompressed) stream has been read, in [0, 1]: the
  /// reader's byte position over the stream's size, which a gzip file states
  /// in its trailer (modulo 4 GiB, resolved against the position). NaN when
  /// the size is not known (not a regular file).
  double fraction_read() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relock::io
