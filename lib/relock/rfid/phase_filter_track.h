#pragma once

#include <Eigen/Core>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "relock/core/tag.h"
#include "relock/rfid/multipath.h"
#include "relock/rfid/phase_filter.h"
#include "relock/rfid/reference_tags.h"
#include "relock/rfid/segment_pose_estimator.h"

namespace relock::rfid {

/// The per-read phase filter as a track beside a segment estimator: it
/// buffers the reads, places each on the odometry of the last seconds,
/// predicts by the odometry and updates by every reference-tag read, starts
/// at each global fix and starts again from a segment estimate after
/// `lost_after` net contradictions. One component for the RFID-only
/// tracker's `[window] output = filtered` and the fused filter's
/// `[fusion] rfid_source = filter`, so that both run the same filter.
class PhaseFilterTrack {
 public:
  /// `mounts` may be empty when the recording carries them (set_mounts).
  /// `global`: its read_range_m bounds how far off a tag that was read can be.
  PhaseFilterTrack(const core::TagMap& tags, core::AntennaMounts mounts, const SegmentOptions& segment,
                   const WindowOptions& window, const GlobalStartOptions& global);
  void set_mounts(const core::AntennaMounts& mounts) {
    if (mounts_.empty()) mounts_ = mounts;
  }
  void add_reads(const std::vector<core::RfidRead>& reads) { reads_.insert(reads_.end(), reads.begin(), reads.end()); }
  /// One odometry sample, after `estimator` took it (`estimate`: what it
  /// returned for it).
  void step(double t, const core::Pose2D& odometry, const std::optional<SegmentEstimate>& estimate,
            const SegmentPoseEstimator& estimator);

  bool live() const { return live_; }
  const core::Pose2D& pose() const { return filter_.pose(); }
  Eigen::Matrix3d covariance() const { return filter_.covariance(); }
  /// Bumped at every (re)start: the filter's pose then rests on a segment
  /// estimate, not on what it had before.
  std::size_t starts() const { return starts_; }
  /// The filter's pose marginal carried from a mark by the odometry alone,
  /// with the filter's own process model (no read): what the filter would
  /// hold now had no read come since. nullopt before a mark, or when the
  /// filter started again since it.
  std::optional<std::pair<core::Pose2D, Eigen::Matrix3d>> since_mark() const;
  /// The same prediction from the marked pose taken as certain: the motion
  /// since the mark (in the frame of the pose then, the travel scale
  /// applied) and the process noise it added (in that frame too), so that a prior
  /// can move by the one odometry model the increment was taken against.
  /// nullopt as for since_mark().
  std::optional<std::pair<core::Pose2D, Eigen::Matrix3d>> motion_since_mark() const;
  /// Marks now: since_mark() carries the present pose marginal from here.
  void mark();
  /// What was marked no longer stands (the fused cloud was moved): the next
  /// pose weighs whole.
  void unmark() {
    marked_.reset();
    motion_.reset();
  }

  /// True after a step in which most of the filter's reads over the last
  /// `max_gap_s` contradicted its pose (from tags its antennas cannot reach
  /// from there, or gated out), on several tags: the pose is no longer the
  /// robot's (a kidnap) long before `lost_after` segment estimates say so.
  /// The caller has the estimator check it (SegmentPoseEstimator::suspect);
  /// a fix elsewhere restarts the filter.
  bool suspects() const { return suspects_; }
  std::size_t suspicions() const { return suspicions_; }

  /// The filter's consistency from its own reads (a gated read at the
  /// gate) over the last [window] filter_health_window_m of the robot's
  /// travel since it last started.
  const FilterHealth& health() const { return health_; }
  /// The fused filter may weigh the pose: live, and (filter_health = weigh
  /// or both) judged by health() and within its bound: too few reads to
  /// judge the filter are no evidence for it. A pose left out keeps the
  /// mark of the last one taken, so the next taken weighs as what the reads
  /// added since that one: weighed whole, it would count again every read
  /// already taken as increments.
  bool weighable() const;

  std::size_t reads_used() const { return used_; }
  std::size_t reads_gated() const { return gated_; }
  std::size_t restarts() const { return restarts_; }

 private:
  void predict(PhaseFilter& f, const core::Pose2D& step) const;
  bool contradicted();  // over the verdicts of the last max_gap_s

  PhaseFilter filter_;
  std::optional<PhaseFilter> marked_;  // the pose marginal at the mark, predicted only
  std::optional<PhaseFilter> motion_;  // the marked pose without its covariance, predicted only
  core::Pose2D marked_pose_;
  std::size_t marked_starts_ = 0;
  bool live_ = false;
  SegmentOptions segment_;
  WindowOptions window_;
  GlobalStartOptions global_;
  ReferenceTags refs_;  // their numbers are the filter's tag indices
  core::AntennaMounts mounts_;
  std::vector<core::RfidRead> reads_;
  std::deque<core::TimedPose2D> history_;  // odometry samples of the last seconds
  // [window] filter_rssi_multipath = link: each link's reads over its last
  // window length_m of antenna travel (the travel at the read, and the read
  // as multipath_phase_variance takes it), and where the antenna was last.
  struct LinkRssi {
    std::deque<std::pair<double, RssiSample>> reads;
    double travel = 0.0;
    Eigen::Vector2d last = Eigen::Vector2d::Zero();
  };
  std::map<std::tuple<int, int, double>, LinkRssi> link_rssi_;
  // antenna: its pose in the map at the read.
  double link_multipath_variance(const core::RfidRead& r, int tag, const core::AntennaMount& m, const core::Pose2D& antenna);
  double scale_ = 1.0;
  double nis_sum_ = 0.0;  // the reads' innovation^2 over its variance since the last segment estimate
  std::size_t nis_reads_ = 0;
  std::size_t used_ = 0, gated_ = 0, restarts_ = 0, starts_ = 0;
  unsigned doubts_ = 0;  // segment estimates contradicting the filter, in excess of agreeing ones
  struct Verdict {
    double t;
    std::size_t tag;
    bool contradicts;
  };
  std::deque<Verdict> verdicts_;  // the reads over the last max_gap_s
  bool suspects_ = false, checking_ = false;
  std::size_t suspicions_ = 0;
  double travel_ = 0.0;  // the robot's, for health()
  FilterHealth health_;
};

}  // namespace relock::rfid
