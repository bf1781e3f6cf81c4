#include "relock/io/rawlog_reader.h"

#include <mrpt/io/CFileGZInputStream.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CObservationComment.h>
#include <mrpt/obs/CObservationOdometry.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/serialization/CArchive.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>

#include "relock/core/error.h"
#include "relock/core/interrupt.h"
#include "relock/io/csv.h"
#include "relock/io/observation_rfid_phase.h"
#include "relock/io/rawlog_writer.h"

namespace relock::io {

double event_time(const RawlogEvent& e) {
  return std::visit(
      [](const auto& ev) {
        using T = std::decay_t<decltype(ev)>;
        if constexpr (std::is_same_v<T, OdometryEvent>)
          return ev.sample.t;
        else
          return ev.t;
      },
      e);
}

std::string RawlogStats::format() const {
  const bool ao = action_entries + sensory_frame_entries > 0;
  const bool oo = observation_entries > 0;
  if (ao && oo) return "mixed";
  if (ao) return "actions-observations";
  if (oo) return "observations-only";
  return "empty";
}

namespace {

// The uncompressed size of a rawlog: a gzip member ends with it modulo
// 2^32 (RFC 1952, ISIZE); a plain file is its own size. 0 when unknown.
uint64_t stream_size(const std::string& path) {
  std::error_code ec;
  const uint64_t bytes = std::filesystem::file_size(path, ec);
  if (ec) return 0;
  std::ifstream in(path, std::ios::binary);
  unsigned char magic[2] = {0, 0};
  in.read(reinterpret_cast<char*>(magic), 2);
  if (!in || magic[0] != 0x1f || magic[1] != 0x8b) return bytes;
  if (bytes < 18) return 0;
  unsigned char trailer[4];
  in.seekg(static_cast<std::streamoff>(bytes - 4));
  in.read(reinterpret_cast<char*>(trailer), 4);
  if (!in) return 0;
  return uint64_t(trailer[0]) | uint64_t(trailer[1]) << 8 | uint64_t(trailer[2]) << 16 | uint64_t(trailer[3]) << 24;
}

bool valid(mrpt::system::TTimeStamp ts) { return ts != mrpt::system::TTimeStamp(); }

// NaN for a missing timestamp, resolved in read_entry().
double seconds(mrpt::system::TTimeStamp ts) {
  return valid(ts) ? mrpt::Clock::toDouble(ts) : std::numeric_limits<double>::quiet_NaN();
}

void set_time(RawlogEvent& e, double t) {
  std::visit(
      [t](auto& ev) {
        using T = std::decay_t<decltype(ev)>;
        if constexpr (std::is_same_v<T, OdometryEvent>)
          ev.sample.t = t;
        else
          ev.t = t;
      },
      e);
}

}  // namespace

struct RawlogReader::Impl {
  std::string path;
  uint64_t size = 0;  // of the uncompressed stream (mod 2^32 for gzip); 0: unknown
  mrpt::io::CFileGZInputStream file;
  mrpt::serialization::CArchive::UniquePtr archive;
  RawlogStats stats;
  std::deque<RawlogEvent> pending;
  std::vector<RawlogEvent> untimed;  // waiting for the next valid timestamp
  // The actions-observations format carries odometry as increments.
  mrpt::poses::CPose2D odometry_pose;
  bool last_was_action = false;
  double last_odo_t = -1e300, last_scan_t = -1e300, last_rfid_t = -1e300;

  void note_time(mrpt::system::TTimeStamp ts) {
    if (!valid(ts)) return;
    const double t = seconds(ts);
    if (!stats.has_time) {
      stats.first_time = stats.last_time = t;
      stats.has_time = true;
    }
    stats.first_time = std::min(stats.first_time, t);
    stats.last_time = std::max(stats.last_time, t);
  }

  void check_order(double t, double& last) {
    if (t < last) ++stats.time_regressions;
    last = std::max(last, t);
  }

  void observation(const mrpt::obs::CObservation::Ptr& obs, std::vector<RawlogEvent>& out) {
    stats.per_class[obs->GetRuntimeClass()->className]++;
    const auto* comment = dynamic_cast<const mrpt::obs::CObservationComment*>(obs.get());
    const bool is_note = comment && comment->text.rfind(kNoteMarker, 0) == 0;
    // MRPT does not store a comment's label: name relock's note for what it is.
    stats.per_label[is_note ? "(relock import note)" : obs->sensorLabel]++;
    note_time(obs->timestamp);
    const double t = seconds(obs->timestamp);
    if (auto scan = std::dynamic_pointer_cast<mrpt::obs::CObservation2DRangeScan>(obs)) {
      out.push_back(ScanEvent{t, scan});
    } else if (auto odo = std::dynamic_pointer_cast<mrpt::obs::CObservationOdometry>(obs)) {
      OdometryEvent e;
      e.sample.t = t;
      e.sample.pose = {odo->odometry.x(), odo->odometry.y(), odo->odometry.phi()};
      e.label = odo->sensorLabel;
      out.push_back(e);
    } else if (auto rfid = std::dynamic_pointer_cast<CObservationRFIDPhase>(obs)) {
      RfidEvent e;
      e.t = t;
      e.label = rfid->sensorLabel;
      for (const auto& r : rfid->reads) {
        note_time(r.timestamp);
        e.reads.push_back({valid(r.timestamp) ? seconds(r.timestamp) : t, r.epc, r.antenna_port,
                           r.phase, r.rssi, r.freq});
      }
      for (const auto& a : rfid->antennas)
        e.antennas.push_back({a.port, a.pose_on_robot.x(), a.pose_on_robot.y(), a.pose_on_robot.z(),
                              a.pose_on_robot.yaw(), a.beam_width});
      out.push_back(std::move(e));
    } else if (is_note) {
      stats.notes.push_back(comment->text);
    } else {
      stats.skipped[obs->GetRuntimeClass()->className]++;
    }
  }

