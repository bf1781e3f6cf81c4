#include "relock/lidar/icp_matcher.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/slam/CICP.h>

#include <Eigen/Dense>

namespace relock::lidar {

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
  mrpt::maps::CSimplePointsMap map_points;
  mrpt::slam::CICP icp;
  IcpOptions o;
};

IcpMatcher::IcpMatcher(const mrpt::maps::COccupancyGridMap2D& grid, IcpOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->o = options;
  impl_->grid = &grid;
  for (unsigned cy = 0; cy < grid.getSizeY(); ++cy)
    for (unsigned cx = 0; cx < grid.getSizeX(); ++cx)
      if (grid.getCell(cx, cy) < 0.3f) impl_->map_points.insertPoint(grid.idx2x(cx), grid.idx2y(cy), 0.0f);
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
  if (scan_points.size() < 10 || impl_->map_points.size() < 10) return std::nullopt;
  mrpt::slam::CICP::TReturnInfo info;
  const auto pdf = impl_->icp.Align(&impl_->map_points, &scan_points, mrpt::poses::CPose2D(guess.x, guess.y, guess.yaw), info);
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
