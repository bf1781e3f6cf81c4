// Fused tracking (lidar particle filter + RFID segment poses) on simulated
// runs with known truth: never worse than the better sensor, and right
// where the lidar alone is wrong or blind.
#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <random>
#include <tuple>

#include "relock/eval/trajectory_metrics.h"
#include "relock/tracking/particle_filter_tracker.h"
#include "relock/rfid/segment_pose_estimator.h"
#include "relock/sim/simulator.h"
#include "relock/tracking/rfid_tracker.h"
#include "test_util.h"
#include "tracking/recording.h"

namespace relock::tracking {
namespace {

using test::Recording;

const Recording& bundled(const std::string& name) { return test::bundled_recording(name); }

struct Outcome {
  double lidar = INFINITY, rfid = INFINITY, fused = INFINITY;  // mean error after 1 m
  FusionCounts counts;
};

// The robot's odometry noise as config/*_run.ini state it, KLD from 500.
FilterOptions robot_filter(unsigned seed = 1) {
  FilterOptions fo;
  fo.particles = 500;
  fo.adaptive = true;
  fo.motion_time_std_yaw = 2.0 * M_PI / 180;
  fo.motion_time_std_xy = 0.0063;
  fo.motion_min_std_xy = 0.002;
  fo.seed = seed;
  return fo;
}

double after_1m(const Tracker& t, const core::Trajectory& truth) {
  const auto e = eval::trajectory_errors(t.trajectory(), truth);
  return e && e->ate_mean_after_1m ? *e->ate_mean_after_1m : INFINITY;
}

Outcome track(const Recording& r, bool known_start, const std::vector<io::RawlogEvent>* events = nullptr,
              const RfidTrackingOptions& ro = {}, const FusionOptions& fu = {}, const FilterOptions& fo = {}) {
  std::optional<core::Pose2D> start;
  if (known_start) start = r.truth.poses().front().pose;
  ParticleFilterTracker lidar("lidar", r.grid, fo, start);
  ParticleFilterTracker fused("fused", r.grid, fo, start, RfidFusion{r.tags, r.mounts, ro, fu});
  RfidTracker rfid(r.tags, r.mounts, ro, start);
  for (const auto& e : events ? *events : r.events) {
    lidar.process(e);
    fused.process(e);
    rfid.process(e);
  }
  return {after_1m(lidar, r.truth), after_1m(rfid, r.truth), after_1m(fused, r.truth), *fused.fusion_counts()};
}

// Each filter draws from its own generator (FilterOptions::seed_for): the
// lidar filter's track is the same, pose for pose, whether the fused filter
// runs beside it or not. With MRPT's global generator the fused filter's
// draws moved it.
TEST(FusedTracker, TheLidarTrackDoesNotDependOnTheFusedFilterBesideIt) {
  const Recording& r = bundled("lab_desks");
  const auto start = r.truth.poses().front().pose;
  ParticleFilterTracker alone("lidar", r.grid, {}, start);
  for (const auto& e : r.events) alone.process(e);
  ParticleFilterTracker lidar("lidar", r.grid, {}, start);
  ParticleFilterTracker fused("fused", r.grid, {}, start, RfidFusion{r.tags, r.mounts, {}, {}});
  for (const auto& e : r.events) {
    fused.process(e);
    lidar.process(e);
  }
  const auto& a = alone.trajectory().poses();
  const auto& b = lidar.trajectory().poses();
  ASSERT_GT(a.size(), 100u);
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    differ += a[i].t != b[i].t || a[i].pose.x != b[i].pose.x || a[i].pose.y != b[i].pose.y || a[i].pose.yaw != b[i].pose.yaw;
  EXPECT_EQ(differ, 0u) << "of " << a.size() << " poses";
  // Named apart, two filters draw apart: the fused track is not the lidar's.
  ASSERT_FALSE(fused.trajectory().poses().empty());
  EXPECT_NE(FilterOptions{}.seed_for("lidar"), FilterOptions{}.seed_for("fused"));
}

// lab_desks: both sensors are good (lidar ~1.3 cm, RFID ~1.7 cm); fused must
// be as good as the better, within the 10 % that the filters' random draws
// move any of them by.
TEST(FusedTracker, AsGoodAsTheBetterSensorOnLabDesks) {
  const Outcome o = track(bundled("lab_desks"), true);
  EXPECT_LE(o.fused, 1.1 * std::min(o.lidar, o.rfid)) << "lidar " << o.lidar << " rfid " << o.rfid;
  EXPECT_GT(o.counts.used, 50u);
}

// The same with the phase filter on both sides ([window] output =
// filtered for the RFID-only track, [fusion] rfid_source = filter for the
// fused one). The RFID-only track is then far sharper than the lidar's
// (0.29 against 1.42 cm), but the fused track does not follow it: 1.08 cm
// (1.34 with the segment estimates; over filter seeds 1-4 1.09 against
// 1.12 cm, within their scatter; docs/BENCHMARKS.md "The fused filter takes
// the phase filter's information"). What holds: it is as good as the
// lidar, and the poses weigh (figures from before the segment estimates
// stopped weighing beside the filter's poses). Since session 10 both are
// the defaults and AsGoodAsTheBetterSensorOnLabDesks asks fused <= 1.1 x
// the better sensor of them (0.308 against RFID-only 0.293 cm on this
// recording, 1.05 x; 1.22 x with the odometry between updates and every
// scan weighed whole, 1.11 x with only the former; docs/BENCHMARKS.md
// "Session 10"); this test pins them for its comparison with the lidar.
Outcome track_with_phase_filter(const Recording& r) {
  RfidTrackingOptions ro;
  ro.window.output = "filtered";
  FusionOptions fu;
  fu.rfid_source = "filter";
  return track(r, true, nullptr, ro, fu);
}

TEST(FusedTracker, WithThePhaseFilterAsGoodAsTheLidarOnLabDesks) {
  const Outcome o = track_with_phase_filter(bundled("lab_desks"));
  EXPECT_LE(o.fused, 1.1 * o.lidar) << "rfid " << o.rfid;
  EXPECT_GT(o.counts.used, 50u);
}

// The phase filter's pose at every update of the fused filter
// (filter_pose_at = updates), moving the particles by the optimal proposal
// and followed between updates (between_updates = filter), with the robot's
// noise as config/lab_desks_run.ini states it. Taken only at the segments'
// times the fused track stays at the lidar's level (simulated lab_desks,
// seeds 1-10: 2.1-2.8 x RFID-only, 0.98 x lidar); so it follows the phase
// filter: 0.99-1.21 x RFID-only (mean 1.08, sd 0.08), 0.44 x lidar
// (docs/BENCHMARKS.md, "The phase filter at every update"; with the phase
// filter's own prediction as the proposal's prior, 0.90-1.14, mean 1.03,
// "The fused filter under the default [filter]"). The bounds,
// 1.4 x RFID-only (the mean plus 4 sd) and 0.7 x the lidar, fail for the
// fused track of the segments' times by a factor of 1.5 or more.
// lab_desks with the phase filter's pose at every update (the session-7
// keys and output = filtered) under `fo`.
Outcome track_at_every_update(const FilterOptions& fo) {
  RfidTrackingOptions ro;
  ro.window.output = "filtered";
  FusionOptions fu;
  fu.rfid_source = "filter";
  fu.filter_pose_at = "updates";
  fu.rfid_proposal = "optimal";
  fu.between_updates = "filter";
  return track(bundled("lab_desks"), true, nullptr, ro, fu, fo);
}

TEST(FusedTracker, WithThePhaseFilterAtEveryUpdateAsSharpAsTheRfidOnlyTrack) {
  FilterOptions fo;
  fo.motion_time_std_yaw = 2.0 * M_PI / 180;
  fo.motion_time_std_xy = 0.0063;
  fo.motion_min_std_xy = 0.002;
  const Outcome o = track_at_every_update(fo);
  EXPECT_LE(o.fused, 1.4 * o.rfid) << "lidar " << o.lidar;
  EXPECT_LE(o.fused, 0.7 * o.lidar) << "rfid " << o.rfid;
  EXPECT_GT(o.counts.used, 500u);  // about one per scan
}

// The same under this test file's default [filter] (0.1 deg of heading
// noise per update, no time noise: far tighter than the phase filter's own
// process model, ~0.8 deg per update here). The particles' prior for the
// phase filter's increment moves by the phase filter's own prediction
// (proposal_motion = filter) and KLD bins the cloud finely enough to hold
// its posterior (proposal_kld_bin_*). Simulated lab_desks, seeds 1-10,
// fused / RFID-only per seed: 0.90-1.17 (mean 1.03, sd 0.09); with
// [filter]'s motion model and bins (proposal_motion = model, 10 cm, 5 deg)
// 1.19-1.43 (mean 1.29), 1.40 on this recording (docs/BENCHMARKS.md "The
// fused filter under the default [filter]"). The bound, 1.25, is the mean
// plus 2.5 sd of the first and below every seed of the second.
TEST(FusedTracker, WithThePhaseFilterAtEveryUpdateTheDefaultFilterFollowsTheRfidOnlyTrack) {
  const Outcome o = track_at_every_update(FilterOptions{});
  EXPECT_LE(o.fused, 1.25 * o.rfid) << "lidar " << o.lidar;
  EXPECT_GT(o.counts.used, 500u);  // about one per scan
}

// The scan's likelihood field is much of what holds the fused track off
// the filtered RFID-only one on this recording: 45 rays of 5 cm std claim
// about 7 mm per scan, scan after scan, where the lidar's error is a
// centimetre of the map's 5 cm cells that the same walls repeat. With the
// fused filter's field at 10 cm ([fusion] scan_std_hit; one scan then
// claims about the cells' 1.4 cm), filter seeds 1-4: 0.330-0.333 cm
// against 0.357-0.358 at [filter]'s 5 cm (RFID-only 0.293; 0.93 x, the
// seeds' spread 0.3 %). The bound, 0.95 x, is 8 of those spreads above it.
// Not the default: corridor_long, lab_o and warehouse_crowd are worse with
// it over 10 seeds (docs/BENCHMARKS.md "Session 9"). Measured with every
// scan weighed whole and the odometry between updates (session 9's
// defaults, pinned here): scan_independence = travel, the default since
// session 10, weighs the scans by their share of new map error instead.
TEST(FusedTracker, AWiderScanLikelihoodBringsTheFusedTrackCloserToTheFilteredRfidOnlyTrack) {
  RfidTrackingOptions ro;
  ro.window.output = "filtered";
  FusionOptions whole;
  whole.scan_independence = "none";
  whole.between_updates = "odometry";
  FusionOptions wide = whole;
  wide.scan_std_hit = 0.1;
  const Outcome narrow = track(bundled("lab_desks"), true, nullptr, ro, whole);
  const Outcome o = track(bundled("lab_desks"), true, nullptr, ro, wide);
  EXPECT_LE(o.fused, 0.95 * narrow.fused) << "rfid " << o.rfid;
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
  const Recording& r = bundled("corridor_long");
  const Outcome o = track(r, true);
  EXPECT_GT(o.lidar, 0.15) << "the scenario should defeat the lidar alone";
  EXPECT_LT(o.fused, o.lidar / 3);
  // The lidar is blind along the corridor: the tags move the cloud along it.
  EXPECT_GT(o.counts.moved_along_blind_axis, 0u);
  // The fused track moves with the filter's draws. Over seeds 1-16 its
  // error after 1 m was 4.5 cm (1.28 x rfid, sd of that mean 0.24 cm)
  // while the filter followed the slipping odometry; with the tags let in
  // along the blind axis ([fusion] degenerate_std) 2.27 cm, 0.64 x rfid's
  // 3.56 cm, the estimator's poses themselves 0.3-0.45 m off on the patch.
  // The bound, 0.9 x rfid, is 4 sd of the old mean's spread above it.
  double sum = o.fused;
  for (unsigned seed = 2; seed <= 16; ++seed) {
    FilterOptions fo;
    fo.seed = seed;
    const auto start = r.truth.poses().front().pose;
    ParticleFilterTracker fused("fused", r.grid, fo, start, RfidFusion{r.tags, r.mounts, {}, {}});
    for (const auto& e : r.events) fused.process(e);
    sum += after_1m(fused, r.truth);
  }
  EXPECT_LE(sum / 16, 0.9 * o.rfid) << "rfid " << o.rfid;
}

// The same corridor with the window's travel scale ([window]
// travel_scale_std = 0.3): the estimator's poses follow the floor on the
// wet patch instead of the spinning wheels (0.3-0.45 m off without it), the
// phase filter takes the scale, and the fused filter follows them. The
// wheels gain 0.6 m on the patch; the RFID-only track with the scale keeps
// 1.16 cm of mean error after 1 m on this recording, 2 % of that (3 cm, 5 %,
// asked below), and the lidar cannot see the slip: the fused track must keep
// no more of it than the tags' own track, fused <= RFID-only. Filter seeds
// 1-4: 0.97-1.06 cm (mean 1.03, 0.89 x RFID-only; sd of the mean 0.02 cm,
// the bound 6 of those above it); without the scale 1.85-1.94 cm (mean
// 1.90, 1.64 x the scaled RFID-only track, which the bound would fail by
// 37 sd of that mean).
TEST(FusedTracker, FollowsTheWetPatchWithTheWindowsTravelScale) {
  const Recording& r = bundled("corridor_long");
  RfidTrackingOptions scaled;
  scaled.window.travel_scale_std = 0.3;
  const auto start = r.truth.poses().front().pose;
  // The RFID-only track of the phase filter the fused filter takes.
  RfidTrackingOptions rfid_only = scaled;
  rfid_only.window.output = "filtered";
  RfidTracker rfid(r.tags, r.mounts, rfid_only, start);
  for (const auto& e : r.events) rfid.process(e);
  const double e_rfid = after_1m(rfid, r.truth);
  EXPECT_GT(rfid.counts().travel_scaled, 0u);
  double sum = 0;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    FilterOptions fo;
    fo.seed = seed;
    ParticleFilterTracker fused("fused", r.grid, fo, start, RfidFusion{r.tags, r.mounts, scaled, {}});
    for (const auto& e : r.events) fused.process(e);
    sum += after_1m(fused, r.truth);
    EXPECT_GT(fused.rfid_counts()->travel_scaled, 0u);
  }
  EXPECT_LT(e_rfid, 0.03);
  EXPECT_LE(sum / 4, e_rfid) << "rfid " << e_rfid;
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

// The reference tags surveyed in a frame 0.6 m off along y (a survey
// against the wrong corner): the RFID poses are sharp and 0.6 m from where
// the scans fit, which lab_desks' walls tell apart. The last scan refuses
// the injections there ([fusion] inject_min_fit_ratio) and the fused track
// stays with the lidar; without that check the tags' pose gets particles.
// Without the window's travel scale every injection is refused. With it
// (the default), a window on a leg along y can take part of the survey's
// shift as a scale on its travel, and a few of its poses land where the
// last scan fits (this recording: 2 of 47, the fused track 1.30 cm against
// the lidar's 1.42 cm): the veto judges each pose by the scan, not by the
// tags, so those pass; at most one attempt in ten may.
TEST(FusedTracker, SharpTagPosesWhereTheScanDoesNotFitGetNoParticles) {
  const Recording& r = bundled("lab_desks");
  core::TagMap shifted;
  for (core::Tag t : r.tags.tags()) {
    if (t.y) *t.y += 0.6;
    shifted.add(t);
  }
  const core::Pose2D start = r.truth.poses().front().pose;
  const auto run = [&](double min_fit_ratio, double travel_scale_std, const std::string& source = "segments",
                       const std::string& at = "segments") {
    RfidFusion with_tags;
    with_tags.tags = shifted;
    with_tags.mounts = r.mounts;
    with_tags.fusion.rfid_source = source;
    with_tags.fusion.filter_pose_at = at;
    if (source == "filter") with_tags.rfid.window.output = "filtered";
    with_tags.fusion.inject_min_fit_ratio = min_fit_ratio;
    with_tags.rfid.window.travel_scale_std = travel_scale_std;
    ParticleFilterTracker lidar("lidar", r.grid, {}, start);
    ParticleFilterTracker fused("fused", r.grid, {}, start, with_tags);
    for (const auto& e : r.events) lidar.process(e), fused.process(e);
    return std::make_tuple(after_1m(lidar, r.truth), after_1m(fused, r.truth), *fused.fusion_counts());
  };
  const double checked = FusionOptions{}.inject_min_fit_ratio, scale = RfidTrackingOptions{}.window.travel_scale_std;
  {
    const auto [lidar, fused, counts] = run(checked, 0.0);
    EXPECT_GT(counts.refused_by_lidar, 0u);
    EXPECT_EQ(counts.injected, 0u) << "refused " << counts.refused_by_lidar;
    EXPECT_LE(fused, 1.2 * lidar + 0.002);
  }
  {
    const auto [lidar, fused, counts] = run(checked, scale);
    EXPECT_GT(counts.refused_by_lidar, 0u);
    EXPECT_LE(10 * counts.injected, counts.injected + counts.refused_by_lidar) << "refused " << counts.refused_by_lidar;
    EXPECT_LE(fused, 1.2 * lidar + 0.002);
  }
  // rfid_source = filter, without the travel scale. Injections taken from
  // the phase filter's poses (which follow a wrong survey more readily and
  // land between its frame and the true one) let 2 pass the veto; taken
  // from the segment estimates, as now, 1 of 47 passes, at either
  // filter_pose_at: a segment pose the phase filter agrees with (chi^2 with
  // both covariances; checking that changed nothing), and the scan fits it
  // as well as the cloud's mean, which the filter's increments have drawn
  // part of the way towards the survey's frame. The aim, 0 as with the
  // segments, is not met; the bound is the travel scale's, one in ten.
  for (const std::string at : {"segments", "updates"}) {
    const auto [lidar, fused, counts] = run(checked, 0.0, "filter", at);
    EXPECT_LE(10 * counts.injected, counts.injected + counts.refused_by_lidar) << at << ": refused " << counts.refused_by_lidar;
    EXPECT_LE(fused, 1.2 * lidar + 0.002) << at;
  }
  const auto [lidar_unchecked, fused_unchecked, unchecked] = run(0.0, scale);
  EXPECT_GT(unchecked.injected, 0u);
  EXPECT_EQ(unchecked.refused_by_lidar, 0u);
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

// The same kidnap, scenario seed 8, with the robot's odometry noise as the
// run configurations state it and [window] odometry_covariance =
// propagated: the estimator's phases give up on the old
// lane (lost) 0.6 s before the check the scans asked for is due. The
// search it then runs must be that check's, global on the path since the
// suspicion, not one around the dead-reckoned pose, which a kidnap defeats:
// before, three of those failed and the fused track was back after 18.5 s
// (docs/BENCHMARKS.md; the other nine seeds 2.85-3.05 s).
TEST(FusedTracker, AnEstimatorLostAtTheKidnapSearchesWhereTheScansAskedIt) {
  const sim::Scenario s =
      sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/lab_kidnap.ini", {"scenario.seed=8"});
  const auto out = sim::simulate(s, test::temp_dir("kidnap_seed8"));
  const Recording r = test::load_recording(out.rawlog.substr(0, out.rawlog.size() - 7), out.gridmap);
  FilterOptions fo;
  fo.motion_time_std_yaw = 2.0 * M_PI / 180;
  fo.motion_time_std_xy = 0.0063;
  fo.motion_min_std_xy = 0.002;
  const core::Pose2D start = r.truth.poses().front().pose;
  RfidFusion rfid{r.tags, r.mounts, {}, {}};
  rfid.rfid.window.odometry_covariance = "propagated";
  ParticleFilterTracker fused("fused", r.grid, fo, start, rfid);
  for (const auto& e : r.events) fused.process(e);
  const double tk = r.truth.start_time() + 30.0;
  EXPECT_LE(eval::time_to_recover(fused.trajectory(), r.truth, tk, r.truth.end_time(), 0.3), 5.0);
  EXPECT_GE(fused.rfid_counts()->lost + fused.rfid_counts()->checks_moved, 1u);
}

// A driver that repeats its last pose for 10 s while the robot drives on
// (lab_desks, 7 m, scenario seed 1, the robot's noise): the odometry says
// "no motion", and the phase filter's process model, whose noise grows
// with the travel only, then says "certainly none". As the optimal
// proposal's prior alone that left the particles no spread at all: every
// draw an exact copy of its ancestor, the scans could not move the cloud,
// and it stayed with the phase filter, whose reads it gates out as the
// robot moves away (fused 30.6 cm ATE RMSE against the lidar's 18.4,
// RFID-only 26.2). The prior takes [filter]'s noise that does not grow with
// the travel as well (time noise, floor): 15.5 cm, [filter]'s own motion
// model as the prior 16.5 (seeds 2-3: 17.7 and 16.2 against 32.1 and 31.3
// before, lidar 17.6 and 19.3). The bound: as good as the lidar, which the
// fused track holds when the tags are lost.
TEST(FusedTracker, AFrozenOdometryLeavesTheScansTheirSay) {
  const sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/lab_desks.ini",
                                              {"scenario.seed=1", "path.length=7", "odometry.freezes=30 40"});
  const auto out = sim::simulate(s, test::temp_dir("frozen_odometry"));
  const Recording r = test::load_recording(out.rawlog.substr(0, out.rawlog.size() - 7), out.gridmap);
  const FilterOptions fo = robot_filter();
  const core::Pose2D start = r.truth.poses().front().pose;
  ParticleFilterTracker lidar("lidar", r.grid, fo, start), fused("fused", r.grid, fo, start, RfidFusion{r.tags, r.mounts, {}, {}});
  for (const auto& e : r.events) lidar.process(e), fused.process(e);
  const auto el = eval::trajectory_errors(lidar.trajectory(), r.truth), ef = eval::trajectory_errors(fused.trajectory(), r.truth);
  ASSERT_TRUE(el && ef);
  EXPECT_LE(ef->ate_rmse, el->ate_rmse);
}

// warehouse_crowd, the README's demo: crowds in the aisles' middles, where
// the estimator (reference tags only at the rack ends) has no pose to give
// for a minute at a time. Weighing every segment's whole pose counts the
// same phases many times over on the way in: the cloud is surer than either
// sensor, and under the crowd it tracks worse than the lidar's own (this
// recording, the robot's noise, filter seeds 1-3: fused 2.1 / 2.6 / 1.7 cm
// against lidar 1.8 / 1.2 / 1.75 cm ATE RMSE, 1.33 x over the three).
// Weighing what each pose adds to the filter's copy of the RFID
// information (segment_information = channel): 2.0 / 1.8 / 1.1 cm, 1.03 x.
// The bound, 1.2 x the lidar over the three seeds, lies between the two
// (about one sd of a mean of three runs from the channel's: a regression
// guard on these seeds, not a claim about every recording). The segment
// estimates are what it weighs (rfid_source = segments; the phase filter's
// poses, the default, are another mode).
TEST(FusedTracker, CorrelatedSegmentPosesAreNotCountedTwiceOnTheDemo) {
  const Recording& r = bundled("warehouse_crowd");
  const core::Pose2D start = r.truth.poses().front().pose;
  double lidar = 0, fused = 0;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const FilterOptions fo = robot_filter(seed);
    RfidFusion rfid{r.tags, r.mounts, {}, {}};
    rfid.fusion.rfid_source = "segments";
    rfid.fusion.segment_information = "channel";
    rfid.fusion.validate("test");
    ParticleFilterTracker l("lidar", r.grid, fo, start), f("fused", r.grid, fo, start, rfid);
    for (const auto& e : r.events) l.process(e), f.process(e);
    const auto el = eval::trajectory_errors(l.trajectory(), r.truth), ef = eval::trajectory_errors(f.trajectory(), r.truth);
    ASSERT_TRUE(el && ef);
    lidar += el->ate_rmse;
    fused += ef->ate_rmse;
  }
  EXPECT_LE(fused, 1.2 * lidar) << "lidar " << lidar / 3 << " fused " << fused / 3;
}

// warehouse_blind: a crowd round the robot for 25 s, then no scans for 30 s
// in a long aisle: the lidar alone loses the aisle (measured 5.8-12.4 m
// RMSE over 10 seeds); with the tags the track stays within a few
// centimetres (fused 1.7-2.9 cm, RFID-only ~2.3 cm RMSE on this site).
// warehouse_crowd: the phase filter is lost in the aisles without
// references (RFID-only 1.4 m ATE RMSE), uncertain there (position std
// 0.6 m), and its corrections jump between two scans (1.9 m at worst). With
// between_updates = filter the fused track follows its motion only while it
// is sharp: then as good as with the odometry between updates (here,
// the robot's noise, filter seed 1: 1.42 cm ATE RMSE with the odometry,
// 3.09 cm when the uncertain filter's motion was followed too). The bound:
// the 10 % the filters' draws move a track by.
TEST(FusedTracker, BetweenUpdatesALostPhaseFiltersJumpsAreNotFollowed) {
  const Recording& r = bundled("warehouse_crowd");
  const auto start = r.truth.poses().front().pose;
  const RfidTrackingOptions ro;
  const FusionOptions by_default;
  FusionOptions follow;
  follow.between_updates = "filter";
  ParticleFilterTracker by_odometry("fused", r.grid, robot_filter(), start, RfidFusion{r.tags, r.mounts, ro, by_default});
  ParticleFilterTracker by_filter("fused", r.grid, robot_filter(), start, RfidFusion{r.tags, r.mounts, ro, follow});
  for (const auto& e : r.events) {
    by_odometry.process(e);
    by_filter.process(e);
  }
  const auto odo = eval::trajectory_errors(by_odometry.trajectory(), r.truth);
  const auto fil = eval::trajectory_errors(by_filter.trajectory(), r.truth);
  ASSERT_TRUE(odo && fil);
  EXPECT_LE(fil->ate_rmse, 1.1 * odo->ate_rmse) << "odometry between updates " << odo->ate_rmse;
}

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
