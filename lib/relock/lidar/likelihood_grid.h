#pragma once

#include <memory>

namespace mrpt::maps {
class COccupancyGridMap2D;
}

namespace relock::lidar {

/// Unknown cells added on every side by likelihood_grid.
constexpr int kLikelihoodMarginCells = 2;

/// The grid as the lidar likelihood field needs it: a copy grown by
/// `margin` unknown cells on every side, each original cell at the same
/// world position. MRPT's likelihood field takes a point in the last row or
/// column of a grid for one outside the map, so a wall drawn there (a
/// room's border, a cropped map) would pull every pose one cell towards
/// -x / -y: the 4-5 cm bias relock's lidar tracker had on every simulated map.
/// The copy keeps the source's corner exactly, on whole cells or not.
std::shared_ptr<mrpt::maps::COccupancyGridMap2D> likelihood_grid(const mrpt::maps::COccupancyGridMap2D& grid,
                                                                 int margin = kLikelihoodMarginCells);

}  // namespace relock::lidar
