// simulate -> export -> import -> run: a recording taken apart into CSV files
// and built again is the same recording, so the run on it gives the same
// summary. The bundled rawlogs are `relock simulate`'s output.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "relock/io/csv_recording.h"
#include "test_util.h"

namespace {

#ifdef RELOCK_APP
namespace fs = std::filesystem;
const std::string kSource = RELOCK_SOURCE_DIR;

int relock(const std::string& args, std::string& out) { return relock::test::run(std::string(RELOCK_APP) + " " + args, out); }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Exports `rawlog` into `dir`, imports the CSV files back into `dir`/back.rawlog.
std::string export_and_import(const std::string& rawlog, const std::string& dir) {
  std::string out;
  EXPECT_EQ(relock("export " + rawlog + " --out " + dir + "/csv", out), 0) << out;
  std::string args = "import --odometry " + dir + "/csv/odo.csv --reads " + dir + "/csv/reads.csv --antennas " + dir +
                     "/csv/antennas.ini";
  if (relock::test::exists(dir + "/csv/scans.csv"))
    args += " --scans " + dir + "/csv/scans.csv --lidar " + dir + "/csv/lidar.ini";
  EXPECT_EQ(relock(args + " --out " + dir + "/back.rawlog", out), 0) << out;
  return dir + "/back.rawlog";
}

// The bundled recordings with RFID reads.
std::vector<std::string> bundled_rfid_rawlogs() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(kSource + "/rawlogs"))
    if (e.path().extension() == ".rawlog" && relock::test::exists(e.path().parent_path().string() + "/" +
                                                                   e.path().stem().string() + ".antennas.ini"))
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Every number `relock export` writes reads back as itself: the rebuilt
// rawlog holds the original's odometry, scans, reads and mounts exactly (no
// tolerance: a rounded reading changes what every tracker does downstream),
// for every bundled recording.
TEST(RoundTrip, ExportThenImportRebuildsEveryBundledRecordingExactly) {
  const auto rawlogs = bundled_rfid_rawlogs();
  ASSERT_GE(rawlogs.size(), 12u);
  for (const auto& rawlog : rawlogs) {
    SCOPED_TRACE(rawlog);
    const std::string d = relock::test::temp_dir("round_trip_" + fs::path(rawlog).stem().string());
    const auto a = relock::io::read_recording(rawlog);
    const auto b = relock::io::read_recording(export_and_import(rawlog, d));
    ASSERT_EQ(a.odometry.size(), b.odometry.size());
    ASSERT_EQ(a.reads.size(), b.reads.size());
    ASSERT_EQ(a.scans.size(), b.scans.size());
    ASSERT_FALSE(a.reads.empty());
    std::size_t odometry_off = 0, reads_off = 0, scans_off = 0;
    for (std::size_t i = 0; i < a.odometry.size(); ++i) {
      const auto &p = a.odometry[i], &q = b.odometry[i];
      odometry_off += !(p.t == q.t && p.pose.x == q.pose.x && p.pose.y == q.pose.y && p.pose.yaw == q.pose.yaw);
    }
    for (std::size_t i = 0; i < a.reads.size(); ++i) {
      const auto &p = a.reads[i], &q = b.reads[i];
      reads_off += !(p.t == q.t && p.epc == q.epc && p.antenna == q.antenna && p.phase == q.phase &&
                     p.rssi == q.rssi && p.freq == q.freq);
    }
    for (std::size_t i = 0; i < a.scans.size(); ++i) {
      const auto &p = a.scans[i], &q = b.scans[i];
      scans_off += !(p.t == q.t && p.angle_min == q.angle_min && p.angle_step == q.angle_step &&
                     p.max_range == q.max_range && p.ranges == q.ranges);
    }
    EXPECT_EQ(odometry_off, 0u) << "odometry samples changed by the round trip";
    EXPECT_EQ(reads_off, 0u) << "reads changed by the round trip";
    EXPECT_EQ(scans_off, 0u) << "scans changed by the round trip";
    ASSERT_EQ(a.antennas.size(), b.antennas.size());
    for (std::size_t i = 0; i < a.antennas.size(); ++i) {
      const auto &p = a.antennas[i], &q = b.antennas[i];
      EXPECT_TRUE(p.port == q.port && p.x == q.x && p.y == q.y && p.z == q.z && p.yaw == q.yaw &&
                  p.beam_width == q.beam_width)
          << "antenna port " << p.port;
    }
    EXPECT_TRUE(a.lidar.x == b.lidar.x && a.lidar.y == b.lidar.y && a.lidar.z == b.lidar.z);
  }
}

// Everything but the wall-clock figures.
nlohmann::json without_timing(nlohmann::json s) {
  s.erase("timing");
  s.erase("input");
  for (auto& [name, t] : s["trackers"].items())
    if (t.is_object()) t.erase("seconds");
  return s;
}

// The whole run, all five trackers and the tags, on the rebuilt recording.
TEST(RoundTrip, RunOnTheRebuiltRecordingGivesTheSameSummary) {
  const std::string d = relock::test::temp_dir("round_trip_run");
  const std::string back = export_and_import(kSource + "/rawlogs/lab_o.rawlog", d);
  fs::copy_file(kSource + "/rawlogs/lab_o.gt.tum", d + "/back.gt.tum");
  const std::string run = "run " + kSource + "/config/lab_o_run.ini --set trackers.enabled='odometry lidar rfid isar fused' -q";
  std::string out;
  ASSERT_EQ(relock(run + " --out " + d + "/orig", out), 0) << out;
  ASSERT_EQ(relock(run + " --set input.rawlog=" + back + " --out " + d + "/back", out), 0) << out;
  const auto a = nlohmann::json::parse(slurp(d + "/orig/summary.json"));
  const auto b = nlohmann::json::parse(slurp(d + "/back/summary.json"));
  ASSERT_TRUE(a["trackers"]["fused"].is_object());
  EXPECT_EQ(without_timing(a).dump(1), without_timing(b).dump(1));
  EXPECT_EQ(slurp(d + "/orig/metrics.csv"), slurp(d + "/back/metrics.csv"));
}
#endif

}  // namespace
