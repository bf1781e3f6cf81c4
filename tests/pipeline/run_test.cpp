// relock run end to end, through the library: the outputs of docs/FORMATS.md
// ("Outputs of relock run") on the bundled lab_desks recording, that they
// agree with each other, that the pictures show what they say, and that bad
// input ends with an error and no output folder.
#include "relock/pipeline/run.h"

#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CObservationComment.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "relock/core/error.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_writer.h"
#include "relock/io/tum.h"
#include "relock/report/map_canvas.h"
#include "test_util.h"

namespace relock::pipeline {
namespace {
namespace fs = std::filesystem;
using Json = nlohmann::json;

const std::string kConfig = RELOCK_SOURCE_DIR "/config/lab_desks_run.ini";
const char* const kTrackers[] = {"odometry", "lidar", "rfid", "fused"};

std::string read_all(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// One run shared by the tests that read its outputs (it takes seconds).
class RunOutputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::temp_dir("pipeline_run") + "/out");
    RunCallbacks cb;
    cb.progress = [](const Progress& p) { stages_seen().insert(p.stage); };
    run(RunOptions::load(kConfig), *dir_, cb);
  }
  static std::set<std::string>& stages_seen() {
    static std::set<std::string> s;
    return s;
  }
  static const std::string& dir() { return *dir_; }
  static std::string* dir_;
};
std::string* RunOutputs::dir_ = nullptr;

TEST_F(RunOutputs, SummaryFollowsTheFormat) {
  const Json s = Json::parse(read_all(dir() + "/summary.json"));
  for (const char* t : kTrackers) {
    ASSERT_TRUE(s["trackers"].contains(t)) << t;
    const Json& j = s["trackers"][t];
    for (const char* k : {"ate_rmse_m", "ate_mean_m", "ate_p95_m", "ate_mean_after_1m_m", "final_error_m",
                          "yaw_rmse_deg", "coverage"})
      EXPECT_TRUE(j[k].is_number()) << t << "." << k;
    EXPECT_TRUE(j["relocalizations"].is_number_unsigned()) << t;
    EXPECT_GE(j["coverage"].get<double>(), 0.95) << t;
    ASSERT_TRUE(s["tags"].contains(t)) << t;
    const Json& tags = s["tags"][t];
    EXPECT_EQ(tags["method"], "relock");
    EXPECT_GT(tags["n_located"].get<int>(), 0) << t;
    EXPECT_LE(tags["n_located"].get<int>(), tags["n_targets"].get<int>());
    ASSERT_TRUE(tags["corrected"].is_object()) << t;
    for (const char* k : {"mean", "local"}) EXPECT_TRUE(tags["corrected"][k]["mean_error_m"].is_number()) << t << k;
    EXPECT_EQ(tags["corrected"]["mean_reference_error_m"].size(), 3u);
    const Json& rotation = tags["corrected"]["local_rotation_prior_m2"];
    EXPECT_TRUE(rotation.is_null() || rotation.get<double>() > 0) << t;
  }
  for (const char* k : {"accepted", "rejected", "rejected_by_reason", "global_attempts"})
    EXPECT_TRUE(s["trackers"]["rfid"]["segments"].contains(k)) << k;
  for (const char* k : {"used", "down_weighted", "rejected_gate", "injected", "seeded_from_rfid"})
    EXPECT_TRUE(s["trackers"]["fused"]["rfid_poses"].contains(k)) << k;
  const Json& timing = s["timing"];
  for (const char* k : {"total_s", "recording_s", "per_scan_ms", "per_segment_fit_ms", "per_tag_ms"})
    EXPECT_TRUE(timing[k].is_number()) << k;
  EXPECT_GT(timing["scans"].get<int>(), 0);
  for (const char* k : {"read_and_track_s", "tags_s", "report_s"}) EXPECT_TRUE(timing["stages"][k].is_number()) << k;
  EXPECT_EQ(stages_seen(), (std::set<std::string>{"tracking", "tags", "report"}));
}

