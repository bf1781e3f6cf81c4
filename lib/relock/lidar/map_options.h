#pragma once

#include <cmath>
#include <string>

#include "relock/core/ini_section.h"

namespace relock::lidar {

/// [map]: `relock map`, the map builder and its options. `method` picks
/// the builder: `graph` (ICP odometry between keyframes, verified loop
/// closures, pose-graph optimisation), `rbpf` (MRPT's Rao-Blackwellized
/// particle filter on grid maps) or `icp` (MRPT's ICP-SLAM, no loop closure).
struct MapOptions {
  std::string method = "graph";
  double resolution = 0.05;          // m, cell of the grid built at the end
  double max_range = 30.0;           // m; longer rays are left out

  // icp: MRPT's CMetricMapBuilderICP.
  double icp_insertion_distance = 0.5;  // m of travel between keyframes
  double icp_insertion_angle = 15.0 * M_PI / 180;
  double icp_min_goodness = 0.4;        // matches below this keep the odometry

  // graph: the front end (scan to the last keyframes' points).
  double keyframe_distance = 0.3;       // m of travel between keyframes (graph nodes)
  double keyframe_angle = 10.0 * M_PI / 180;
  unsigned local_keyframes = 10;        // keyframes in the submap each scan is matched to
  double point_spacing = 0.05;          // m between the scan points used
  double scan_search_xy = 0.3;          // m, correlative search around the odometry's guess (each side)
  double scan_search_yaw = 30.0 * M_PI / 180;
  double scan_min_goodness = 0.5;       // share of matched points below which a scan keeps the odometry guess
  double edge_std_xy = 0.02;            // m, of a sequential edge (keyframe to keyframe)
  double edge_std_yaw = 0.5 * M_PI / 180;
  // graph: loop closures.
  double loop_min_path = 10.0;          // m travelled between two keyframes before they may close a loop
  double loop_radius = 3.0;             // m; candidates this near in the current estimate
  unsigned loop_submap_keyframes = 15;  // the candidate's submap: this many keyframes each side
  double loop_search_xy = 1.5;          // m, correlative search window around the estimate (each side)
  double loop_search_yaw = 30.0 * M_PI / 180;
  double loop_search_step = 0.1;        // m, cell of the correlative search
  double loop_search_yaw_step = 1.0 * M_PI / 180;
  double loop_min_score = 0.6;          // mean point score of the best correlative pose (0..1)
  double loop_max_ambiguity = 0.85;     // best score elsewhere (> loop_distinct m away) / best, above: rejected
  double loop_distinct = 0.25;          // m
  double loop_min_window = 0.5;         // m; the search window grows from this with the path since the last closure
  double loop_window_growth = 0.05;     // m of window per m travelled since the last closure
  double loop_min_goodness = 0.8;       // ICP share of the scan's points within loop_match_distance of the reference
  double loop_match_distance = 0.1;     // m
  double loop_agree_xy = 0.15;          // m; a closure moving the estimate more needs a second one agreeing
  double loop_agree_yaw = 2.0 * M_PI / 180;
  unsigned loop_confirm_window = 5;     // keyframes within which the confirming closure must come
  double loop_std_xy = 0.05;            // m, of a loop-closure edge
  double loop_std_yaw = 1.0 * M_PI / 180;
  double loop_max_chi2 = 25.0;          // after optimising, a closure edge with a larger residual is removed
  unsigned optimizer_iterations = 30;

  // rbpf: MRPT's CMetricMapBuilderRBPF, optimal proposal.
  unsigned rbpf_particles = 30;
  double rbpf_update_distance = 1.0;    // m of travel between filter updates
  double rbpf_update_angle = 40.0 * M_PI / 180;
  double rbpf_insertion_distance = 1.0; // m between insertions into the particles' grids
  double rbpf_insertion_angle = 30.0 * M_PI / 180;
  double rbpf_motion_a1 = 0.10;         // m of xy std per m travelled (relock import's default noise)
  double rbpf_motion_a2 = 0.002;        // m of xy std per deg turned
  double rbpf_motion_a3 = 5.0;          // deg of yaw std per m travelled
  double rbpf_motion_a4 = 0.1;          // deg of yaw std per deg turned
  double rbpf_min_std_xy = 0.02;
  double rbpf_min_std_yaw = 1.0 * M_PI / 180;
  unsigned seed = 1;

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

}  // namespace relock::lidar
