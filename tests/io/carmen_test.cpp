#include "relock/io/carmen.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "relock/core/error.h"
#include "relock/io/rawlog_reader.h"
#include "test_util.h"

namespace relock::io {
namespace {

// One FLASER line: the laser pose 0.1 m ahead of the odometry pose.
std::string flaser(const std::vector<double>& ranges, double x, double t) {
  std::string l = "FLASER " + std::to_string(ranges.size());
  char buf[64];
  for (double r : ranges) std::snprintf(buf, sizeof buf, " %.2f", r), l += buf;
  std::snprintf(buf, sizeof buf, " %.6f 0.000000 0.000000", x + 0.1);
  l += buf;
  std::snprintf(buf, sizeof buf, " %.6f 0.000000 0.000000 %.6f nohost %.6f\n", x, t, t);
  return l + buf;
}

std::string odom(double x, double t) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "ODOM %.6f 0.000000 0.000000 0.5 0 0 %.6f nohost %.6f\n", x, t, t);
  return buf;
}

std::string error_of(const std::string& path, const CarmenOptions& o = {}) {
  try {
    read_carmen(path, o);
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

TEST(Carmen, ReadsFlaserAndOdomWithTheirStampsAndTheLaserMount) {
  const std::string d = test::temp_dir("carmen");
  // Three beams; the laser 0.1 m ahead of the odometry pose; one no-return.
  const std::string log =
      "# comment\n"
      "PARAM robot_frontlaser_offset 0.1 nohost 0\n"
      "ODOM 0.0 0.0 0.0 0 0 0 99.5 host 99.5\n"
      "FLASER 3 1.0 81.91 2.5 0.1 0.0 0.0 0.0 0.0 0.0 100.000001 host 100.1\n"
      "FLASER 3 1.1 1.2 1.3 1.1 0.0 0.0 1.0 0.0 0.0 100.250000 host 100.3\n";
  CarmenOptions o;
  o.no_return_m = 80;
  CarmenReport rep;
  const auto rec = read_carmen(test::write_text(d + "/a.clf", log), o, &rep);
  ASSERT_EQ(rec.scans.size(), 2u);
  ASSERT_EQ(rec.odometry.size(), 2u);  // from the FLASER lines (the default)
  EXPECT_EQ(rep.lines_ignored, 1u);     // the ODOM line
  EXPECT_EQ(rep.no_return_from, "option");
  EXPECT_DOUBLE_EQ(rec.scans[0].t, 100.000001);
  EXPECT_DOUBLE_EQ(rec.odometry[0].t, 100.000001);
  EXPECT_FLOAT_EQ(rec.scans[0].ranges[1], 0.0f);  // no return
  EXPECT_FLOAT_EQ(rec.scans[0].ranges[2], 2.5f);
  EXPECT_NEAR(rec.scans[0].angle_min, -M_PI / 2, 1e-12);
  EXPECT_NEAR(rec.scans[0].angle_step, M_PI / 2, 1e-12);
  EXPECT_NEAR(rec.lidar.x, 0.1, 1e-12);
  EXPECT_NEAR(rec.odometry[1].pose.x, 1.0, 1e-12);
  // The same, gzip-compressed.
  std::string out;
  ASSERT_EQ(test::run("gzip -c " + d + "/a.clf > " + d + "/a.clf.gz", out), 0);
  EXPECT_EQ(read_carmen(d + "/a.clf.gz", o).scans.size(), 2u);
  // ODOM lines instead.
  o.odometry = "odom";
  const auto by_odom = read_carmen(d + "/a.clf", o);
  ASSERT_EQ(by_odom.odometry.size(), 1u);
  EXPECT_DOUBLE_EQ(by_odom.odometry[0].t, 99.5);
}

// A log whose laser marks "no return" with 50.00 m: 40 scans of 10 beams,
// every third beam at 50.00, the others real walls 1..30 m away (one at
// 49.99 m, just short of the mark, which stays).
std::string no_return_50_log(const std::string& params) {
  std::string log = "# no-return test\n" + params;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> wall(1.0, 30.0);
  for (int i = 0; i < 40; ++i) {
    std::vector<double> r(10);
    for (int b = 0; b < 10; ++b) r[b] = b % 3 == 0 ? 50.0 : wall(rng);
    if (i == 5) r[1] = 49.99;
    log += flaser(r, 0.1 * i, 10.0 + 0.2 * i);
  }
  return log;
}

void expect_50_m_dropped(const CsvRecording& rec, const CarmenReport& rep) {
  EXPECT_DOUBLE_EQ(rep.no_return_m, 50.0);
  EXPECT_EQ(rep.no_return_readings, 40u * 4);  // beams 0, 3, 6, 9
  ASSERT_EQ(rec.scans.size(), 40u);
  for (const auto& s : rec.scans) {
    EXPECT_DOUBLE_EQ(s.max_range, 50.0);
    for (int b = 0; b < 10; ++b)
      if (b % 3 == 0)
        EXPECT_EQ(s.ranges[b], 0.0f);
      else
        EXPECT_GT(s.ranges[b], 0.9f);
  }
  EXPECT_FLOAT_EQ(rec.scans[5].ranges[1], 49.99f);
}

TEST(Carmen, NoReturnAt50MetresFromAParamLine) {
  const std::string d = test::temp_dir("carmen_nr_param");
  for (const std::string name : {"robot_front_laser_max", "laser_front_laser_max_range"}) {
    CarmenReport rep;
    const auto rec = read_carmen(
        test::write_text(d + "/p.clf", no_return_50_log("PARAM robot_rear_laser_max 20.0 nohost 0\nPARAM " + name +
                                                        " 50.0 nohost 0\n")),
        {}, &rep);
    EXPECT_EQ(rep.no_return_from, "PARAM " + name);  // the rear laser's is not the front one's
    expect_50_m_dropped(rec, rep);
  }
}

TEST(Carmen, NoReturnAt50MetresFromTheReadingsAlone) {
  const std::string d = test::temp_dir("carmen_nr_detect");
  CarmenReport rep;
  const auto rec = read_carmen(test::write_text(d + "/n.clf", no_return_50_log("")), {}, &rep);
  EXPECT_EQ(rep.no_return_from, "readings");
  expect_50_m_dropped(rec, rep);
  // The old fixed 80 m limit would have kept all 160 readings at 50 m.
  // Without a repeated maximum nothing is taken for a no-return mark.
  std::string spread;
  for (int i = 0; i < 20; ++i) spread += flaser({1.0 + i, 2.0 + i, 3.0 + 0.5 * i}, 0.1 * i, 1.0 + i);
  CarmenReport none;
  const auto kept = read_carmen(test::write_text(d + "/s.clf", spread), {}, &none);
  EXPECT_EQ(none.no_return_from, "none");
  EXPECT_EQ(none.no_return_readings, 0u);
  EXPECT_FLOAT_EQ(kept.scans[19].ranges[1], 21.0f);  // the largest reading stays valid
  EXPECT_GT(kept.scans[19].max_range, 21.0);
}

TEST(Carmen, StampsUpToOneSecondOutOfOrderArePutInOrderAndCounted) {
  const std::string d = test::temp_dir("carmen_order");
  // 1000 scans at 10 Hz; 300 of them (every third) stamped 0.5..1 s before
  // the line above them, the odometry x of each line encoding its index.
  const auto stamp = [](int i) {
    const double t = 100.0 + 0.1 * i;
    return i % 3 == 1 && i < 900 ? t - 0.1 - (0.5037 + 0.0049 * ((i / 3) % 101)) : t;
  };
  std::string log;
  for (int i = 0; i < 1000; ++i) log += flaser({1.0, 2.0, 3.0}, 0.01 * i, stamp(i));
  CarmenReport rep;
  const auto rec = read_carmen(test::write_text(d + "/o.clf", log), {}, &rep);
  EXPECT_EQ(rep.scans_reordered, 300u);
  EXPECT_EQ(rep.duplicate_stamps, 0u);
  EXPECT_NEAR(rep.largest_step_back_s, 0.5037 + 0.0049 * 100, 1e-6);
  ASSERT_EQ(rec.scans.size(), 1000u);
  ASSERT_EQ(rec.odometry.size(), 1000u);
  for (std::size_t k = 1; k < rec.scans.size(); ++k) {
    EXPECT_LT(rec.scans[k - 1].t, rec.scans[k].t);
    EXPECT_EQ(rec.odometry[k].t, rec.scans[k].t);  // each scan keeps its own odometry pose
  }
  const auto at = [&](double t) {
    for (std::size_t k = 0; k < rec.scans.size(); ++k)
      if (std::abs(rec.scans[k].t - t) < 1e-9) return k;
    return rec.scans.size();
  };
  ASSERT_LT(at(stamp(4)), rec.scans.size());
  EXPECT_NEAR(rec.odometry[at(stamp(4))].pose.x, 0.04, 1e-9);
  EXPECT_LT(at(stamp(4)), at(stamp(3)));  // put before the line above it

  // The same out of order on ODOM lines, with --odometry odom.
  std::string with_odom = flaser({1.0, 2.0}, 0.0, 99.0);
  for (int i = 0; i < 1000; ++i) with_odom += odom(0.01 * i, stamp(i));
  CarmenOptions o;
  o.odometry = "odom";
  CarmenReport orep;
  const auto r2 = read_carmen(test::write_text(d + "/oo.clf", with_odom), o, &orep);
  EXPECT_EQ(orep.odometry_reordered, 300u);
  EXPECT_EQ(orep.scans_reordered, 0u);
  ASSERT_EQ(r2.odometry.size(), 1000u);
  for (std::size_t k = 1; k < r2.odometry.size(); ++k) EXPECT_LT(r2.odometry[k - 1].t, r2.odometry[k].t);

  // 10 s back is refused, naming the line; a narrower window refuses 1 s.
  const std::string far = flaser({1, 2}, 0, 50.0) + flaser({1, 2}, 0, 60.0) + flaser({1, 2}, 0, 50.0);
  const std::string e = error_of(test::write_text(d + "/far.clf", far));
  EXPECT_NE(e.find("far.clf:3: FLASER: stamp 50.000000 is 10.000 s before line 2's"), std::string::npos) << e;
  CarmenOptions narrow;
  narrow.reorder_window_s = 0.5;
  EXPECT_NE(error_of(d + "/o.clf", narrow).find("o.clf:2: FLASER"), std::string::npos) << error_of(d + "/o.clf", narrow);
}

TEST(Carmen, OdomAndFlaserInterleavedGiveOneActionPerScan) {
  const std::string d = test::temp_dir("carmen_interleaved");
  // 1 m/s along x: ODOM at 20 Hz, FLASER at 5 Hz between them, 10 s.
  std::string log = "# interleaved\n";
  for (int j = 0; j <= 200; ++j) {
    const double t = 100.0 + 0.05 * j;
    log += odom(t - 100.0, t);
    if (j % 4 == 0 && j < 200) log += flaser({1.0, 2.0, 3.0}, t + 0.01 - 100.0, t + 0.01);
  }
  const std::string clf = test::write_text(d + "/i.clf", log);
  for (const std::string source : {"odom", "flaser"}) {
    CarmenOptions o;
    o.odometry = source;
    const auto rec = read_carmen(clf, o);
    ASSERT_EQ(rec.scans.size(), 50u);
    ASSERT_EQ(rec.odometry.size(), source == "odom" ? 201u : 50u);
    ActionOptions a;
    a.one_step_per_frame = true;
    const std::string out = d + "/i_" + source + ".rawlog";
    const auto counts = write_rawlog(rec, out, RawlogFormat::kActionsObservations, 0.05, 1, a, "[import]\nx = 1\n");
    EXPECT_EQ(counts.actions, 50u) << source;
    RawlogReader reader(out);
    RawlogEvent ev;
    std::vector<OdometryEvent> odo;
    std::vector<double> scan_t;
    while (reader.next(ev)) {
      if (const auto* e = std::get_if<OdometryEvent>(&ev)) odo.push_back(*e);
      if (const auto* s = std::get_if<ScanEvent>(&ev)) scan_t.push_back(s->t);
    }
    EXPECT_EQ(reader.stats().action_entries, 50u) << source;
    EXPECT_EQ(reader.stats().sensory_frame_entries, 50u) << source;
    EXPECT_EQ(reader.stats().unpaired_sensory_frames, 0u);
    ASSERT_EQ(odo.size(), 50u);
    ASSERT_EQ(scan_t.size(), 50u);
    for (std::size_t k = 0; k < odo.size(); ++k) {
      // Each action ends where its scan was taken: x = t - 100 (interpolated between ODOM samples).
      EXPECT_NEAR(odo[k].sample.t, scan_t[k], 1e-6);
      EXPECT_NEAR(odo[k].sample.pose.x - odo[0].sample.pose.x, scan_t[k] - scan_t[0], 1e-6) << source << " " << k;
    }
    ASSERT_EQ(reader.stats().notes.size(), 1u);
    EXPECT_EQ(reader.stats().per_label.count(""), 0u) << "the note is listed by what it is, not as '(no label)'";
    EXPECT_EQ(reader.stats().per_label.at("(relock import note)"), 1u);
    const std::string& note = reader.stats().notes[0];
    EXPECT_NE(note.find("[import]\nx = 1\n"), std::string::npos);
    if (source == "odom") {
      // 201 samples + 50 interpolated, 50 actions; the 4 ODOM samples after the last scan are left out.
      EXPECT_NE(note.find("steps_merged = 197\n"), std::string::npos) << note;
      EXPECT_NE(note.find("odometry_interpolated_at_scans = 50\n"), std::string::npos) << note;
      EXPECT_NE(note.find("trailing_odometry_dropped = 4\n"), std::string::npos) << note;
    } else {
      EXPECT_NE(note.find("steps_merged = 0\n"), std::string::npos) << note;
    }
    EXPECT_NE(note.find("[motion_model]\n"), std::string::npos) << note;
  }
}

TEST(Carmen, ReadsRobotlaser1WithAndWithoutRemissions) {
  const std::string d = test::temp_dir("carmen_robotlaser");
  // 5 beams from -45 deg in 22.5 deg steps, 30 m maximum range (one reading
  // at it), the laser 0.2 m ahead of the robot, facing along it.
  const std::string head = "ROBOTLASER1 0 -0.785398 1.570796 0.392699 30.0 0.01 0 5 1.0 2.0 30.0 4.0 5.0";
  const std::string tail = " 1.2 0.0 0.0 1.0 0.0 0.0 0.3 0.0 0.5 0.2";
  const std::string log = "# robotlaser\n" + head + " 2 7 8" + tail + " 0.0 200.000000 host 200.0\n" +  // logger's format
                          head + tail + " 201.000000 host 201.0\n" +  // older: no remissions, no turn_axis
                          "FLASER 2 1 1 0 0 0 0 0 0 200.5 host 200.5\n";  // the same laser again: ignored
  CarmenReport rep;
  const auto rec = read_carmen(test::write_text(d + "/r.clf", log), {}, &rep);
  EXPECT_EQ(rep.laser_lines, "ROBOTLASER1");
  EXPECT_EQ(rep.no_return_from, "ROBOTLASER1");
  EXPECT_EQ(rep.lines_ignored, 1u);
  ASSERT_EQ(rec.scans.size(), 2u);
  EXPECT_DOUBLE_EQ(rec.scans[0].t, 200.0);
  EXPECT_DOUBLE_EQ(rec.scans[1].t, 201.0);
  EXPECT_NEAR(rec.scans[0].angle_min, -M_PI / 4, 1e-6);
  EXPECT_NEAR(rec.scans[0].angle_step, M_PI / 8, 1e-6);
  EXPECT_DOUBLE_EQ(rec.scans[0].max_range, 30.0);
  EXPECT_EQ(rec.scans[0].ranges[2], 0.0f);  // at the maximum range: no return
  EXPECT_FLOAT_EQ(rec.scans[1].ranges[4], 5.0f);
  EXPECT_NEAR(rec.lidar.x, 0.2, 1e-9);
  ASSERT_EQ(rec.odometry.size(), 2u);
  EXPECT_NEAR(rec.odometry[0].pose.x, 1.0, 1e-12);
  const std::string bad = test::write_text(d + "/rb.clf", head + " 1.2 0.0 200.0 host 200.0\n");
  EXPECT_NE(error_of(bad).find("rb.clf:1: ROBOTLASER1: expected [num_remissions"), std::string::npos) << error_of(bad);
}

TEST(Carmen, CommentAndOtherLinesAreSkipped) {
  const std::string d = test::temp_dir("carmen_comments");
  const std::string log =
      "# CARMEN Logfile\n"
      "# file format is one message per line\n"
      "#FLASER 2 1 1 0 0 0 0 0 0 1.0 host 1.0\n"  // a commented-out message
      "\n"
      "   \n"
      "PARAM robot_width 0.5 nohost 0\n"
      "SYNC 1.5 host 1.5\n"
      "TRUEPOS 0 0 0 0 0 0 1.5 host 1.5\n" +
      flaser({1.0, 2.0}, 0.0, 2.0) + "# trailing comment\n" + flaser({1.0, 2.0}, 0.1, 2.1);
  const auto rec = read_carmen(test::write_text(d + "/c.clf", log));
  ASSERT_EQ(rec.scans.size(), 2u);
  EXPECT_DOUBLE_EQ(rec.scans[0].t, 2.0);
}

TEST(Carmen, BadInputNamesTheLine) {
  const std::string d = test::temp_dir("carmen_bad");
  const auto err = [&](const std::string& body) { return error_of(test::write_text(d + "/b.clf", body)); };
  EXPECT_NE(err("FLASER 3 1.0 2.0\n").find("b.clf:1: FLASER: expected 3 ranges"), std::string::npos);
  EXPECT_NE(err("FLASER 2 1 1 0 0 0 0 0 0\n").find("b.clf:1: FLASER: expected poses and a timestamp"), std::string::npos);
  EXPECT_NE(err("FLASER 2 1 x 0 0 0 0 0 0 1 h 1\n").find("b.clf:1: FLASER: a range 'x' is not a number"), std::string::npos);
  EXPECT_NE(err("ODOM 1 2\n").find("b.clf:1: ODOM"), std::string::npos);
  EXPECT_NE(err("FLASER 2 1 1e39 0 0 0 0 0 0 1 h 1\n").find("b.clf:1: FLASER: a range beyond a float's range"),
            std::string::npos)
      << err("FLASER 2 1 1e39 0 0 0 0 0 0 1 h 1\n");
  EXPECT_NE(err("# nothing\n").find("no FLASER, ROBOTLASER1 or ODOM message"), std::string::npos);
  EXPECT_NE(err(odom(0, 1)).find("--odometry flaser, but the log has no FLASER or ROBOTLASER1 line"), std::string::npos);
  CarmenOptions o;
  o.odometry = "odom";
  EXPECT_NE(error_of(test::write_text(d + "/f.clf", flaser({1, 2}, 0, 1)), o).find("no ODOM line"), std::string::npos);
  o.odometry = "wheels";
  EXPECT_NE(error_of(d + "/f.clf", o).find("'wheels' is neither flaser nor odom"), std::string::npos);
}

}  // namespace
}  // namespace relock::io
