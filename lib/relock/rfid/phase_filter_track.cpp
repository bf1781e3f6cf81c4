#include "relock/rfid/phase_filter_track.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "relock/core/pose_measurement.h"
#include "relock/rfid/global_start.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/window_smoother.h"

namespace relock::rfid {

PhaseFilterTrack::PhaseFilterTrack(const core::TagMap& tags, core::AntennaMounts mounts, const SegmentOptions& segment,
                                   const WindowOptions& window, const GlobalStartOptions& global)
    : filter_(segment.max_gap_s, segment.max_gap_m, window.multipath_correlation_m,
              window.filter_offset_std * window.filter_offset_std),
      segment_(segment), window_(window), global_(global), refs_(tags), mounts_(std::move(mounts)),
      health_(window.filter_health_window_m) {
  // The links' correlation length at lags of 0.1 and 0.2 m of travel: past
  // the 1 cm between reads, where white noise would hide it, and within the
  // window, so that a link's residuals hold a few such pairs of lags.
  constexpr double kLinkLagM = 0.1;
  if (window.filter_link_multipath == "residuals")
    filter_.set_link_weighting(window.length_m > 0 ? window.length_m : 1.0, window.filter_link_prior_reads, kLinkLagM);
}

void PhaseFilterTrack::predict(PhaseFilter& f, const core::Pose2D& step) const {
  // Per metre of the robot's travel. The estimator's covariance counts the
  // farthest antenna's arc of a turn as travel too; the same here was within
  // the seeds' scatter but not better everywhere (docs/BENCHMARKS.md).
  const double ds = std::hypot(step.x, step.y);
  f.predict(step, segment_.odometry_std_xy * segment_.odometry_std_xy * ds,
            segment_.odometry_std_yaw * segment_.odometry_std_yaw * ds,
            window_.odometry_std_lateral * window_.odometry_std_lateral * ds);
}

std::optional<std::pair<core::Pose2D, Eigen::Matrix3d>> PhaseFilterTrack::since_mark() const {
  if (!marked_ || marked_starts_ != starts_) return std::nullopt;
  return std::make_pair(marked_->pose(), marked_->covariance());
}

std::optional<std::pair<core::Pose2D, Eigen::Matrix3d>> PhaseFilterTrack::motion_since_mark() const {
  if (!motion_ || marked_starts_ != starts_) return std::nullopt;
  // The noise in the frame of the pose at the mark: a prior at another
  // heading turns it with itself.
  return std::make_pair(core::relative(motion_->pose(), marked_pose_),
                        core::rotate_covariance(motion_->covariance(), -marked_pose_.yaw));
}

void PhaseFilterTrack::mark() {
  // Only the pose enters the copy: the odometry moves the pose marginal
  // alone (the offsets do not depend on it), so it is the filter's own
  // prediction of the pose.
  marked_.emplace(segment_.max_gap_s, segment_.max_gap_m);
  marked_->reset(filter_.pose(), filter_.covariance());
  motion_.emplace(segment_.max_gap_s, segment_.max_gap_m);
  motion_->reset(filter_.pose(), Eigen::Matrix3d::Zero());
  marked_pose_ = filter_.pose();
  marked_starts_ = starts_;
}

double PhaseFilterTrack::link_multipath_variance(const core::RfidRead& r, int tag, const core::AntennaMount& m,
                                                 const core::Pose2D& w) {
  // The link's own multipath from its RSSI over its last window of travel,
  // across its gaps: a piece at a strong reflector is short (the fades
  // split it) and its own spread sees little of a ripple of 0.3-1 m.
  LinkRssi& l = link_rssi_[{tag, r.antenna, r.freq}];
  const Eigen::Vector2d here(w.x, w.y);
  if (!l.reads.empty()) l.travel += (here - l.last).norm();
  l.last = here;
  l.reads.push_back(
      {l.travel, RssiSample::at(r.rssi, {w.x, w.y, m.z}, w.yaw, refs_.position(static_cast<std::size_t>(tag)))});
  while (!l.reads.empty() && l.reads.front().first < l.travel - window_.length_m) l.reads.pop_front();
  thread_local std::vector<RssiSample> rs;
  rs.clear();
  for (const auto& [travel, sample] : l.reads) rs.push_back(sample);
  return multipath_phase_variance(rs, m.beam_width, window_.rssi_noise_db);
}

bool PhaseFilterTrack::weighable() const {
  const bool judges = window_.filter_health == "weigh" || window_.filter_health == "both";
  return live_ && (!judges || (health_.judged() && health_.consistent()));
}

bool PhaseFilterTrack::contradicted() {
  // At the right pose few reads come from out of reach (0.2-1.6 % on the
  // simulated sites) and 0.1 % fail the gate by chance, more where a
  // reflection or a slip makes one link's reads fail together. When most
  // reads fail, on more tags than min_tags, over the time a piece lives
  // without a taken read (max_gap_s), the pose is wrong for every link:
  // after lab_kidnap's 3 m lift 99 % of them do (seed 1, first second).
  std::size_t bad = 0;
  std::vector<std::size_t> tags;
  for (const auto& v : verdicts_)
    if (v.contradicts) {
      ++bad;
      if (std::find(tags.begin(), tags.end(), v.tag) == tags.end()) tags.push_back(v.tag);
    }
  if (2 * bad <= verdicts_.size() || tags.size() <= segment_.min_tags) return false;
  verdicts_.clear();  // one suspicion per contradiction
  ++suspicions_;
  return true;
}

void PhaseFilterTrack::step(double t, const core::Pose2D& odometry, const std::optional<SegmentEstimate>& e,
                            const SegmentPoseEstimator& estimator) {
  // A read above this innovation (chi^2, 1 dof, 99.9 %) is left out: a
  // phase that no pose near the filter's explains is a reflection or a
  // slip the wheels hide, and one update by it would pull the pose away.
  constexpr double kReadGateChi2 = 10.83;
  const core::Pose2D prev_odo = history_.empty() ? odometry : history_.back().pose;
  // The odometry of the last seconds: an RFID batch may come after the
  // sample that covers its reads' times, and its reads are placed on it.
  // Not a tuning: it need only exceed a reader's batch delay (an older read
  // is skipped); any longer history gives the same track.
  constexpr double kHistoryS = 2.0;
  history_.push_back({t, odometry});
  while (history_.size() > 2 && history_.front().t < t - kHistoryS) history_.pop_front();
  if (e && e->accepted) scale_ = e->travel_scale;
  const auto restart = [&] {
    filter_.reset(estimator.pose(), estimator.covariance());
    live_ = true;
    doubts_ = 0;
    verdicts_.clear();
    checking_ = false;
    // The lost filter's innovations must not judge the first estimate after.
    nis_sum_ = 0.0;
    nis_reads_ = 0;
    health_.clear();
    ++starts_;
  };
  suspects_ = false;
  std::vector<core::RfidRead> now;
  {
    // Reads up to this sample go now; later ones wait for the next.
    auto split = std::stable_partition(reads_.begin(), reads_.end(), [&](const auto& r) { return r.t <= t; });
    now.assign(reads_.begin(), split);
    reads_.erase(reads_.begin(), split);
    std::stable_sort(now.begin(), now.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  }
  if (!estimator.localized()) {
    live_ = false;
    return;
  }
  if (!live_ || (e && e->accepted && e->global)) {
    restart();
    return;
  }
  const core::Pose2D step = scale_travel(core::relative(odometry, prev_odo), scale_);
  travel_ += std::hypot(step.x, step.y);
  predict(filter_, step);
  if (marked_) predict(*marked_, step);
  if (motion_) predict(*motion_, step);
  for (const auto& r : now) {
    const int tag = refs_.index(r.epc);
    const core::AntennaMount* m = core::find_antenna(mounts_, r.antenna);
    if (tag < 0 || !m || r.t < history_.front().t) continue;
    // The read's pose by the odometry between the samples around it, in this one's frame.
    std::size_t k = history_.size() - 1;
    while (k > 0 && history_[k].t > r.t) --k;
    const auto& a0 = history_[k];
    const auto& a1 = history_[std::min(k + 1, history_.size() - 1)];
    const double f = a1.t > a0.t ? std::clamp((r.t - a0.t) / (a1.t - a0.t), 0.0, 1.0) : 0.0;
    const core::Pose2D inc = core::relative(a1.pose, a0.pose);
    const core::Pose2D odo_at = core::compose(a0.pose, {f * inc.x, f * inc.y, f * inc.yaw});
    const core::Pose2D at = scale_travel(core::relative(odo_at, odometry), scale_);
    const core::Pose2D a = core::compose(at, {m->x, m->y, m->yaw});
    PhaseObservation obs;
    obs.tag = static_cast<std::size_t>(tag);
    obs.port = r.antenna;
    obs.freq = r.freq;
    obs.t = r.t;
    obs.lever = {a.x, a.y};
    obs.antenna_z = m->z;
    obs.tag_position = refs_.position(static_cast<std::size_t>(tag));
    obs.wavenumber = round_trip_wavenumber(r.freq);
    obs.phase = r.phase;
    const core::Pose2D antenna = core::compose(filter_.pose(), a);  // in the map, where the filter has it
    // [window] filter_rssi_multipath: the multipath the RSSI measures on top
    // of the phase noise, as the window weighs its pieces.
    obs.variance = window_.phase_std * window_.phase_std;
    if (window_.filter_rssi_multipath == "window") obs.variance += estimator.window_multipath_variance();
    if (window_.filter_rssi_multipath == "link") obs.variance += link_multipath_variance(r, tag, *m, antenna);
    // Out of reach: behind the antenna (a patch's back lobe is 15-25 dB
    // down each way, its range a tenth of the front's) or beyond the global
    // start's own bound for a tag that was read (farthest_read_m).
    const Eigen::Vector2d to_tag(obs.tag_position.x() - antenna.x, obs.tag_position.y() - antenna.y);
    const bool out_of_reach = to_tag.dot(Eigen::Vector2d(std::cos(antenna.yaw), std::sin(antenna.yaw))) < 0 ||
                              to_tag.norm() > global_.farthest_read_m();
    const bool taken = filter_.update(obs, true, kReadGateChi2);
    if (filter_.last_nis() > 0) {
      // A gated read counts at the gate: it contradicts the pose, but one
      // reflection's outlier must not decide alone.
      nis_sum_ += std::min(filter_.last_nis(), kReadGateChi2);
      ++nis_reads_;
      // Kept only where asked: the window is evicted by travel, so a robot
      // standing would grow it with every read.
      if (window_.filter_health != "off")
        health_.add(travel_, filter_.last_independence(), std::min(filter_.last_own_nis(), kReadGateChi2));
    }
    (taken ? used_ : gated_)++;
    verdicts_.push_back({r.t, obs.tag, out_of_reach || !taken});
  }
  filter_.drop_stale(t);
  health_.advance(travel_);
  // One suspicion until the estimator's check of it comes back (a global
  // estimate, whatever its outcome) or the filter starts again.
  if (e && e->global) checking_ = false;
  // Verdicts older than max_gap_s are dropped also while a check is out (a
  // robot standing after a suspicion would grow them without end).
  while (!verdicts_.empty() && verdicts_.front().t < t - segment_.max_gap_s) verdicts_.pop_front();
  suspects_ = !checking_ && contradicted();
  checking_ = checking_ || suspects_;
  if (e && e->accepted) {
    // The segment estimates keep the filter in check: where they disagree
    // with it beyond the estimator's own gate `lost_after` times more often
    // than they agree (a slip the filter followed, reads it gated out), the
    // filter starts again from the estimate. Not at the first: the filter
    // is the sharper of the two (a restart at every disagreement threw away
    // its heading, lab_o 1.8 -> 2.8 deg at rho = 0), and the estimate's
    // covariance claims less than its error.
    const core::Pose2D p = filter_.pose(), q = estimator.pose();
    const Eigen::Vector3d d(p.x - q.x, p.y - q.y, core::wrap_to_pi(p.yaw - q.yaw));
    // ... unless the filter's own reads since the previous estimate agree
    // with it (mean innovation^2 over its variance under
    // filter_restart_nis): the reads' weights bound their error, so a filter
    // they do not contradict is not the lost one. Where a wall reflects
    // strongly the window's rigid, odometry-shaped fit bends to the
    // multipath and contradicts a filter whose reads agree with it (lab_o at
    // rho 0.99: mean 0.04-1.4 at those estimates), while after a slip or a
    // kidnap the reads contradict the filter too (lab_kidnap: 0.8-3.2).
    // No read measured since the previous estimate (each opened a new
    // piece) is no evidence for the filter: the contradiction counts.
    // filter_health = restart: the same question asked of the health over
    // its window, whose bound does not move with the read spacing.
    const bool by_health = window_.filter_health == "restart" || window_.filter_health == "both";
    const bool reads_agree = by_health ? health_.judged() && health_.consistent()
                                       : nis_reads_ > 0 && nis_sum_ / static_cast<double>(nis_reads_) < window_.filter_restart_nis;
    nis_sum_ = 0.0;
    nis_reads_ = 0;
    if (d.dot((filter_.covariance() + estimator.covariance()).ldlt().solve(d)) <= segment_.gate_chi2 || reads_agree) {
      if (doubts_ > 0) --doubts_;
    } else if (++doubts_ >= segment_.lost_after) {
      restart();
      ++restarts_;
    }
  }
}

}  // namespace relock::rfid
