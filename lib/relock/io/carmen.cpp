#include "relock/io/carmen.h"

#include <mrpt/io/CFileGZInputStream.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <functional>
#include <sstream>
#include <vector>

#include "relock/core/error.h"
#include "relock/core/interrupt.h"
#include "relock/core/files.h"

namespace relock::io {
namespace {

// CARMEN prints ranges in cm: a reading within half of that of the no-return
// value is one.
constexpr double kRangePrintTolerance = 0.005;

struct LaserLine {
  int line = 0;
  double t = 0;
  double angle_min = 0, angle_step = 0;
  double max_range = 0;  // as the line states it (ROBOTLASER1), else 0
  std::vector<float> ranges;
  core::Pose2D laser, odom;
};

struct OdomLine {
  int line = 0;
  double t = 0;
  core::Pose2D pose;
};

// The words of one line, read as numbers on demand; failures name the line.
class Words {
 public:
  Words(const std::string& line, std::string kind, std::function<void(const std::string&)> fail)
      : kind_(std::move(kind)), fail_(std::move(fail)) {
    std::istringstream is(line);
    for (std::string w; is >> w;) words_.push_back(w);
  }
  std::size_t size() const { return words_.size(); }
  std::size_t left() const { return words_.size() - next_; }
  std::size_t position() const { return next_; }
  void seek(std::size_t i) { next_ = i; }
  double number(const char* what) {
    if (next_ >= words_.size()) fail(std::string("expected ") + what);
    const std::string& w = words_[next_++];
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (end == w.c_str() || *end != '\0' || !std::isfinite(v)) fail(std::string(what) + " '" + w + "' is not a number");
    return v;
  }
  int count(const char* what) {
    const double v = number(what);
    if (v != std::floor(v) || v < 0 || v > 100000) fail(std::string("bad ") + what);
    return static_cast<int>(v);
  }
  core::Pose2D pose(const char* what) {
    const double x = number(what), y = number(what), th = number(what);
    return {x, y, th};
  }
  [[noreturn]] void fail(const std::string& what) const {
    fail_(kind_ + ": " + what);
    throw Error(what);  // fail_ throws; this keeps the compiler sure of it
  }
  // Whether word i is a whole non-negative number.
  bool is_count(std::size_t i) const {
    if (i >= words_.size()) return false;
    const std::string& w = words_[i];
    return !w.empty() && w.find_first_not_of("0123456789") == std::string::npos;
  }

