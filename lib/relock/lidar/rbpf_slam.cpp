// relock map --method rbpf: MRPT's CMetricMapBuilderRBPF in-process, with the
// options of MRPT's gridmapping_optimal_sampling.ini (the example that maps
// MIT CSAIL, docs/BENCHMARKS.md) and relock's motion noise in the actions.
#include <mrpt/config/CConfigFileMemory.h>
#include <mrpt/maps/CMultiMetricMap.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/random/RandomGenerators.h>
#include <mrpt/slam/CMetricMapBuilderRBPF.h>

#include <sstream>

#include "relock/core/error.h"
#include "relock/io/mrpt_motion_noise.h"
#include "relock/io/rawlog_reader.h"
#include "relock/lidar/map_builder.h"
#include "relock/lidar/odometry_action.h"

namespace relock::lidar {

IcpSlamResult build_map_rbpf(const std::string& rawlog, const MapOptions& o, const std::function<void(double)>& progress) {
  std::ostringstream cfg;
  cfg << "[MappingApplication]\n"
      << "insertionLinDistance=" << o.rbpf_insertion_distance << "\n"
      << "insertionAngDistance_deg=" << o.rbpf_insertion_angle * 180 / M_PI << "\n"
      << "localizeLinDistance=" << o.rbpf_update_distance << "\n"
      << "localizeAngDistance_deg=" << o.rbpf_update_angle * 180 / M_PI << "\n"
      << "PF_algorithm=3\nadaptiveSampleSize=0\nresamplingMethod=0\nsampleSize=" << o.rbpf_particles << "\nBETA=0.5\n"
      << "occupancyGrid_count=1\ngasGrid_count=0\nlandmarksMap_count=0\nbeaconMap_count=0\npointsMap_count=0\n"
      << "likelihoodMapSelection=-1\npowFactor=0.01\npfAuxFilterOptimal_MaximumSearchSamples=400\n"
      << "pfOptimalProposal_mapSelection=0\n"
      << "KLD_maxSampleSize=150\nKLD_minSampleSize=15\nKLD_binSize_XY=0.03\nKLD_binSize_PHI_deg=1\n"
      << "KLD_delta=0.001\nKLD_epsilon=0.5\n"
      << "[MappingApplication_occupancyGrid_00_creationOpts]\nresolution=" << o.resolution << "\n"
      << "[MappingApplication_occupancyGrid_00_insertOpts]\nmaxDistanceInsertion=" << o.max_range << "\n"
      << "maxOccupancyUpdateCertainty=0.60\nconsiderInvalidRangesAsFreeSpace=1\nminLaserScanNoiseStd=0.001\n"
      << "wideningBeamsWithDistance=0\n"
      << "[MappingApplication_occupancyGrid_00_likelihoodOpts]\nlikelihoodMethod=4\nLF_decimation=5\nLF_stdHit=0.20\n"
      << "LF_maxCorrsDistance=0.30\nLF_zHit=0.999\nLF_zRandom=0.001\nLF_maxRange=" << o.max_range << "\n"
      << "LF_alternateAverageMethod=0\nenableLikelihoodCache=1\n";
  mrpt::config::CConfigFileMemory mem(cfg.str());
  mrpt::slam::CMetricMapBuilderRBPF::TConstructionOptions co;
  co.loadFromConfigFile(mem, "MappingApplication");
  co.verbosity_level = mrpt::system::LVL_ERROR;
  mrpt::random::getRandomGenerator().randomize(o.seed);
  mrpt::slam::CMetricMapBuilderRBPF builder(co);
  builder.setMinLoggingLevel(mrpt::system::LVL_ERROR);
  builder.initialize();

  // The noise of every action: MRPT's Gaussian model (the options are per
  // degree, as relock import's).
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions motion;
  motion.modelSelection = mrpt::obs::CActionRobotMovement2D::mmGaussian;
  motion.gaussianModel = io::mrpt_gaussian_motion(o.rbpf_motion_a1, o.rbpf_motion_a2, o.rbpf_motion_a3, o.rbpf_motion_a4,
                                                  o.rbpf_min_std_xy, o.rbpf_min_std_yaw);
  IcpSlamResult out;
  for_each_scan(rawlog, o.max_range, [&](double t, const auto& scan, const std::optional<core::Pose2D>& inc) {
    mrpt::obs::CSensoryFrame sf;
    sf.insert(scan);
    auto acts = odometry_action(inc.value_or(core::Pose2D{0, 0, 0}), motion, scan->timestamp);
    builder.processActionObservation(acts, sf);
    const auto pose = builder.getCurrentPoseEstimation()->getMeanVal();
    if (out.path.empty() || t > out.path.end_time()) out.path.push_back({t, {pose.x(), pose.y(), pose.yaw()}});
  }, progress);
  // The most likely particle's grid.
  const auto* maps = builder.getCurrentlyBuiltMetricMap();
  const auto grid = maps->mapByClass<mrpt::maps::COccupancyGridMap2D>();
  if (!grid) throw Error("rbpf: MRPT's builder made no occupancy grid");
  out.grid = std::make_shared<mrpt::maps::COccupancyGridMap2D>(*grid);
  out.keyframes = builder.getCurrentlyBuiltMapSize();
  if (progress) progress(1.0);
  return out;
}

}  // namespace relock::lidar
