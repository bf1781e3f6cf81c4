#include "relock/lidar/icp_matcher.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/slam/CICP.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "relock/lidar/distance_transform.h"

namespace relock::lidar {

namespace {

// The occupied cells' centres as MRPT's point cloud for CICP, with MRPT's
// matching (determineMatching2D: each scan point's nearest map point, kept
// within the distance and angular thresholds) answered mostly from the
// grid instead of MRPT's kd-tree. Every map point is a cell centre, so the
// nearest one to a scan point near a wall is found by searching the cells
// around it ring by ring until no farther ring can hold a nearer one. A
// distance transform (each cell's distance to the nearest occupied cell,
// built once per map) rejects at once a point with no map point within its
// threshold, skips the rings that hold none, and leaves the points far
// from every wall to the kd-tree. The same nearest point as the kd-tree's
// (a tie aside), hence the same correspondences, ratio and mean error.
class OccupiedCellsMap final : public mrpt::maps::CSimplePointsMap {
 public:
  // Scan points nearer than this to a wall (on MRPT's simul 87 % of the
  // queries: ICP starts from the particle filter's mean) search rings of
  // cells; the rest the kd-tree.
  static constexpr double kRingSearchCells = 4.0;

  explicit OccupiedCellsMap(const mrpt::maps::COccupancyGridMap2D& grid)
      : grid_(grid), x_min_(grid.getXMin()), y_min_(grid.getYMin()), res_(grid.getResolution()),
        sx_(static_cast<int>(grid.getSizeX())), sy_(static_cast<int>(grid.getSizeY())) {
    // The occupied cell values (p(free) < 0.3), by the grid's log-odds byte.
    using Cell = mrpt::maps::COccupancyGridMap2D::cellType;
    for (int v = std::numeric_limits<Cell>::min(); v <= std::numeric_limits<Cell>::max(); ++v)
      occupied_[static_cast<std::uint8_t>(v)] = mrpt::maps::COccupancyGridMap2D::l2p(static_cast<Cell>(v)) < 0.3f;
    row_start_.reserve(static_cast<std::size_t>(sy_) + 1);
    for (int cy = 0; cy < sy_; ++cy) {
      row_start_.push_back(cells_.size());
      const Cell* row = grid.getRow(cy);
      for (int cx = 0; cx < sx_; ++cx)
        if (occupied(row, cx)) {
          cells_.push_back(static_cast<std::size_t>(cy) * sx_ + cx);  // row-major: the points' order
          insertPoint(grid.idx2x(cx), grid.idx2y(cy), 0.0f);
        }
    }
    row_start_.push_back(cells_.size());
    bounds_ = boundingBox();
    quarter_cells_.resize(static_cast<std::size_t>(sx_) * sy_);
    squared_distance_transform(
        sx_, sy_,
        [&](int y, std::uint8_t* marks) {
          const Cell* row = grid.getRow(y);
          for (int x = 0; x < sx_; ++x) marks[x] = occupied(row, x);
        },
        [&](int y, const float* d_sq) {
          std::uint8_t* out = &quarter_cells_[static_cast<std::size_t>(y) * sx_];
          for (int x = 0; x < sx_; ++x)
            out[x] = static_cast<std::uint8_t>(std::min(255.0, std::floor(4.0 * std::sqrt(double(d_sq[x])))));
        });
  }

