// Fused tracking (lidar particle filter + RFID segment poses) on simulated
// runs with known truth: never worse than the better sensor, and right
// where the lidar alone is wrong or blind.
#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <random>

#include "relock/eval/trajectory_metrics.h"
#include "relock/tracking/particle_filter_tracker.h"
#include "relock/rfid/segment_pose_estimator.h"
#include "relock/tracking/rfid_tracker.h"
#include "tracking/recording.h"

namespace relock::tracking {
namespace {

using test::Recording;

const Recording& bundled(const std::string& name) { return test::bundled_recording(name); }

struct Outcome {
  double lidar = INFINITY, rfid = INFINITY, fused = INFINITY;  // mean error after 1 m
  FusionCounts counts;
};

double after_1m(const Tracker& t, const core::Trajectory& truth) {
  const auto e = eval::trajectory_errors(t.trajectory(), truth);
  return e && e->ate_mean_after_1m ? *e->ate_mean_after_1m : INFINITY;
}

Outcome track(const Recording& r, bool known_start, const std::vector<io::RawlogEvent>* events = nullptr) {
  std::optional<core::Pose2D> start;
  if (known_start) start = r.truth.poses().front().pose;
  FilterOptions fo;
  ParticleFilterTracker lidar("lidar", r.grid, fo, start);
  ParticleFilterTracker fused("fused", r.grid, fo, start, RfidFusion{r.tags, r.mounts, {}, {}});
  RfidTracker rfid(r.tags, r.mounts, {}, start);
  for (const auto& e : events ? *events : r.events) {
    lidar.process(e);
    fused.process(e);
    rfid.process(e);
  }
  return {after_1m(lidar, r.truth), after_1m(rfid, r.truth), after_1m(fused, r.truth), *fused.fusion_counts()};
}

// lab_desks: both sensors are good (lidar ~1.3 cm, RFID ~1.7 cm); fused must
// be as good as the better, within the 10 % that the filters' random draws
// move any of them by.
TEST(FusedTracker, AsGoodAsTheBetterSensorOnLabDesks) {
  const Outcome o = track(bundled("lab_desks"), true);
  EXPECT_LE(o.fused, 1.1 * std::min(o.lidar, o.rfid)) << "lidar " << o.lidar << " rfid " << o.rfid;
  EXPECT_GT(o.counts.used, 50u);
}

// lab_o: a square room, the lidar's global start cannot tell its four
// symmetric poses apart; the tags can.
TEST(FusedTracker, GlobalStartInASymmetricRoomSeedsFromTheTags) {
  const Outcome o = track(bundled("lab_o"), false);
  EXPECT_TRUE(o.counts.seeded_from_rfid);
  EXPECT_LT(o.fused, 0.03);
  EXPECT_LT(o.fused, o.rfid);
  EXPECT_GT(o.lidar, 0.5) << "the lidar alone should have been fooled by the symmetry";
}

// corridor_long: 30 m without features along its axis and a 2 m wet patch
// where both wheels spin 30 %: the lidar cannot see the 0.6 m the odometry
// gains (measured ~0.3 m mean error); the reference tags can (~3.5 cm).
TEST(FusedTracker, StaysWithTheTagsWhereTheCorridorBlindsTheLidar) {
  const Outcome o = track(bundled("corridor_long"), true);
  EXPECT_GT(o.lidar, 0.15) << "the scenario should defeat the lidar alone";
  EXPECT_LT(o.fused, o.lidar / 3);
  EXPECT_LE(o.fused, 1.3 * o.rfid) << "rfid " << o.rfid;
  EXPECT_GT(o.counts.injected, 0u);
}

// warehouse_symmetric: identical aisles and a 5 m lidar, unknown start; the
// lidar alone takes the hall's mirror image (measured: 10.5 m mean error).
TEST(FusedTracker, IdenticalAislesAreToldApartByTheTags) {
  const Outcome o = track(bundled("warehouse_symmetric"), false);
  EXPECT_TRUE(o.counts.seeded_from_rfid);
  EXPECT_LT(o.fused, 0.05);
  EXPECT_GT(o.lidar, 1.0) << "the lidar alone should have taken the wrong aisle or end";
}

// Every scan of 30 s returns nothing (a blinded lidar): the filter goes on
// with odometry and the RFID poses (predicting without scans).
TEST(FusedTracker, BlindLidarFor30sIsBridgedByRfid) {
  const Recording& r = bundled("lab_desks");
  auto events = r.events;
  const double t0 = r.truth.start_time() + 40, t1 = t0 + 30;
  for (auto& e : events)
    if (auto* s = std::get_if<io::ScanEvent>(&e); s && s->t > t0 && s->t < t1) {
      auto blind = std::make_shared<mrpt::obs::CObservation2DRangeScan>(*s->scan);
      for (std::size_t i = 0; i < blind->getScanSize(); ++i) blind->setScanRangeValidity(i, false);
      s->scan = blind;
    }
  const Outcome o = track(r, true, &events);
  EXPECT_LT(o.fused, 0.03);
  EXPECT_LT(o.fused, o.lidar);
}

// Random phase for 6 s: the RFID poses of that stretch are wrong or
// rejected, and the fused filter stays with the lidar.
TEST(FusedTracker, GarbageRfidDoesNotCaptureTheFilter) {
  const Recording& r = bundled("lab_desks");
  auto events = r.events;
  const double t0 = r.truth.start_time() + 50, t1 = t0 + 6;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  for (auto& e : events)
    if (auto* rf = std::get_if<io::RfidEvent>(&e))
      for (auto& read : rf->reads)
        if (read.t > t0 && read.t < t1) read.phase = phase(rng);
  const Outcome o = track(r, true, &events);
  EXPECT_LE(o.fused, 1.2 * o.lidar + 0.002) << "rfid " << o.rfid;
}

// The lidar-only and fused filters run side by side on a recording from its true start.
struct Tracks {
  core::Trajectory lidar, fused;
  FusionCounts counts;
  rfid::EstimatorCounts estimator;
};

Tracks lidar_and_fused(const Recording& r) {
  const core::Pose2D start = r.truth.poses().front().pose;
  ParticleFilterTracker lidar("lidar", r.grid, {}, start);
  ParticleFilterTracker fused("fused", r.grid, {}, start, RfidFusion{r.tags, r.mounts, {}, {}});
  for (const auto& e : r.events) {
    lidar.process(e);
    fused.process(e);
  }
  return {lidar.trajectory(), fused.trajectory(), *fused.fusion_counts(), *fused.rfid_counts()};
}

// lab_kidnap: 30 s in, the robot is carried 3 m to the other lane; the
// odometry does not see it. The scan stops fitting at once, the estimator
// checks its track on the path from there, and ~0.5 m of path (2.5 s at
// 0.2 m/s) of the irregular tag field places it. The lidar alone stays in
// the wrong lane (measured: never back within the run).
TEST(FusedTracker, AKidnappedRobotIsFoundByTheTagsWithinSeconds) {
  const Recording& r = bundled("lab_kidnap");
  const Tracks t = lidar_and_fused(r);
  const double tk = r.truth.start_time() + 30.0;
  const double fused_back = eval::time_to_recover(t.fused, r.truth, tk, r.truth.end_time(), 0.3);
  EXPECT_LE(fused_back, 5.0);
  EXPECT_GT(eval::time_to_recover(t.lidar, r.truth, tk, r.truth.end_time(), 0.3), 5.0);
  EXPECT_GE(t.estimator.checks_moved + t.estimator.lost, 1u);
  EXPECT_GE(t.counts.injected, 1u);
  // Before the kidnap, the fused track was right too.
  const auto before = eval::trajectory_errors(t.fused, core::Trajectory([&] {
    std::vector<core::TimedPose2D> v;
    for (const auto& p : r.truth.poses())
      if (p.t < tk) v.push_back(p);
    return v;
  }()));
  ASSERT_TRUE(before);
  EXPECT_LT(before->ate_max, 0.1);
}

// warehouse_blind: a crowd round the robot for 25 s, then no scans for 30 s
// in a long aisle: the lidar alone loses the aisle (measured 5.8-12.4 m
// RMSE over 10 seeds); with the tags the track stays within a few
// centimetres (fused 1.7-2.9 cm, RFID-only ~2.3 cm RMSE on this site).
TEST(FusedTracker, ACrowdAndALidarOutageAreBridgedByTheTags) {
  const std::string src = RELOCK_SOURCE_DIR;
  const Recording r = test::load_recording(src + "/rawlogs/warehouse_blind", src + "/maps/warehouse_symmetric.gridmap.gz");
  const Tracks t = lidar_and_fused(r);
  const auto fused = eval::trajectory_errors(t.fused, r.truth), lidar = eval::trajectory_errors(t.lidar, r.truth);
  ASSERT_TRUE(fused && lidar);
  EXPECT_LT(fused->ate_rmse, 0.05);
  EXPECT_GT(lidar->ate_rmse, 0.1);
  EXPECT_GT(fused->coverage, 0.99);
}

}  // namespace
}  // namespace relock::tracking
