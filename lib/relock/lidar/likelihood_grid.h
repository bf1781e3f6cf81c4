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
///
/// Its computeObservationLikelihood, for a 2D scan with MRPT's
/// lmLikelihoodField_Thrun (the particle filter's weights), gives MRPT's
/// value from a table of log-likelihoods built once per map and set of
/// likelihood options (an exact distance transform of the occupied cells),
/// with the pose's sine and cosine taken once per call, not once per point:
/// a flat lookup per scan point in place of MRPT's per-point sincos, log
/// and lazily filled cache. The copy must not be edited after its first
/// likelihood (the table would be stale); other methods are MRPT's own.
std::shared_ptr<mrpt::maps::COccupancyGridMap2D> likelihood_grid(const mrpt::maps::COccupancyGridMap2D& grid,
                                                                 int margin = kLikelihoodMarginCells);

}  // namespace relock::lidar
