#include "relock/lidar/likelihood_grid.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CPointsMap.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/poses/CPose3D.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "relock/io/map_loader.h"
#include "relock/lidar/distance_transform.h"

namespace relock::lidar {

namespace {

using Grid = mrpt::maps::COccupancyGridMap2D;

// The likelihood options the table depends on.
struct FieldKey {
  float std_hit = 0, z_hit = 0, z_random = 0, max_range = 0, max_corr = 0;
  bool square_dist = false;
  bool operator==(const FieldKey& o) const {
    return std_hit == o.std_hit && z_hit == o.z_hit && z_random == o.z_random && max_range == o.max_range &&
           max_corr == o.max_corr && square_dist == o.square_dist;
  }
};

class LikelihoodFieldGrid final : public Grid {
 public:
  explicit LikelihoodFieldGrid(const Grid& g) : Grid(g) {}

 private:
  // Per cell, its squared distance to the nearest occupied cell in cells²,
  // capped: an index into log_lik_by_distance_, whose few entries stay in
  // the cache. (The last row and column are never looked up: off the map.)
  mutable std::vector<std::uint16_t> distance_index_;
  mutable std::vector<double> log_lik_by_distance_;
  mutable double log_lik_off_map_ = 0;
  mutable FieldKey key_;
  mutable bool built_ = false;

  static FieldKey key_of(const TLikelihoodOptions& o) {
    return {o.LF_stdHit, o.LF_zHit, o.LF_zRandom, o.LF_maxRange, o.LF_maxCorrsDistance, o.LF_useSquareDist};
  }

  // MRPT's per-point value (computeLikelihoodField_Thrun): zRandom/maxRange
  // + zHit exp(-d^2 / 2 stdHit^2), d the distance from the point's cell to
  // the nearest occupied cell (p(free) < 0.5), capped at LF_maxCorrsDistance
  // (MRPT searches a window of that half-width, in hundredths of cells²),
  // and the capped value off the map and in its last row and column.
  void build_table() const {
    const FieldKey k = key_of(likelihoodOptions);
    const float z_random_term = k.z_random / k.max_range;
    const float q = -0.5f / (k.std_hit * k.std_hit);
    const double max_corr_sq = k.max_corr * k.max_corr;  // squared in single precision, as MRPT
    const double units = 100.0 / (double(m_resolution) * m_resolution);  // MRPT's discrete distance units per m²
    const double cap_units = std::round(max_corr_sq * units);
    // Squared distances in cells² are whole numbers: one value for each up to the cap.
    const double cap_cells_sq = std::ceil(cap_units / 100.0);
    if (!(cap_cells_sq < kExactDistanceSquaredCells))
      throw std::invalid_argument("likelihood field: LF_maxCorrsDistance is beyond 254 cells");
    const auto cap = static_cast<std::uint16_t>(cap_cells_sq);
    log_lik_by_distance_.resize(cap + 1u);
    for (unsigned d = 0; d <= cap; ++d) {
      float dist = static_cast<float>(std::min(100.0 * d, cap_units) * (1.0 / units));  // as MRPT rounds it
      if (k.square_dist) dist *= dist;
      log_lik_by_distance_[d] = std::log(double(z_random_term + k.z_hit * std::exp(q * dist)));
    }
    log_lik_off_map_ = std::log(z_random_term + k.z_hit * std::exp(q * max_corr_sq));
    const int sx = static_cast<int>(m_size_x), sy = static_cast<int>(m_size_y);
    distance_index_.resize(m_map.size());
    const cellType occupied_below = p2l(0.5f);
    squared_distance_transform(
        sx, sy,
        [&](int y, std::uint8_t* marks) {
          const cellType* row = &m_map[static_cast<std::size_t>(y) * sx];
          for (int x = 0; x < sx; ++x) marks[x] = row[x] < occupied_below;
        },
        [&](int y, const float* d_sq) {
          std::uint16_t* out = &distance_index_[static_cast<std::size_t>(y) * sx];
          for (int x = 0; x < sx; ++x) out[x] = d_sq[x] < cap_cells_sq ? static_cast<std::uint16_t>(d_sq[x]) : cap;
        });
    key_ = k;
    built_ = true;
  }

