#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/ini_section.h"
#include "relock/core/pose_measurement.h"
#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"
#include "relock/rfid/global_start.h"
#include "relock/rfid/pose_fit.h"
#include "relock/rfid/reference_tags.h"

namespace relock::rfid {

struct WindowSolution;

/// [segment]: the segment fit and when to trust it.
struct SegmentOptions {
  double length_m = 0.15;         // antenna travel per segment
  double max_gap_s = 0.5;         // a longer pause in a link's reads starts a new phase piece
  double max_gap_m = 0.04;        // so does more antenna travel (lambda / 8 at 866 MHz)
  unsigned min_piece_reads = 5;   // shorter pieces are dropped (their offset would absorb them)
  // Reads in the current segment; fewer: no estimate. A count grows with
  // the reader's rate and falls with the robot's speed (corridor_long at a
  // quarter of the rate: 209 of 209 segments refused); min_information is
  // the rate-free rule, which wants this at 0 (a floor only).
  unsigned min_reads = 20;
  // > 0: the current segment's reads must measure its pose, in their
  // best-measured direction, at least this many times as well as the
  // odometry relays a pose across the window (odometry_std_* over [window]
  // length_m, at least length_m, the heading's walk carried into the
  // lateral position): the largest eigenvalue of Q^1/2 I Q^1/2, I their
  // Fisher information ([window] phase_std_rad, one read per
  // read_correlation_m of each piece, a piece's offset known from the
  // window's older reads only as well as the odometry relays their antenna
  // positions: rfid::moving_information, window_offset_variance). 1 is the
  // physical bar: below it the window's estimate of this pose is the
  // odometry's from its neighbours; such a segment neither raises nor
  // lowers the doubts. Default 0 (off; with min_reads 20): with 1 and
  // min_reads 0 corridor_long at a quarter of the read rate goes from no
  // fix to 5.0 cm (RFID-only), but with half the references its RFID-only
  // heading is 1.1 deg worse (docs/BENCHMARKS.md, session 10).
  double min_information = 0.0;
  unsigned min_tags = 2;          // reference tags in the window
  double max_residual = 0.6;      // rad, RMS; above: rejected
  double max_position_std = 0.10; // m
  double max_yaw_std = 5.0 * M_PI / 180;
  double gate_chi2 = 16.27;       // Mahalanobis^2 of the fit against the prediction (3 dof, 99.9 %)
  double max_tag_residual = 0.8;  // rad, RMS of one tag; above: that tag is left out and the fit redone
  unsigned lost_after = 4;        // contradicting segments (gate, residual) in excess of agreeing ones: lost
  // Odometry noise as a random walk over the travel (std per sqrt(m)): the
  // covariance's growth between fixes and the weight of the odometry
  // between segments in the joint window.
  double odometry_std_xy = 0.02;                // m per sqrt(m)
  double odometry_std_yaw = 6.0 * M_PI / 180;   // rad per sqrt(m)
  // The prediction's covariance between fixes: "diagonal" grows x, y and
  // yaw as independent random walks (odometry_std_xy, odometry_std_yaw);
  // "propagated" carries it through each odometry step to first order
  // (rfid::propagate_odometry_step: odometry_std_xy along the path,
  // odometry_std_yaw the heading, [window] odometry_std_lateral_m
  // sideways), so that a heading error turns into a sideways one, ~ (travel
  // sigma_yaw)^2. Why: over a 17 m aisle without references the dead
  // reckoning drifts 1.3-4 m sideways while "diagonal" claims 8 cm; the
  // gate then takes a fit from a pose metres off for a small step.
  std::string prediction_covariance = "diagonal";
  // > 0: a segment whose prediction is less sure than this (position std,
  // m, the largest axis) is not fitted locally from the prediction, whose
  // phases could converge to a wrong minimum metres off, but placed by the
  // relocal search around it ([global_start] relocal_sigma: over its
  // k-sigma ellipse), on the latest path; found unambiguously, it replaces
  // the track (a global estimate); else the segment is refused and the
  // search retried after [global_start] retry_m of travel. 0: off.
  double search_std_m = 0.0;
  double initial_std_xy = 0.05;   // m, around a given start
  double initial_std_yaw = 2.0 * M_PI / 180;
  PoseFitOptions fit;

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// [window]: the previous segments fitted with the current one.
struct WindowOptions {
  double length_m = 1.0;      // travel of the previous segments taken into the fit
  // After each segment: "joint" re-estimates every segment pose of the
  // window together (odometry between them, a prior on the oldest);
  // "rigid" refits the window as one rigid super-segment (as published);
  // "none" keeps the chain.
  std::string refit = "joint";
  double phase_std = 0.15;    // rad: phase noise and multipath, the weight of the reads in "joint"
  // "joint": each phase piece's multipath variance measured from the
  // spread of its RSSI (see SegmentPoseEstimator::multipath_variance),
  // less rssi_noise_db of RSSI spread that is not multipath.
  // Off by default: on corridor_long it made the RFID-only track 4.4 ->
  // 18 cm and the fused test fail (docs/BENCHMARKS.md); on lab_o it helps.
  // Since the travel scale it helps corridor_long too (2.58 -> 2.39 cm) but
  // costs the heading on lab_o and lab_desks (0.03-0.1 deg).
  bool rssi_multipath = false;
  double rssi_noise_db = 2.0;
  // rssi_multipath: "piece" weighs each piece with its own RSSI's multipath
  // variance; "window" with the mean over the window's pieces (each by its
  // reads), for every piece. Why: the reflections are the site's walls'; a
  // piece shorter than their correlation length sees little of them in its
  // own RSSI's spread about its mean (on lab_o at rho 0.99 half of the
  // pieces measure none), yet its phase carries their slope. Off
  // ("piece") by default: it costs the heading 0.03-0.1 deg on lab_o and
  // lab_desks (docs/BENCHMARKS.md).
  std::string rssi_multipath_scope = "piece";
  // "joint": "fixed" weighs the reads with phase_std (and rssi_multipath);
  // "odometry" multiplies that variance by a factor estimated from the
  // odometry links' residuals (Helmert's equation of the odometry group,
  // rfid::phase_variance_factor), pooled over phase_variance_horizon_m of
  // travel and bounded to [1, (pi / sqrt(3) / phase_std)^2] (no phase error
  // spreads more than a uniform one). Why: smooth multipath bends the poses
  // away from the odometry while the phases' own residuals hide it. But
  // the odometry links cannot tell that from wheels noisier than [segment]
  // odometry_std_* says: with the default noise the factor stays 1 on
  // every case measured, and with lab_o's own it reaches 1.5-6 at rho 0.99
  // (the hand value is ~35). Off by default (docs/BENCHMARKS.md, "Issue 8,
  // rho ~ 1 from the data").
  std::string phase_variance = "fixed";
  double phase_variance_horizon_m = 5.0;
  // "joint": reads closer than this along the path share their multipath
  // error (a piece counts travel / this independent reads). A reflection's
  // phase turns once per wavelength of path difference: lambda / |u_image -
  // u_tag| of travel (u: unit vectors from the antenna), 0.3-1 m for a wall
  // 0.3 m behind the tag seen from 1-3 m, 0.1-0.3 m for a farther wall.
  // The fit's covariance and the global start keep [segment]
  // read_correlation_m.
  double multipath_correlation_m = 0.05;  // 0.15 with rssi_multipath on lab_o (docs/BENCHMARKS.md)
  // "joint": the weight of the odometry between consecutive anchors.
  // "propagated": its covariance propagated along the odometry samples
  // between them ([segment] odometry_std_xy along the path,
  // odometry_std_yaw_deg the heading, odometry_std_lateral_m sideways), so
  // that the sideways error is the heading error integrated over the travel
  // (rfid::odometry_increment_covariance); "diagonal": x, y and yaw
  // independent random walks. Default "diagonal": "propagated" is better for
  // the RFID-only track in 4 of the 5 cases measured (docs/BENCHMARKS.md)
  // and the fused track gets better too, but not as much as the RFID-only
  // one, so that two fused-tracker tests comparing the two fail.
  std::string odometry_covariance = "diagonal";
  double odometry_std_lateral = 0.002;  // m per sqrt(m): sideways slip, "propagated" only
  // "joint": > 0, an odometry link between anchors further than this
  // (Mahalanobis distance) from the poses costs linearly beyond it (Huber),
  // so that a wheel slip is not spread over the window. 0: quadratic.
  // Default 0: 3 helps the RFID-only track on corridor_long only and takes
  // the fused one there from 1.28 to 1.35 x the RFID-only (docs/BENCHMARKS.md).
  double odometry_huber = 0.0;
  // "joint": > 0, the window's travel scale (true travel over the
  // odometry's) is a further unknown with the prior N(1, this^2); the
  // samples after the window are dead-reckoned with its last estimate. Why:
  // a wheel slip (a wet floor) makes the odometry overstate the travel by a
  // factor that lasts, which a random walk of 2 cm per sqrt(m) cannot
  // follow; the phases measure the along-track motion, and so the scale.
  // 0: off. 0.3, the default: a weak prior (a slip of tens of percent is
  // plausible), the score test below decides where it acts. It takes
  // corridor_long's fused track from 7.7 to 1.6 cm and is better or equal
  // on every other case measured but lab_desks, whose fused track it makes
  // 1.2 % (0.1 mm) worse, within the 0.9 % its filter draws alone move it
  // (docs/BENCHMARKS.md, "Fused tracking": the wheel's travel scale).
  double travel_scale_std = 0.3;
  // The scale is estimated only in a window whose phases ask for it: the
  // score test at the solution without it (the cost its step saves, a
  // likelihood ratio with 1 dof) must reach this (10.83: 99.9 %); else
  // the window is solved as without the option. 0: always estimated.
  double travel_scale_min_chi2 = 10.83;
  // The RFID tracker's trajectory: "causal" (each sample's pose as it was
  // estimated then: the last segment estimate carried by the odometry) or
  // "smoothed" (fixed-lag: each sample's pose once the window no longer
  // moves it, about length_m later; complete at the recording's end), or
  // "filtered" (causal: a per-read phase filter, rfid::PhaseFilter, carries
  // the pose between the segment estimates; better than "causal" on every
  // case measured but the one-antenna lab_o, where both are lost, and back
  // within 5 s of lab_kidnap's lift on 10 of 10 seeds against 0; the
  // default since session 10, when the fused track stopped trailing it
  // ([fusion] between_updates = filter, scan_independence = travel;
  // docs/BENCHMARKS.md "Session 10").
  std::string output = "filtered";
  // "filtered": > 0, multipath in the phase filter as each piece's offset
  // wandering by this (rad per sqrt(m) of the antenna's travel), the reads
  // then white: a phase error of variance s^2 correlated over l of travel
  // wanders as 2 s^2 / l per m (s^2 = Li2(rho^2) / 2 = 0.046 rad^2 at
  // rho = 0.3, l ~ 0.5-1 m: 0.3-0.43). 0: the reads share their error over
  // multipath_correlation_m instead. Default 0: lab_desks' position is
  // worse with it (docs/BENCHMARKS.md).
  double filter_offset_std = 0.0;
  // "filtered": the reads' multipath variance from the RSSI, added to
  // phase_std^2 as the joint window adds it to its pieces': "window" (the
  // last joint window's mean over its pieces by their reads; needs
  // rssi_multipath), "link" (each link's own RSSI over its last length_m of
  // antenna travel, across its gaps), or "off". Why: at a strongly
  // reflecting site (rho ~ 1) the filter's reads weighing phase_std alone
  // bend the track to fit the multipath (lab_o at rho = 0.99: 8.1 cm).
  // Default off: it costs lab_desks and lab_o's heading (docs/BENCHMARKS.md,
  // "Issue 8, sixth pass").
  std::string filter_rssi_multipath = "off";
  // "filtered": "residuals" weighs each link's reads by at least their own
  // error as the link's innovations over its last length_m of antenna
  // travel measure it (rfid::LinkResiduals), shrunk to phase_std^2 by
  // filter_link_prior_reads reads, shared over the link's own correlation
  // length; "off" weighs every read by phase_std. Off by default: lab_desks
  // and corridor_long worse, and at rho 0.99 a seed lost, its loose weights
  // hiding it from filter_restart_nis (docs/BENCHMARKS.md, "Issue 8,
  // seventh pass").
  std::string filter_link_multipath = "off";
  double filter_link_prior_reads = 20.0;
  // "filtered": a segment estimate that contradicts the filter (segment
  // gate_chi2) counts towards its restart (segment lost_after) only when
  // the filter's reads since the previous estimate contradict it too: their
  // mean innovation^2 over its variance is at least this (1: the reads err
  // by more than their weights allow). 0: every contradicting estimate
  // counts. Why: at a strongly reflecting site the window's estimates
  // contradict a filter its reads agree with, and each restart moves it to
  // the worse estimate (lab_o at rho 0.99: 3.2 restarts a run, 8.10 ->
  // 5.98 cm without them; docs/BENCHMARKS.md, "Issue 8, seventh pass").
  double filter_restart_nis = 1.0;
  // "filtered": the phase filter's health (rfid::PhaseFilterTrack::health:
  // its reads' innovation^2 over their own variance, weighed by their
  // independence, over the last filter_health_window_m of travel; 1 where
  // the filter's model holds) decides "restart" (a contradicting segment
  // estimate counts only when the health is beyond its chi^2 bound, in
  // place of filter_restart_nis), "weigh" (the fused filter does not weigh
  // the phase filter's pose while it is), both, or neither ("off").
  std::string filter_health = "off";
  double filter_health_window_m = 1.0;

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// [segment] min_information's measure: the largest eigenvalue of a pose
/// information (x, y, yaw) whitened by the odometry's random walk over
/// `travel` m on a path heading `yaw` (`options` odometry_std_xy,
/// odometry_std_yaw, the heading's walk carried into the lateral position:
/// rfid::odometry_walk_covariance): 1 is a direction known as well as the
/// odometry knows it after that travel.
double information_over_odometry(const Eigen::Matrix3d& information, double travel, double yaw,
                                 const SegmentOptions& options);

/// The covariance of the pose (x, y, yaw) at the end of `travel` m of
/// odometry on a path heading `yaw` relative to its start, the odometry a
/// random walk per sqrt(m) (`options` odometry_std_xy on each axis,
/// odometry_std_yaw on the heading, whose error s back along the path
/// moves the end sideways: lateral variance std_yaw^2 travel^3 / 3,
/// lateral-heading covariance std_yaw^2 travel^2 / 2).
Eigen::Matrix3d odometry_walk_covariance(double travel, double yaw, const SegmentOptions& options);

/// A phase piece's reads before the current segment (the window's older
/// ones, placed by the earlier estimates): what they say of its offset.
struct WindowPiece {
  std::size_t reads = 0;  // 0: the piece starts in the segment
  double near_m = 0.0;    // antenna travel from the newest of them to the segment's anchor
  double span_m = 0.0;    // antenna travel over them
  double radial2 = 0.0;   // squared horizontal part of the unit range gradient (at the newest)
  double lateral2 = 0.0;  // the square of its part across the robot's path
  double wavenumber = 0.0;
};

/// The variance (rad^2) of a piece's offset as its reads before the
/// segment fix it for the segment: their phase noise (`phase_std`, one read
/// per read_correlation_m) plus their antenna positions' error relative to
/// the anchor, the odometry's random walk over the lever, averaged over the
/// reads (their offset is their mean residual), projected on the range.
/// Infinite for a piece without such reads.
double window_offset_variance(const WindowPiece& piece, double phase_std, const SegmentOptions& options);

/// One segment's outcome.
struct SegmentEstimate {
  double t = 0.0;                  // the segment's newest odometry sample: the pose is the robot's then
  core::Pose2D pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  bool accepted = false;
  bool global = false;             // a global-start fix rather than a segment
  std::string reason;              // why rejected, or notes ("tag ... left out")
  double rms = 0.0;                // rad
  std::size_t n_reads = 0, n_tags = 0;
  double margin = 0.0;             // global fixes: over the runner-up
  std::size_t hypotheses = 0, solutions = 0;  // global searches: started, and fitting the phases
  double seconds = 0.0;            // fit time
  // Segments only: the estimator's own prediction the fit started from (its
  // last estimate carried by the odometry), so that a consumer can take what
  // this segment adds to it rather than the whole, chained posterior.
  bool has_prediction = false;
  core::Pose2D prediction;
  Eigen::Matrix3d prediction_covariance = Eigen::Matrix3d::Identity();

