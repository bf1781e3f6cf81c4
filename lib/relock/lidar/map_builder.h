#pragma once

#include <functional>
#include <string>
#include <vector>

#include "relock/lidar/icp_slam.h"
#include "relock/lidar/map_options.h"

namespace relock::lidar {

/// Loads [map] from an `.ini` file (empty path: the defaults) with
/// `overrides` ("map.key=value") on top, and validates it.
MapOptions load_map_options(const std::string& path, const std::vector<std::string>& overrides);
/// Writes the options as a `[map]` section of an `.ini` file.
void save_map_options(const std::string& path, const MapOptions& options);

/// MRPT's Rao-Blackwellized particle filter (CMetricMapBuilderRBPF) on grid
/// maps with the optimal proposal, the actions carrying relock's motion
/// noise (rbpf_motion_*); the path is the filter's mean at every scan.
IcpSlamResult build_map_rbpf(const std::string& rawlog, const MapOptions& options,
                             const std::function<void(double)>& progress = {});

/// The map builder `options.method` names (graph | rbpf | icp).
IcpSlamResult build_map(const std::string& rawlog, const MapOptions& options,
                        const std::function<void(double)>& progress = {});

}  // namespace relock::lidar
