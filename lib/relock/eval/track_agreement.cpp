#include "relock/eval/track_agreement.h"

#include <cmath>
#include <vector>

#include "relock/eval/statistics.h"

namespace relock::eval {

std::optional<TrackAgreement> compare_with_references(const core::Trajectory& track,
                                                      const core::Trajectory& reference, double disagree_m,
                                                      std::size_t min_poses) {
  std::vector<double> dx, dy, dyaw, distance;
  for (const auto& r : reference.poses()) {
    const auto p = track.interpolate(r.t);
    if (!p) continue;
    dx.push_back(p->x - r.pose.x);
    dy.push_back(p->y - r.pose.y);
    dyaw.push_back(core::wrap_to_pi(p->yaw - r.pose.yaw));
    distance.push_back(std::hypot(dx.back(), dy.back()));
  }
  if (dx.size() < min_poses || dx.empty()) return std::nullopt;
  // Medians: a few wrong segment poses, or the filter's moments astray,
  // do not make an offset.
  TrackAgreement a;
  a.n = dx.size();
  a.offset_x = percentile(dx, 0.5);
  a.offset_y = percentile(dy, 0.5);
  a.yaw_offset = percentile(dyaw, 0.5);
  a.median_distance = percentile(distance, 0.5);
  std::vector<double> from_offset(dx.size());
  for (std::size_t i = 0; i < dx.size(); ++i) from_offset[i] = std::hypot(dx[i] - a.offset_x, dy[i] - a.offset_y);
  a.spread = percentile(from_offset, 0.5);
  a.disagrees = a.median_distance > disagree_m;
  a.constant_offset = a.disagrees && a.spread < 0.5 * std::hypot(a.offset_x, a.offset_y);
  return a;
}

}  // namespace relock::eval