  // The joint window's travel scale at this segment ([window]
  // travel_scale_std > 0; else 1) and its std (0 when not estimated).
  double travel_scale = 1.0, travel_scale_std = 0.0;

  core::PoseMeasurement measurement() const { return {t, pose, covariance}; }
};

/// What the estimator saw, for the run's summary.
struct EstimatorCounts {
  std::size_t segments = 0, accepted = 0;
  std::map<std::string, std::size_t> rejected;  // reason -> count
  std::size_t global_attempts = 0, global_fixes = 0, lost = 0;
  std::size_t wide_searches = 0, wide_fixes = 0;  // [segment] search_std_m: searches for an unsure prediction, and fixes
  std::size_t checks = 0, checks_moved = 0;  // global searches on suspicion (suspect()), and those that moved the track
  std::size_t tags_left_out = 0;           // a tag's reads dropped from a fit for their residual
  std::size_t travel_scaled = 0;           // joint windows solved with their travel scale ([window] travel_scale_std: a slip)
  double phase_variance_factor = 1.0;      // [window] phase_variance = odometry: the factor at the end
  std::size_t reads_unknown_epc = 0;       // EPCs in no tag list
  std::size_t reads_target = 0;            // target tags' reads (not used for the robot)
  std::size_t reads_unplaced = 0;          // before the first odometry sample, or from a port without a mount
  double last_margin = 0.0;                // of the last global attempt
};

/// RFID robot localization from reference-tag phase and odometry (the
/// published segment method). The path is cut into segments of
/// `length_m` of travel; a segment's shape comes from the odometry, its
/// pose (that of its newest sample) is fitted to the unwrapped phases of the
/// reference tags read in it and in the previous `window.length_m` of path,
/// those placed at their estimated poses; then the window is refitted as
/// one rigid super-segment. Before the first fix (or once lost), the global
/// start runs on the path travelled so far. Between segments the pose
/// follows the odometry and its covariance grows.
class SegmentPoseEstimator {
 public:
  /// `start`: the known initial pose, or nullopt for a global start.
  SegmentPoseEstimator(const core::TagMap& tags, core::AntennaMounts mounts, SegmentOptions segment,
                       WindowOptions window, GlobalStartOptions global, std::optional<core::Pose2D> start);

