// Known answers for the scans-against-the-map classification: a 4 m x 3 m
// room, a 0.4 m x 1 m box (a shelf) at x 2.0-2.4, y 1.0-2.0, a 360-ray scan
// (1 degree apart) from (1.0, 1.5) facing it.
#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <cmath>

#include "relock/lidar/scan_map_agreement.h"

namespace relock::lidar {
namespace {

mrpt::maps::COccupancyGridMap2D room(bool with_box) {
  mrpt::maps::COccupancyGridMap2D g(0, 4, 0, 3, 0.05f);
  g.fill(1.0f);
  const int nx = static_cast<int>(g.getSizeX()), ny = static_cast<int>(g.getSizeY());
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const double x = g.idx2x(i), y = g.idx2y(j);
      const bool border = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
      const bool box = with_box && x > 2.0 && x < 2.4 && y > 1.0 && y < 2.0;
      if (border || box) g.setCell(i, j, 0.0f);
    }
  return g;
}

mrpt::obs::CObservation2DRangeScan scan_in(mrpt::maps::COccupancyGridMap2D& world, const core::Pose2D& p) {
  mrpt::obs::CObservation2DRangeScan scan;
  scan.aperture = 2 * M_PI;
  scan.maxRange = 8;
  scan.resizeScan(360);
  world.laserScanSimulator(scan, mrpt::poses::CPose2D(p.x, p.y, p.yaw), 0.5f, 360, 0, 1, 0);
  return scan;
}

const core::Pose2D kPose{1.0, 1.5, 0.0};
constexpr double kReach = 0.3;  // the likelihood field's reach, [filter] lf_max_corr_distance

// The world agrees with its own map: every ray ends on a wall.
TEST(ScanMapAgreement, AScanOnItsOwnMapMatchesEverywhere) {
  auto world = room(false);
  const auto scan = scan_in(world, kPose);
  ScanMapAgreement a(world, kReach);
  a.add(scan, kPose);
  const auto s = a.summary(1);
  EXPECT_EQ(s.scans, 1u);
  EXPECT_EQ(s.rays, 360u);
  EXPECT_EQ(s.matched, 360u);
  EXPECT_EQ(s.persistent_cells, 0u);
  EXPECT_FALSE(s.cluster_box);
}

// The box removed from the world, still in the map: the rays that cross
// it at least 3 cells (15 cm) deep see through. They hit its near face
// (x = 2.0) within +-26.6 deg; those within +-19.7 deg leave by its far
// face (0.4 m deep), those up to 23.8 deg by its side 15 cm or more after
// entering; each edge to a cell (5 cm at 1 m: +-3 deg). Its near face is
// what they entered: the cluster, scan after scan.
TEST(ScanMapAgreement, ABoxRemovedFromTheWorldIsSeenThroughWhereItStood) {
  auto world = room(false);
  auto map = room(true);
  const auto scan = scan_in(world, kPose);
  ScanMapAgreement a(map, kReach);
  for (int k = 0; k < 10; ++k) a.add(scan, kPose);
  const auto s = a.summary(10);
  EXPECT_EQ(s.rays, 3600u);
  EXPECT_GE(s.through_map, 10u * (2 * 20 - 6));
  EXPECT_LE(s.through_map, 10u * (2 * 24 + 6));
  EXPECT_EQ(s.short_of_map, 0u);
  EXPECT_EQ(s.matched + s.through_map, s.rays);
  ASSERT_TRUE(s.cluster_box);
  EXPECT_EQ(s.cluster_cells, s.persistent_cells);
  const auto& b = *s.cluster_box;
  EXPECT_GE(b[0], 2.0 - 0.05);
  EXPECT_LE(b[2], 2.0 + 0.1);
  EXPECT_GE(b[1], 1.0 - 0.05);
  EXPECT_LE(b[3], 2.0 + 0.05);
  // Seen in 10 scans, not in 11.
  EXPECT_EQ(a.summary(11).persistent_cells, 0u);
}

// The box in the world, not in the map: the rays that end on it end 1 m or
// more from any mapped wall, short of the map (within +-26.6 deg, to a
// cell), and nothing is seen through.
TEST(ScanMapAgreement, ABoxTheMapDoesNotHaveEndsRaysShort) {
  auto world = room(true);
  auto map = room(false);
  const auto scan = scan_in(world, kPose);
  ScanMapAgreement a(map, kReach);
  a.add(scan, kPose);
  const auto s = a.summary(1);
  EXPECT_GE(s.short_of_map, 2u * 26 - 6);
  EXPECT_LE(s.short_of_map, 2u * 27 + 6);
  EXPECT_EQ(s.through_map, 0u);
  EXPECT_EQ(s.matched + s.short_of_map, s.rays);
}

}  // namespace
}  // namespace relock::lidar