// The lidar and fused tracks of lab_desks are good to a few cm (BENCHMARKS);
// dead reckoning is not: a run whose scores are all alike is broken.
TEST_F(RunOutputs, MetricsSummaryAndReportAgree) {
  const Json s = Json::parse(read_all(dir() + "/summary.json"));
  std::istringstream csv(read_all(dir() + "/metrics.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("tracker,ate_rmse_m,", 0), 0u);
  std::map<std::string, double> rmse;
  while (std::getline(csv, line)) {
    const auto comma = line.find(',');
    rmse[line.substr(0, comma)] = std::stod(line.substr(comma + 1));
  }
  for (const char* t : kTrackers) {
    ASSERT_TRUE(rmse.count(t)) << t;
    EXPECT_NEAR(rmse[t], s["trackers"][t]["ate_rmse_m"].get<double>(), 5e-5) << t;  // 4 decimals in the CSV
  }
  EXPECT_LT(rmse["fused"], 0.05);
  EXPECT_LT(rmse["lidar"], 0.05);
  EXPECT_GT(rmse["odometry"], 2 * rmse["lidar"]);
  const std::string report = read_all(dir() + "/report.md");
  EXPECT_NE(report.find(read_all(dir() + "/metrics.csv")), std::string::npos) << "report.md carries metrics.csv";
  for (const auto& e : fs::directory_iterator(dir() + "/images"))
    EXPECT_NE(report.find("images/" + e.path().filename().string()), std::string::npos) << e.path();
  // The tag table's raw mean error is the summary's, in cm to 0.1.
  std::ostringstream fused_row;
  fused_row << "| fused | " << s["tags"]["fused"]["n_located"].get<int>() << " / " << s["tags"]["fused"]["n_targets"].get<int>()
            << " | " << std::fixed << std::setprecision(1) << 100 * s["tags"]["fused"]["mean_error_m"].get<double>() << " cm";
  EXPECT_NE(report.find(fused_row.str()), std::string::npos) << fused_row.str();
  const auto config = RunOptions::load(dir() + "/config.ini");
  EXPECT_EQ(config.trackers.enabled, RunOptions::load(kConfig).trackers.enabled);
}

int count_colour(const cv::Mat& img, cv::Rect r, cv::Vec3b bgr) {
  r &= cv::Rect(0, 0, img.cols, img.rows);
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += img.at<cv::Vec3b>(y, x) == bgr;
  return n;
}

// Each tracker's colour where its path is, along the whole path, and in
// the legend band below the map.
TEST_F(RunOutputs, MapShowsEveryTrackerWhereItsPathIs) {
  const cv::Mat img = cv::imread(dir() + "/images/map_trajectories.png");
  ASSERT_FALSE(img.empty());
  const auto grid = io::load_occupancy_grid(RELOCK_SOURCE_DIR "/maps/lab_desks.gridmap.gz").grid;
  report::MapCanvas canvas(*grid);
  EXPECT_EQ(img.cols, canvas.pixel(grid->getXMax(), 0).first);
  const std::map<std::string, cv::Vec3b> colour = {
      {"odometry", {120, 120, 120}}, {"lidar", {220, 90, 20}}, {"rfid", {0, 120, 230}}, {"fused", {170, 30, 150}}};
  for (const auto& [name, bgr] : colour) {
    const auto traj = io::read_tum(dir() + "/trajectories/" + name + ".tum");
    int seen = 0, tried = 0;
    for (std::size_t i = 0; i < traj.size(); i += std::max<std::size_t>(1, traj.size() / 200), ++tried) {
      const auto [c, r] = canvas.pixel(traj.poses()[i].pose.x, traj.poses()[i].pose.y);
      EXPECT_LT(r, canvas.map_bottom());
      seen += count_colour(img, cv::Rect(c - 5, r - 5, 11, 11), bgr) > 0;
    }
    EXPECT_GT(seen, 0.9 * tried) << name << ": its colour near " << seen << " of " << tried << " poses";
    EXPECT_GT(count_colour(img, cv::Rect(0, canvas.map_bottom(), img.cols, img.rows - canvas.map_bottom()), bgr), 50)
        << name << " in the legend";
  }
}

TEST_F(RunOutputs, EveryFigureIsThereAtItsSize) {
  const std::string im = dir() + "/images/";
  for (const char* f : {"error_vs_distance.png", "tag_error_cdf.png"}) {
    const cv::Mat img = cv::imread(im + f);
    ASSERT_FALSE(img.empty()) << f;
    EXPECT_EQ(img.cols, 1200) << f;
    EXPECT_EQ(img.rows, 720) << f;
    for (const auto& bgr : {cv::Vec3b{220, 90, 20}, cv::Vec3b{170, 30, 150}}) EXPECT_GT(count_colour(img, {0, 0, img.cols, img.rows}, bgr), 200) << f;
  }
  int phase = 0, holographic = 0;
  for (const auto& e : fs::directory_iterator(im)) {
    const std::string n = e.path().filename().string();
    const cv::Mat img = cv::imread(e.path().string());
    ASSERT_FALSE(img.empty()) << n;
    if (n.rfind("phase_", 0) == 0) {
      ++phase;
      EXPECT_EQ(img.cols, 1200) << n;
      EXPECT_GT(count_colour(img, {0, 0, img.cols, img.rows}, {220, 90, 20}), 300) << n << ": the unwrapped phase";
    }
    if (n.rfind("holographic_", 0) == 0) ++holographic;
  }
  EXPECT_EQ(phase, 3);
  EXPECT_EQ(holographic, 1);
  for (const char* t : kTrackers) EXPECT_TRUE(test::exists(im + "tags_" + t + ".png")) << t;
}

// Bad input: one relock::Error, and neither the output folder nor its
// staging folder left behind.
void expect_refused(const RunOptions& o, const std::string& out, const std::string& says) {
  try {
    run(o, out);
    ADD_FAILURE() << "no error; expected one saying '" << says << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out)) << out;
  EXPECT_FALSE(fs::exists(out + ".tmp")) << out;
}

RunOptions options_for(const std::string& rawlog) {
  RunOptions o = RunOptions::load(kConfig, {"trackers.enabled=odometry"});
  o.input.rawlog = rawlog;
  o.input.ground_truth = RELOCK_SOURCE_DIR "/rawlogs/lab_desks.gt.tum";
  return o;
}

// Every file of a run folder but config.ini (it holds [run] threads), with
// summary.json's times and memory ("timing", each tracker's "seconds") left out.
std::map<std::string, std::string> outputs_of(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& f : fs::recursive_directory_iterator(dir)) {
    if (!f.is_regular_file()) continue;
    const std::string rel = fs::relative(f.path(), dir).string();
    if (rel == "config.ini") continue;
    std::string content = read_all(f.path().string());
    if (rel == "summary.json") {
      Json j = Json::parse(content);
      j.erase("timing");
      for (auto& [name, t] : j["trackers"].items())
        if (t.is_object()) t.erase("seconds");
      content = j.dump(1);
    }
    files[rel] = content;
  }
  return files;
}

