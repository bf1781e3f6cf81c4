#include "relock/io/rawlog_info.h"

#include "relock/core/files.h"

#include <mrpt/obs/CObservation2DRangeScan.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <set>

namespace relock::io {

std::string ground_truth_path_for(const std::string& rawlog_path) {
  return strip_suffixes(rawlog_path, {".gz", ".rawlog"}) + ".gt.tum";
}

RawlogInfo summarize_rawlog(const std::string& path, const std::function<void(double)>& progress) {
  RawlogInfo info;
  info.path = path;
  RawlogReader reader(path);
  info.file_bytes = std::filesystem::file_size(path);
  std::optional<core::Pose2D> last_odo;
  double first_scan_t = 0.0, last_scan_t = 0.0;
  std::set<std::string> epcs;
  std::set<double> freqs;
  std::set<int> mounts;
  RawlogEvent ev;
  std::size_t n = 0;
  while (reader.next(ev)) {
    if (progress && ++n % 2048 == 0) progress(reader.fraction_read());
    if (const auto* o = std::get_if<OdometryEvent>(&ev)) {
      ++info.odometry_samples;
      if (last_odo)
        info.odometry_distance_m += std::hypot(o->sample.pose.x - last_odo->x, o->sample.pose.y - last_odo->y);
      last_odo = o->sample.pose;
    } else if (const auto* s = std::get_if<ScanEvent>(&ev)) {
      if (info.scans == 0) {
        first_scan_t = s->t;
        info.scan_rays = s->scan->getScanSize();
        info.scan_fov_deg = s->scan->aperture * 180.0 / M_PI;
        info.scan_max_range_m = s->scan->maxRange;
      }
      last_scan_t = s->t;
      ++info.scans;
      info.scans_per_label[s->scan->sensorLabel]++;
    } else if (const auto* r = std::get_if<RfidEvent>(&ev)) {
      ++info.rfid_observations;
      info.rfid_reads += r->reads.size();
      for (const auto& read : r->reads) {
        info.reads_per_antenna[read.antenna]++;
        epcs.insert(read.epc);
        freqs.insert(read.freq);
      }
      for (const auto& a : r->antennas) mounts.insert(a.port);
    }
  }
  info.stats = reader.stats();
  info.duration_s = info.stats.has_time ? info.stats.last_time - info.stats.first_time : 0.0;
  if (info.scans > 1 && last_scan_t > first_scan_t)
    info.scan_rate_hz = (info.scans - 1) / (last_scan_t - first_scan_t);
  info.distinct_epcs = epcs.size();
  info.distinct_frequencies = freqs.size();
  info.antenna_mounts = mounts.size();
  const std::string gt = ground_truth_path_for(path);
  if (std::filesystem::exists(gt)) info.ground_truth = gt;
  if (progress) progress(1.0);
  return info;
}

}  // namespace relock::io
