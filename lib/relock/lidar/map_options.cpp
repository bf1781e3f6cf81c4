#include "relock/lidar/map_options.h"

#include "relock/core/error.h"

namespace relock::lidar {

void MapOptions::bind(core::IniSection& s) {
  s.add("method", method, "graph | rbpf | icp")
      .add("resolution", resolution, "m, cell of the grid")
      .add("max_range", max_range, "m; longer rays are left out of the map")
      .add("icp_insertion_distance", icp_insertion_distance, "icp: m of travel between keyframes")
      .add_degrees("icp_insertion_angle_deg", icp_insertion_angle, "icp: turn between keyframes")
      .add("icp_min_goodness", icp_min_goodness, "icp: ICP matches below this keep the odometry")
      .add("keyframe_distance", keyframe_distance, "graph: m of travel between keyframes")
      .add_degrees("keyframe_angle_deg", keyframe_angle, "graph: turn between keyframes")
      .add("local_keyframes", local_keyframes, "graph: keyframes in the submap each scan is matched to")
      .add("point_spacing", point_spacing, "graph: m between the scan points used")
      .add("scan_search_xy", scan_search_xy, "graph: m, correlative search around the odometry's guess, each side")
      .add_degrees("scan_search_yaw_deg", scan_search_yaw, "graph: heading window of that search, each side")
      .add("scan_min_goodness", scan_min_goodness, "graph: ICP share below which a scan keeps the odometry guess")
      .add("edge_std_xy", edge_std_xy, "graph: m, std of a keyframe-to-keyframe edge")
      .add_degrees("edge_std_yaw_deg", edge_std_yaw, "graph: std of a keyframe-to-keyframe edge")
      .add("loop_min_path", loop_min_path, "graph: m travelled between two keyframes before they may close a loop")
      .add("loop_radius", loop_radius, "graph: m; loop candidates this near in the current estimate")
      .add("loop_submap_keyframes", loop_submap_keyframes, "graph: the candidate's submap, keyframes each side")
      .add("loop_search_xy", loop_search_xy, "graph: m, correlative search window each side of the estimate")
      .add_degrees("loop_search_yaw_deg", loop_search_yaw, "graph: correlative search window each side")
      .add("loop_search_step", loop_search_step, "graph: m, cell of the correlative search")
      .add_degrees("loop_search_yaw_step_deg", loop_search_yaw_step, "graph: heading step of the correlative search")
      .add("loop_min_window", loop_min_window, "graph: m, least search window (it grows with the path since the last closure)")
      .add("loop_window_growth", loop_window_growth, "graph: m of search window per m travelled since the last closure")
      .add("loop_min_score", loop_min_score, "graph: mean point score (0..1) of the best correlative pose")
      .add("loop_max_ambiguity", loop_max_ambiguity, "graph: best score loop_distinct m away / best; above: rejected")
      .add("loop_distinct", loop_distinct, "graph: m, how far a rival pose must be to count as ambiguous")
      .add("loop_min_goodness", loop_min_goodness, "graph: share of the scan's points within loop_match_distance after ICP")
      .add("loop_match_distance", loop_match_distance, "graph: m")
      .add("loop_agree_xy", loop_agree_xy, "graph: m; a closure moving the estimate more needs a second one agreeing")
      .add_degrees("loop_agree_yaw_deg", loop_agree_yaw, "graph: the same for the heading")
      .add("loop_confirm_window", loop_confirm_window, "graph: keyframes within which the confirming closure must come")
      .add("loop_std_xy", loop_std_xy, "graph: m, std of a loop-closure edge")
      .add_degrees("loop_std_yaw_deg", loop_std_yaw, "graph: std of a loop-closure edge")
      .add("loop_max_chi2", loop_max_chi2, "graph: closure edges with a larger residual after optimising are removed")
      .add("optimizer_iterations", optimizer_iterations, "graph: Levenberg-Marquardt iterations per optimisation")
      .add("rbpf_particles", rbpf_particles, "rbpf: particles")
      .add("rbpf_update_distance", rbpf_update_distance, "rbpf: m of travel between filter updates")
      .add_degrees("rbpf_update_angle_deg", rbpf_update_angle, "rbpf: turn between filter updates")
      .add("rbpf_insertion_distance", rbpf_insertion_distance, "rbpf: m of travel between map insertions")
      .add_degrees("rbpf_insertion_angle_deg", rbpf_insertion_angle, "rbpf: turn between map insertions")
      .add("rbpf_motion_a1", rbpf_motion_a1, "rbpf: m of xy std per m travelled")
      .add("rbpf_motion_a2", rbpf_motion_a2, "rbpf: m of xy std per deg turned")
      .add("rbpf_motion_a3", rbpf_motion_a3, "rbpf: deg of yaw std per m travelled")
      .add("rbpf_motion_a4", rbpf_motion_a4, "rbpf: deg of yaw std per deg turned")
      .add("rbpf_min_std_xy", rbpf_min_std_xy, "rbpf: m, least xy std of a motion")
      .add_degrees("rbpf_min_std_yaw_deg", rbpf_min_std_yaw, "rbpf: least yaw std of a motion")
      .add("seed", seed, "rbpf: random seed");
}

void MapOptions::validate(const std::string& src) const {
  const auto bad = [&](const std::string& key, const std::string& why) { throw Error(src + ": [map] " + key + ": " + why); };
  if (method != "graph" && method != "rbpf" && method != "icp") bad("method", "'" + method + "' is none of graph, rbpf, icp");
  const std::pair<const char*, double> positive[] = {
      {"resolution", resolution}, {"max_range", max_range}, {"icp_insertion_distance", icp_insertion_distance},
      {"icp_insertion_angle_deg", icp_insertion_angle}, {"keyframe_distance", keyframe_distance},
      {"keyframe_angle_deg", keyframe_angle}, {"point_spacing", point_spacing}, {"scan_search_xy", scan_search_xy},
      {"scan_search_yaw_deg", scan_search_yaw}, {"edge_std_xy", edge_std_xy},
      {"edge_std_yaw_deg", edge_std_yaw}, {"loop_min_path", loop_min_path}, {"loop_radius", loop_radius},
      {"loop_search_xy", loop_search_xy}, {"loop_search_yaw_deg", loop_search_yaw}, {"loop_search_step", loop_search_step},
      {"loop_search_yaw_step_deg", loop_search_yaw_step}, {"loop_min_window", loop_min_window},
      {"loop_distinct", loop_distinct}, {"loop_match_distance", loop_match_distance}, {"loop_agree_xy", loop_agree_xy}, {"loop_agree_yaw_deg", loop_agree_yaw},
      {"loop_std_xy", loop_std_xy}, {"loop_std_yaw_deg", loop_std_yaw}, {"loop_max_chi2", loop_max_chi2},
      {"rbpf_update_distance", rbpf_update_distance}, {"rbpf_update_angle_deg", rbpf_update_angle},
      {"rbpf_insertion_distance", rbpf_insertion_distance}, {"rbpf_insertion_angle_deg", rbpf_insertion_angle}};
  for (const auto& [key, v] : positive) core::require_positive(src, "map", key, v);
  for (const auto& [key, v] : {std::pair<const char*, double>{"icp_min_goodness", icp_min_goodness},
                               {"scan_min_goodness", scan_min_goodness}, {"loop_min_score", loop_min_score},
                               {"loop_max_ambiguity", loop_max_ambiguity}, {"loop_min_goodness", loop_min_goodness}})
    if (!(v >= 0 && v <= 1)) bad(key, "must be in [0, 1]");
  for (const auto& [key, v] : {std::pair<const char*, double>{"rbpf_motion_a1", rbpf_motion_a1}, {"rbpf_motion_a2", rbpf_motion_a2},
                               {"rbpf_motion_a3", rbpf_motion_a3}, {"rbpf_motion_a4", rbpf_motion_a4},
                               {"rbpf_min_std_xy", rbpf_min_std_xy}, {"rbpf_min_std_yaw_deg", rbpf_min_std_yaw}})
    if (!(v >= 0)) bad(key, "must not be negative");
  if (!(loop_window_growth >= 0)) bad("loop_window_growth", "must not be negative");
  if (local_keyframes < 1) bad("local_keyframes", "must be at least 1");
  if (optimizer_iterations < 1) bad("optimizer_iterations", "must be at least 1");
  if (loop_confirm_window < 1) bad("loop_confirm_window", "must be at least 1");
  if (rbpf_particles < 1) bad("rbpf_particles", "must be at least 1");
  if (loop_search_xy < loop_search_step) bad("loop_search_xy", "must be at least loop_search_step");
}

}  // namespace relock::lidar