// The trackers run concurrently, each with its own random generator: one
// thread must give the concurrent run's every output, bit for bit.
TEST(RunThreads, OneThreadReproducesTheConcurrentRunBitForBit) {
  const std::string d = test::temp_dir("run_threads");
  run(RunOptions::load(kConfig, {"run.threads=1"}), d + "/one");
  run(RunOptions::load(kConfig, {"run.threads=2"}), d + "/two");
  const auto one = outputs_of(d + "/one"), two = outputs_of(d + "/two");
  ASSERT_GT(one.size(), 10u);
  ASSERT_EQ(one.size(), two.size());
  for (const auto& [file, content] : one) {
    ASSERT_TRUE(two.count(file)) << file;
    EXPECT_TRUE(content == two.at(file)) << file << " differs between 1 and 2 threads";
  }
  for (const char* t : kTrackers) EXPECT_TRUE(one.count(std::string("trajectories/") + t + ".tum")) << t;
}

TEST(RunBadInput, EmptyAndEventlessRawlogs) {
  const std::string d = test::temp_dir("run_bad_rawlogs");
  test::write_text(d + "/empty.rawlog", "");
  expect_refused(options_for(d + "/empty.rawlog"), d + "/out", "nothing to track");
  {
    io::RawlogWriter w(d + "/comments.rawlog", io::RawlogFormat::kObservationsOnly);
    auto c = std::make_shared<mrpt::obs::CObservationComment>();
    c->text = "no sensor data";
    c->timestamp = mrpt::Clock::fromDouble(1.0);
    w.add_observation(c);
    w.close();
  }
  expect_refused(options_for(d + "/comments.rawlog"), d + "/out", "nothing to track");
}

TEST(RunBadInput, RawlogWithoutOdometry) {
  const std::string d = test::temp_dir("run_no_odometry");
  {
    io::RawlogWriter w(d + "/scans.rawlog", io::RawlogFormat::kObservationsOnly);
    for (int i = 0; i < 5; ++i) {
      auto s = std::make_shared<mrpt::obs::CObservation2DRangeScan>();
      s->resizeScanAndAssign(10, 2.0f, true);
      s->timestamp = mrpt::Clock::fromDouble(1.0 + i);
      w.add_observation(s);
    }
    w.close();
  }
  expect_refused(options_for(d + "/scans.rawlog"), d + "/out", "no odometry");
}

TEST(RunBadInput, TagsWithoutReferencesWhileCorrecting) {
  const std::string d = test::temp_dir("run_no_references");
  std::istringstream in(read_all(RELOCK_SOURCE_DIR "/rawlogs/lab_desks.tags.csv"));
  std::string line, targets;
  while (std::getline(in, line))
    if (line.find("reference") == std::string::npos) targets += line + "\n";
  test::write_text(d + "/targets.csv", targets);
  RunOptions o = options_for(RELOCK_SOURCE_DIR "/rawlogs/lab_desks.rawlog");
  o.input.tags = d + "/targets.csv";
  expect_refused(o, d + "/out", "no reference tag");
  // Without the correction, the same tags are fine (checked up to the tracking).
  o.correction.method = "none";
  o.input.rawlog = d + "/missing.rawlog";
  expect_refused(o, d + "/out", "missing.rawlog");
}

TEST(RunBadInput, OutputFolderThatCannotBeWritten) {
  const std::string d = test::temp_dir("run_bad_out");
  test::write_text(d + "/file", "x");
  const RunOptions o = options_for(RELOCK_SOURCE_DIR "/rawlogs/lab_desks.rawlog");
  expect_refused(o, d + "/file/out", "cannot write the output folder");
  // A folder of someone else's files is not replaced.
  test::write_text(d + "/theirs/notes.txt", "keep me");
  try {
    run(o, d + "/theirs");
    ADD_FAILURE() << "replaced a folder that is not relock's";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not an output of relock"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(test::exists(d + "/theirs/notes.txt"));
}

}  // namespace
}  // namespace relock::pipeline
