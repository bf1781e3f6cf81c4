#include "relock/pipeline/run_options.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "relock/core/error.h"
#include "relock/core/files.h"

namespace relock::pipeline {
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kTrackers{"odometry", "lidar", "rfid", "isar", "fused"};
const std::vector<std::string> kTagMethods{"relock", "holographic", "fingerprint"};

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::vector<core::IniSection> sections_of(RunOptions& o) {
  std::vector<core::IniSection> s{core::IniSection("input"),   core::IniSection("trackers"),
                                  core::IniSection("filter"),  core::IniSection("segment"),
                                  core::IniSection("window"),  core::IniSection("global_start"),
                                  core::IniSection("fusion"),  core::IniSection("tags"),
                                  core::IniSection("correction"), core::IniSection("isar"),
                                  core::IniSection("run")};
  o.input.bind(s[0]);
  o.trackers.bind(s[1]);
  o.filter.bind(s[2]);
  o.rfid.segment.bind(s[3]);
  o.rfid.window.bind(s[4]);
  o.rfid.global.bind(s[5]);
  o.fusion.bind(s[6]);
  o.tags.bind(s[7]);
  o.correction.bind(s[8]);
  o.isar.bind(s[9]);
  o.execution.bind(s[10]);
  return s;
}

}  // namespace

void InputOptions::bind(core::IniSection& s) {
  s.add("rawlog", rawlog, "the recording (.rawlog or .rawlog.gz)")
      .add("map", map, "occupancy grid: .gridmap(.gz), .simplemap(.gz), ROS .yaml or an image")
      .add("tags", tags, "tags.csv with reference and target tags")
      .add("antennas", antennas, "antennas.ini; optional when the rawlog carries the mounts")
      .add("ground_truth", ground_truth, "TUM trajectory; default <rawlog>.gt.tum if present")
      .add("initial_pose", initial_pose, "'x y yaw_deg' or 'global'")
      .add("max_map_cells", max_map_cells, "a map of more cells is refused before it is allocated")
      .add("max_odometry_speed", max_odometry_speed,
           "m/s: an odometry step faster than this (plus 2 cm of noise) is a jump: removed, counted in summary.json")
      .add("sensor_gap_s", sensor_gap_s, "s: a sensor silent this long is reported as a gap in summary.json");
}

bool InputOptions::parse_initial_pose(core::Pose2D& out) const {
  if (initial_pose == "global") return false;
  std::istringstream is(initial_pose);
  double yaw_deg = 0;
  std::string rest;
  if (!(is >> out.x >> out.y >> yaw_deg) || (is >> rest))
    throw Error("[input] initial_pose: '" + initial_pose + "' is neither 'x y yaw_deg' nor 'global'");
  out.yaw = core::wrap_to_pi(yaw_deg * M_PI / 180.0);
  return true;
}

void InputOptions::validate(const std::string& source) const {
  const auto file = [&](const char* key, const std::string& p, bool required) {
    if (p.empty()) {
      if (required) throw Error(source + ": [input] " + key + " is required");
      return;
    }
    if (!fs::is_regular_file(p))
      throw Error(source + ": [input] " + key + ": '" + p + "' does not exist");
  };
  file("rawlog", rawlog, true);
  file("map", map, false);
  file("tags", tags, false);
  file("antennas", antennas, false);
  file("ground_truth", ground_truth, false);
  if (!(max_map_cells >= 1)) throw Error(source + ": [input] max_map_cells must be at least 1");
  if (!(max_odometry_speed > 0)) throw Error(source + ": [input] max_odometry_speed must be positive");
  if (!(sensor_gap_s > 0)) throw Error(source + ": [input] sensor_gap_s must be positive");
  core::Pose2D p;
  try {
    parse_initial_pose(p);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
}

void TrackerOptions::bind(core::IniSection& s) {
  s.add("enabled", enabled, "any of: odometry lidar rfid isar fused");
  s.add("map_agreement_m", map_agreement_m,
        "m: lidar or fused farther than this (median) from the RFID segment poses disagree with the tag survey");
}

void TrackerOptions::validate(const std::string& source) const {
  if (enabled.empty()) throw Error(source + ": [trackers] enabled names no tracker");
  for (const auto& t : enabled)
    if (std::find(kTrackers.begin(), kTrackers.end(), t) == kTrackers.end())
      throw Error(source + ": [trackers] enabled: unknown tracker '" + t + "' (known: " + join(kTrackers) + ")");
  core::require_positive(source, "trackers", "map_agreement_m", map_agreement_m);
}

void TagOptions::bind(core::IniSection& s) {
  s.add("method", method, "relock | holographic | fingerprint");
}

void TagOptions::validate(const std::string& source) const {
  if (std::find(kTagMethods.begin(), kTagMethods.end(), method) == kTagMethods.end())
    throw Error(source + ": [tags] method: unknown method '" + method + "' (known: " + join(kTagMethods) + ")");
}

void ExecutionOptions::bind(core::IniSection& s) {
  s.add("threads", threads,
        "threads for the trackers, the tag localization and the figures (0: the machine's hardware concurrency); "
        "the outputs are the same with any number");
}

void ExecutionOptions::validate(const std::string& source) const {
  if (threads > 256) throw Error(source + ": [run] threads must be at most 256 (0: the machine's hardware concurrency)");
}

void RunOptions::validate(const std::string& source) const {
  input.validate(source);
  trackers.validate(source);
  filter.validate(source);
  rfid.segment.validate(source);
  rfid.window.validate(source);
  rfid.global.validate(source);
  fusion.validate(source);
  tags.validate(source);
  correction.validate(source);
  isar.validate(source);
  execution.validate(source);
}

RunOptions RunOptions::load(const std::string& path, const std::vector<std::string>& overrides) {
  RunOptions o;
  core::load_ini_file(path, overrides, sections_of(o));
  const std::string base_dir = fs::path(path).parent_path().string();
  for (std::string* p : {&o.input.rawlog, &o.input.map, &o.input.tags, &o.input.antennas,
                         &o.input.ground_truth})
    *p = resolve_path(*p, base_dir);
  o.validate(path);
  return o;
}

void RunOptions::save(const std::string& path) const {
  RunOptions copy = *this;
  core::save_ini_file(path, "relock run: the effective configuration (paths as resolved)", sections_of(copy));
}

}  // namespace relock::pipeline