 private:
  std::string kind_;
  std::function<void(const std::string&)> fail_;
  std::vector<std::string> words_;
  std::size_t next_ = 1;  // past the message name
};

std::string read_text(const std::string& path) {
  require_readable_file(path);
  // Plain or gzip: MRPT's stream reads both.
  mrpt::io::CFileGZInputStream in(path);
  std::string text;
  char buf[1 << 16];
  for (std::size_t n; (n = in.Read(buf, sizeof buf)) > 0;) text.append(buf, n);
  return text;
}

std::vector<float> read_ranges(Words& w, int n) {
  std::vector<float> r(n);
  for (int i = 0; i < n; ++i) {
    const double v = w.number("a range");
    // Stored as a float: beyond its range it would become infinite.
    if (std::abs(v) > std::numeric_limits<float>::max()) w.fail("a range beyond a float's range");
    r[i] = static_cast<float>(v);
  }
  return r;
}

// FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp
LaserLine parse_flaser(Words& w, int line) {
  LaserLine l;
  l.line = line;
  const int n = w.count("the number of readings");
  if (n < 2) w.fail("bad number of readings");
  if (static_cast<int>(w.left()) < n) w.fail("expected " + std::to_string(n) + " ranges");
  l.ranges = read_ranges(w, n);
  if (w.left() < 7) w.fail("expected poses and a timestamp after the ranges");
  l.laser = w.pose("the laser pose");
  l.odom = w.pose("the odometry pose");
  l.t = w.number("the timestamp");
  l.angle_min = -M_PI / 2;
  l.angle_step = M_PI / (n - 1);
  return l;
}

// ROBOTLASER1 laser_type start_angle field_of_view angular_resolution maximum_range accuracy
// remission_mode n r_1..r_n [num_remissions remissions] laser_x laser_y laser_theta robot_x robot_y
// robot_theta laser_tv laser_rv forward_safety_dist side_safety_dist [turn_axis] ipc_timestamp host
// logger_timestamp. Logs with and without the remissions and turn_axis fields are both published.
LaserLine parse_robotlaser(Words& w, int line) {
  LaserLine l;
  l.line = line;
  w.number("laser_type");
  const double start = w.number("start_angle"), fov = w.number("field_of_view"), res = w.number("angular_resolution");
  l.max_range = w.number("maximum_range");
  w.number("accuracy");
  w.number("remission_mode");
  const int n = w.count("the number of readings");
  if (n < 2) w.fail("bad number of readings");
  if (static_cast<int>(w.left()) < n) w.fail("expected " + std::to_string(n) + " ranges");
  l.ranges = read_ranges(w, n);
  // After the ranges, as CARMEN's logger writes it: num_remissions, that
  // many remissions, 11 pose/velocity fields and 3 stamp fields; older logs
  // have no remissions and no turn_axis (10 fields).
  const std::size_t after = w.left(), here = w.position();
  bool turn_axis = false;
  if (w.is_count(here) && after == static_cast<std::size_t>(w.count("num_remissions")) + 15) {
    w.seek(after - 14 + here);
    turn_axis = true;
  } else if (after == 13) {
    w.seek(here);
  } else {
    w.fail("expected [num_remissions remissions] and 10 or 11 pose and velocity fields and a timestamp after the ranges");
  }
  l.laser = w.pose("the laser pose");
  l.odom = w.pose("the robot pose");
  for (int i = 0; i < (turn_axis ? 5 : 4); ++i) w.number("a velocity or safety field");
  l.t = w.number("the timestamp");
  l.angle_min = start;
  l.angle_step = res > 0 ? res : fov / (n - 1);
  return l;
}

// Puts each stream in time order: a stamp may go back by up to `window` s
// (counted), further is an error naming the line; repeated stamps are dropped.
template <class Line>
void put_in_order(std::vector<Line>& lines, double window, const char* kind, const std::string& path,
                  std::size_t& reordered, double& largest_back, std::size_t& duplicates) {
  double newest = -INFINITY;
  int newest_line = 0;
  for (const auto& l : lines) {
    if (l.t < newest) {
      const double back = newest - l.t;
      if (back > window) {
        char msg[200];
        std::snprintf(msg, sizeof msg, "%s: stamp %.6f is %.3f s before line %d's; more than the reorder window of %g s",
                      kind, l.t, back, newest_line, window);
        throw Error(path + ":" + std::to_string(l.line) + ": " + msg);
      }
      ++reordered;
      largest_back = std::max(largest_back, back);
    } else {
      newest = l.t;
      newest_line = l.line;
    }
  }
  std::stable_sort(lines.begin(), lines.end(), [](const Line& a, const Line& b) { return a.t < b.t; });
  std::vector<Line> unique;
  unique.reserve(lines.size());
  for (auto& l : lines)
    if (unique.empty() || l.t > unique.back().t)
      unique.push_back(std::move(l));
    else
      ++duplicates;
  lines = std::move(unique);
}

// A front laser's maximum range, as CARMEN's parameter names state it
// (robot_front_laser_max, laser_front_laser_max_range, ...).
bool is_max_range_param(const std::string& name) {
  return name.find("laser") != std::string::npos && name.find("max") != std::string::npos &&
         name.find("rear") == std::string::npos;
}

// A sensor that marks "no return" with its maximum range gives it away: the
// largest reading repeats exactly, far more often than the readings just
// below it. 0 when no value stands out so.
double detect_no_return(const std::vector<LaserLine>& lines, std::size_t& repeats) {
  float top = 0;
  for (const auto& l : lines)
    for (float r : l.ranges) top = std::max(top, r);
  std::size_t at = 0, below = 0;
  for (const auto& l : lines)
    for (float r : l.ranges) {
      if (r == top)
        ++at;
      else if (r > top - 1.0f)
        ++below;
    }
  repeats = at;
  return (top > 0 && at >= 10 && at > 10 * below) ? top : 0.0;
}

}  // namespace

void CarmenOptions::validate() const {
  if (!(no_return_m >= 0)) throw Error("--no-return must be >= 0 (0: from the log)");
  if (!(reorder_window_s >= 0)) throw Error("--reorder-window must be >= 0");
  if (odometry != "flaser" && odometry != "odom")
    throw Error("--odometry with --carmen: '" + odometry + "' is neither flaser nor odom");
}

std::string CarmenReport::ini() const {
  std::ostringstream o;
  o << "[import]\n"
    << "source = " << source << "\n"
    << "laser_lines = " << laser_lines << "\n"
    << "odometry = " << odometry << "\n"
    << "no_return_m = " << no_return_m << "\n"
    << "no_return_from = " << no_return_from << "\n"
    << "no_return_readings = " << no_return_readings << "\n"
    << "reorder_window_s = " << reorder_window_s << "\n"
    << "scans_reordered = " << scans_reordered << "\n"
    << "odometry_reordered = " << odometry_reordered << "\n"
    << "largest_step_back_s = " << largest_step_back_s << "\n"
    << "duplicate_stamps_dropped = " << duplicate_stamps << "\n"
    << "lines_ignored = " << lines_ignored << "\n";
  return o.str();
}

CsvRecording read_carmen(const std::string& path, const CarmenOptions& opt, CarmenReport* report_out) {
  opt.validate();
  const std::string text = read_text(path);
  std::vector<LaserLine> flaser, robotlaser;
  std::vector<OdomLine> odom;
  std::string param_name;
  double param_max = 0;
  std::istringstream lines(text);
  std::string line;
  int no = 0;
  const auto fail = [&](const std::string& m) { throw Error(path + ":" + std::to_string(no) + ": " + m); };
  while (std::getline(lines, line)) {
    throw_if_interrupted();
    ++no;
    std::istringstream is(line);
    std::string kind;
    if (!(is >> kind) || kind[0] == '#') continue;
    Words w(line, kind, fail);
    if (kind == "FLASER") {
      flaser.push_back(parse_flaser(w, no));
    } else if (kind == "ROBOTLASER1") {
      robotlaser.push_back(parse_robotlaser(w, no));
    } else if (kind == "ODOM") {
      OdomLine o;
      o.line = no;
      if (w.size() < 8) fail("ODOM: expected x y theta tv rv accel timestamp");
      o.pose = w.pose("x y theta");
      for (int i = 0; i < 3; ++i) w.number("tv rv accel");
      o.t = w.number("the timestamp");
      odom.push_back(o);
    } else if (kind == "PARAM") {
      std::string name, value;
      if ((is >> name >> value) && param_name.empty() && is_max_range_param(name)) {
        char* end = nullptr;
        const double v = std::strtod(value.c_str(), &end);
        if (*end == '\0' && v > 0) param_name = name, param_max = v;
      }
    }
  }
  if (flaser.empty() && robotlaser.empty() && odom.empty())
    throw Error(path + ": no FLASER, ROBOTLASER1 or ODOM message");

  CarmenReport rep;
  rep.source = path;
  rep.odometry = opt.odometry;
  rep.reorder_window_s = opt.reorder_window_s;
  // A log may carry the same laser twice, as ROBOTLASER1 and as FLASER.
  std::vector<LaserLine>& laser = robotlaser.empty() ? flaser : robotlaser;
  rep.laser_lines = robotlaser.empty() ? "FLASER" : "ROBOTLASER1";
  if (!robotlaser.empty()) rep.lines_ignored += flaser.size();
  if (opt.odometry == "odom") {
    if (odom.empty()) throw Error(path + ": --odometry odom, but the log has no ODOM line (use --odometry flaser)");
  } else {
    if (laser.empty()) throw Error(path + ": --odometry flaser, but the log has no FLASER or ROBOTLASER1 line (use --odometry odom)");
    rep.lines_ignored += odom.size();
  }

  // No return.
  if (opt.no_return_m > 0) {
    rep.no_return_m = opt.no_return_m;
    rep.no_return_from = "option";
  } else if (!robotlaser.empty() && robotlaser.front().max_range > 0) {
    rep.no_return_m = robotlaser.front().max_range;
    rep.no_return_from = "ROBOTLASER1";
  } else if (param_max > 0) {
    rep.no_return_m = param_max;
    rep.no_return_from = "PARAM " + param_name;
  } else {
    std::size_t repeats = 0;
    rep.no_return_m = detect_no_return(laser, repeats);
    rep.no_return_from = rep.no_return_m > 0 ? "readings" : "none";
  }
  float top = 0;
  for (auto& l : laser) {
    // ROBOTLASER1 lines state their own maximum range, which wins unless given.
    const double limit = (rep.no_return_from == "ROBOTLASER1" && l.max_range > 0) ? l.max_range : rep.no_return_m;
    for (float& r : l.ranges) {
      if (limit > 0 && r >= limit - kRangePrintTolerance) {
        r = 0.0f;
        ++rep.no_return_readings;
      } else if (!(r > 0)) {
        r = 0.0f;
      }
      top = std::max(top, r);
    }
  }

  put_in_order(laser, opt.reorder_window_s, rep.laser_lines.c_str(), path, rep.scans_reordered, rep.largest_step_back_s,
               rep.duplicate_stamps);
  if (opt.odometry == "odom")
    put_in_order(odom, opt.reorder_window_s, "ODOM", path, rep.odometry_reordered, rep.largest_step_back_s,
                 rep.duplicate_stamps);

  CsvRecording rec;
  if (!laser.empty()) {
    const auto& f = laser.front();
    const double c = std::cos(f.odom.yaw), s = std::sin(f.odom.yaw), dx = f.laser.x - f.odom.x,
                 dy = f.laser.y - f.odom.y;
    rec.lidar = {c * dx + s * dy, -s * dx + c * dy, 0.0, core::wrap_to_pi(f.laser.yaw - f.odom.yaw)};
  }
  // Without a stated no-return value every reading is valid: the scans' maximum range lies just above them.
  const double scan_max = rep.no_return_m > 0 ? rep.no_return_m : top + 0.01;
  for (auto& l : laser) {
    ScanRow row;
    row.t = l.t;
    row.angle_min = l.angle_min;
    row.angle_step = l.angle_step;
    row.max_range = (rep.no_return_from == "ROBOTLASER1" && l.max_range > 0) ? l.max_range : scan_max;
    row.ranges = std::move(l.ranges);
    rec.scans.push_back(std::move(row));
    if (opt.odometry == "flaser") rec.odometry.push_back({l.t, l.odom});
  }
  if (opt.odometry == "odom")
    for (const auto& o : odom) rec.odometry.push_back({o.t, o.pose});
  if (report_out) *report_out = rep;
  return rec;
}

}  // namespace relock::io
