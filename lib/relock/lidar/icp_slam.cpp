#include "relock/lidar/icp_slam.h"

#include <mrpt/config/CConfigFileMemory.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CSimpleMap.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/slam/CMetricMapBuilderICP.h>

#include <sstream>

#include "relock/core/error.h"
#include "relock/io/rawlog_reader.h"
#include "relock/lidar/odometry_action.h"

namespace relock::lidar {

std::shared_ptr<mrpt::obs::CObservation2DRangeScan> limit_range(const mrpt::obs::CObservation2DRangeScan& scan,
                                                                double max_range) {
  auto out = std::make_shared<mrpt::obs::CObservation2DRangeScan>(scan);
  for (std::size_t i = 0; i < out->getScanSize(); ++i)
    if (out->getScanRange(i) > max_range) out->setScanRangeValidity(i, false);
  return out;
}

void for_each_scan(const std::string& rawlog, double max_range, const ScanVisitor& visit,
                   const std::function<void(double)>& progress) {
  // Count scans first, for the progress.
  std::size_t total = 0;
  {
    io::RawlogReader r(rawlog);
    io::RawlogEvent e;
    while (r.next(e)) total += std::holds_alternative<io::ScanEvent>(e);
  }
  if (total == 0) throw Error(rawlog + ": no 2D scan to build a map from");
  io::RawlogReader reader(rawlog);
  io::RawlogEvent ev;
  std::optional<core::Pose2D> odo, odo_used;
  std::size_t done = 0;
  while (reader.next(ev)) {
    if (const auto* o2 = std::get_if<io::OdometryEvent>(&ev)) {
      odo = o2->sample.pose;
      continue;
    }
    const auto* s = std::get_if<io::ScanEvent>(&ev);
    if (!s) continue;
    std::optional<core::Pose2D> inc;
    if (odo) inc = core::relative(*odo, odo_used ? *odo_used : *odo), odo_used = odo;
    visit(s->t, limit_range(*s->scan, max_range), inc);
    if (progress && ++done % 50 == 0) progress(static_cast<double>(done) / total);
  }
}

mrpt::obs::CActionCollection odometry_action(const core::Pose2D& motion,
                                             const mrpt::obs::CActionRobotMovement2D::TMotionModelOptions& noise,
                                             mrpt::Clock::time_point stamp) {
  mrpt::obs::CActionRobotMovement2D act;
  act.computeFromOdometry(mrpt::poses::CPose2D(motion.x, motion.y, motion.yaw), noise);
  act.timestamp = stamp;
  mrpt::obs::CActionCollection acts;
  acts.insert(act);
  return acts;
}

IcpSlamResult build_map_icp_slam(const std::string& rawlog, const IcpSlamOptions& o,
                                 const std::function<void(double)>& progress) {
  // MRPT's builder reads its options from a configuration: a points map for
  // matching, classic ICP.
  std::ostringstream cfg;
  cfg << "[MappingApplication]\n"
      << "localizationLinDistance=0.0\nlocalizationAngDistance=0.0\n"
      << "insertionLinDistance=" << o.insertion_distance << "\n"
      << "insertionAngDistance=" << o.insertion_angle * 180 / M_PI << "\n"
      << "minICPgoodnessToAccept=" << o.min_goodness << "\nmatchAgainstTheGrid=0\n"
      << "occupancyGrid_count=0\ngasGrid_count=0\nlandmarksMap_count=0\nbeaconMap_count=0\npointsMap_count=1\n"
      << "likelihoodMapSelection=-1\n"
      << "[MappingApplication_pointsMap_00_insertOpts]\nminDistBetweenLaserPoints=0.05\nfuseWithExisting=false\nisPlanarMap=1\n"
      << "[ICP]\nmaxIterations=80\nminAbsStep_trans=1e-6\nminAbsStep_rot=1e-6\nthresholdDist=0.3\nthresholdAng_DEG=5\n"
      << "ALFA=0.8\nsmallestThresholdDist=0.05\nonlyClosestCorrespondences=true\nonlyUniqueRobust=true\n"
      << "ICP_algorithm=icpClassic\ncorresponding_points_decimation=5\n";
  mrpt::config::CConfigFileMemory mem(cfg.str());
  mrpt::slam::CMetricMapBuilderICP builder;
  builder.setMinLoggingLevel(mrpt::system::LVL_ERROR);  // the library prints nothing
  builder.ICP_options.loadFromConfigFile(mem, "MappingApplication");
  builder.ICP_params.loadFromConfigFile(mem, "ICP");
  builder.initialize();

  IcpSlamResult out;
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions motion;
  for_each_scan(rawlog, o.max_range, [&](double t, const auto& scan, const std::optional<core::Pose2D>& inc) {
    mrpt::obs::CSensoryFrame sf;
    sf.insert(scan);
    auto acts = inc ? odometry_action(*inc, motion, scan->timestamp) : mrpt::obs::CActionCollection{};
    builder.processActionObservation(acts, sf);
    const auto pose = builder.getCurrentPoseEstimation()->getMeanVal();
    if (out.path.empty() || t > out.path.end_time()) out.path.push_back({t, {pose.x(), pose.y(), pose.yaw()}});
  }, progress);
  mrpt::maps::CSimpleMap keyframes;
  builder.getCurrentlyBuiltMap(keyframes);
  out.keyframes = keyframes.size();
  out.grid = std::make_shared<mrpt::maps::COccupancyGridMap2D>(-1.0f, 1.0f, -1.0f, 1.0f, static_cast<float>(o.resolution));
  out.grid->insertionOptions.maxDistanceInsertion = static_cast<float>(o.max_range);
  out.grid->loadFromSimpleMap(keyframes);
  if (progress) progress(1.0);
  return out;
}

}  // namespace relock::lidar
