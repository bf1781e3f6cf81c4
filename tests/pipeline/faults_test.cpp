// Faults during a run, from simulated lab_desks recordings: the lidar out
// for 30 s, the RFID reader silent for 30 s, the odometry frozen for 5 s or
// jumping 1 m, a reference tag moved, a map shifted or with a shelf the
// world no longer has. The run goes on with every tracker, and summary.json's
// "recording" says what happened, where the simulator put it.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "relock/io/map_loader.h"
#include "relock/pipeline/run.h"
#include "relock/sim/scenario.h"
#include "relock/sim/simulator.h"
#include "relock/sim/world.h"
#include "test_util.h"

namespace relock::pipeline {
namespace {
using Json = nlohmann::json;

const std::string kScenario = RELOCK_SOURCE_DIR "/config/lab_desks.ini";
const std::string kRunConfig = RELOCK_SOURCE_DIR "/config/lab_desks_run.ini";

// lab_desks simulated with `faults`, then run with `trackers`; its summary.
// The pass is cut to 7 m (88 s at 8 cm/s) to keep the test short.
// `settings` go to the run's configuration.
Json run_with_faults(const std::string& name, std::vector<std::string> faults, const std::string& trackers,
                     const std::vector<std::string>& settings = {}, std::vector<std::string>* warnings = nullptr) {
  const std::string d = test::temp_dir("faults_" + name);
  faults.push_back("path.length=7");
  const sim::Scenario s = sim::Scenario::load(kScenario, faults);
  sim::simulate(s, d);
  std::vector<std::string> run_settings{"input.rawlog=" + d + "/lab_desks.rawlog",
                                        "input.tags=" + d + "/lab_desks.tags.csv",
                                        "input.ground_truth=" + d + "/lab_desks.gt.tum", "trackers.enabled=" + trackers};
  run_settings.insert(run_settings.end(), settings.begin(), settings.end());
  const RunOptions o = RunOptions::load(kRunConfig, run_settings);
  RunCallbacks cb;
  cb.warning = [&](const std::string& w) {
    if (warnings) warnings->push_back(w);
  };
  run(o, d + "/out", cb);
  std::ifstream f(d + "/out/summary.json");
  return Json::parse(f);
}

// Every tracker of the run went on to the end of the recording, without a
// span in which it gave no pose (coverage counts none: summary "gaps").
void expect_every_tracker_went_on(const Json& s, const std::string& trackers) {
  std::istringstream names(trackers);
  for (std::string t; names >> t;) {
    ASSERT_TRUE(s["trackers"][t].is_object()) << t;
    EXPECT_GE(s["trackers"][t]["coverage"].get<double>(), 0.95) << t << " " << s["trackers"][t]["gaps"].dump();
  }
}

const std::string kAll = "odometry lidar rfid isar fused";

// The lidar out from 20 s to 50 s: one gap, bounded by the scans on either
// side (5 Hz: within 0.2 s of the outage), and nothing else silent.
TEST(Faults, LidarMissingFor30s) {
  const Json s = run_with_faults("lidar", {"lidar.outages=20 50"}, kAll);
  const Json& lidar = s["recording"]["lidar"];
  ASSERT_EQ(lidar["n_gaps"], 1) << lidar.dump(1);
  EXPECT_NEAR(lidar["gaps"][0]["from_s"].get<double>(), 20.0, 0.2 + 0.02);
  EXPECT_NEAR(lidar["gaps"][0]["to_s"].get<double>(), 50.0, 0.2 + 0.02);
  EXPECT_EQ(s["recording"]["odometry"]["n_gaps"], 0);
  EXPECT_EQ(s["recording"]["odometry"]["n_jumps_removed"], 0);
  expect_every_tracker_went_on(s, kAll);
}

// The reader silent from 20 s to 50 s: one RFID gap; the RFID tracker's
// segments in the silence are rejected for too few reference reads.
TEST(Faults, RfidSilentFor30s) {
  std::vector<std::string> warnings;
  const Json s = run_with_faults("rfid", {"rfid.silences=20 50"}, kAll, {}, &warnings);
  const Json& rfid = s["recording"]["rfid"];
  ASSERT_EQ(rfid["n_gaps"], 1) << rfid.dump(1);
  // Reads come every few ms with tags on both sides of the corridor.
  EXPECT_NEAR(rfid["gaps"][0]["from_s"].get<double>(), 20.0, 0.1);
  EXPECT_NEAR(rfid["gaps"][0]["to_s"].get<double>(), 50.0, 0.1);
  EXPECT_EQ(s["recording"]["lidar"]["n_gaps"], 0);
  EXPECT_GT(s["trackers"]["rfid"]["segments"]["rejected"].get<int>(), 0);
  // Fixed before and after: not the warning of a reader never heard.
  EXPECT_GT(s["trackers"]["rfid"]["segments"]["accepted"].get<int>(), 0);
  for (const auto& w : warnings) EXPECT_EQ(w.find("no RFID segment pose accepted"), std::string::npos) << w;
  expect_every_tracker_went_on(s, kAll);
}

// The reader silent all along: no segment pose, a warning that says so for
// the rfid tracker (its track is the odometry's) and the fused one; the rfid
// tracker dead-reckons (no span without a pose, and no loss warned).
TEST(Faults, RfidSilentAllAlongIsSaid) {
  std::vector<std::string> warnings;
  const Json s = run_with_faults("rfid_never", {"rfid.silences=0 1000"}, "odometry rfid fused", {}, &warnings);
  const auto said = [&](const std::string& what) {
    return std::any_of(warnings.begin(), warnings.end(), [&](const std::string& w) { return w.rfind(what, 0) == 0; });
  };
  EXPECT_TRUE(said("rfid: no RFID segment pose accepted in the whole run")) << ::testing::PrintToString(warnings);
  // The rule behind the reason, named by its keys.
  EXPECT_TRUE(std::any_of(warnings.begin(), warnings.end(), [](const std::string& w) {
    return w.find("most rejected as 'too few reference reads in the segment'") != std::string::npos &&
           w.find("needs [segment] min_reads reference reads") != std::string::npos;
  })) << ::testing::PrintToString(warnings);
  EXPECT_TRUE(said("fused: no RFID segment pose accepted in the whole run")) << ::testing::PrintToString(warnings);
  EXPECT_FALSE(said("rfid: no pose for")) << ::testing::PrintToString(warnings);
  EXPECT_EQ(s["trackers"]["rfid"]["segments"]["accepted"], 0);
  EXPECT_EQ(s["trackers"]["rfid"]["n_gaps"], 0);
  EXPECT_EQ(s["trackers"]["rfid"]["ate_rmse_m"], s["trackers"]["odometry"]["ate_rmse_m"]);
}

// An unknown start: the fused filter has no pose until it has a start
// (the RFID tracker's fix, its path then written from the first odometry
// on). That span is listed from the recording's start, but it is a start
// searched for, not a loss: no "lost there" warning.
TEST(Faults, AGlobalStartsSearchIsNoLoss) {
  std::vector<std::string> warnings;
  const Json s = run_with_faults("global", {}, "odometry lidar rfid fused", {"input.initial_pose=global"}, &warnings);
  const Json& fused = s["trackers"]["fused"];
  ASSERT_GE(fused["n_gaps"].get<int>(), 1) << fused["gaps"].dump();
  EXPECT_EQ(fused["gaps"][0]["from_s"].get<double>(), 0.0);
  EXPECT_EQ(fused["n_gaps"], 1) << fused["gaps"].dump();
  EXPECT_FALSE(std::any_of(warnings.begin(), warnings.end(),
                           [](const std::string& w) { return w.find(": no pose for") != std::string::npos; }))
      << ::testing::PrintToString(warnings);
  EXPECT_LT(fused["final_error_m"].get<double>(), 0.3);
}

// The odometry repeats its pose from 30 s to 35 s (20 Hz): one still span,
// from the last moving sample to the first one after the freeze.
TEST(Faults, OdometryFrozenFor5s) {
  const Json s = run_with_faults("freeze", {"odometry.freezes=30 35"}, kAll);
  const Json& odo = s["recording"]["odometry"];
  ASSERT_EQ(odo["n_still_spans"], 1) << odo.dump(1);
  EXPECT_NEAR(odo["still_spans"][0]["from_s"].get<double>(), 30.0, 0.05 + 1e-6);
  EXPECT_NEAR(odo["still_spans"][0]["to_s"].get<double>(), 35.0, 0.05 + 1e-6);
  EXPECT_EQ(odo["n_jumps_removed"], 0);
  expect_every_tracker_went_on(s, "odometry lidar isar fused");
  // The robot drove 0.4 m on frozen wheels: the RFID estimator's phases
  // contradict its odometry, it is lost and finds the robot again from the
  // tags with a global start: one span without a pose, ended well before
  // the recording is, and the track at its end as good as a global fix
  // must be (< 0.3 m, as for issue 8's global start).
  const Json& rfid = s["trackers"]["rfid"];
  ASSERT_TRUE(rfid.is_object());
  ASSERT_LE(rfid["n_gaps"].get<int>(), 1) << rfid["gaps"].dump();
  if (rfid["n_gaps"] == 1) {
    EXPECT_GE(rfid["gaps"][0]["from_s"].get<double>(), 30.0);  // not before the freeze
    EXPECT_LE(rfid["gaps"][0]["to_s"].get<double>(), 88.0 - 10.0);
  }
  EXPECT_LT(rfid["final_error_m"].get<double>(), 0.3);
}

// The odometry jumps 1 m sideways at 40 s: detected, counted and taken out,
// so that dead reckoning ends where it ends without the jump (the same
// wheel noise, the same seed), within what replacing the jump sample's
// translation by the step before costs: the two steps differ by the wheel
// noise, 2 mm per wheel, 3 mm together, 1 cm at 3 sigma.
TEST(Faults, OdometryJumping1m) {
  const Json jumped = run_with_faults("jump", {"odometry.jumps=40 0 1.0"}, "odometry");
  const Json clean = run_with_faults("nojump", {}, "odometry");
  const Json& odo = jumped["recording"]["odometry"];
  ASSERT_EQ(odo["n_jumps_removed"], 1) << odo.dump(1);
  EXPECT_NEAR(odo["jumps_removed"][0]["at_s"].get<double>(), 40.0, 0.05 + 1e-6);
  EXPECT_NEAR(odo["jumps_removed"][0]["step_m"].get<double>(), 1.0, 0.01);
  EXPECT_EQ(clean["recording"]["odometry"]["n_jumps_removed"], 0);
  const double with_jump = jumped["trackers"]["odometry"]["final_error_m"].get<double>();
  const double without = clean["trackers"]["odometry"]["final_error_m"].get<double>();
  EXPECT_NEAR(with_jump, without, 0.01) << "the 1 m jump is not in the odometry track";
}

// Every tracker goes on through a jump too, and with the jump removed no
// reference tag disagrees with its neighbours: none is left out of the
// correction of the map-based trajectories.
TEST(Faults, EveryTrackerGoesOnThroughAJump) {
  const Json s = run_with_faults("jump_all", {"odometry.jumps=40 0 1.0"}, kAll);
  EXPECT_EQ(s["recording"]["odometry"]["n_jumps_removed"], 1);
  expect_every_tracker_went_on(s, kAll);
  for (const char* t : {"lidar", "fused"}) EXPECT_EQ(s["tags"][t]["corrected"]["n_references_rejected"], 0) << t;
}

// Reference tag 7 (4.0, 1.8) stands 1 m from its survey: from every
// trajectory that locates it, the correction leaves it out (its error is
// 1 m off its neighbours', smooth drift is not), and says so.
TEST(Faults, AReferenceTagMovedAfterItsSurvey) {
  const Json s = run_with_faults("moved", {"tags.moved=7 0 -1.0"}, kAll);
  const std::string moved = "E28011606000000000000007";
  expect_every_tracker_went_on(s, kAll);
  for (const char* t : {"lidar", "fused"}) {
    const Json& c = s["tags"][t]["corrected"];
    ASSERT_TRUE(c.is_object()) << t;
    ASSERT_EQ(c["n_references_rejected"], 1) << t << c.dump(1);
    EXPECT_EQ(c["references_rejected"][0]["epc"], moved) << t;
    // Its error against the survey is the 1 m move, give or take the tag
    // fit and the trajectory's error at it (centimetres).
    EXPECT_NEAR(c["references_rejected"][0]["residual_m"].get<double>(), 1.0, 0.15) << t;
  }
}

// The bundled map with its origin moved 0.5 m along x (the map's walls 0.5 m
// from where the world has them): the lidar and fused tracks are where the
// map says, 0.5 m from where the reference tags put the robot, and the
// summary's "agreement" says so, as an offset the whole path shares. On the
// true map both agree with the RFID poses to within their own errors (a few
// cm each, docs/BENCHMARKS.md). The offset is the shift, within the lidar's
// and the RFID poses' errors (2-3 cm each here) with room for their medians.
TEST(Faults, AMapShiftedByHalfAMetre) {
  const std::string d = test::temp_dir("faults_shifted_map");
  std::filesystem::copy_file(RELOCK_SOURCE_DIR "/maps/lab_desks.png", d + "/lab_desks.png");
  test::write_text(d + "/shifted.yaml", "image: lab_desks.png\nresolution: 0.05\norigin: [0.5, 0, 0]\n");
  const Json shifted = run_with_faults("map_shifted", {}, kAll, {"input.map=" + d + "/shifted.yaml"});
  const Json clean = run_with_faults("map_true", {}, kAll);
  expect_every_tracker_went_on(shifted, kAll);
  for (const char* t : {"lidar", "fused"}) {
    const Json& a = shifted["agreement"][t];
    ASSERT_TRUE(a.is_object()) << t << shifted["agreement"].dump(1);
    EXPECT_TRUE(a["disagrees"].get<bool>()) << t;
    EXPECT_TRUE(a["constant_offset"].get<bool>()) << t;
    EXPECT_EQ(a["shape"], "frame") << t;  // off from the first pose: not a slip, not a lost track
    EXPECT_FALSE(a["references_astray"].get<bool>()) << t;
    EXPECT_NEAR(a["offset_m"][0].get<double>(), 0.5, 0.05) << t;
    EXPECT_NEAR(a["offset_m"][1].get<double>(), 0.0, 0.05) << t;
    EXPECT_GE(a["n_rfid_poses"].get<int>(), 20) << t;
    const Json& c = clean["agreement"][t];
    ASSERT_TRUE(c.is_object()) << t;
    EXPECT_FALSE(c["disagrees"].get<bool>()) << t;
    EXPECT_LT(c["median_distance_m"].get<double>(), 0.05) << t;
  }
  // The lidar track is presented against the ground truth as it is: 0.5 m off.
  EXPECT_NEAR(shifted["trackers"]["lidar"]["ate_mean_m"].get<double>(), 0.5, 0.05);
}

// A shelf across the end of the lab's corridor (x 10.0-10.4, y 2.4-3.6)
// is in the map but no longer in the world: the scans reach the wall 1.6 m
// behind where it stood. The likelihood field takes those rays as hits on
// that wall, so the tracks go on as on the true map: within the clean
// run's error plus 1 cm (a few per cent of the rays, the shelf's share of
// the scan, lose their pull along x). The summary's "scan_map" says why:
// the map's cells the scans see through, scan after scan, are the shelf's
// face, one cluster (25 cells: its 1.2 m face), and on the true map there
// is none.
TEST(Faults, AShelfRemovedFromTheWorld) {
  const std::string d = test::temp_dir("faults_shelf_map");
  const sim::Scenario with_shelf =
      sim::Scenario::load(kScenario, {"world.obstacles=1.0 1.0 11.5 1.8; 1.0 4.2 11.5 5.0; 10.0 2.4 10.4 3.6"});
  io::save_gridmap(d + "/with_shelf.gridmap.gz", *sim::build_world(with_shelf.world));
  const Json removed = run_with_faults("shelf_removed", {}, kAll, {"input.map=" + d + "/with_shelf.gridmap.gz"});
  const Json clean = run_with_faults("shelf_clean", {}, kAll);
  expect_every_tracker_went_on(removed, kAll);
  for (const char* t : {"lidar", "fused"}) {
    const Json& m = removed["trackers"][t]["scan_map"];
    ASSERT_TRUE(m.is_object()) << t << removed["trackers"][t].dump(1);
    EXPECT_GE(m["cluster_cells"].get<int>(), 5) << t << m.dump(1);
    // The cluster lies on the shelf (to a cell: the entry cell of each ray).
    const auto box = m["cluster_box_m"].get<std::vector<double>>();
    EXPECT_GE(box[0], 10.0 - 0.05) << t;
    EXPECT_GE(box[1], 2.4 - 0.05) << t;
    EXPECT_LE(box[2], 10.4 + 0.05) << t;
    EXPECT_LE(box[3], 3.6 + 0.05) << t;
    const Json& c = clean["trackers"][t]["scan_map"];
    // On the true map, at most a stray cell or two (a desk corner), below
    // the run's warning (5 cells together).
    EXPECT_LT(c["cluster_cells"].get<int>(), 5) << t << c.dump(1);
    EXPECT_GT(m["through_share"].get<double>(), c["through_share"].get<double>()) << t;
    EXPECT_LT(removed["trackers"][t]["ate_rmse_m"].get<double>(), clean["trackers"][t]["ate_rmse_m"].get<double>() + 0.01)
        << t;
  }
}

}  // namespace
}  // namespace relock::pipeline
