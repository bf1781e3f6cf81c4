// Odometry-only and lidar-only tracking on simulated runs with known truth.
#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include "relock/eval/trajectory_metrics.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tum.h"
#include "relock/sim/simulator.h"
#include "relock/tracking/odometry_tracker.h"
#include "relock/tracking/particle_filter_tracker.h"
#include <limits>
#include <memory>

#include "test_util.h"

namespace relock::tracking {
namespace {

void feed(const std::string& rawlog, std::vector<Tracker*> trackers) {
  io::RawlogReader r(rawlog);
  io::RawlogEvent e;
  while (r.next(e))
    for (auto* t : trackers) t->process(e);
}

// A bundled simulated recording with its ground truth and map.
struct Bundled {
  std::string rawlog;
  core::Trajectory truth;
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;
};

Bundled bundled(const std::string& name, const std::string& map) {
  const std::string base = std::string(RELOCK_SOURCE_DIR) + "/rawlogs/" + name;
  return {base + ".rawlog", io::read_tum(base + ".gt.tum"),
          io::load_occupancy_grid(std::string(RELOCK_SOURCE_DIR) + "/maps/" + map + ".gridmap.gz").grid};
}

// The lidar tracker over a bundled run from its true start, and its errors.
struct Tracked {
  std::unique_ptr<ParticleFilterTracker> lidar;
  eval::TrajectoryErrors errors;
};

Tracked track(const Bundled& b, const FilterOptions& o) {
  Tracked t;
  t.lidar = std::make_unique<ParticleFilterTracker>("lidar", b.grid, o, b.truth.poses().front().pose);
  feed(b.rawlog, {t.lidar.get()});
  const auto e = eval::trajectory_errors(t.lidar->trajectory(), b.truth);
  EXPECT_TRUE(e) << "the tracker covers no ground-truth time";
  if (e) t.errors = *e;
  else t.errors.ate_rmse = std::numeric_limits<double>::infinity();
  return t;
}

TEST(Trackers, ComposeAndRelativeAreInverse) {
  const core::Pose2D a{1.0, -2.0, 0.7}, b{0.3, 0.4, -2.9};
  const core::Pose2D r = relative(a, b), back = compose(b, r);
  EXPECT_NEAR(back.x, a.x, 1e-12);
  EXPECT_NEAR(back.y, a.y, 1e-12);
  EXPECT_NEAR(core::wrap_to_pi(back.yaw - a.yaw), 0.0, 1e-12);
}

TEST(Trackers, OdometryOnlyFollowsNoiselessOdometryExactly) {
  sim::Scenario s;
  s.scenario.name = "odo";
  s.world.width = 6;
  s.world.height = 4;
  s.path.type = "pi";
  s.path.start = "1 3 0";
  s.path.length = 3;
  s.path.width = 1.5;
  s.odometry.sigma_left = s.odometry.sigma_right = 0;
  s.lidar.enabled = false;
  const auto out = sim::simulate(s, test::temp_dir("odo_tracker"));
  const auto truth = io::read_tum(out.ground_truth);
  OdometryTracker odo(truth.poses().front().pose);
  feed(out.rawlog, {&odo});
  const auto e = eval::trajectory_errors(odo.trajectory(), truth);
  ASSERT_TRUE(e);
  EXPECT_LT(e->ate_max, 1e-4);
  EXPECT_NEAR(e->coverage, 1.0, 1e-9);
}

// The bundled lab_desks run: a known start, 137 s at 8 cm/s between desk
// rows, odometry noise and slips. Acceptance of the lidar tracker: ATE RMSE
// <= 5 cm. The odometry alone drifts far more.
TEST(Trackers, LidarTracksLabDesksWithinFiveCentimetres) {
  const Bundled b = bundled("lab_desks", "lab_desks");
  const Tracked t = track(b, FilterOptions());
  const auto& el = t.errors;
  OdometryTracker odo(b.truth.poses().front().pose);
  feed(b.rawlog, {&odo});
  const auto eo = eval::trajectory_errors(odo.trajectory(), b.truth);
  ASSERT_TRUE(eo);
  EXPECT_LE(el.ate_rmse, 0.05);
  EXPECT_GT(el.coverage, 0.99);
  EXPECT_GT(eo->ate_rmse, 2 * el.ate_rmse);
  EXPECT_GT(t.lidar->report().updates, 600u);
}

// The filter's schemes are configurable: a fixed particle count with
// residual resampling tracks lab_desks as well.
TEST(Trackers, FixedCountWithResidualResamplingTracksLabDesks) {
  FilterOptions o;
  o.adaptive = false;
  o.resampling = "residual";
  o.validate("test");
  const Tracked t = track(bundled("lab_desks", "lab_desks"), o);
  EXPECT_LE(t.errors.ate_rmse, 0.05);
  EXPECT_EQ(t.lidar->particle_count(), o.particles);
}

// The motion model must cover the odometry's heading noise. The bundled
// robot's wheels read 2 mm of noise per 50 ms sample over a 0.35 m base: the
// heading walks by 0.0081 rad per sample, 0.93 deg between two 5 Hz scans,
// moving or not. A filter whose particles spread less than that between
// scans cannot follow the heading (each scan finds the whole cloud off and
// keeps a few survivors): its heading error is larger than the odometry's
// own noise over one scan interval. With that noise in the model
// (motion_time_std_*, as config/lab_desks_run.ini states it) the scans hold
// the heading below it, and lab_desks meets issue 12's 2 cm; with the
// default model (0.1 deg per update) neither holds (yaw RMSE 2.2 deg, ATE
// 1.7-2.1 cm over seeds).
TEST(Trackers, TheMotionModelCoversTheOdometrysHeadingNoise) {
  const Bundled b = bundled("lab_desks", "lab_desks");
  const double per_sample_heading = 0.002 * std::sqrt(2.0) / 0.35;  // rad: two wheels' noise over the base
  const double per_scan_heading_noise_deg = per_sample_heading * std::sqrt(4.0) * 180 / M_PI;  // 20 Hz odometry, 5 Hz scans
  FilterOptions robot;
  robot.motion_time_std_yaw = per_sample_heading * std::sqrt(20.0);  // per sqrt(s)
  robot.motion_time_std_xy = 0.002 / std::sqrt(2.0) * std::sqrt(20.0);  // the mean of two wheels' travel
  robot.motion_min_std_xy = 0.002;
  const Tracked with = track(b, robot);
  EXPECT_LT(with.errors.yaw_rmse_deg, per_scan_heading_noise_deg);
  EXPECT_LE(with.errors.ate_rmse, 0.02);
  const Tracked without = track(b, FilterOptions());
  EXPECT_GT(without.errors.yaw_rmse_deg, per_scan_heading_noise_deg);
  EXPECT_GT(without.errors.ate_rmse, with.errors.ate_rmse);
}

TEST(Trackers, LidarTracksTheWarehouseWithoutPeopleWithinFiveCentimetres) {
  EXPECT_LE(track(bundled("warehouse_empty", "warehouse_crowd"), FilterOptions()).errors.ate_rmse, 0.05);
}

// A global start (no initial pose) on lab_desks: within 10 s of data the
// estimate is within 20 cm of the truth and stays there.
TEST(Trackers, GlobalStartConvergesWithinTenSecondsOnLabDesks) {
  const Bundled b = bundled("lab_desks", "lab_desks");
  const auto& truth = b.truth;
  ParticleFilterTracker lidar("lidar", b.grid, FilterOptions(), std::nullopt);
  feed(b.rawlog, {&lidar});
  ASSERT_GT(lidar.trajectory().size(), 100u);
  double worst_after_10s = 0;
  for (const auto& p : lidar.trajectory().poses()) {
    if (p.t < truth.start_time() + 10.0) continue;
    const auto g = truth.interpolate(p.t);
    if (g) worst_after_10s = std::max(worst_after_10s, std::hypot(p.pose.x - g->x, p.pose.y - g->y));
  }
  EXPECT_LT(worst_after_10s, 0.2);
}

TEST(Trackers, BadScansAndTimeGoingBackwardsAreCountedNotFatal) {
  auto grid = std::make_shared<mrpt::maps::COccupancyGridMap2D>(0.0f, 4.0f, 0.0f, 4.0f, 0.05f);
  FilterOptions o;
  o.particles = 50;
  o.adaptive = false;
  ParticleFilterTracker pf("lidar", grid, o, core::Pose2D{2, 2, 0});
  io::OdometryEvent odo;
  odo.sample.t = 10.0;
  pf.process(odo);
  auto scan = std::make_shared<mrpt::obs::CObservation2DRangeScan>();
  scan->resizeScan(10);
  for (int i = 0; i < 10; ++i) scan->setScanRangeValidity(i, false);
  pf.process(io::ScanEvent{10.01, scan});
  odo.sample.t = 9.0;  // backwards
  pf.process(odo);
  odo.sample.t = 20.0;  // a 10 s gap
  pf.process(odo);
  EXPECT_EQ(pf.report().warnings.at("scan with no valid ray"), 1u);
  EXPECT_EQ(pf.report().warnings.at("odometry time not increasing"), 1u);
  EXPECT_EQ(pf.report().warnings.at("odometry time jumps over 1 s"), 1u);
  OdometryTracker dr({0, 0, 0});
  for (double t : {1.0, 2.0, 1.5, 5.0}) {
    io::OdometryEvent e;
    e.sample.t = t;
    dr.process(e);
  }
  EXPECT_EQ(dr.report().warnings.at("odometry time not increasing"), 1u);
  EXPECT_EQ(dr.report().warnings.at("odometry time jumps over 1 s"), 1u);
  EXPECT_EQ(dr.trajectory().size(), 3u);
}

}  // namespace
}  // namespace relock::tracking
