// Round trips and bad input for the text formats of docs/FORMATS.md.
#include <gtest/gtest.h>

#include <cmath>

#include "relock/core/error.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/odometry_csv.h"
#include "relock/io/reads_csv.h"
#include "relock/io/tag_results_csv.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "test_util.h"

namespace relock::io {
namespace {

using test::temp_dir;
using test::write_text;

// The error's text, or "" when `f` does not throw relock::Error.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_ERROR_CONTAINS(expr, text)                                    \
  do {                                                                       \
    const std::string msg_ = error_of([&] { (void)(expr); });                \
    EXPECT_NE(msg_.find(text), std::string::npos) << "error was: '" << msg_ << "'"; \
  } while (0)

TEST(TagsCsv, RoundTrip) {
  core::TagMap tags;
  tags.add({"E200A", 1.2, 0.4, 0.8, core::TagRole::kReference});
  tags.add({"E200B", 1.6, -0.4, 0.8, core::TagRole::kTarget});
  tags.add({"E200C", std::nullopt, std::nullopt, 1.1, core::TagRole::kTarget});
  tags.add({"E200D", std::nullopt, std::nullopt, std::nullopt, core::TagRole::kTarget});
  const std::string p = temp_dir("tags") + "/tags.csv";
  write_tags_csv(p, tags);
  const auto back = read_tags_csv(p);
  ASSERT_EQ(back.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto &a = tags.tags()[i], &b = back.tags()[i];
    EXPECT_EQ(a.epc, b.epc);
    EXPECT_EQ(a.role, b.role);
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.y, b.y);
    EXPECT_EQ(a.z, b.z);
  }
  EXPECT_EQ(back.count(core::TagRole::kReference), 1u);
  ASSERT_NE(back.find("E200C"), nullptr);
  EXPECT_FALSE(back.find("E200C")->has_xy());
}

TEST(TagsCsv, BadInput) {
  const std::string d = temp_dir("tags_bad");
  EXPECT_ERROR_CONTAINS(read_tags_csv(d + "/missing.csv"), "missing.csv: no such file");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/a.csv", "epc,x,y,role\nA,1,2,target\n")),
                        "missing column 'z'");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/b.csv", "epc,x,y,z,role\nA,1,two,0,target\n")),
                        "b.csv:2: column 'y': 'two' is not a number");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/c.csv", "epc,x,y,z,role\nA,1,nan,0,target\n")),
                        "c.csv:2: column 'y': 'nan' is not finite");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/d.csv", "epc,x,y,z,role\nA,1,2,0,refrence\n")),
                        "d.csv:2: role 'refrence'");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/e.csv", "epc,x,y,z,role\nA,,,0.8,reference\n")),
                        "e.csv:2: reference tag A needs x, y and z");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/f.csv", "epc,x,y,z,role\nA,1,2,0,target\nA,1,2,0,target\n")),
                        "f.csv:3: duplicate tag EPC A");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/g.csv", "epc,x,y,z,role\nA,1,2\n")),
                        "g.csv:2: expected 5 fields, found 3");
  EXPECT_ERROR_CONTAINS(read_tags_csv(write_text(d + "/h.csv", "")), "h.csv: empty file");
}

TEST(ReadsCsv, RoundTripKeepsMicrosecondsAndPhase) {
  std::vector<core::RfidRead> reads{{12.003114, "E2A", 1, 2.9134, -61.5, 866900000},
                                    {1700000000.000001, "E2B", 2, 6.2831, -70.25, 920625000}};
  const std::string p = temp_dir("reads") + "/reads.csv";
  write_reads_csv(p, reads);
  const auto back = read_reads_csv(p);
  ASSERT_EQ(back.size(), 2u);
  // Exactly: every number is written as the shortest decimal that reads back as itself.
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].t, reads[i].t);
    EXPECT_EQ(back[i].epc, reads[i].epc);
    EXPECT_EQ(back[i].antenna, reads[i].antenna);
    EXPECT_EQ(back[i].phase, reads[i].phase);
    EXPECT_EQ(back[i].rssi, reads[i].rssi);
    EXPECT_EQ(back[i].freq, reads[i].freq);
  }
}

