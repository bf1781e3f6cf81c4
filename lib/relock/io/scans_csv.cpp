#include "relock/io/scans_csv.h"

#include <mrpt/config/CConfigFileBase.h>

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "relock/core/error.h"
#include "relock/core/ini_section.h"
#include "relock/core/ini_file.h"
#include "relock/io/csv.h"

namespace relock::io {

std::vector<ScanRow> read_scans_csv(const std::string& path) {
  CsvReader csv(path);
  const auto c_t = csv.column("t"), c_min = csv.column("angle_min_rad"), c_step = csv.column("angle_step_rad"),
             c_max = csv.column("max_range_m"), c_r = csv.column("ranges");
  std::vector<ScanRow> scans;
  while (csv.next_row()) {
    ScanRow s;
    s.t = csv.number(c_t);
    s.angle_min = csv.number(c_min);
    s.angle_step = csv.number(c_step);
    s.max_range = csv.number(c_max);
    if (!(s.max_range > 0.0)) csv.fail("max_range_m must be positive");
    if (!(s.angle_step != 0.0)) csv.fail("angle_step_rad must not be 0");
    std::istringstream is(csv.field(c_r));
    for (std::string w; is >> w;) {
      double r;
      try {
        r = core::parse_double(w);
      } catch (const std::invalid_argument&) {
        csv.fail("ranges: '" + w + "' is not a number");
      }
      if (r < 0.0) csv.fail("ranges: negative range " + w);
      // Stored as a float: beyond its range it would become infinite.
      if (r > std::numeric_limits<float>::max()) csv.fail("ranges: " + w + " is beyond a float's range");
      s.ranges.push_back(static_cast<float>(r));
    }
    if (s.ranges.size() < 2) csv.fail("a scan needs at least 2 rays");
    if (std::abs(s.angle_step) * (s.ranges.size() - 1) > 2.0 * M_PI + 1e-6)
      csv.fail("the rays span more than 360 degrees");
    if (!scans.empty() && s.t < scans.back().t) csv.fail("time goes backwards");
    // One file is one lidar: a row with another ray count is a cut line (or another sensor).
    if (!scans.empty() && s.ranges.size() != scans.front().ranges.size())
      csv.fail(std::to_string(s.ranges.size()) + " rays where the first row has " +
               std::to_string(scans.front().ranges.size()) + " (a cut row, or two lidars in one file)");
    scans.push_back(std::move(s));
  }
  return scans;
}

void write_scans_csv(const std::string& path, const std::vector<ScanRow>& scans) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "t,angle_min_rad,angle_step_rad,max_range_m,ranges\n";
    for (const auto& s : scans) {
      out << exact_decimal(s.t) << ',' << exact_decimal(s.angle_min) << ',' << exact_decimal(s.angle_step) << ','
          << exact_decimal(s.max_range) << ',';
      for (std::size_t i = 0; i < s.ranges.size(); ++i) out << (i ? " " : "") << exact_decimal(s.ranges[i]);
      out << '\n';
    }
  });
}

namespace {
core::IniSection bind_lidar(LidarMount& m) {
  core::IniSection s("lidar");
  s.add("x", m.x, "m, robot frame").add("y", m.y, "m, robot frame").add("z", m.z, "m above the floor");
  s.add_degrees("yaw_deg", m.yaw, "heading of the scan's zero angle relative to the robot's x axis");
  return s;
}
}  // namespace

LidarMount read_lidar_ini(const std::string& path) {
  const auto file = core::read_ini_file(path);
  const auto& cfg = *file;
  core::require_known_sections(cfg, {"lidar"}, path);
  LidarMount m;
  bind_lidar(m).load(cfg, path);
  return m;
}

void write_lidar_ini(const std::string& path, const LidarMount& mount) {
  LidarMount m = mount;
  write_file_atomically(path, [&](std::ostream& out) { bind_lidar(m).save(out); });
}

}  // namespace relock::io
