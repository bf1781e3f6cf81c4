#include "relock/eval/causal_bound.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "relock/rfid/phase_filter.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/reference_tags.h"

namespace relock::eval {

std::vector<Eigen::Matrix3d> causal_pose_bound(const core::Trajectory& truth, const std::vector<core::RfidRead>& reads,
                                               const core::TagMap& tags, const core::AntennaMounts& mounts,
                                               const CausalBoundOptions& o) {
  const auto& poses = truth.poses();
  std::vector<Eigen::Matrix3d> out;
  if (poses.empty()) return out;
  std::vector<const core::RfidRead*> sorted;
  for (const auto& r : reads) sorted.push_back(&r);
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto* a, const auto* b) { return a->t < b->t; });
  const rfid::ReferenceTags refs(tags);

  // The filter's covariance, linearized at the truth, is the bound.
  rfid::PhaseFilter filter(o.max_gap_s, o.max_gap_m);
  filter.reset(poses.front().pose, Eigen::Vector3d(o.initial_std_xy * o.initial_std_xy, o.initial_std_xy * o.initial_std_xy,
                                                   o.initial_std_yaw * o.initial_std_yaw)
                                       .asDiagonal());
  // Wheel noise on the step's travel (their mean) and turn (their difference over the base).
  const double var_along = o.wheel_std * o.wheel_std / 2, var_yaw = 2 * o.wheel_std * o.wheel_std / (o.wheel_base * o.wheel_base);
  std::size_t next = 0;
  while (next < sorted.size() && sorted[next]->t < poses.front().t) ++next;  // before the first pose: no state to place them
  for (std::size_t k = 0; k < poses.size(); ++k) {
    if (k > 0) {
      filter.predict(core::relative(poses[k].pose, poses[k - 1].pose), var_along, var_yaw);
      filter.set_pose(poses[k].pose);
    }
    // The reads up to this pose's time, each at its own antenna position.
    for (; next < sorted.size() && sorted[next]->t <= poses[k].t; ++next) {
      const core::RfidRead& r = *sorted[next];
      const int ref = refs.index(r.epc);
      const core::AntennaMount* m = core::find_antenna(mounts, r.antenna);
      const auto at = truth.interpolate(r.t);
      if (ref < 0 || !m || !at) continue;
      rfid::PhaseObservation obs;
      obs.tag = static_cast<std::size_t>(ref);
      obs.port = r.antenna;
      obs.freq = r.freq;
      obs.t = r.t;
      const core::Pose2D lever = core::relative(core::compose(*at, {m->x, m->y, m->yaw}), poses[k].pose);
      obs.lever = {lever.x, lever.y};
      obs.antenna_z = m->z;
      obs.tag_position = refs.position(static_cast<std::size_t>(ref));
      obs.wavenumber = rfid::round_trip_wavenumber(r.freq);
      obs.variance = o.phase_std * o.phase_std;
      filter.update(obs, false);
    }
    out.push_back(filter.covariance());
    filter.drop_stale(poses[k].t);
  }
  return out;
}

}  // namespace relock::eval
