#include "relock/lidar/likelihood_grid.h"

#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPose3D.h>

#include <cmath>
#include <random>

#include "relock/io/map_loader.h"

namespace relock::lidar {
namespace {

// A room whose walls are the grid's outermost cells, as relock's simulator
// and many cropped maps draw them; a 360-degree scan simulated by MRPT at
// P; the pose of best likelihood-field fit over a 2.5 mm grid around P.
std::pair<double, double> likelihood_optimum(mrpt::maps::COccupancyGridMap2D& g, double px, double py) {
  mrpt::obs::CObservation2DRangeScan scan;
  scan.aperture = 2 * M_PI;
  scan.maxRange = 12;
  scan.resizeScan(360);
  g.laserScanSimulator(scan, mrpt::poses::CPose2D(px, py, 0.3), 0.5f, 360, 0, 1, 0);
  auto& lo = g.likelihoodOptions;
  lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
  lo.LF_stdHit = 0.05f;
  lo.LF_decimation = 1;
  double best = -1e300, bx = 0, by = 0;
  for (double dx = -0.1; dx <= 0.1001; dx += 0.0025)
    for (double dy = -0.1; dy <= 0.1001; dy += 0.0025) {
      const double l = g.computeObservationLikelihood(scan, mrpt::poses::CPose3D(px + dx, py + dy, 0, 0.3, 0, 0));
      if (l > best) best = l, bx = dx, by = dy;
    }
  return {bx, by};
}

TEST(LikelihoodGrid, AScanAtPPeaksWithin5mmOfPEvenWithWallsOnTheBorder) {
  mrpt::maps::COccupancyGridMap2D room(0, 4, 0, 3, 0.05f);
  room.fill(1.0f);
  const int nx = static_cast<int>(room.getSizeX()), ny = static_cast<int>(room.getSizeY());
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      if (i == 0 || j == 0 || i == nx - 1 || j == ny - 1) room.setCell(i, j, 0.0f);
  auto loaded = likelihood_grid(room);
  // Every cell keeps its world position; the margin is unknown.
  EXPECT_EQ(loaded->getSizeX(), room.getSizeX() + 2 * kLikelihoodMarginCells);
  EXPECT_NEAR(loaded->getCell(loaded->x2idx(3.975), loaded->y2idx(1.5)), 0.0, 0.01);
  EXPECT_NEAR(loaded->getCell(loaded->x2idx(3.925), loaded->y2idx(1.5)), 1.0, 0.01);
  EXPECT_NEAR(loaded->getCell(loaded->x2idx(4.025), loaded->y2idx(1.5)), 0.5, 0.01);
  const auto [dx, dy] = likelihood_optimum(*loaded, 1.37, 1.21);
  EXPECT_LE(std::abs(dx), 0.005);
  EXPECT_LE(std::abs(dy), 0.005);
  // Without the margin MRPT's field is a whole cell off: the reason for it.
  const auto [rx, ry] = likelihood_optimum(room, 1.37, 1.21);
  EXPECT_GT(std::hypot(rx, ry), 0.03);
}

// The same room with its corner 0.3 and 0.7 of a cell off whole cells (a
// ROS map's origin): the copy keeps every cell where it was, and the fit
// peaks at P as well. A copy sized by MRPT's setSize would round the corner
// and move the field by up to half a cell.
TEST(LikelihoodGrid, AGridOffWholeCellsKeepsItsCellsAndItsPeak) {
  const double r = 0.05, ox = 0.3 * r, oy = -1.0 + 0.7 * r;
  auto room = io::make_placed_grid(ox, oy, 80, 60, r, 1.0f);
  const int nx = 80, ny = 60;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      if (i == 0 || j == 0 || i == nx - 1 || j == ny - 1 || (i == 50 && j > 20)) room->setCell(i, j, 0.0f);
  auto grown = likelihood_grid(*room);
  const int m = kLikelihoodMarginCells;
  ASSERT_EQ(grown->getSizeX(), unsigned(nx + 2 * m));
  for (int j = 0; j < ny; j += 7)
    for (int i = 0; i < nx; i += 3) {
      ASSERT_NEAR(grown->idx2x(i + m), room->idx2x(i), 1e-6);
      ASSERT_NEAR(grown->idx2y(j + m), room->idx2y(j), 1e-6);
      ASSERT_NEAR(grown->getCell(i + m, j + m), room->getCell(i, j), 0.01);  // MRPT stores log-odds bytes
    }
  EXPECT_NEAR(grown->getCell(0, 0), 0.5, 0.01);
  const auto [dx, dy] = likelihood_optimum(*grown, ox + 1.37, oy + 1.21);
  EXPECT_LE(std::abs(dx), 0.005);
  EXPECT_LE(std::abs(dy), 0.005);
}

// The table behind likelihood_grid's field gives MRPT's own value (to 4 ulps): the
// same grid copied into a plain COccupancyGridMap2D is the reference, at
// poses all over the map and off it (the off-map value), for several sets
// of likelihood options changed after the first call (the table follows).
TEST(LikelihoodGrid, TheFieldGivesMrptsLikelihoodAtEveryPoseAndOption) {
  mrpt::maps::COccupancyGridMap2D room(-2, 3, -1, 2.5, 0.05f);
  room.fill(1.0f);
  const int nx = static_cast<int>(room.getSizeX()), ny = static_cast<int>(room.getSizeY());
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      if (i == 0 || j == 0 || i == nx - 1 || j == ny - 1 || (i == 40 && j > 20 && j < 50)) room.setCell(i, j, 0.0f);
      if (i > 70 && j > 40) room.setCell(i, j, 0.5f);              // unknown: neither wall nor free
      if (i > 10 && i < 14 && j > 10 && j < 13) room.setCell(i, j, 0.35f);  // occupied only to the field (< 0.5)
    }
  auto field = likelihood_grid(room);
  mrpt::obs::CObservation2DRangeScan scan;
  scan.aperture = 2 * M_PI;
  scan.maxRange = 8;
  scan.resizeScan(361);
  field->laserScanSimulator(scan, mrpt::poses::CPose2D(0.3, 0.4, 0.2), 0.5f, 361, 0.01f, 1, 0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(-3, 4), uy(-2, 3.5), uyaw(-M_PI, M_PI);
  struct Options {
    float std_hit, max_corr;
    unsigned decimation;
    bool square;
  };
  for (const auto& o : {Options{0.05f, 0.3f, 1, false}, Options{0.1f, 0.3f, 10, false}, Options{0.2f, 0.5f, 4, false},
                        Options{0.1f, 0.23f, 3, true}}) {
    // A plain copy computes as MRPT does; a fresh one per set of options,
    // since MRPT's own cache does not follow a change of options.
    mrpt::maps::COccupancyGridMap2D reference(*likelihood_grid(room));
    for (auto* g : {field.get(), &reference}) {
      auto& lo = g->likelihoodOptions;
      lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
      lo.LF_stdHit = o.std_hit;
      lo.LF_maxCorrsDistance = o.max_corr;
      lo.LF_decimation = o.decimation;
      lo.LF_useSquareDist = o.square;
    }
    for (int k = 0; k < 400; ++k) {
      // Near the true pose (the values that matter) and anywhere, off the map too.
      const mrpt::poses::CPose3D at = k % 2 ? mrpt::poses::CPose3D(0.3 + 0.2 * (ux(rng) - 0.5) / 3.5,
                                                                     0.4 + 0.2 * (uy(rng) - 0.75) / 2.75, 0,
                                                                     0.2 + 0.1 * uyaw(rng) / M_PI, 0, 0)
                                            : mrpt::poses::CPose3D(ux(rng), uy(rng), 0, uyaw(rng), 0, 0);
      const double want = reference.computeObservationLikelihood(scan, at);
      const double got = field->computeObservationLikelihood(scan, at);
      ASSERT_DOUBLE_EQ(got, want) << "stdHit " << o.std_hit << " pose " << at;
    }
  }
}

}  // namespace
}  // namespace relock::lidar
