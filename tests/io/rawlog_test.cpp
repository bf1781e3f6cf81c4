#include <gtest/gtest.h>
#include <mrpt/io/CFileGZInputStream.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/poses/CPosePDFParticles.h>
#include <mrpt/serialization/CArchive.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>

#include "relock/core/error.h"
#include "relock/io/observation_rfid_phase.h"
#include "relock/io/rawlog_info.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/rawlog_writer.h"
#include "test_util.h"

namespace relock::io {
namespace {
namespace fs = std::filesystem;

const std::string kDatasets = "/usr/share/mrpt/datasets";

std::shared_ptr<mrpt::obs::CObservation2DRangeScan> make_scan(double t, int rays) {
  auto s = std::make_shared<mrpt::obs::CObservation2DRangeScan>();
  s->timestamp = mrpt::Clock::fromDouble(t);
  s->sensorLabel = "LIDAR";
  s->aperture = 2 * M_PI;
  s->maxRange = 12.0f;
  s->resizeScan(rays);
  for (int i = 0; i < rays; ++i) {
    s->setScanRange(i, 1.0f + 0.01f * i);
    s->setScanRangeValidity(i, true);
  }
  return s;
}

std::shared_ptr<CObservationRFIDPhase> make_rfid(double t, int n) {
  auto o = std::make_shared<CObservationRFIDPhase>();
  o->timestamp = mrpt::Clock::fromDouble(t);
  o->sensorLabel = "RFID";
  for (int i = 0; i < n; ++i)
    o->reads.push_back({mrpt::Clock::fromDouble(t + 0.001 * i), "E2" + std::to_string(i % 3), 1 + i % 2,
                        0.1 * i, -60.0 - i, 866.9e6});
  o->antennas.push_back({1, mrpt::poses::CPose3D(0, 0.2, 0.8, M_PI / 2, 0, 0), 100 * M_PI / 180});
  o->antennas.push_back({2, mrpt::poses::CPose3D(0, -0.2, 0.8, -M_PI / 2, 0, 0), 100 * M_PI / 180});
  return o;
}

// A small recording: odometry at 20 Hz along a curve, scans at 10 Hz, RFID at 5 Hz.
void write_sample(const std::string& path, RawlogFormat format) {
  RawlogWriter w(path, format);
  for (int i = 0; i < 40; ++i) {
    const double t = 100.0 + 0.05 * i;
    w.add_odometry({t, {0.01 * i, 0.002 * i * i, 0.01 * i}});
    if (i % 2 == 0) w.add_observation(make_scan(t + 0.01, 90));
    if (i % 4 == 0) w.add_observation(make_rfid(t + 0.02, 6));
  }
  w.close();
}

struct Collected {
  std::vector<OdometryEvent> odo;
  std::vector<ScanEvent> scans;
  std::vector<RfidEvent> rfid;
  RawlogStats stats;
};

Collected read_all(const std::string& path) {
  RawlogReader r(path);
  Collected c;
  RawlogEvent e;
  while (r.next(e)) {
    if (auto* o = std::get_if<OdometryEvent>(&e)) c.odo.push_back(*o);
    if (auto* s = std::get_if<ScanEvent>(&e)) c.scans.push_back(*s);
    if (auto* f = std::get_if<RfidEvent>(&e)) c.rfid.push_back(*f);
  }
  c.stats = r.stats();
  return c;
}

class RawlogRoundTrip : public ::testing::TestWithParam<RawlogFormat> {};

TEST_P(RawlogRoundTrip, EveryEventComesBackInTimeOrder) {
  const std::string p = test::temp_dir("rawlog_rt") + "/sample.rawlog";
  write_sample(p, GetParam());
  ASSERT_FALSE(fs::exists(p + ".tmp"));
  const Collected c = read_all(p);
  ASSERT_EQ(c.odo.size(), 40u);
  ASSERT_EQ(c.scans.size(), 20u);
  ASSERT_EQ(c.rfid.size(), 10u);
  EXPECT_EQ(c.stats.time_regressions, 0u);
  EXPECT_EQ(c.stats.format(),
            GetParam() == RawlogFormat::kObservationsOnly ? "observations-only" : "actions-observations");
  // The actions-observations format stores increments: compare relative to the first pose.
  for (std::size_t i = 0; i < c.odo.size(); ++i) {
    EXPECT_NEAR(c.odo[i].sample.t, 100.0 + 0.05 * i, 1e-6);
    EXPECT_NEAR(c.odo[i].sample.pose.x - c.odo[0].sample.pose.x, 0.01 * i, 1e-9);
    EXPECT_NEAR(c.odo[i].sample.pose.y - c.odo[0].sample.pose.y, 0.002 * i * i, 1e-9);
    EXPECT_NEAR(c.odo[i].sample.pose.yaw, 0.01 * i, 1e-9);
  }
  EXPECT_EQ(c.scans[3].scan->getScanSize(), 90u);
  EXPECT_FLOAT_EQ(c.scans[3].scan->getScanRange(10), 1.1f);
  const RfidEvent& r = c.rfid[2];
  ASSERT_EQ(r.reads.size(), 6u);
  EXPECT_NEAR(r.reads[5].t, 100.0 + 0.05 * 8 + 0.02 + 0.005, 1e-6);
  EXPECT_EQ(r.reads[5].epc, "E22");
  EXPECT_EQ(r.reads[5].antenna, 2);
  EXPECT_DOUBLE_EQ(r.reads[5].phase, 0.5);
  EXPECT_DOUBLE_EQ(r.reads[5].rssi, -65.0);
  EXPECT_DOUBLE_EQ(r.reads[5].freq, 866.9e6);
  ASSERT_EQ(r.antennas.size(), 2u);
  EXPECT_NEAR(r.antennas[1].y, -0.2, 1e-12);
  EXPECT_NEAR(r.antennas[1].yaw, -M_PI / 2, 1e-12);
  double last = -1;
  for (const auto& o : c.odo) {
    EXPECT_GT(o.sample.t, last);
    last = o.sample.t;
  }
}

INSTANTIATE_TEST_SUITE_P(BothFormats, RawlogRoundTrip,
                         ::testing::Values(RawlogFormat::kObservationsOnly, RawlogFormat::kActionsObservations));

// The actions of a rawlog as MRPT reads them.
std::vector<mrpt::obs::CActionRobotMovement2D::Ptr> actions_of(const std::string& path) {
  mrpt::io::CFileGZInputStream f(path);
  auto ar = mrpt::serialization::archiveFrom(f);
  std::vector<mrpt::obs::CActionRobotMovement2D::Ptr> out;
  for (;;) {
    mrpt::serialization::CSerializable::Ptr obj;
    try {
      obj = ar.ReadObject();
    } catch (const std::exception&) {
      break;
    }
    if (auto acts = std::dynamic_pointer_cast<mrpt::obs::CActionCollection>(obj))
      for (const auto& a : *acts)
        if (auto mv = std::dynamic_pointer_cast<mrpt::obs::CActionRobotMovement2D>(a.get_ptr())) out.push_back(mv);
  }
  return out;
}

TEST(RawlogWriter, WritesTheMotionModelInItsDocumentedUnits) {
  const std::string d = test::temp_dir("rawlog_motion");
  ActionOptions a;
  auto& m = a.motion;
  m.a1 = 0.1, m.a2 = 0.002, m.a3 = 5.0, m.a4 = 0.1, m.min_std_xy = 0.02, m.min_std_yaw = 1.0 * M_PI / 180;
  {
    RawlogWriter w(d + "/g.rawlog", RawlogFormat::kActionsObservations, 1, a);
    w.add_odometry({1.0, {0, 0, 0}});
    w.add_odometry({2.0, {2, 0, 0}});          // 2 m straight
    w.add_odometry({3.0, {2, 0, M_PI / 2}});  // 90 deg on the spot
    w.close();
  }
  const auto g = actions_of(d + "/g.rawlog");
  ASSERT_EQ(g.size(), 3u);
  const auto cov = [](const mrpt::obs::CActionRobotMovement2D& act) {
    auto pdf = std::dynamic_pointer_cast<mrpt::poses::CPosePDFGaussian>(act.poseChange.get_ptr());
    EXPECT_TRUE(pdf);
    return pdf ? pdf->cov : mrpt::math::CMatrixDouble33();
  };
  const double deg = M_PI / 180;
  const double single = 1e-7;  // MRPT stores the covariance in single precision
  // Straight: std_xy = 0.02 + 0.1 * 2, std_yaw = 1 + 5 * 2 deg (MRPT puts the yaw's lever arm on y).
  EXPECT_NEAR(std::sqrt(cov(*g[1])(0, 0)), 0.22, single);
  EXPECT_NEAR(std::sqrt(cov(*g[1])(2, 2)), 11 * deg, single);
  // Turn: std_xy = 0.02 + 0.002 * 90, std_yaw = 1 + 0.1 * 90 deg.
  EXPECT_NEAR(std::sqrt(cov(*g[2])(0, 0)), 0.2, single);
  EXPECT_NEAR(std::sqrt(cov(*g[2])(2, 2)), 10 * deg, single);

  // Thrun: sampled increments, the raw increment kept exactly for relock.
  a.motion.model = "thrun";
  a.motion.thrun_samples = 50;
  {
    RawlogWriter w(d + "/t.rawlog", RawlogFormat::kActionsObservations, 1, a);
    w.add_odometry({1.0, {0, 0, 0}});
    w.add_odometry({2.0, {1, 0.5, 0.3}});
    w.close();
  }
  const auto t = actions_of(d + "/t.rawlog");
  ASSERT_EQ(t.size(), 2u);
  auto parts = std::dynamic_pointer_cast<mrpt::poses::CPosePDFParticles>(t[1]->poseChange.get_ptr());
  ASSERT_TRUE(parts);
  EXPECT_EQ(parts->size(), 50u);
  RawlogReader r(d + "/t.rawlog");
  RawlogEvent ev;
  std::vector<core::Pose2D> poses;
  while (r.next(ev))
    if (const auto* o = std::get_if<OdometryEvent>(&ev)) poses.push_back(o->sample.pose);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_NEAR(poses[1].x - poses[0].x, 1.0, 1e-9);
  EXPECT_NEAR(poses[1].yaw - poses[0].yaw, 0.3, 1e-9);

  ActionOptions bad;
  bad.motion.model = "ackermann";
  EXPECT_THROW(RawlogWriter(d + "/b.rawlog", RawlogFormat::kActionsObservations, 1, bad), Error);
}

TEST(RawlogWriter, LeavesNothingWhenNotClosed) {
  const std::string p = test::temp_dir("rawlog_abort") + "/x.rawlog";
  {
    RawlogWriter w(p, RawlogFormat::kObservationsOnly);
    w.add_odometry({1.0, {}});
  }
  EXPECT_FALSE(fs::exists(p));
  EXPECT_FALSE(fs::exists(p + ".tmp"));
}

std::string error_of(const std::string& path) {
  try {
    read_all(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RawlogReader, TruncatedOrCorruptFilesAreErrorsThatSayWhere) {
  const std::string d = test::temp_dir("rawlog_bad");
  write_sample(d + "/good.rawlog", RawlogFormat::kObservationsOnly);
  std::ifstream in(d + "/good.rawlog", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  for (double frac : {0.3, 0.6, 0.95}) {
    const std::string p = test::write_text(d + "/cut.rawlog", bytes.substr(0, bytes.size() * frac));
    const std::string e = error_of(p);
    EXPECT_NE(e.find("cut.rawlog: truncated file"), std::string::npos) << frac << ": " << e;
    EXPECT_NE(e.find("at entry"), std::string::npos) << e;
  }
  EXPECT_NE(error_of(test::write_text(d + "/text.rawlog", "not a rawlog at all\n")).find("text.rawlog: corrupt"),
            std::string::npos);
  EXPECT_NE(error_of(d + "/none.rawlog").find("none.rawlog: no such file"), std::string::npos);
  EXPECT_NE(error_of(d).find("is a directory"), std::string::npos);
}

TEST(RawlogReader, UnregisteredClassIsAnErrorNamingIt) {
  // An observation class whose name MRPT does not know, as a rawlog from a
  // program with other plugins would contain: rename our class in the bytes.
  const std::string d = test::temp_dir("rawlog_unknown");
  {
    RawlogWriter w(d + "/a.rawlog", RawlogFormat::kObservationsOnly, 0);
    w.add_observation(make_rfid(1.0, 2));
    w.close();
  }
  std::string out;
  ASSERT_EQ(test::run("gzip -dc '" + d + "/a.rawlog' > '" + d + "/plain.rawlog'", out), 0) << out;
  std::ifstream in(d + "/plain.rawlog", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto pos = bytes.find("CObservationRFIDPhase");
  ASSERT_NE(pos, std::string::npos);
  bytes.replace(pos, 5, "CObsX");
  const std::string e = error_of(test::write_text(d + "/b.rawlog", bytes));
  EXPECT_NE(e.find("b.rawlog: corrupt entry or unregistered class"), std::string::npos) << e;
  EXPECT_NE(e.find("CObsXrvationRFIDPhase"), std::string::npos) << e;
}

// `rawlog-edit --info` figures: overall objects and occurrences per sensor label.
struct EditInfo {
  std::size_t objects = 0;
  std::map<std::string, std::size_t> per_label;
};

EditInfo rawlog_edit_info(const std::string& path, const std::string& plugin = "") {
  std::string out;
  const std::string cmd = test::rawlog_edit() + " " + (plugin.empty() ? "" : "-p '" + plugin + "' ") + "--info -i '" + path + "'";
  EXPECT_EQ(test::run(cmd, out), 0) << out;
  EditInfo info;
  std::smatch m;
  if (std::regex_search(out, m, std::regex("Overall number of objects\\s*:\\s*(\\d+)")))
    info.objects = std::stoul(m[1]);
  const std::regex row("Sensor \\(Label/Occurs/Rate/Durat.\\)\\s*:\\s*(\\S*)\\s*/\\s*(\\d+)|\\n\\s+(\\S*)\\s*/\\s*(\\d+)\\s*/");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), row); it != std::sregex_iterator(); ++it) {
    const auto& mm = *it;
    if (mm[2].matched) info.per_label[mm[1]] = std::stoul(mm[2]);
    if (mm[4].matched) info.per_label[mm[3]] = std::stoul(mm[4]);
  }
  return info;
}

void expect_counts_agree_with_rawlog_edit(const std::string& path) {
  const RawlogInfo ours = summarize_rawlog(path);
  const EditInfo theirs = rawlog_edit_info(path);
  // rawlog-edit pairs actions with frames and skips a frame with no action
  // before it (uwb_ro-localization_demo starts with one); relock reads it.
  EXPECT_EQ(ours.stats.entries - ours.stats.unpaired_sensory_frames, theirs.objects) << path;
  if (ours.stats.unpaired_sensory_frames == 0) {
    EXPECT_EQ(ours.stats.per_label, theirs.per_label) << path;
  }
}

TEST(RawlogReader, ReadsMrptDatasetsInBothFormatsAsRawlogEditCountsThem) {
  if (!fs::exists(kDatasets)) GTEST_SKIP() << kDatasets << " missing (package mrpt-common)";
  const std::string d = test::temp_dir("mrpt_datasets");
  for (const std::string name : {"localization_demo.rawlog", "uwb_ro-localization_demo.rawlog",
                                 "tests_rgbd.rawlog",
                                 "graphslam-engine-demos/action_observations_map/simul.rawlog"}) {
    const std::string gz = kDatasets + "/" + name;  // MRPT ships them gzip-compressed
    SCOPED_TRACE(name);
    expect_counts_agree_with_rawlog_edit(gz);
    // The same data uncompressed.
    const std::string plain = d + "/" + fs::path(name).filename().string();
    std::string out;
    ASSERT_EQ(test::run("gzip -dc '" + gz + "' > '" + plain + "'", out), 0) << out;
    expect_counts_agree_with_rawlog_edit(plain);
    const RawlogInfo a = summarize_rawlog(gz), b = summarize_rawlog(plain);
    EXPECT_EQ(a.stats.per_class, b.stats.per_class);
    EXPECT_DOUBLE_EQ(a.odometry_distance_m, b.odometry_distance_m);
  }
  const RawlogInfo loc = summarize_rawlog(kDatasets + "/localization_demo.rawlog");
  EXPECT_EQ(loc.stats.format(), "actions-observations");
  EXPECT_EQ(loc.scans, 37u);
  EXPECT_EQ(loc.odometry_samples, 37u);
  EXPECT_EQ(loc.scan_rays, 361u);
  EXPECT_EQ(summarize_rawlog(kDatasets + "/uwb_ro-localization_demo.rawlog").stats.unpaired_sensory_frames, 1u);
  EXPECT_EQ(summarize_rawlog(kDatasets + "/tests_rgbd.rawlog").stats.format(), "observations-only");
  EXPECT_EQ(summarize_rawlog(kDatasets + "/tests_rgbd.rawlog").stats.skipped.at("mrpt::obs::CObservation3DRangeScan"),
            1u);
}

TEST(MrptPlugin, RawlogEditReadsRelockRawlogsWithThePlugin) {
  const std::string p = test::temp_dir("plugin") + "/sample.rawlog";
  write_sample(p, RawlogFormat::kObservationsOnly);
  // Without the plugin MRPT cannot deserialize the RFID observation and stops
  // at the first one (silently: rawlog-edit exits 0 after two entries)...
  EXPECT_LT(rawlog_edit_info(p).objects, 70u);
  // ... with it, every entry is read and the RFID sensor is listed.
  const EditInfo info = rawlog_edit_info(p, RELOCK_MRPT_PLUGIN);
  EXPECT_EQ(info.objects, 40u + 20u + 10u);
  EXPECT_EQ(info.per_label.at("RFID"), 10u);
  EXPECT_EQ(info.per_label.at("LIDAR"), 20u);
  const RawlogInfo ours = summarize_rawlog(p);
  EXPECT_EQ(ours.stats.entries, info.objects);
  EXPECT_EQ(ours.stats.per_label, info.per_label);
  EXPECT_EQ(ours.rfid_reads, 60u);
  EXPECT_EQ(ours.distinct_epcs, 3u);
  EXPECT_EQ(ours.reads_per_antenna.at(1), 30u);
}

// Progress comes from the reader's real position in the uncompressed
// stream: monotonic, and exactly 1 at the end, gzip-compressed or plain.
TEST(RawlogReader, FractionReadGrowsToOneOnCompressedAndPlainFiles) {
  const std::string gz = RELOCK_SOURCE_DIR "/rawlogs/lab_o.rawlog";
  const std::string d = test::temp_dir("rawlog_fraction");
  ASSERT_EQ(std::system(("gzip -dc " + gz + " > " + d + "/plain.rawlog").c_str()), 0);
  for (const std::string& path : {gz, d + "/plain.rawlog"}) {
    RawlogReader reader(path);
    RawlogEvent ev;
    double last = 0.0;
    std::size_t n = 0;
    double at_half_events = NAN;
    while (reader.next(ev)) {
      const double f = reader.fraction_read();
      ASSERT_GE(f, last) << path;
      last = f;
      if (++n == 2000) at_half_events = f;
    }
    EXPECT_DOUBLE_EQ(reader.fraction_read(), 1.0) << path;
    EXPECT_GT(at_half_events, 0.0) << path;
    EXPECT_LT(at_half_events, 1.0) << path;
  }
}

}  // namespace
}  // namespace relock::io