  /// Mounts, when they come with the recording rather than the constructor.
  void set_mounts(const core::AntennaMounts& mounts);
  bool has_mounts() const { return !mounts_.empty(); }
  /// Buffers reads until the odometry covers their time.
  void add_reads(const std::vector<core::RfidRead>& reads);
  /// One odometry sample (the accumulated odometry pose); returns the
  /// segment's or global start's outcome when one completes with it.
  std::optional<SegmentEstimate> add_odometry(double t, const core::Pose2D& odometry);

  bool localized() const { return tracking_; }
  /// The pose at the newest odometry sample (valid when localized).
  core::Pose2D pose() const;
  Eigen::Matrix3d covariance() const { return cov_; }
  /// The multipath phase variance (rad^2) the last joint window measured
  /// from its RSSI, the mean over its pieces by their reads ([window]
  /// rssi_multipath; 0 without): what a per-read filter adds to its reads'.
  double window_multipath_variance() const { return window_multipath_variance_; }
  /// Times and poses of the samples the last global fix placed (from its
  /// search start to now): the path before the fix, for a trajectory.
  const std::vector<core::TimedPose2D>& fixed_path() const { return fixed_path_; }
  /// Another sensor says the pose may be wrong (a fused filter's lidar fit
  /// collapsed: a kidnap, a crowd). While tracking, a global search then
  /// runs once on the path from here on, after `initial_travel_m`: a fix
  /// that disagrees with the track replaces it (returned as a global
  /// estimate); otherwise the track stays and the next suspicion starts
  /// afresh. The phases alone need ~0.5 m of path to contradict a track.
  void suspect();
  /// Moves the window rigidly so that the newest sample is at `pose`
  /// (a filter's estimate, in fused tracking); the estimator is then localized.
  void reanchor(const core::Pose2D& pose, const Eigen::Matrix3d& covariance);