  void determineMatching2D(const mrpt::maps::CMetricMap* other_map, const mrpt::poses::CPose2D& other_pose,
                           mrpt::tfest::TMatchingPairList& correspondences, const mrpt::maps::TMatchingParams& params,
                           mrpt::maps::TMatchingExtraResults& extra) const override {
    extra = mrpt::maps::TMatchingExtraResults();
    correspondences.clear();
    const auto* other = dynamic_cast<const mrpt::maps::CPointsMap*>(other_map);
    if (!other) throw std::invalid_argument("OccupiedCellsMap: matching needs a point cloud");
    const std::size_t n_local = other->size();
    if (n_local == 0 || size() == 0) return;
    const std::size_t step = std::max<std::size_t>(1, params.decimation_other_map_points);
    const auto& lx = other->getPointsBufferRef_x();
    const auto& ly = other->getPointsBufferRef_y();
    const auto& lz = other->getPointsBufferRef_z();
    // In single precision as MRPT's transform.
    const float c = static_cast<float>(std::cos(other_pose.phi())), s = static_cast<float>(std::sin(other_pose.phi()));
    const float x0 = static_cast<float>(other_pose.x()), y0 = static_cast<float>(other_pose.y());
    const auto to_map = [&](std::size_t k) {
      return std::pair<float, float>{x0 + (lx[k] * c - ly[k] * s), y0 + (lx[k] * s + ly[k] * c)};
    };
    // MRPT matches nothing when the moved cloud's bounding box misses the map's.
    float bx0 = std::numeric_limits<float>::max(), bx1 = -bx0, by0 = bx0, by1 = -bx0;
    for (std::size_t k = 0; k < n_local; ++k) {
      const auto [gx, gy] = to_map(k);
      bx0 = std::min(bx0, gx), bx1 = std::max(bx1, gx), by0 = std::min(by0, gy), by1 = std::max(by1, gy);
    }
    if (bx0 > bounds_.max.x || bx1 < bounds_.min.x || by0 > bounds_.max.y || by1 < bounds_.min.y) return;
    mrpt::tfest::TMatchingPairList found;
    found.reserve(n_local / step + 1);
    double sum_sq = 0;
    const auto& gxs = getPointsBufferRef_x();
    const auto& gys = getPointsBufferRef_y();
    for (std::size_t k = params.offset_other_map_points; k < n_local; k += step) {
      const auto [gx, gy] = to_map(k);
      const double ax = params.angularDistPivotPoint.x - gx, ay = params.angularDistPivotPoint.y - gy;
      const double reach =
          params.maxAngularDistForCorrespondence * std::sqrt(ax * ax + ay * ay) + params.maxDistForCorrespondence;
      float d_sq = 0;
      const std::int64_t nearest = nearest_point(gx, gy, reach * reach, d_sq);
      if (nearest < 0 || !(d_sq < reach * reach)) continue;
      auto& p = found.emplace_back();
      p.globalIdx = static_cast<std::uint32_t>(nearest);
      p.global = {gxs[nearest], gys[nearest], 0.0f};
      p.localIdx = static_cast<std::uint32_t>(k);
      p.local = {lx[k], ly[k], lz[k]};
      p.errorSquareAfterTransformation = d_sq;
      sum_sq += d_sq;
    }
    const std::size_t matched = found.size();
    if (params.onlyUniqueRobust)
      found.filterUniqueRobustPairs(size(), correspondences);
    else
      correspondences.swap(found);
    extra.sumSqrDist = matched ? sum_sq / static_cast<double>(matched) : 0.0;
    extra.correspondencesRatio = static_cast<float>(step * matched) / static_cast<float>(n_local);
  }

 private:
  const mrpt::maps::COccupancyGridMap2D& grid_;
  float x_min_, y_min_, res_;
  int sx_, sy_;
  bool occupied_[256] = {};
  std::vector<std::size_t> cells_;            // the occupied cells (row-major index), one per map point
  std::vector<std::size_t> row_start_;        // the first map point of each row of cells
  std::vector<std::uint8_t> quarter_cells_;   // from each cell's centre to the nearest map point, 1/4 cells, floored
  mrpt::math::TBoundingBoxf bounds_;

  bool occupied(const mrpt::maps::COccupancyGridMap2D::cellType* row, int x) const {
    return occupied_[static_cast<std::uint8_t>(row[x])];
  }

