#include "relock/lidar/icp_matcher.h"

#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPose2D.h>

#include <cmath>
#include <random>

namespace relock::lidar {
namespace {

// A room with a few boxes and a wall of the occupied value's threshold.
mrpt::maps::COccupancyGridMap2D room() {
  mrpt::maps::COccupancyGridMap2D g(-1, 7, -1, 5, 0.05f);
  g.fill(1.0f);
  const int nx = static_cast<int>(g.getSizeX()), ny = static_cast<int>(g.getSizeY());
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const bool border = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
      const bool box = (i > 30 && i < 36 && j > 20 && j < 40) || (i > 90 && i < 120 && j > 60 && j < 64);
      if (border || box) g.setCell(i, j, 0.0f);
      if (i > 140 && j < 30) g.setCell(i, j, 0.5f);  // an unknown corner, beyond which scans see nothing mapped
    }
  return g;
}

// Scan matching from the grid's cells gives what MRPT's kd-tree gives:
// the same pose and share of matched points, from guesses up to 0.2 m and
// 5 degrees off, at poses all over the room (near walls, in the open, by
// the unknown corner).
TEST(IcpMatcher, GridMatchingFindsTheSamePoseAsMrptsKdTree) {
  const auto grid = room();
  IcpOptions with_grid, with_kd_tree;
  with_kd_tree.grid_matching = false;
  const IcpMatcher fast(grid, with_grid), reference(grid, with_kd_tree);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(0.0, 6.0), uy(0.0, 4.0), uyaw(-M_PI, M_PI), u(-1, 1);
  int compared = 0;
  for (int k = 0; k < 60; ++k) {
    const mrpt::poses::CPose2D truth(ux(rng), uy(rng), uyaw(rng));
    if (grid.getPos(truth.x(), truth.y()) < 0.7f) continue;  // inside a box
    mrpt::obs::CObservation2DRangeScan scan;
    scan.aperture = M_PI;
    scan.maxRange = 12;
    scan.resizeScan(181);
    grid.laserScanSimulator(scan, truth, 0.5f, 181, 0.005f, 1, 0);
    const core::Pose2D guess{truth.x() + 0.2 * u(rng), truth.y() + 0.2 * u(rng), truth.phi() + 5 * M_PI / 180 * u(rng)};
    double g_fast = 0, g_ref = 0;
    const auto a = fast.align(scan, guess, &g_fast);
    const auto b = reference.align(scan, guess, &g_ref);
    EXPECT_DOUBLE_EQ(g_fast, g_ref) << "pose " << truth;
    ASSERT_EQ(a.has_value(), b.has_value()) << "pose " << truth;
    if (!a) continue;
    EXPECT_NEAR(a->pose.x, b->pose.x, 1e-6) << "pose " << truth;
    EXPECT_NEAR(a->pose.y, b->pose.y, 1e-6) << "pose " << truth;
    EXPECT_NEAR(a->pose.yaw, b->pose.yaw, 1e-6) << "pose " << truth;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(a->covariance(r, c), b->covariance(r, c), 1e-9 + 1e-6 * std::abs(b->covariance(r, c)));
    ++compared;
  }
  EXPECT_GE(compared, 30);
}

}  // namespace
}  // namespace relock::lidar
