#include "relock/tracking/isar_tracker.h"

#include <chrono>

namespace relock::tracking {

IsarTracker::IsarTracker(const core::TagMap& tags, core::AntennaMounts mounts, const rfid::IsarOptions& isar,
                         const RfidTrackingOptions& rfid, std::optional<core::Pose2D> start)
    : isar_(tags, mounts, isar, rfid::OdometryNoise{rfid.segment.odometry_std_xy, rfid.segment.odometry_std_yaw}),
      start_(start) {
  if (!start_) {
    global_ = std::make_unique<rfid::SegmentPoseEstimator>(tags, std::move(mounts), rfid.segment, rfid.window, rfid.global,
                                                           std::nullopt);
    global_counts_ = global_->counts();
  }
}

void IsarTracker::sync() {
  // The poses the ISAR placed since the last call, after the prefix.
  const auto& p = isar_.trajectory().poses();
  auto it = std::upper_bound(p.begin(), p.end(), traj_.empty() ? -1e300 : traj_.end_time(),
                             [](double t, const core::TimedPose2D& q) { return t < q.t; });
  for (; it != p.end(); ++it) traj_.push_back(*it);
}

void IsarTracker::process(const io::RawlogEvent& event) {
  if (finished_) return;
  const auto t0 = std::chrono::steady_clock::now();
  if (const auto* r = std::get_if<io::RfidEvent>(&event)) {
    if (!isar_.has_mounts() && !r->antennas.empty()) isar_.set_mounts(r->antennas);
    if (global_) {
      if (!global_->has_mounts() && !r->antennas.empty()) global_->set_mounts(r->antennas);
      global_->add_reads(r->reads);
    }
    isar_.add_reads(r->reads);
  } else if (const auto* o = std::get_if<io::OdometryEvent>(&event)) {
    const double t = o->sample.t;
    if (odometry_time_advances(t, last_odo_t_, report_)) {
      if (!isar_.started() && start_) {
        isar_.start(t, o->sample.pose, *start_);
      } else if (!isar_.started() && global_) {
        const auto e = global_->add_odometry(t, o->sample.pose);
        global_counts_ = global_->counts();
        if (e && e->global && e->accepted) {
          // The fix places the path travelled while searching; the ISAR goes on from it.
          for (const auto& p : global_->fixed_path())
            if (p.t < t) prefix_.push_back(p), traj_.push_back(p);
          isar_.start(t, o->sample.pose, e->pose);
          global_.reset();
        }
      } else {
        isar_.add_odometry(t, o->sample.pose);
      }
      sync();
    }
  }
  report_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void IsarTracker::finish() {
  if (finished_) return;
  finished_ = true;
  const auto t0 = std::chrono::steady_clock::now();
  isar_.finish();
  traj_ = core::Trajectory(prefix_);
  sync();
  const auto& chosen = isar_.candidates()[isar_.chosen()];
  report_.updates = chosen.steps.matched;
  for (const auto& [why, n] : chosen.steps.followed) report_.warnings["ISAR steps that followed their centre (odometry): " + why] = n;
  if (isar_.read_counts().unplaced) report_.warnings["reads from a port without a mount"] = isar_.read_counts().unplaced;
  report_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace relock::tracking
