#include "relock/tracking/rfid_tracker.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "relock/rfid/phase_model.h"
#include "relock/rfid/window_smoother.h"

namespace relock::tracking {

RfidTracker::RfidTracker(const core::TagMap& tags, core::AntennaMounts mounts, const RfidTrackingOptions& o,
                         std::optional<core::Pose2D> start)
    : estimator_(tags, mounts, o.segment, o.window, o.global, start), smoothed_output_(o.window.output == "smoothed"),
      filtered_output_(o.window.output == "filtered"),
      filter_(o.segment.max_gap_s, o.segment.max_gap_m, o.window.multipath_correlation_m,
              o.window.filter_offset_std * o.window.filter_offset_std),
      segment_(o.segment), window_(o.window),
      mounts_(std::move(mounts)) {
  for (const auto& tag : tags.tags())
    if (tag.role == core::TagRole::kReference && tag.has_xy())
      references_.emplace_back(tag.epc, Eigen::Vector3d(*tag.x, *tag.y, tag.z.value_or(0.0)));
}

void RfidTracker::filter_step(double t, const core::Pose2D& odometry, const std::optional<rfid::SegmentEstimate>& e) {
  // A read above this innovation (chi^2, 1 dof, 99.9 %) is left out: a
  // phase that no pose near the filter's explains is a reflection or a
  // slip the wheels hide, and one update by it would pull the pose away.
  constexpr double kReadGateChi2 = 10.83;
  const core::Pose2D prev_odo = filter_history_.empty() ? odometry : filter_history_.back().pose;
  // The odometry of the last seconds: an RFID batch may come after the
  // sample that covers its reads' times, and its reads are placed on it.
  constexpr double kHistoryS = 2.0;
  filter_history_.push_back({t, odometry});
  while (filter_history_.size() > 2 && filter_history_.front().t < t - kHistoryS) filter_history_.pop_front();
  if (e && e->accepted) filter_scale_ = e->travel_scale;
  const auto restart = [&] {
    filter_.reset(estimator_.pose(), estimator_.covariance());
    filter_live_ = true;
    filter_doubts_ = 0;
  };
  std::vector<core::RfidRead> now;
  {
    // Reads up to this sample go now; later ones wait for the next.
    auto split = std::stable_partition(filter_reads_.begin(), filter_reads_.end(), [&](const auto& r) { return r.t <= t; });
    now.assign(filter_reads_.begin(), split);
    filter_reads_.erase(filter_reads_.begin(), split);
    std::stable_sort(now.begin(), now.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  }
  if (!estimator_.localized()) {
    filter_live_ = false;
    return;
  }
  if (!filter_live_ || (e && e->accepted && e->global)) {
    restart();
    return;
  }
  const core::Pose2D step = rfid::scale_travel(core::relative(odometry, prev_odo), filter_scale_);
  const double ds = std::hypot(step.x, step.y);
  filter_.predict(step, segment_.odometry_std_xy * segment_.odometry_std_xy * ds,
                  segment_.odometry_std_yaw * segment_.odometry_std_yaw * ds,
                  window_.odometry_std_lateral * window_.odometry_std_lateral * ds);
  for (const auto& r : now) {
    std::size_t tag = 0;
    while (tag < references_.size() && references_[tag].first != r.epc) ++tag;
    const core::AntennaMount* m = core::find_antenna(mounts_, r.antenna);
    if (tag == references_.size() || !m || r.t < filter_history_.front().t) continue;
    // The read's pose by the odometry between the samples around it, in this one's frame.
    std::size_t k = filter_history_.size() - 1;
    while (k > 0 && filter_history_[k].t > r.t) --k;
    const auto& a0 = filter_history_[k];
    const auto& a1 = filter_history_[std::min(k + 1, filter_history_.size() - 1)];
    const double f = a1.t > a0.t ? std::clamp((r.t - a0.t) / (a1.t - a0.t), 0.0, 1.0) : 0.0;
    const core::Pose2D inc = core::relative(a1.pose, a0.pose);
    const core::Pose2D odo_at = core::compose(a0.pose, {f * inc.x, f * inc.y, f * inc.yaw});
    const core::Pose2D at = rfid::scale_travel(core::relative(odo_at, odometry), filter_scale_);
    const core::Pose2D a = core::compose(at, {m->x, m->y, m->yaw});
    rfid::PhaseObservation obs;
    obs.tag = tag;
    obs.port = r.antenna;
    obs.freq = r.freq;
    obs.t = r.t;
    obs.lever = {a.x, a.y};
    obs.antenna_z = m->z;
    obs.tag_position = references_[tag].second;
    obs.wavenumber = rfid::round_trip_wavenumber(r.freq);
    obs.phase = r.phase;
    obs.variance = window_.phase_std * window_.phase_std;
    (filter_.update(obs, true, kReadGateChi2) ? filter_used_ : filter_gated_)++;
  }
  filter_.drop_stale(t);
  if (e && e->accepted) {
    // The segment estimates keep the filter in check: where they disagree
    // with it beyond the estimator's own gate `lost_after` times more often
    // than they agree (a slip the filter followed, reads it gated out), the
    // filter starts again from the estimate. Not at the first: the filter
    // is the sharper of the two (a restart at every disagreement threw away
    // its heading, lab_o 1.8 -> 2.8 deg at rho = 0), and the estimate's
    // covariance claims less than its error.
    const core::Pose2D p = filter_.pose(), q = estimator_.pose();
    const Eigen::Vector3d d(p.x - q.x, p.y - q.y, core::wrap_to_pi(p.yaw - q.yaw));
    if (d.dot((filter_.covariance() + estimator_.covariance()).ldlt().solve(d)) <= segment_.gate_chi2) {
      if (filter_doubts_ > 0) --filter_doubts_;
    } else if (++filter_doubts_ >= segment_.lost_after) {
      restart();
      ++filter_restarts_;
    }
  }
}

void RfidTracker::take_settled(bool all) {
  for (const auto& p : estimator_.take_settled(all))
    if (smoothed_.empty() || p.t > smoothed_.end_time()) smoothed_.push_back(p);
}

void RfidTracker::finish() {
  const auto t0 = std::chrono::steady_clock::now();
  take_settled(true);
  report_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void RfidTracker::process(const io::RawlogEvent& event) {
  const auto t0 = std::chrono::steady_clock::now();
  if (const auto* r = std::get_if<io::RfidEvent>(&event)) {
    if (!estimator_.has_mounts() && !r->antennas.empty()) estimator_.set_mounts(r->antennas);
    if (mounts_.empty() && !r->antennas.empty()) mounts_ = r->antennas;
    estimator_.add_reads(r->reads);
    if (filtered_output_) filter_reads_.insert(filter_reads_.end(), r->reads.begin(), r->reads.end());
  } else if (const auto* o = std::get_if<io::OdometryEvent>(&event)) {
    const double t = o->sample.t;
    if (odometry_time_advances(t, last_odo_t_, report_)) {
      auto e = estimator_.add_odometry(t, o->sample.pose);
      if (filtered_output_) filter_step(t, o->sample.pose, e);
      if (e) {
        if (e->accepted) ++report_.updates;
        if (e->global && e->accepted) {
          if (traj_.empty()) {
            // The first fix places the path travelled while searching.
            for (const auto& p : estimator_.fixed_path())
              if (p.t < t) traj_.push_back(p);
          } else {
            ++report_.relocalizations;
          }
        }
        estimates_.push_back(std::move(*e));
      }
      if (estimator_.localized() && (traj_.empty() || t > traj_.end_time()))
        traj_.push_back({t, filtered_output_ && filter_live_ ? filter_.pose() : estimator_.pose()});
      take_settled(false);
    }
  }
  report_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace relock::tracking
