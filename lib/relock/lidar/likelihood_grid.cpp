#include "relock/lidar/likelihood_grid.h"

#include <mrpt/maps/COccupancyGridMap2D.h>

#include "relock/io/map_loader.h"

namespace relock::lidar {

std::shared_ptr<mrpt::maps::COccupancyGridMap2D> likelihood_grid(const mrpt::maps::COccupancyGridMap2D& g, int margin) {
  const double r = g.getResolution();
  // Placed, not sized by MRPT's setSize: that would round the corner to
  // whole cells and move a map whose origin is not (a ROS map's). The new
  // cells are unknown: neither free to a global start nor occupied to the
  // likelihood.
  auto out = io::make_placed_grid(g.getXMin() - margin * r, g.getYMin() - margin * r, g.getSizeX() + 2 * margin,
                                  g.getSizeY() + 2 * margin, r, 0.5f);
  for (unsigned j = 0; j < g.getSizeY(); ++j)
    for (unsigned i = 0; i < g.getSizeX(); ++i)
      out->setCell(static_cast<int>(i) + margin, static_cast<int>(j) + margin, g.getCell(i, j));
  out->likelihoodOptions = g.likelihoodOptions;
  out->insertionOptions = g.insertionOptions;
  return out;
}

}  // namespace relock::lidar