  // The map point nearest to (x, y) and its squared distance, or -1 when
  // none lies within sqrt(max_sq).
  std::int64_t nearest_point(float x, float y, double max_sq, float& best_sq) const {
    best_sq = std::numeric_limits<float>::infinity();
    const int cx = static_cast<int>(std::floor((x - x_min_) / res_)), cy = static_cast<int>(std::floor((y - y_min_) / res_));
    double centre_dist = std::numeric_limits<double>::infinity(), off_inf = 0;
    if (cx >= 0 && cy >= 0 && cx < sx_ && cy < sy_) {
      const double ox = x - grid_.idx2x(cx), oy = y - grid_.idx2y(cy);
      off_inf = std::max(std::abs(ox), std::abs(oy));
      centre_dist = 0.25 * quarter_cells_[static_cast<std::size_t>(cy) * sx_ + cx] * res_;
      // Every map point is at least centre_dist from the cell's centre.
      const double lower = centre_dist - std::sqrt(ox * ox + oy * oy);
      if (lower > 0 && lower * lower >= max_sq) return -1;
    }
    if (!(centre_dist <= kRingSearchCells * res_)) {
      // Off the grid or far from every wall (a reading beyond the map, an
      // unmapped object): the nearest point may lie far in any direction,
      // where the kd-tree is quicker than rings of cells.
      const auto p = static_cast<std::int64_t>(kdTreeClosestPoint2D(x, y, best_sq));
      return best_sq < max_sq ? p : -1;
    }
    std::size_t best_cell = 0;
    bool found = false;
    double bound = max_sq;  // the squared distance a nearer point must beat
    const auto visit_row = [&](int iy, int ix0, int ix1) {
      const auto* row = grid_.getRow(iy);
      const float py = grid_.idx2y(iy), dy = py - y;
      for (int ix = ix0; ix <= ix1; ++ix) {
        if (!occupied(row, ix)) continue;
        const float dx = grid_.idx2x(ix) - x, d = dx * dx + dy * dy;
        if (d < best_sq) best_sq = d, best_cell = static_cast<std::size_t>(iy) * sx_ + ix, found = true;
      }
    };
    // Ring k (cells k apart in x or y) lies within k sqrt(2) cells of the
    // centre: rings nearer than centre_dist hold no map point.
    const int first = std::max(0, static_cast<int>(std::floor(centre_dist / (res_ * std::sqrt(2.0)))) - 1);
    const int last = std::max({cx, sx_ - 1 - cx, cy, sy_ - 1 - cy});
    for (int k = first; k <= last; ++k) {
      // Every point of ring k is at least k cells less the offset away.
      const double ring = k * double(res_) - off_inf;
      if (found) bound = std::min(max_sq, double(best_sq));
      if (ring > 0 && ring * ring >= bound) break;
      const int x0 = std::max(cx - k, 0), x1 = std::min(cx + k, sx_ - 1);
      if (cy - k >= 0) visit_row(cy - k, x0, x1);
      if (k > 0 && cy + k < sy_) visit_row(cy + k, x0, x1);
      for (int iy = std::max(cy - k + 1, 0); iy <= std::min(cy + k - 1, sy_ - 1); ++iy) {
        if (cx - k >= 0) visit_row(iy, cx - k, cx - k);
        if (k > 0 && cx + k < sx_) visit_row(iy, cx + k, cx + k);
      }
    }
    if (!found) return -1;
    // The map point's index: the rank of its cell among the occupied ones.
    const auto row = cells_.begin() + static_cast<std::ptrdiff_t>(row_start_[best_cell / sx_]);
    return std::lower_bound(row, cells_.begin() + static_cast<std::ptrdiff_t>(row_start_[best_cell / sx_ + 1]), best_cell) -
           cells_.begin();
  }
};

}  // namespace

Eigen::Matrix3d likelihood_covariance(const mrpt::maps::COccupancyGridMap2D& grid,
                                      const mrpt::obs::CObservation2DRangeScan& scan, const core::Pose2D& at,
                                      const IcpOptions& o) {
  const double h[3] = {o.curvature_step_xy, o.curvature_step_xy, o.curvature_step_yaw};
  // f at the pose moved by (si h_i) along i and (sj h_j) along j.
  const auto f = [&](int i, double si, int j, double sj) {
    double d[3] = {0, 0, 0};
    if (i >= 0) d[i] += si * h[i];
    if (j >= 0) d[j] += sj * h[j];
    return grid.computeObservationLikelihood(scan, mrpt::poses::CPose3D(at.x + d[0], at.y + d[1], 0, at.yaw + d[2], 0, 0));
  };
  const double f0 = f(-1, 0, -1, 0);
  Eigen::Matrix3d H;
  for (int i = 0; i < 3; ++i) H(i, i) = (f(i, 1, -1, 0) - 2 * f0 + f(i, -1, -1, 0)) / (h[i] * h[i]);
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j)
      H(i, j) = H(j, i) = (f(i, 1, j, 1) - f(i, 1, j, -1) - f(i, -1, j, 1) + f(i, -1, j, -1)) / (4 * h[i] * h[j]);
  // The information is -H where it curves down; where it does not, none.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(-H);
  const Eigen::Vector3d var = eig.eigenvalues().unaryExpr([&](double v) { return 1.0 / std::max(v, o.min_information); });
  return eig.eigenvectors() * var.asDiagonal() * eig.eigenvectors().transpose();
}

