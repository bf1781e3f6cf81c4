// The command line as a user meets it: exit codes and one-line errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <cstdio>
#include <fstream>

#include "test_util.h"

namespace {

#ifdef RELOCK_APP
const std::string kApp = RELOCK_APP;

int relock(const std::string& args, std::string& out) { return relock::test::run(kApp + " " + args, out); }

// Exactly one line, starting with "error: ".
void expect_one_error_line(const std::string& out, const std::string& contains) {
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_NE(out.find(contains), std::string::npos) << out;
}

TEST(Cli, InfoOnTheBundledRawlog) {
  std::string out;
  ASSERT_EQ(relock("info " RELOCK_SOURCE_DIR "/rawlogs/mrpt_localization_demo.rawlog", out), 0) << out;
  EXPECT_NE(out.find("actions-observations, 74 entries"), std::string::npos) << out;
  EXPECT_NE(out.find("37 scans"), std::string::npos) << out;
  EXPECT_NE(out.find("361 rays, 180.0 deg"), std::string::npos) << out;
  EXPECT_NE(out.find("ground truth         : none"), std::string::npos) << out;
}

TEST(Cli, HelpAndVersionExitZero) {
  std::string out;
  EXPECT_EQ(relock("--help", out), 0);
  EXPECT_NE(out.find("info"), std::string::npos);
  EXPECT_EQ(relock("info --help", out), 0);
  EXPECT_NE(out.find("ground truth"), std::string::npos) << out;
  EXPECT_EQ(relock("--version", out), 0);
}

TEST(Cli, BadInputGivesOneErrorLineAndNonZeroExit) {
  std::string out;
  EXPECT_NE(relock("info /nonexistent.rawlog", out), 0);
  expect_one_error_line(out, "/nonexistent.rawlog: no such file");
  const std::string d = relock::test::temp_dir("cli");
  relock::test::write_text(d + "/bad.rawlog", "garbage");
  EXPECT_NE(relock("info " + d + "/bad.rawlog", out), 0);
  expect_one_error_line(out, "bad.rawlog: corrupt");
  ASSERT_EQ(relock::test::run("head -c 9000 " RELOCK_SOURCE_DIR "/rawlogs/mrpt_localization_demo.rawlog > " + d +
                                  "/cut.rawlog",
                              out),
            0);
  EXPECT_NE(relock("info " + d + "/cut.rawlog", out), 0);
  expect_one_error_line(out, "cut.rawlog: truncated file");
  EXPECT_NE(relock("info", out), 0);
  expect_one_error_line(out, "rawlog");
  EXPECT_NE(relock("frobnicate", out), 0);
  expect_one_error_line(out, "unknown command 'frobnicate'");
  EXPECT_NE(relock("", out), 0);
}

TEST(Cli, ExportThenImportRebuildsTheRecording) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_export");
  ASSERT_EQ(relock("export " RELOCK_SOURCE_DIR "/rawlogs/mrpt_localization_demo.rawlog --out " + d, out), 0) << out;
  ASSERT_EQ(relock("import --odometry " + d + "/odo.csv --reads " + d + "/reads.csv --scans " + d +
                       "/scans.csv --lidar " + d + "/lidar.ini --out " + d + "/back.rawlog",
                   out),
            0)
      << out;
  ASSERT_EQ(relock("info " + d + "/back.rawlog", out), 0) << out;
  EXPECT_NE(out.find("37 scans"), std::string::npos) << out;
  EXPECT_NE(out.find("37 samples, 12.756 m"), std::string::npos) << out;
  // A read on a port the antennas file does not describe.
  relock::test::write_text(d + "/ant.ini", "[antenna_1]\nx=0\n");
  relock::test::write_text(d + "/reads2.csv", "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n1,A,3,1.0,-60,866900000\n");
  EXPECT_NE(relock("import --odometry " + d + "/odo.csv --reads " + d + "/reads2.csv --antennas " + d +
                       "/ant.ini --out " + d + "/x.rawlog",
                   out),
            0);
  expect_one_error_line(out, "antenna port 3 is not in");
  EXPECT_FALSE(relock::test::exists(d + "/x.rawlog"));
}
TEST(Cli, EveryBundledRawlogReadsWithRelockAndWithRawlogEditAndThePlugin) {
  namespace fs = std::filesystem;
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(RELOCK_SOURCE_DIR "/rawlogs")) {
    if (e.path().extension() != ".rawlog") continue;
    SCOPED_TRACE(e.path().string());
    std::string out;
    ASSERT_EQ(relock("info " + e.path().string(), out), 0) << out;
    const auto entries = out.find(" entries");
    ASSERT_NE(entries, std::string::npos) << out;
    const std::string count = out.substr(out.rfind(' ', entries - 1) + 1, entries - out.rfind(' ', entries - 1) - 1);
    ASSERT_EQ(relock::test::run(relock::test::rawlog_edit() + " -p " RELOCK_MRPT_PLUGIN " --info -i " + e.path().string(), out), 0) << out;
    EXPECT_NE(out.find("Overall number of objects         : " + count + "\n"), std::string::npos)
        << "relock counted " << count << "; rawlog-edit: " << out;
    ++n;
  }
  EXPECT_GE(n, 9u);
}