  double scan_log_likelihood(const mrpt::obs::CObservation2DRangeScan& scan, const mrpt::poses::CPose2D& at) const {
    // The scan's points as MRPT's field takes them (cached in the scan).
    mrpt::maps::CPointsMap::TInsertionOptions opts;
    opts.minDistBetweenLaserPoints = m_resolution * 0.5f;
    opts.isPlanarMap = true;
    opts.horizontalTolerance = insertionOptions.horizontalTolerance;
    const auto* points = scan.buildAuxPointsMap<mrpt::maps::CPointsMap>(&opts);
    const std::size_t n = points->size();
    if (n == 0) return -100;  // as MRPT: no way to estimate it
    if (!built_ || !(key_ == key_of(likelihoodOptions))) build_table();
    const std::size_t step = n < 10 ? 1 : likelihoodOptions.LF_decimation;
    const auto& xs = points->getPointsBufferRef_x();
    const auto& ys = points->getPointsBufferRef_y();
    const double c = std::cos(at.phi()), s = std::sin(at.phi()), px = at.x(), py = at.y();
    const unsigned last_x = m_size_x - 1, last_y = m_size_y - 1;
    double sum = 0;
    for (std::size_t j = 0; j < n; j += step) {
      const double gx = px + xs[j] * c - ys[j] * s, gy = py + xs[j] * s + ys[j] * c;
      const int cx = x2idx(gx), cy = y2idx(gy);
      sum += static_cast<unsigned>(cx) < last_x && static_cast<unsigned>(cy) < last_y
                 ? log_lik_by_distance_[distance_index_[static_cast<std::size_t>(cy) * m_size_x + cx]]
                 : log_lik_off_map_;
    }
    return sum;
  }

  double internal_computeObservationLikelihood(const mrpt::obs::CObservation& obs,
                                               const mrpt::poses::CPose3D& taken_from) const override {
    const mrpt::poses::CPose2D at(taken_from);
    const bool scan = IS_CLASS(obs, mrpt::obs::CObservation2DRangeScan);
    if (scan) {
      // MRPT's own checks before any method.
      const auto& o = static_cast<const mrpt::obs::CObservation2DRangeScan&>(obs);
      if (!o.isPlanarScan(insertionOptions.horizontalTolerance)) return -10;
      if (insertionOptions.useMapAltitude && std::abs(insertionOptions.mapAltitude - o.sensorPose.z()) > 0.01) return -10;
      if (likelihoodOptions.likelihoodMethod == lmLikelihoodField_Thrun && !likelihoodOptions.LF_alternateAverageMethod)
        return scan_log_likelihood(o, at);
    }
    // Any other observation or method: MRPT's (its dispatch, which is private).
    switch (likelihoodOptions.likelihoodMethod) {
      case lmMeanInformation: return computeObservationLikelihood_MI(obs, at);
      case lmConsensus: return computeObservationLikelihood_Consensus(obs, at);
      case lmCellsDifference: return computeObservationLikelihood_CellsDifference(obs, at);
      case lmLikelihoodField_Thrun: return computeObservationLikelihood_likelihoodField_Thrun(obs, at);
      case lmLikelihoodField_II: return computeObservationLikelihood_likelihoodField_II(obs, at);
      case lmConsensusOWA: return computeObservationLikelihood_ConsensusOWA(obs, at);
      case lmRayTracing:
      default: return computeObservationLikelihood_rayTracing(obs, at);
    }
  }
};

}  // namespace

std::shared_ptr<mrpt::maps::COccupancyGridMap2D> likelihood_grid(const mrpt::maps::COccupancyGridMap2D& g, int margin) {
  const double r = g.getResolution();
  // Placed, not sized by MRPT's setSize: that would round the corner to
  // whole cells and move a map whose origin is not (a ROS map's). The new
  // cells are unknown: neither free to a global start nor occupied to the
  // likelihood.
  auto placed = io::make_placed_grid(g.getXMin() - margin * r, g.getYMin() - margin * r, g.getSizeX() + 2 * margin,
                                     g.getSizeY() + 2 * margin, r, 0.5f);
  for (unsigned j = 0; j < g.getSizeY(); ++j)
    for (unsigned i = 0; i < g.getSizeX(); ++i)
      placed->setCell(static_cast<int>(i) + margin, static_cast<int>(j) + margin, g.getCell(i, j));
  placed->likelihoodOptions = g.likelihoodOptions;
  placed->insertionOptions = g.insertionOptions;
  return std::make_shared<LikelihoodFieldGrid>(*placed);
}

}  // namespace relock::lidar
