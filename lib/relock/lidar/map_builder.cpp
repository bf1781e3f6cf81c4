#include "relock/lidar/map_builder.h"

#include "relock/core/error.h"
#include "relock/lidar/graph_slam.h"

namespace relock::lidar {

MapOptions load_map_options(const std::string& path, const std::vector<std::string>& overrides) {
  MapOptions o;
  core::IniSection s("map");
  o.bind(s);
  if (path.empty())
    core::load_ini_text("", "--set", overrides, {s});
  else
    core::load_ini_file(path, overrides, {s});
  o.validate(path.empty() ? "--set" : path);
  return o;
}

void save_map_options(const std::string& path, const MapOptions& options) {
  MapOptions o = options;
  core::IniSection s("map");
  o.bind(s);
  core::save_ini_file(path, "relock map options ([map], docs/FORMATS.md)", {s});
}

IcpSlamResult build_map(const std::string& rawlog, const MapOptions& o, const std::function<void(double)>& progress) {
  if (o.method == "graph") return build_map_graph_slam(rawlog, o, progress);
  if (o.method == "rbpf") return build_map_rbpf(rawlog, o, progress);
  IcpSlamOptions icp;
  icp.resolution = o.resolution;
  icp.insertion_distance = o.icp_insertion_distance;
  icp.insertion_angle = o.icp_insertion_angle;
  icp.min_goodness = o.icp_min_goodness;
  icp.max_range = o.max_range;
  return build_map_icp_slam(rawlog, icp, progress);
}

}  // namespace relock::lidar
