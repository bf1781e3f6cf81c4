#include "relock/io/csv_recording.h"

#include <mrpt/obs/CObservation2DRangeScan.h>

#include <cmath>
#include <filesystem>

#include "relock/core/error.h"
#include "relock/core/trajectory.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/observation_rfid_phase.h"
#include "relock/io/odometry_csv.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/reads_csv.h"

namespace relock::io {
namespace {

std::shared_ptr<mrpt::obs::CObservation2DRangeScan> to_scan(const ScanRow& row, const LidarMount& mount) {
  auto s = std::make_shared<mrpt::obs::CObservation2DRangeScan>();
  s->timestamp = mrpt::Clock::fromDouble(row.t);
  s->sensorLabel = "LIDAR";
  const std::size_t n = row.ranges.size();
  s->aperture = static_cast<float>(std::abs(row.angle_step) * (n - 1));
  s->rightToLeft = row.angle_step > 0;
  s->maxRange = static_cast<float>(row.max_range);
  // MRPT's rays are symmetric about the sensor's x axis: turn the sensor to
  // the middle ray.
  const double centre = row.angle_min + row.angle_step * (n - 1) / 2.0;
  s->sensorPose = mrpt::poses::CPose3D(mount.x, mount.y, mount.z, mount.yaw + centre, 0, 0);
  s->resizeScan(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float r = row.ranges[i];
    const bool ok = r > 0.0f && r < s->maxRange;
    s->setScanRange(i, ok ? r : 0.0f);
    s->setScanRangeValidity(i, ok);
  }
  return s;
}

ScanRow from_scan(const mrpt::obs::CObservation2DRangeScan& s, double t) {
  ScanRow row;
  row.t = t;
  const std::size_t n = s.getScanSize();
  const double step = n > 1 ? s.aperture / (n - 1) : 0.0;
  row.angle_step = s.rightToLeft ? step : -step;
  row.angle_min = s.sensorPose.yaw() - row.angle_step * (n - 1) / 2.0;
  row.max_range = s.maxRange;
  row.ranges.resize(n);
  for (std::size_t i = 0; i < n; ++i) row.ranges[i] = s.getScanRangeValidity(i) ? s.getScanRange(i) : 0.0f;
  return row;
}

std::shared_ptr<CObservationRFIDPhase> new_report(const core::AntennaMounts& antennas) {
  auto o = std::make_shared<CObservationRFIDPhase>();
  o->sensorLabel = "RFID";
  for (const auto& a : antennas)
    o->antennas.push_back({a.port, mrpt::poses::CPose3D(a.x, a.y, a.z, a.yaw, 0, 0), a.beam_width});
  return o;
}

}  // namespace

WrittenCounts write_rawlog(const CsvRecording& rec, const std::string& path, RawlogFormat format, double rfid_report_s,
                          int compression_level, const ActionOptions& actions, const std::string& note) {
  RawlogWriter w(path, format, compression_level, actions);
  WrittenCounts counts;
  const bool odometry_at_scans = format == RawlogFormat::kActionsObservations && actions.one_step_per_frame;
  std::size_t io = 0, is = 0, ir = 0;
  const double inf = std::numeric_limits<double>::infinity();
  for (;;) {
    const double to = io < rec.odometry.size() ? rec.odometry[io].t : inf;
    const double ts = is < rec.scans.size() ? rec.scans[is].t : inf;
    const double tr = ir < rec.reads.size() ? rec.reads[ir].t : inf;
    if (to == inf && ts == inf && tr == inf) break;
    if (to <= ts && to <= tr) {
      w.add_odometry(rec.odometry[io++]);
    } else if (ts <= tr) {
      // An action ends where its scan was taken: odometry between two samples is interpolated there.
      if (odometry_at_scans && io > 0 && to != inf && rec.odometry[io - 1].t < ts) {
        const auto& lo = rec.odometry[io - 1];
        const auto& hi = rec.odometry[io];
        const core::Trajectory span({{lo.t, lo.pose}, {hi.t, hi.pose}});
        w.add_interpolated_odometry({ts, *span.interpolate(ts)});
      }
      w.add_observation(to_scan(rec.scans[is++], rec.lidar));
    } else {
      auto report = new_report(rec.antennas);
      report->timestamp = mrpt::Clock::fromDouble(tr);
      // A report ends at its window or at the next odometry or scan, so that
      // the rawlog stays time-ordered.
      while (ir < rec.reads.size() && rec.reads[ir].t <= tr + rfid_report_s && rec.reads[ir].t < std::min(to, ts)) {
        const auto& r = rec.reads[ir++];
        report->reads.push_back({mrpt::Clock::fromDouble(r.t), r.epc, r.antenna, r.phase, r.rssi, r.freq});
      }
      w.add_observation(report);
    }
  }
  if (!note.empty()) w.set_note(note);
  w.close();
  counts.actions = w.actions_written();
  counts.steps_merged = w.steps_merged();
  counts.odometry_interpolated = w.odometry_interpolated();
  counts.trailing_odometry_dropped = w.trailing_odometry_dropped();
  return counts;
}

CsvRecording read_recording(const std::string& rawlog_path) {
  CsvRecording rec;
  RawlogReader reader(rawlog_path);
  RawlogEvent ev;
  bool have_lidar = false;
  while (reader.next(ev)) {
    if (const auto* o = std::get_if<OdometryEvent>(&ev)) {
      if (rec.odometry.empty() || o->sample.t > rec.odometry.back().t) rec.odometry.push_back(o->sample);
    } else if (const auto* s = std::get_if<ScanEvent>(&ev)) {
      if (!have_lidar) {
        rec.lidar = {s->scan->sensorPose.x(), s->scan->sensorPose.y(), s->scan->sensorPose.z(), 0.0};
        have_lidar = true;
      }
      rec.scans.push_back(from_scan(*s->scan, s->t));
    } else if (const auto* r = std::get_if<RfidEvent>(&ev)) {
      rec.reads.insert(rec.reads.end(), r->reads.begin(), r->reads.end());
      if (rec.antennas.empty()) rec.antennas = r->antennas;
    }
  }
  std::stable_sort(rec.reads.begin(), rec.reads.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  return rec;
}

void write_csv_files(const CsvRecording& rec, const std::string& dir) {
  std::filesystem::create_directories(dir);
  write_odometry_csv(dir + "/odo.csv", rec.odometry, OdometryCsvKind::kPoses);
  write_reads_csv(dir + "/reads.csv", rec.reads);
  if (!rec.scans.empty()) {
    write_scans_csv(dir + "/scans.csv", rec.scans);
    write_lidar_ini(dir + "/lidar.ini", rec.lidar);
  }
  if (!rec.antennas.empty()) write_antennas_ini(dir + "/antennas.ini", rec.antennas);
}

}  // namespace relock::io