TEST(Cli, SimulateWritesEveryOutputAndRejectsBadScenarios) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_sim");
  ASSERT_EQ(relock("simulate " RELOCK_SOURCE_DIR "/config/lab_o.ini --out " + d + " --seed 3 --set path.laps=1 -q", out), 0)
      << out;
  EXPECT_TRUE(out.empty()) << out;
  for (const char* f : {"lab_o.rawlog", "lab_o.gt.tum", "lab_o.tags.csv", "lab_o.antennas.ini", "lab_o.gridmap.gz",
                        "lab_o.png", "lab_o.yaml", "lab_o.scenario.ini", "lab_o.preview.png"})
    EXPECT_TRUE(relock::test::exists(d + "/" + f)) << f;
  EXPECT_NE(relock("simulate " RELOCK_SOURCE_DIR "/config/lab_o.ini --out " + d + " --set rfid.rhoo=0.1", out), 0);
  expect_one_error_line(out, "[rfid] unknown key 'rhoo'");
  EXPECT_NE(relock("simulate " RELOCK_SOURCE_DIR "/config/lab_o.ini --out " + d + " --set path.speed=-1", out), 0);
  expect_one_error_line(out, "[path] speed: must be in [0.01, 5] m/s");
  EXPECT_NE(relock("simulate " RELOCK_SOURCE_DIR "/config/lab_o.ini --out " + d + " --set path.length=40", out), 0);
  expect_one_error_line(out, "[path] passes through an obstacle");
  EXPECT_NE(relock("simulate --out " + d, out), 0);
  expect_one_error_line(out, "scenario");
}
TEST(Cli, TagsLocalizesTheCorridorBenchAndRejectsBadReads) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_tags");
  const std::string base = RELOCK_SOURCE_DIR "/rawlogs/corridor_bench";
  ASSERT_EQ(relock("export " + base + ".rawlog --out " + d, out), 0) << out;
  const std::string common = " --trajectory " + base + ".gt.tum --tags " + base + ".tags.csv --antennas " + base +
                             ".antennas.ini";
  ASSERT_EQ(relock("tags --reads " + d + "/reads.csv" + common + " --out " + d + "/est.csv", out), 0) << out;
  EXPECT_NE(out.find("82 tags"), std::string::npos) << out;
  std::ifstream in(d + "/est.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("epc,role,status,x_est,y_est,z_est,x_true,y_true,z_true,error_m,error_corrected_m,n_reads,"
                         "residual_rad",
                         0),
            0u)
      << header;
  ASSERT_EQ(relock("tags --method fingerprint --reads " + d + "/reads.csv" + common + " --out " + d + "/fp.csv", out), 0)
      << out;
  relock::test::write_text(d + "/bad.csv", "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n1.0,A,1,nan,-60,866900000\n");
  EXPECT_NE(relock("tags --reads " + d + "/bad.csv" + common + " --out " + d + "/x.csv", out), 0);
  expect_one_error_line(out, "bad.csv:2: column 'phase_rad'");
  EXPECT_FALSE(relock::test::exists(d + "/x.csv"));
  EXPECT_NE(relock("tags --method magic --reads " + d + "/reads.csv" + common + " --out " + d + "/x.csv", out), 0);
  expect_one_error_line(out, "magic");
  // A tag with a handful of reads is "not located" with the reason, never a position.
  relock::test::write_text(d + "/few.csv",
                           "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n1700000010.0,E28011606000000000000002,1,1.0,-60,866900000\n"
                           "1700000010.1,E28011606000000000000002,1,1.2,-60,866900000\n");
  ASSERT_EQ(relock("tags --reads " + d + "/few.csv" + common + " --out " + d + "/few_est.csv", out), 0) << out;
  std::ifstream few(d + "/few_est.csv");
  std::string line, row;
  while (std::getline(few, line))
    if (line.rfind("E28011606000000000000002,", 0) == 0) row = line;
  EXPECT_NE(row.find("not_located:too few reads (2 < 20)"), std::string::npos) << row;
  EXPECT_NE(row.find("not_located:too few reads (2 < 20),,,,"), std::string::npos) << "no estimate columns: " << row;
}
TEST(Cli, RunWritesEveryOutputAndTracksLabDesks) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_run");
  ASSERT_EQ(relock("run " RELOCK_SOURCE_DIR "/config/lab_desks_run.ini --out " + d + "/out", out), 0) << out;
  for (const char* f : {"summary.json", "metrics.csv", "config.ini", "report.md", "trajectories/odometry.tum",
                        "trajectories/lidar.tum", "trajectories/rfid.tum", "trajectories/ground_truth.tum",
                        "trajectories/fused.tum", "tags_lidar.csv", "tags_rfid.csv", "tags_fused.csv",
                        "images/error_vs_distance.png", "images/tags_fused.png",
                        "images/map_trajectories.png"})
    EXPECT_TRUE(relock::test::exists(d + "/out/" + f)) << f;
  std::ifstream js(d + "/out/summary.json");
  const std::string summary((std::istreambuf_iterator<char>(js)), {});
  EXPECT_NE(summary.find("\"rfid_poses\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"leave_one_out\""), std::string::npos) << summary;
  // Every picture report.md links exists.
  std::ifstream rep(d + "/out/report.md");
  for (std::string line; std::getline(rep, line);) {
    if (const auto a = line.find("](images/"); a != std::string::npos) {
      EXPECT_TRUE(relock::test::exists(d + "/out/" + line.substr(a + 2, line.find(')', a) - a - 2))) << line;
    }
  }
  EXPECT_NE(summary.find("\"rejected_by_reason\""), std::string::npos) << summary;
  EXPECT_EQ(summary.find("\"per_segment_fit_ms\": null"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"per_scan_ms\""), std::string::npos);
  // The effective configuration runs again to the same figures.
  ASSERT_EQ(relock("run " + d + "/out/config.ini --out " + d + "/again", out), 0) << out;
  std::ifstream a(d + "/out/metrics.csv"), b(d + "/again/metrics.csv");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(a)), {}), std::string((std::istreambuf_iterator<char>(b)), {}));
  EXPECT_NE(relock("run " RELOCK_SOURCE_DIR "/config/lab_desks_run.ini --out " + d + "/bad --set filter.resampling=systematic", out), 0);
  expect_one_error_line(out, "[filter] resampling");
  EXPECT_FALSE(relock::test::exists(d + "/bad"));
}
TEST(Cli, RunWithTheIsarTrackerWritesItsEntryTagsAndConfiguration) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_run_isar");
  const std::string args = "run " RELOCK_SOURCE_DIR "/config/lab_o_run.ini --set 'trackers.enabled=odometry isar' "
                           "--set 'input.initial_pose=2.5 0.9 0' --out ";
  ASSERT_EQ(relock(args + d + "/out", out), 0) << out;
  for (const char* f : {"trajectories/isar.tum", "tags_isar.csv", "images/tags_isar.png"})
    EXPECT_TRUE(relock::test::exists(d + "/out/" + f)) << f;
  std::ifstream js(d + "/out/summary.json");
  const std::string summary((std::istreambuf_iterator<char>(js)), {});
  for (const char* key : {"\"isar\": {", "\"followed_by_reason\"", "\"loop\"", "\"sar_reference_error_m\"", "\"refinements\"", "\"isar_s\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key << "\n" << summary;
  std::ifstream ini(d + "/out/config.ini");
  const std::string config((std::istreambuf_iterator<char>(ini)), {});
  EXPECT_NE(config.find("[isar]"), std::string::npos);
  EXPECT_NE(config.find("heading_ranges_deg = 4 8 16"), std::string::npos) << config;
  // The effective configuration runs again to the same figures.
  ASSERT_EQ(relock("run " + d + "/out/config.ini --out " + d + "/again", out), 0) << out;
  std::ifstream a(d + "/out/metrics.csv"), b(d + "/again/metrics.csv");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(a)), {}), std::string((std::istreambuf_iterator<char>(b)), {}));
  EXPECT_NE(relock(args + d + "/bad --set isar.heading_cells=10", out), 0);
  expect_one_error_line(out, "[isar] heading_cells must be odd");
  EXPECT_FALSE(relock::test::exists(d + "/bad"));
}