struct IcpMatcher::Impl {
  const mrpt::maps::COccupancyGridMap2D* grid = nullptr;
  std::unique_ptr<mrpt::maps::CSimplePointsMap> map_points;  // an OccupiedCellsMap, or MRPT's own (grid_matching false)
  mrpt::slam::CICP icp;
  IcpOptions o;
};

IcpMatcher::IcpMatcher(const mrpt::maps::COccupancyGridMap2D& grid, IcpOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->o = options;
  impl_->grid = &grid;
  if (options.grid_matching) {
    impl_->map_points = std::make_unique<OccupiedCellsMap>(grid);
  } else {
    impl_->map_points = std::make_unique<mrpt::maps::CSimplePointsMap>();
    for (unsigned cy = 0; cy < grid.getSizeY(); ++cy)
      for (unsigned cx = 0; cx < grid.getSizeX(); ++cx)
        if (grid.getCell(cx, cy) < 0.3f) impl_->map_points->insertPoint(grid.idx2x(cx), grid.idx2y(cy), 0.0f);
  }
  auto& io = impl_->icp.options;
  io.maxIterations = options.max_iterations;
  io.thresholdDist = static_cast<float>(options.threshold_dist);
  io.thresholdAng = static_cast<float>(options.threshold_ang);
  io.smallestThresholdDist = 0.02f;
  io.ALFA = 0.5f;
  io.onlyUniqueRobust = false;
}

IcpMatcher::~IcpMatcher() = default;

std::optional<core::PoseMeasurement> IcpMatcher::align(const mrpt::obs::CObservation2DRangeScan& scan,
                                                           const core::Pose2D& guess, double* goodness) const {
  mrpt::maps::CSimplePointsMap scan_points;
  scan_points.insertionOptions.minDistBetweenLaserPoints = static_cast<float>(impl_->o.point_spacing);
  scan_points.insertObservation(scan);
  if (goodness) *goodness = 0.0;
  if (scan_points.size() < 10 || impl_->map_points->size() < 10) return std::nullopt;
  mrpt::slam::CICP::TReturnInfo info;
  const auto pdf = impl_->icp.Align(impl_->map_points.get(), &scan_points, mrpt::poses::CPose2D(guess.x, guess.y, guess.yaw), info);
  if (goodness) *goodness = info.goodness;
  if (info.goodness < impl_->o.min_goodness) return std::nullopt;
  mrpt::poses::CPosePDFGaussian g;
  g.copyFrom(*pdf);
  core::PoseMeasurement m;
  m.pose = {g.mean.x(), g.mean.y(), g.mean.phi()};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.covariance(r, c) = g.cov(r, c);
  // MRPT's ICP covariance does not see a degenerate geometry (a corridor
  // looks the same wherever along it the scan is put). The curvature of the
  // scan's likelihood on the grid at the ICP pose does: a direction with
  // no curvature gets a huge variance, whatever ICP claims.
  m.covariance += likelihood_covariance(*impl_->grid, scan, m.pose, impl_->o);
  const double fxy = impl_->o.min_std_xy * impl_->o.min_std_xy, fyaw = impl_->o.min_std_yaw * impl_->o.min_std_yaw;
  m.covariance(0, 0) = std::max(m.covariance(0, 0), fxy);
  m.covariance(1, 1) = std::max(m.covariance(1, 1), fxy);
  m.covariance(2, 2) = std::max(m.covariance(2, 2), fyaw);
  return m;
}

}  // namespace relock::lidar
