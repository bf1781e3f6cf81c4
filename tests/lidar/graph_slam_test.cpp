#include "relock/lidar/graph_slam.h"

#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>

#include <cmath>
#include <random>

#include "relock/core/error.h"
#include "relock/io/tum.h"
#include "relock/lidar/map_builder.h"
#include "relock/sim/scenario.h"
#include "relock/sim/simulator.h"
#include "test_util.h"

namespace relock::lidar {
namespace {

// Points every 5 cm along the segment.
void wall(Points2D& out, double x0, double y0, double x1, double y1) {
  const int n = static_cast<int>(std::ceil(std::hypot(x1 - x0, y1 - y0) / 0.05));
  for (int i = 0; i <= n; ++i) out.emplace_back(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n);
}

// The points of `world` within `range` of `at`, in the frame of `at`, with
// 1 cm of Gaussian noise: a scan from `at` (no occlusion needed: the
// reference is what the candidate saw).
Points2D seen_from(const Points2D& world, const core::Pose2D& at, double range, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.01);
  Points2D out;
  for (std::size_t i = 0; i < world.size(); i += 2) {
    const core::Pose2D p = core::relative({world[i].x(), world[i].y(), 0}, at);
    if (std::hypot(p.x, p.y) < range) out.emplace_back(p.x + noise(rng), p.y + noise(rng));
  }
  return out;
}

// An 8 m x 5 m room with a door niche and two boxes: structure in x and y.
Points2D room() {
  Points2D r;
  wall(r, 0, 0, 8, 0), wall(r, 8, 0, 8, 5), wall(r, 8, 5, 0, 5), wall(r, 0, 5, 0, 0);
  wall(r, 3, 5, 3, 5.6), wall(r, 3, 5.6, 4, 5.6), wall(r, 4, 5.6, 4, 5);
  wall(r, 5, 1, 6, 1), wall(r, 6, 1, 6, 1.5), wall(r, 6, 1.5, 5, 1.5), wall(r, 5, 1.5, 5, 1);
  wall(r, 1.5, 3, 2, 3), wall(r, 2, 3, 2, 4), wall(r, 2, 4, 1.5, 4), wall(r, 1.5, 4, 1.5, 3);
  return r;
}

TEST(LoopClosure, FindsTheTruePoseFromADriftedGuess) {
  const core::Pose2D truth{4.0, 2.5, 0.3};
  const Points2D scan = seen_from(room(), truth, 10.0, 1);
  const MapOptions o;
  // Drift of 0.6 m and 12 deg: inside the search window (1.5 m, 30 deg).
  const LoopCheck c = verify_loop_closure(room(), scan, {4.5, 2.1, 0.3 + 12 * M_PI / 180}, 1.5, o);
  ASSERT_TRUE(c.accepted) << c.why;
  // 1 cm point noise over ~300 points: ICP lands within a few mm; 2 cm
  // leaves room for the 5 cm spacing of the reference points.
  EXPECT_NEAR(c.pose.x, truth.x, 0.02);
  EXPECT_NEAR(c.pose.y, truth.y, 0.02);
  EXPECT_NEAR(core::wrap_to_pi(c.pose.yaw - truth.yaw), 0.0, 0.5 * M_PI / 180);
  EXPECT_GT(c.goodness, 0.95);
}

TEST(LoopClosure, RefusesACorridorThatFitsAnywhereAlongIt) {
  // A straight 20 m corridor, 2 m wide: a scan of it fits equally well
  // 1 m further on; the closure would be a guess.
  Points2D corridor;
  wall(corridor, 0, 0, 20, 0), wall(corridor, 0, 2, 20, 2);
  const core::Pose2D truth{10, 1, 0};
  const Points2D scan = seen_from(corridor, truth, 5.0, 2);
  const LoopCheck c = verify_loop_closure(corridor, scan, {10.3, 1.1, 0.05}, 1.5, MapOptions{});
  EXPECT_FALSE(c.accepted);
  EXPECT_EQ(c.why, "ambiguous");
}

TEST(LoopClosure, RefusesAPlaceThatIsNotTheCandidate) {
  // The scan comes from the room; the candidate's submap is another room of
  // the same size whose boxes and niche are elsewhere.
  Points2D other;
  wall(other, 0, 0, 8, 0), wall(other, 8, 0, 8, 5), wall(other, 8, 5, 0, 5), wall(other, 0, 5, 0, 0);
  wall(other, 6, 0, 6, -0.6), wall(other, 6, -0.6, 7, -0.6), wall(other, 7, -0.6, 7, 0);
  wall(other, 3, 2, 4, 2), wall(other, 4, 2, 4, 3), wall(other, 4, 3, 3, 3), wall(other, 3, 3, 3, 2);
  const core::Pose2D truth{4.0, 2.5, 0.3};
  const Points2D scan = seen_from(room(), truth, 10.0, 3);
  const LoopCheck c = verify_loop_closure(other, scan, {4.2, 2.4, 0.35}, 1.5, MapOptions{});
  EXPECT_FALSE(c.accepted) << "score " << c.score << " ambiguity " << c.ambiguity << " goodness " << c.goodness;
}

// A 16 m x 12 m hall with an 8 m x 4 m block in the middle and small boxes
// along the walls every 3-4 m: the robot drives round the block in 4 m
// corridors (the lidar reaches 6 m, so ICP sees little along them and their
// length leans on the odometry, its right wheel 3 % long from x = 8 m on)
// and comes back past its start: the loop must close there.
sim::Scenario loop_scenario() {
  sim::Scenario s;
  s.scenario.name = "loop";
  s.world.width = 16.0;
  s.world.height = 12.0;
  s.world.obstacles =
      "4 4 12 8; 3 0 3.3 0.3; 6.5 0 6.8 0.5; 10 0 10.3 0.3; 13 0 13.4 0.4; 15.7 3 16 3.3; 15.6 6.5 16 6.9; "
      "15.7 9.5 16 9.8; 12 11.7 12.3 12; 8.5 11.6 8.9 12; 5 11.7 5.3 12; 1.5 11.7 1.8 12; 0 9 0.3 9.3; "
      "0 5.5 0.4 5.9; 0 2.5 0.3 2.8; 7 4 7.4 3.7; 12 6 12.3 6.4; 9 8 9.3 8.3; 4 6 3.7 6.4";
  s.path.type = "waypoints";
  s.path.start = "2 2 0";
  s.path.waypoints = "14 2; 14 10; 2 10; 2 2; 6 2";
  s.path.speed = 0.5;
  s.path.turn_rate_deg = 45;
  s.odometry.slips = "8 2 1000 0.03";
  s.lidar.rays = 360;
  s.lidar.max_range = 6.0;
  s.lidar.rate_hz = 5.0;
  return s;
}

struct PathErrors {
  double worst = 0, last = 0;  // m, over the path and at its end
};

PathErrors path_errors(const core::Trajectory& truth, const core::Trajectory& path) {
  const core::Pose2D start = truth.poses().front().pose;
  PathErrors e;
  for (const auto& p : path.poses()) {
    const auto g = truth.interpolate(p.t);
    if (!g) continue;
    const core::Pose2D q = core::compose(start, p.pose);
    e.last = std::hypot(q.x - g->x, q.y - g->y);
    e.worst = std::max(e.worst, e.last);
  }
  return e;
}

TEST(GraphSlam, ClosesASimulatedLoopWithDriftingOdometry) {
  const auto sim = sim::simulate(loop_scenario(), test::temp_dir("graph_slam_loop"));
  const auto truth = io::read_tum(sim.ground_truth);
  MapOptions o;
  const auto closed = build_map_graph_slam(sim.rawlog, o);
  MapOptions open = o;
  open.loop_min_path = 1e9;  // no loop closure
  const auto drifted = build_map_graph_slam(sim.rawlog, open);
  const PathErrors e_closed = path_errors(truth, closed.path), e_open = path_errors(truth, drifted.path);
  std::printf("position error, worst / at the end: closed %.3f / %.3f m (%zu closures), open %.3f / %.3f m\n",
              e_closed.worst, e_closed.last, closed.loop_closures, e_open.worst, e_open.last);
  EXPECT_GT(closed.loop_closures, 0u);
  // Back at the start the pose rests on closures to the first keyframes:
  // ICP on 1 cm range noise, a few cm at most. Without them, the odometry's
  // 3 % leaves well over twice that.
  EXPECT_LT(e_closed.last, 0.05);
  EXPECT_GT(e_open.last, 0.1);
  EXPECT_LT(e_closed.worst, e_open.worst);
  ASSERT_EQ(closed.path.size(), sim.scans);  // one pose per scan
}

// MRPT's RBPF in-process on the same loop, with relock's motion noise: it
// follows the loop and ends nearer the truth than the graph front end
// without closures does (0.21 m; measured 0.11 m), one pose per scan.
TEST(RbpfSlam, FollowsTheSimulatedLoop) {
  const auto sim = sim::simulate(loop_scenario(), test::temp_dir("rbpf_loop"));
  MapOptions o;
  o.method = "rbpf";
  const auto result = build_map(sim.rawlog, o);
  const PathErrors e = path_errors(io::read_tum(sim.ground_truth), result.path);
  std::printf("rbpf position error, worst / at the end: %.3f / %.3f m\n", e.worst, e.last);
  EXPECT_LT(e.last, 0.2);
  EXPECT_EQ(result.path.size(), sim.scans);
  ASSERT_TRUE(result.grid);
}

TEST(MapOptions, LoadSaveRoundTripAndBadKeys) {
  const std::string dir = test::temp_dir("map_options");
  MapOptions o;
  o.method = "icp";
  o.loop_radius = 4.5;
  o.loop_search_yaw = 20 * M_PI / 180;
  save_map_options(dir + "/map.ini", o);
  const MapOptions back = load_map_options(dir + "/map.ini", {});
  EXPECT_EQ(back.method, "icp");
  EXPECT_DOUBLE_EQ(back.loop_radius, 4.5);
  EXPECT_NEAR(back.loop_search_yaw, o.loop_search_yaw, 1e-12);
  EXPECT_EQ(load_map_options("", {"map.method=rbpf"}).method, "rbpf");
  EXPECT_THROW(load_map_options("", {"map.method=slam"}), Error);
  EXPECT_THROW(load_map_options("", {"map.loop_radus=3"}), Error);
  EXPECT_THROW(load_map_options("", {"map.loop_min_goodness=1.5"}), Error);
  EXPECT_THROW(load_map_options(dir + "/missing.ini", {}), Error);
}

}  // namespace
}  // namespace relock::lidar