TEST(ReadsCsv, BadInput) {
  const std::string d = temp_dir("reads_bad");
  const std::string h = "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n";
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/a.csv", "t,epc,antenna,phase_rad,freq_hz\n")),
                        "missing column 'rssi_dbm'");
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/b.csv", h + "1.0,A,1,7.0,-60,866900000\n")),
                        "b.csv:2: phase_rad 7.0 is outside [0, 2*pi)");
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/c.csv", h + "1.0,A,1,NaN,-60,866900000\n")),
                        "c.csv:2: column 'phase_rad'");
  EXPECT_ERROR_CONTAINS(
      read_reads_csv(write_text(d + "/d.csv", h + "2.0,A,1,1.0,-60,866900000\n1.0,A,1,1.0,-60,866900000\n")),
      "d.csv:3: time goes backwards");
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/e.csv", h + "1.0,A,one,1.0,-60,866900000\n")),
                        "e.csv:2: column 'antenna': 'one' is not an integer");
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/f.csv", h + "1.0,A,1,1.0,-60,0\n")),
                        "f.csv:2: freq_hz 0 is not positive");
  // 2^32 + 1 would wrap round to port 1 in an int.
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/g.csv", h + "1.0,A,4294967297,1.0,-60,866900000\n")),
                        "g.csv:2: antenna 4294967297 is not a reader port (0..65535)");
  EXPECT_ERROR_CONTAINS(read_reads_csv(write_text(d + "/h.csv", h + "1.0,A,-1,1.0,-60,866900000\n")),
                        "h.csv:2: antenna -1 is not a reader port");
}

TEST(OdometryCsv, PosesRoundTrip) {
  std::vector<core::OdometrySample> odo;
  for (int i = 0; i < 5; ++i) odo.push_back({1000.0 + 0.02 * i, {0.1 * i, -0.05 * i, 0.3 * i - 0.6}});
  const std::string p = temp_dir("odo") + "/odo.csv";
  write_odometry_csv(p, odo, OdometryCsvKind::kPoses);
  const auto back = read_odometry_csv(p, 0.0);
  ASSERT_EQ(back.size(), odo.size());
  for (std::size_t i = 0; i < odo.size(); ++i) {
    EXPECT_NEAR(back[i].t, odo[i].t, 1e-6);
    EXPECT_NEAR(back[i].pose.x, odo[i].pose.x, 1e-6);
    EXPECT_NEAR(back[i].pose.y, odo[i].pose.y, 1e-6);
    EXPECT_NEAR(back[i].pose.yaw, odo[i].pose.yaw, 1e-8);
    EXPECT_FALSE(back[i].has_wheels);
  }
}

TEST(OdometryCsv, WheelIncrementsRoundTripAndIntegrate) {
  const std::string d = temp_dir("odo_wheels");
  const std::string p = write_text(d + "/odo.csv", "t,d_left,d_right\n0.0,0,0\n0.1,0.1,0.1\n0.2,0.1,0.1\n");
  const auto odo = read_odometry_csv(p, 0.5);
  ASSERT_EQ(odo.size(), 3u);
  EXPECT_NEAR(odo.back().pose.x, 0.2, 1e-12);
  EXPECT_TRUE(odo.back().has_wheels);
  write_odometry_csv(d + "/again.csv", odo, OdometryCsvKind::kWheelIncrements);
  const auto back = read_odometry_csv(d + "/again.csv", 0.5);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_NEAR(back[2].d_left, 0.1, 1e-8);
  EXPECT_NEAR(back[2].pose.x, 0.2, 1e-8);
  EXPECT_ERROR_CONTAINS(read_odometry_csv(p, 0.0), "positive wheel base");
}

TEST(OdometryCsv, BadInput) {
  const std::string d = temp_dir("odo_bad");
  EXPECT_ERROR_CONTAINS(read_odometry_csv(write_text(d + "/a.csv", "t,x,y\n0,0,0\n"), 0.4),
                        "missing column 'theta'");
  EXPECT_ERROR_CONTAINS(read_odometry_csv(write_text(d + "/b.csv", "t,x,y,theta\n1,0,0,0\n1,0,0,0\n"), 0.4),
                        "b.csv:3: time does not increase");
  EXPECT_ERROR_CONTAINS(read_odometry_csv(write_text(d + "/c.csv", "t,x,y,theta\n1,0,abc,0\n"), 0.4),
                        "c.csv:2: column 'y': 'abc' is not a number");
}

TEST(Tum, RoundTripPlanarPoses) {
  core::Trajectory t;
  for (int i = 0; i < 10; ++i) t.push_back({1.5e9 + 0.1 * i, {0.3 * i, std::sin(i), core::wrap_to_pi(0.7 * i)}});
  const std::string p = temp_dir("tum") + "/t.tum";
  write_tum(p, t);
  const auto back = read_tum(p);
  ASSERT_EQ(back.size(), t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(back.poses()[i].t, t.poses()[i].t, 1e-6);
    EXPECT_NEAR(back.poses()[i].pose.x, t.poses()[i].pose.x, 1e-6);
    EXPECT_NEAR(back.poses()[i].pose.y, t.poses()[i].pose.y, 1e-6);
    EXPECT_NEAR(core::wrap_to_pi(back.poses()[i].pose.yaw - t.poses()[i].pose.yaw), 0.0, 1e-8);
  }
}

