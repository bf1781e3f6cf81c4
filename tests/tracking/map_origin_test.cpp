// Lidar tracking on a ROS map whose origin is not a whole number of cells
// (issue 14): the same run moved with its map gives the same track moved.
#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>

#include <iomanip>
#include <sstream>
#include <opencv2/imgcodecs.hpp>

#include "relock/eval/trajectory_metrics.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tum.h"
#include "relock/sim/simulator.h"
#include "relock/tracking/particle_filter_tracker.h"
#include "test_util.h"

namespace relock::tracking {
namespace {

constexpr double kRes = 0.05;

// A 4 m x 3 m room as a ROS map (PGM + YAML) with its lower-left corner at
// (origin, origin): walls on the border, a desk and a pillar to break the
// room's symmetry.
std::string write_room_map(const std::string& dir, double origin) {
  cv::Mat img(60, 80, CV_8UC1, cv::Scalar(254));
  img.row(0).setTo(0), img.row(59).setTo(0), img.col(0).setTo(0), img.col(79).setTo(0);
  img(cv::Rect(30, 14, 20, 6)).setTo(0);  // desk: x 1.5-2.5 m, y 2.0-2.3 m from the corner
  img(cv::Rect(70, 51, 3, 3)).setTo(0);   // pillar: x 3.5-3.65 m, y 0.3-0.45 m
  cv::imwrite(dir + "/site.pgm", img);
  std::ostringstream y;
  y << std::setprecision(17) << "image: site.pgm\nresolution: " << kRes << "\norigin: [" << origin << ", " << origin
    << ", 0.0]\n";
  return test::write_text(dir + "/site.yaml", y.str());
}

struct SimulatedRun {
  std::vector<io::RawlogEvent> events;
  core::Trajectory truth, lidar;
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;
};

// KLD sampling counts the particles' 10 cm bins, a grid anchored at the
// world's (0, 0): a moved run would draw other particle counts, and other
// noise. A fixed count keeps the comparison to the map.
FilterOptions fixed_count() {
  FilterOptions o;
  o.adaptive = false;
  o.validate("test");
  return o;
}

core::Trajectory track(const std::vector<io::RawlogEvent>& events,
                       const std::shared_ptr<mrpt::maps::COccupancyGridMap2D>& grid, const core::Pose2D& start) {
  ParticleFilterTracker pf("lidar", grid, fixed_count(), start);
  for (const auto& e : events) pf.process(e);
  return pf.trajectory();
}

// Six seconds of a slalom in the room whose corner is `shift` (x and y)
// from (0, 0), simulated on that map and tracked on it from the true start.
SimulatedRun simulate_and_track(const std::string& dir, double shift) {
  sim::Scenario s;
  s.scenario.name = "room";
  s.world.map = write_room_map(dir, shift);
  s.path.type = "slalom";
  std::ostringstream start;
  start << std::setprecision(17) << 0.8 + shift << " " << 1.0 + shift << " 0";
  s.path.start = start.str();
  s.path.length = 2.4;
  s.path.amplitude = 0.3;
  s.path.wavelength = 1.2;
  s.path.speed = 0.4;
  s.lidar.rays = 180;
  s.rfid.antennas = {"left"};
  s.validate("test");
  const sim::SimulationOutput out = sim::simulate(s, dir);
  EXPECT_EQ(out.gridmap.empty(), !io::origin_on_whole_cells(*io::load_occupancy_grid(s.world.map).grid));
  SimulatedRun r;
  io::RawlogReader reader(out.rawlog);
  io::RawlogEvent e;
  while (reader.next(e)) r.events.push_back(e);
  r.truth = io::read_tum(out.ground_truth);
  r.grid = io::load_occupancy_grid(s.world.map).grid;
  r.lidar = track(r.events, r.grid, r.truth.poses().front().pose);
  return r;
}

// `moved` taken back by `shift` against `base`, pose for pose (both have
// the same instants): the largest distance and the mean offset.
struct TrackDifference {
  double largest = 0, mean_x = 0, mean_y = 0;
};

TrackDifference difference(const core::Trajectory& moved, const core::Trajectory& base, double shift) {
  TrackDifference d;
  EXPECT_EQ(moved.size(), base.size());
  const std::size_t n = std::min(moved.size(), base.size());
  for (std::size_t k = 0; k < n; ++k) {
    const auto& a = moved.poses()[k];
    const auto& b = base.poses()[k];
    EXPECT_EQ(a.t, b.t);
    const double dx = a.pose.x - shift - b.pose.x, dy = a.pose.y - shift - b.pose.y;
    d.largest = std::max(d.largest, std::hypot(dx, dy));
    d.mean_x += dx / n, d.mean_y += dy / n;
  }
  return d;
}

// Acceptance of issue 14. The runs are one run moved by 0.1 to 0.9 of a
// cell, with its map: the map's origin is off whole cells by as much.
// Rounding the origin to whole cells, as MRPT's setSize does, moves the
// map and offsets the track by 5 to 25 mm here. The offset is what is
// compared, not each pose: a particle filter amplifies the rounding of
// moved coordinates (float scan points, ICP) into different resampling
// draws, so two tracks drift apart by millimetres even when the run is
// moved by whole cells, which MRPT never rounded (measured: 1, 2 and 20
// cells gave pose-by-pose 6.7-8.5 mm at most, 2-3 mm RMS, and mean
// offsets of at most 0.5 mm).
TEST(MapOrigin, ARunOnAMapOffWholeCellsHasTheAlignedTrackMoved) {
  const SimulatedRun aligned = simulate_and_track(test::temp_dir("origin_0"), 0.0);
  ASSERT_GT(aligned.lidar.size(), 50u);
  const auto e = eval::trajectory_errors(aligned.lidar, aligned.truth);
  ASSERT_TRUE(e);
  EXPECT_LT(e->ate_rmse, 0.02);  // a real track, not a frozen one
  for (const double f : {0.1, 0.25, 0.5, 0.9}) {
    SCOPED_TRACE("origin offset " + std::to_string(f) + " cell");
    const double shift = f * kRes;
    const SimulatedRun moved = simulate_and_track(test::temp_dir("origin_" + std::to_string(int(f * 100))), shift);
    EXPECT_LT(difference(moved.truth, aligned.truth, shift).largest, 1e-9);
    const TrackDifference d = difference(moved.lidar, aligned.lidar, shift);
    EXPECT_LE(std::hypot(d.mean_x, d.mean_y), 0.002) << d.mean_x << ", " << d.mean_y;
    // The aligned run's own recording on the moved map, from the moved
    // start: the loader and the filter alone. This is the comparison a
    // rounded origin fails (7, 18, 35 and 7.5 mm with MRPT's rounding put
    // back, measured); the one above would not, the simulator reading its
    // world through the same loader.
    core::Pose2D start = aligned.truth.poses().front().pose;
    start.x += shift, start.y += shift;
    const TrackDifference r = difference(track(aligned.events, moved.grid, start), aligned.lidar, shift);
    EXPECT_LE(std::hypot(r.mean_x, r.mean_y), 0.002) << r.mean_x << ", " << r.mean_y;
  }
}

}  // namespace
}  // namespace relock::tracking
