#include "relock/lidar/icp_matcher.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/slam/CICP.h>

namespace relock::lidar {

struct IcpMatcher::Impl {
  mrpt::maps::CSimplePointsMap map_points;
  mrpt::slam::CICP icp;
  IcpOptions o;
};

IcpMatcher::IcpMatcher(const mrpt::maps::COccupancyGridMap2D& grid, IcpOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->o = options;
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
  const double fxy = impl_->o.min_std_xy * impl_->o.min_std_xy, fyaw = impl_->o.min_std_yaw * impl_->o.min_std_yaw;
  m.covariance(0, 0) = std::max(m.covariance(0, 0), fxy);
  m.covariance(1, 1) = std::max(m.covariance(1, 1), fxy);
  m.covariance(2, 2) = std::max(m.covariance(2, 2), fyaw);
  return m;
}

}  // namespace relock::lidar
