#include "relock/lidar/likelihood_grid.h"

#include <mrpt/maps/COccupancyGridMap2D.h>

namespace relock::lidar {

std::shared_ptr<mrpt::maps::COccupancyGridMap2D> likelihood_grid(const mrpt::maps::COccupancyGridMap2D& g, int margin) {
  const double r = g.getResolution();
  auto out = std::make_shared<mrpt::maps::COccupancyGridMap2D>(
      static_cast<float>(g.getXMin() - margin * r), static_cast<float>(g.getXMax() + margin * r),
      static_cast<float>(g.getYMin() - margin * r), static_cast<float>(g.getYMax() + margin * r), static_cast<float>(r));
  out->fill(0.5f);  // unknown: neither free to a global start nor occupied to the likelihood
  // Both grids round their limits to cells the same way, so the source's
  // cell (i, j) is (i + di, j + dj) here.
  const int di = out->x2idx(g.idx2x(0)), dj = out->y2idx(g.idx2y(0));
  for (unsigned j = 0; j < g.getSizeY(); ++j)
    for (unsigned i = 0; i < g.getSizeX(); ++i)
      out->setCell(static_cast<int>(i) + di, static_cast<int>(j) + dj, g.getCell(i, j));
  out->likelihoodOptions = g.likelihoodOptions;
  out->insertionOptions = g.insertionOptions;
  return out;
}

}  // namespace relock::lidar