  const EstimatorCounts& counts() const { return counts_; }
  /// Fixed-lag smoothing: the placed samples that left the buffer since the
  /// last call (the window will not move them again), oldest first; with
  /// `all` (the recording's end) also every placed sample still held.
  std::vector<core::TimedPose2D> take_settled(bool all = false);

 private:
  struct Sample {
    double t;
    core::Pose2D odometry, world;
    double travel;  // cumulative antenna travel, m
    bool placed = false;  // its world pose comes from a fix (not dead reckoning before the first one)
  };
  struct PlacedRead {
    std::size_t sample;  // absolute index of the sample before the read (or at it)
    double frac;         // towards the next one
    int reference;       // index into refs_
    int antenna;         // index into mounts_
    double freq, phase, t, rssi;
  };
  struct Stretch;  // fit data built from a range of samples
  using LinkKey = std::tuple<int, int, double>;  // reference, antenna, frequency

  Sample& at(std::size_t abs) { return samples_[abs - base_]; }
  const Sample& at(std::size_t abs) const { return samples_[abs - base_]; }
  std::size_t newest() const { return base_ + samples_.size() - 1; }
  std::size_t window_start(std::size_t from_abs, double length) const;
  void place_pending();
  Stretch build(std::size_t first, std::size_t moving_from, const std::vector<char>& skip_reference) const;
  void move_rigidly(std::size_t first, std::size_t last, const core::Pose2D& old_anchor, const core::Pose2D& new_anchor);
  // kStart: the global start (or, relocalizing_, around the dead-reckoned
  // pose); kCheck: suspect()'s; kWide: a segment's prediction too unsure to
  // fit from ([segment] search_std_m).
  enum class Search { kStart, kCheck, kWide };
  std::optional<SegmentEstimate> try_global(Search mode = Search::kStart);
  SegmentEstimate fit_segment();
  // `step`: the odometry's step in the map frame, unscaled; from, to: the
  // dead-reckoned poses before and after it.
  void grow_covariance(double ds, const Eigen::Vector2d& step, const core::Pose2D& from, const core::Pose2D& to);
  void trim();
  bool doubt();
  std::vector<double> piece_weights(const std::vector<int>& reads_per_piece, const std::vector<double>& travel,
                                    double correlation_m, const std::vector<double>* multipath = nullptr,
                                    double variance_factor = 1.0) const;
  void pool_phase_variance(const WindowSolution& solution, double travel);
  double multipath_variance(const std::vector<std::size_t>& idx, const std::vector<Eigen::Vector2d>& pos,
                            const std::vector<double>& boresight, std::size_t begin, std::size_t end, int antenna) const;