  void action(const mrpt::obs::CActionCollection& acts, std::vector<RawlogEvent>& out) {
    for (const auto& a : acts) {
      stats.per_class[a->GetRuntimeClass()->className]++;
      note_time(a->timestamp);
      if (auto mv = std::dynamic_pointer_cast<mrpt::obs::CActionRobotMovement2D>(a.get_ptr())) {
        odometry_pose = odometry_pose + mv->rawOdometryIncrementReading;
        OdometryEvent e;
        e.sample.t = seconds(mv->timestamp);
        e.sample.pose = {odometry_pose.x(), odometry_pose.y(), odometry_pose.phi()};
        out.push_back(e);
      } else {
        stats.skipped[a->GetRuntimeClass()->className]++;
      }
    }
  }

  [[noreturn]] void fail(const std::string& what, uint64_t offset) {
    throw Error(path + ": " + what + " at entry " + std::to_string(stats.entries + 1) +
                " (uncompressed byte " + std::to_string(offset) + ")");
  }

  // Reads one top-level object; false at a clean end of file.
  bool read_entry() {
    const uint64_t start = file.getPosition();
    mrpt::serialization::CSerializable::Ptr obj;
    try {
      obj = archive->ReadObject();
    } catch (const mrpt::serialization::CExceptionEOF&) {
      if (file.getPosition() == start) return false;
      fail("truncated file: it ends inside an object", start);
    } catch (const std::exception& e) {
      if (file.checkEOF()) fail("truncated file: it ends inside an object", start);
      fail("corrupt entry or unregistered class (" + concise_message(e) + ")", start);
    }
    if (!obj) fail("corrupt entry (null object)", start);
    ++stats.entries;
    std::vector<RawlogEvent> events;
    const bool this_is_action = static_cast<bool>(std::dynamic_pointer_cast<mrpt::obs::CActionCollection>(obj));
    if (auto acts = std::dynamic_pointer_cast<mrpt::obs::CActionCollection>(obj)) {
      ++stats.action_entries;
      action(*acts, events);
    } else if (auto sf = std::dynamic_pointer_cast<mrpt::obs::CSensoryFrame>(obj)) {
      ++stats.sensory_frame_entries;
      if (!last_was_action) ++stats.unpaired_sensory_frames;
      for (const auto& o : *sf) observation(o, events);
    } else if (auto obs = std::dynamic_pointer_cast<mrpt::obs::CObservation>(obj)) {
      ++stats.observation_entries;
      observation(obs, events);
    } else {
      stats.per_class[obj->GetRuntimeClass()->className]++;
      stats.skipped[obj->GetRuntimeClass()->className]++;
    }
    last_was_action = this_is_action;
    // An entry without a timestamp (MRPT's first action often has none) takes
    // the latest time seen before it, or else the next one seen after it.
    for (auto it = events.begin(); it != events.end();) {
      if (!std::isnan(event_time(*it))) {
        ++it;
        continue;
      }
      ++stats.untimed_events;
      if (stats.has_time) {
        set_time(*it, stats.last_time);
        ++it;
      } else {
        untimed.push_back(std::move(*it));
        it = events.erase(it);
      }
    }
    if (!untimed.empty() && stats.has_time) {
      for (auto& u : untimed) set_time(u, stats.first_time);
      events.insert(events.begin(), std::make_move_iterator(untimed.begin()), std::make_move_iterator(untimed.end()));
      untimed.clear();
    }
    // Sensory frames group observations of slightly different times.
    std::stable_sort(events.begin(), events.end(), [](const RawlogEvent& a, const RawlogEvent& b) {
      return event_time(a) < event_time(b);
    });
    for (auto& e : events) {
      if (std::holds_alternative<OdometryEvent>(e))
        check_order(event_time(e), last_odo_t);
      else if (std::holds_alternative<ScanEvent>(e))
        check_order(event_time(e), last_scan_t);
      else
        check_order(event_time(e), last_rfid_t);
      pending.push_back(std::move(e));
    }
    return true;
  }
};

RawlogReader::RawlogReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  register_mrpt_classes();
  require_readable_file(path);
  impl_->path = path;
  impl_->size = stream_size(path);
  if (!impl_->file.open(path)) throw Error(path + ": cannot open as a rawlog");
  impl_->archive = mrpt::serialization::archiveUniquePtrFrom(impl_->file);
}

RawlogReader::~RawlogReader() = default;

bool RawlogReader::next(RawlogEvent& event) {
  throw_if_interrupted();
  while (impl_->pending.empty())
    if (!impl_->read_entry()) {
      if (!impl_->untimed.empty())
        throw Error(impl_->path + ": no entry has a valid timestamp");
      return false;
    }
  event = std::move(impl_->pending.front());
  impl_->pending.pop_front();
  return true;
}

const RawlogStats& RawlogReader::stats() const { return impl_->stats; }
const std::string& RawlogReader::path() const { return impl_->path; }

double RawlogReader::fraction_read() const {
  if (impl_->size == 0) return std::numeric_limits<double>::quiet_NaN();
  const uint64_t pos = impl_->file.getPosition();
  // Past 4 GiB the trailer wraps: the size is the smallest one congruent
  // to it that is not behind the position.
  uint64_t size = impl_->size;
  while (size < pos) size += uint64_t(1) << 32;
  return static_cast<double>(pos) / static_cast<double>(size);
}

}  // namespace relock::io