TEST(Cli, MapBuildsTheLabDesksRoomFromItsRun) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_map");
  ASSERT_EQ(relock("map " RELOCK_SOURCE_DIR "/rawlogs/lab_desks.rawlog --out " + d + "/m.gridmap.gz", out), 0) << out;
  for (const char* f : {"m.gridmap.gz", "m.png", "m.yaml", "m.tum"}) EXPECT_TRUE(relock::test::exists(d + "/" + f)) << f;
  EXPECT_NE(relock("map " RELOCK_SOURCE_DIR "/rawlogs/lab_desks.rawlog --out " + d + "/m.png", out), 0);
  expect_one_error_line(out, "--out must end in .gridmap.gz");
  EXPECT_NE(relock("map " RELOCK_SOURCE_DIR "/rawlogs/corridor_bench.rawlog --out " + d + "/c.gridmap.gz", out), 0);
  expect_one_error_line(out, "no 2D scan");
  EXPECT_NE(relock("import --out " + d + "/x.rawlog", out), 0);
  expect_one_error_line(out, "--odometry and --reads (or --carmen)");
}

TEST(Cli, ImportCarmenAndInfoReportWhatTheImportDid) {
  std::string out;
  const std::string d = relock::test::temp_dir("cli_carmen");
  // 30 scans of 4 beams, beam 0 at the 50 m no-return mark, one stamp 0.7 s back; ODOM at twice the scan rate.
  std::string log = "# test\n";
  char buf[200];
  for (int i = 0; i < 30; ++i) {
    const double t = 10.0 + 0.2 * i - (i == 12 ? 0.9 : 0.0);
    std::snprintf(buf, sizeof buf, "ODOM %.3f 0 0 0 0 0 %.6f h %.6f\nODOM %.3f 0 0 0 0 0 %.6f h %.6f\n", 0.1 * i,
                  10.0 + 0.2 * i - 0.15, 0.0, 0.1 * i + 0.05, 10.0 + 0.2 * i - 0.05, 0.0);
    log += buf;
    std::snprintf(buf, sizeof buf, "FLASER 4 50.00 1.5 2.5 3.5 %.3f 0 0 %.3f 0 0 %.6f h %.6f\n", 0.1 * i, 0.1 * i, t, t);
    log += buf;
  }
  const std::string clf = relock::test::write_text(d + "/t.clf", log);
  ASSERT_EQ(relock("import --carmen " + clf + " --odometry odom --actions-observations --out " + d + "/t.rawlog", out), 0)
      << out;
  EXPECT_NE(out.find("50.00 m (from readings), 30 readings dropped"), std::string::npos) << out;
  EXPECT_NE(out.find("warning: "), std::string::npos) << out;
  ASSERT_EQ(relock("info " + d + "/t.rawlog", out), 0) << out;
  EXPECT_NE(out.find("actions-observations"), std::string::npos) << out;
  EXPECT_NE(out.find("30 scans"), std::string::npos) << out;
  EXPECT_NE(out.find("no_return_m = 50"), std::string::npos) << out;
  EXPECT_NE(out.find("scans_reordered = 1"), std::string::npos) << out;
  EXPECT_NE(out.find("steps_merged = "), std::string::npos) << out;
  EXPECT_NE(out.find("model = gaussian"), std::string::npos) << out;
  EXPECT_EQ(out.find("not used by relock"), std::string::npos) << out;
  // Bad options: one error line each.
  EXPECT_NE(relock("import --carmen " + clf + " --odometry wheels --out " + d + "/x.rawlog", out), 0);
  expect_one_error_line(out, "'wheels' is neither flaser nor odom");
  EXPECT_NE(relock("import --carmen " + clf + " --motion a1=-1 --out " + d + "/x.rawlog", out), 0);
  expect_one_error_line(out, "[motion_model] a1");
  EXPECT_NE(relock("import --carmen " + clf + " --motion b7=1 --out " + d + "/x.rawlog", out), 0);
  expect_one_error_line(out, "b7");
  EXPECT_FALSE(relock::test::exists(d + "/x.rawlog"));
}
#endif

}  // namespace