TEST(Tum, BadInput) {
  const std::string d = temp_dir("tum_bad");
  EXPECT_ERROR_CONTAINS(read_tum(write_text(d + "/a.tum", "# only a comment\n")), "a.tum: no poses");
  EXPECT_ERROR_CONTAINS(read_tum(write_text(d + "/b.tum", "0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n")),
                        "b.tum:2: time does not increase");
  EXPECT_ERROR_CONTAINS(read_tum(write_text(d + "/c.tum", "0 0 0 0 0 0 0.5 0.5\n")),
                        "c.tum:1: quaternion is not unit length");
  EXPECT_ERROR_CONTAINS(read_tum(write_text(d + "/e.tum", "0 0 x 0 0 0 0 1\n")), "e.tum:1: expected 8 numbers");
  EXPECT_ERROR_CONTAINS(read_tum(write_text(d + "/f.tum", "0 0 nan 0 0 0 0 1\n")), "f.tum:1: expected 8 numbers");
}

TEST(AntennasIni, RoundTrip) {
  core::AntennaMounts mounts{{1, 0.0, 0.2, 0.8, M_PI / 2, 100 * M_PI / 180},
                             {2, 0.05, -0.2, 0.8, -M_PI / 2, 70 * M_PI / 180}};
  const std::string p = temp_dir("ant") + "/antennas.ini";
  write_antennas_ini(p, mounts);
  const auto back = read_antennas_ini(p);
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].port, mounts[i].port);
    EXPECT_NEAR(back[i].x, mounts[i].x, 1e-9);
    EXPECT_NEAR(back[i].y, mounts[i].y, 1e-9);
    EXPECT_NEAR(back[i].z, mounts[i].z, 1e-9);
    EXPECT_NEAR(back[i].yaw, mounts[i].yaw, 1e-9);
    EXPECT_NEAR(back[i].beam_width, mounts[i].beam_width, 1e-9);
  }
}

TEST(AntennasIni, ReadsTheDocumentedExampleAndRejectsBadInput) {
  const std::string d = temp_dir("ant_bad");
  const auto a = read_antennas_ini(
      write_text(d + "/ok.ini", "[antenna_1]\nx=0.0\ny=0.20\nz=0.80\nyaw_deg=90\nbeam_width_deg=100\n"));
  ASSERT_EQ(a.size(), 1u);
  EXPECT_NEAR(a[0].yaw, M_PI / 2, 1e-12);
  EXPECT_ERROR_CONTAINS(read_antennas_ini(write_text(d + "/a.ini", "[antenna_1]\nyaw=90\n")),
                        "[antenna_1] unknown key 'yaw'");
  EXPECT_ERROR_CONTAINS(read_antennas_ini(write_text(d + "/b.ini", "[antena_1]\nx=0\n")),
                        "section [antena_1] is not of the form [antenna_<port>]");
  EXPECT_ERROR_CONTAINS(read_antennas_ini(write_text(d + "/c.ini", "[antenna_1]\nx=zero\n")),
                        "[antenna_1] x: 'zero' is not a finite number");
  EXPECT_ERROR_CONTAINS(read_antennas_ini(write_text(d + "/d.ini", "[antenna_1]\nbeam_width_deg=-5\n")),
                        "beam_width_deg must be in (0, 360]");
  EXPECT_ERROR_CONTAINS(read_antennas_ini(write_text(d + "/e.ini", "")), "no [antenna_<port>] section");
  EXPECT_ERROR_CONTAINS(read_antennas_ini(write_text(d + "/f.ini", "[antenna_1]\nx=0\n[antenna_01]\nx=1\n")),
                        "f.ini: port 1 is described by two sections");
}

TEST(TagResultsCsv, RoundTripAndBadInput) {
  std::vector<TagResultRow> rows(2);
  rows[0] = {"E1", "target", "located", 1.25, 2.5, 0.8, 1.2, 2.5, 0.8, 0.05, std::nullopt, 120, 0.15, "height not observable; assumed"};
  rows[1].epc = "E2";
  rows[1].role = "reference";
  rows[1].status = "not_located:too few reads (2 < 20)";
  rows[1].n_reads = 2;
  const std::string d = temp_dir("tag_results");
  write_tag_results(d + "/t.csv", rows);
  const auto back = read_tag_results(d + "/t.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].epc, "E1");
  EXPECT_NEAR(*back[0].x_est, 1.25, 1e-4);
  EXPECT_NEAR(*back[0].error, 0.05, 1e-4);
  EXPECT_FALSE(back[0].error_corrected);
  EXPECT_EQ(back[0].n_reads, 120u);
  EXPECT_EQ(back[0].reason, "height not observable; assumed");
  EXPECT_EQ(back[1].status, "not_located:too few reads (2 < 20)");
  EXPECT_FALSE(back[1].x_est);
  EXPECT_ERROR_CONTAINS(read_tag_results(write_text(d + "/bad.csv", "epc,role,status\nA,target,located\n")),
                        "missing column 'x_est'");
}

}  // namespace
}  // namespace relock::io