  ReferenceTags refs_;
  core::AntennaMounts mounts_;
  SegmentOptions so_;
  WindowOptions wo_;
  GlobalStartOptions go_;
  std::optional<core::Pose2D> start_;

  std::deque<Sample> samples_;
  std::size_t base_ = 0;
  std::deque<PlacedRead> reads_;
  // Joint window: the segment anchors (absolute sample indices, oldest
  // first), each one's marginal covariance, and the prior on the oldest.
  std::deque<std::size_t> anchors_;
  std::deque<Eigen::Matrix3d> anchor_cov_;
  core::Pose2D prior_pose_;
  Eigen::Matrix3d prior_cov_ = Eigen::Matrix3d::Identity();
  void start_anchors(std::size_t first);
  void push_anchor();
  bool smooth(const core::Pose2D& current_guess, SegmentEstimate& est, const std::vector<char>& skip);
  Eigen::Matrix3d odometry_information(std::size_t from, std::size_t to) const;
  std::vector<core::RfidRead> pending_;
  bool tracking_ = false;
  bool relocalizing_ = false;  // lost after tracking: the next fixes search around the dead-reckoned pose
  unsigned relocal_failures_ = 0;
  std::size_t search_start_ = 0, segment_start_ = 0;
  double last_attempt_travel_ = -1e300;
  double retry_m_ = 0.0;  // travel before the next attempt: retry_m, doubled after each failure
  double wide_search_travel_ = -1e300;  // travel at the last failed kWide search
  unsigned doubts_ = 0;
  bool suspected_ = false;       // suspect(): a check is due on the path since suspect_start_
  std::size_t suspect_start_ = 0;
  Eigen::Matrix3d cov_ = Eigen::Matrix3d::Identity();
  double travel_scale_ = 1.0;  // the last window's travel scale: new samples are dead-reckoned with it
  double window_multipath_variance_ = 0.0;  // window_multipath_variance()
  // [window] phase_variance = odometry: the pooled Helmert sums (forgotten
  // over the horizon's travel), the travel at the last window, and the
  // factor the next window's phases weigh with.
  double phase_factor_num_ = 0.0, phase_factor_den_ = 0.0, phase_factor_travel_ = 0.0;
  double phase_variance_factor_ = 1.0;
  double travel_scale_std_ = 0.0;  // its std (0: not estimated)
  // The path dead-reckoned with that scale since cov_ last came from a fit
  // (map frame, unscaled): what a wrong scale puts along it.
  Eigen::Vector2d scaled_path_ = Eigen::Vector2d::Zero();
  std::vector<core::TimedPose2D> fixed_path_;
  std::vector<core::TimedPose2D> settled_;  // take_settled()
  EstimatorCounts counts_;
};

}  // namespace relock::rfid
