#include "relock/rfid/segment_pose_estimator.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "relock/core/error.h"
#include "relock/rfid/multipath.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/unwrap.h"
#include "relock/rfid/window_smoother.h"

namespace relock::rfid {

void SegmentOptions::bind(core::IniSection& s) {
  s.add("length_m", length_m, "antenna travel per segment")
      .add("max_gap_s", max_gap_s, "a longer pause in one link's reads starts a new phase piece (own offset)")
      .add("max_gap_m", max_gap_m, "so does more antenna travel between two reads (lambda / 8 at 866 MHz)")
      .add("min_piece_reads", min_piece_reads, "shorter phase pieces are dropped")
      .add("min_reads", min_reads, "reads in the current segment; fewer: no estimate (with min_information: 0, a floor)")
      .add("min_information", min_information,
           "> 0: the current segment's reads must measure its pose, in their best direction, this many times as well "
           "as the odometry relays it across the window ([window] length_m; 1: the physical bar); 0: off")
      .add("min_tags", min_tags, "reference tags in the window; fewer: no estimate")
      .add("max_residual_rad", max_residual, "RMS phase residual; above: the estimate is rejected")
      .add("max_position_std_m", max_position_std, "position std; above: rejected")
      .add_degrees("max_yaw_std_deg", max_yaw_std, "heading std; above: rejected")
      .add("gate_chi2", gate_chi2, "Mahalanobis^2 of a fit against the odometry prediction; above: rejected")
      .add("max_tag_residual_rad", max_tag_residual, "RMS residual of one tag; above: it is left out, the fit redone")
      .add("lost_after", lost_after, "consecutive gate rejections after which the global start runs again")
      .add("odometry_std_xy", odometry_std_xy, "odometry position noise, m per sqrt(m) travelled (random walk)")
      .add_degrees("odometry_std_yaw_deg", odometry_std_yaw, "odometry heading noise, deg per sqrt(m) travelled")
      .add("prediction_covariance", prediction_covariance,
           "the prediction's covariance between fixes: diagonal (x, y, yaw random walks) | propagated (through "
           "each odometry step: the heading's error turns sideways)")
      .add("search_std_m", search_std_m,
           "> 0: a segment whose prediction's position std exceeds this is placed by the relocal search around it, "
           "not fitted from it; 0: off")
      .add("initial_std_xy", initial_std_xy, "m, std of a given initial pose")
      .add_degrees("initial_std_yaw_deg", initial_std_yaw, "std of a given initial heading")
      .add("max_evaluations", fit.max_evaluations, "NLopt evaluations per fit")
      .add("min_phase_std_rad", fit.min_phase_std, "floor of the residual std in the covariance")
      .add("read_correlation_m", fit.read_correlation_m,
           "reads closer than this along the path count once in the covariance (multipath is smooth)");
}

void SegmentOptions::validate(const std::string& source) const {
  const auto positive = [&](const char* key, double v) { core::require_positive(source, "segment", key, v); };
  positive("length_m", length_m);
  positive("max_gap_s", max_gap_s);
  positive("max_gap_m", max_gap_m);
  positive("max_residual_rad", max_residual);
  positive("max_position_std_m", max_position_std);
  positive("max_yaw_std_deg", max_yaw_std);
  positive("gate_chi2", gate_chi2);
  positive("max_tag_residual_rad", max_tag_residual);
  positive("initial_std_xy", initial_std_xy);
  positive("initial_std_yaw_deg", initial_std_yaw);
  positive("min_phase_std_rad", fit.min_phase_std);
  positive("read_correlation_m", fit.read_correlation_m);
  positive("odometry_std_xy", odometry_std_xy);
  positive("odometry_std_yaw_deg", odometry_std_yaw);
  if (!(min_information >= 0)) throw Error(source + ": [segment] min_information must be >= 0");
  if (prediction_covariance != "propagated" && prediction_covariance != "diagonal")
    throw Error(source + ": [segment] prediction_covariance: '" + prediction_covariance + "' is not propagated or diagonal");
  if (!(search_std_m >= 0)) throw Error(source + ": [segment] search_std_m must be >= 0");
  if (min_piece_reads < 2) throw Error(source + ": [segment] min_piece_reads must be >= 2");
  if (min_tags < 1) throw Error(source + ": [segment] min_tags must be >= 1");
  if (lost_after < 1) throw Error(source + ": [segment] lost_after must be >= 1");
  if (fit.max_evaluations < 10) throw Error(source + ": [segment] max_evaluations must be >= 10");
}

void WindowOptions::bind(core::IniSection& s) {
  s.add("length_m", length_m, "travel of the previous segments fitted with the current one (0: none)")
      .add("refit", refit,
           "after each segment: joint (every segment pose of the window re-estimated together, odometry "
           "between them) | rigid (the window as one rigid super-segment, as published) | none")
      .add("phase_std_rad", phase_std,
           "phase noise and multipath: the weight of the reads in the joint window (with rssi_multipath: "
           "plus each piece's multipath variance)")
      .add("rssi_multipath", rssi_multipath,
           "true: each phase piece's multipath variance in the joint window is measured from its RSSI's spread "
           "(added to phase_std_rad^2)")
      .add("rssi_noise_db", rssi_noise_db, "RSSI spread that is not multipath (shadowing, reader noise), dB")
      .add("rssi_multipath_scope", rssi_multipath_scope,
           "rssi_multipath: piece (each piece its own RSSI's multipath variance) | window (the mean over the window's "
           "pieces, by their reads, for every piece)")
      .add("phase_variance", phase_variance,
           "joint: fixed (the reads weigh with phase_std_rad) | odometry (that variance times a factor estimated from "
           "the odometry links' residuals, pooled over phase_variance_horizon_m)")
      .add("phase_variance_horizon_m", phase_variance_horizon_m,
           "phase_variance = odometry: travel over which the windows' estimates are pooled")
      .add("multipath_correlation_m", multipath_correlation_m,
           "joint: reads closer than this along the path share their multipath error (a piece counts travel / "
           "this independent reads)")
      .add("odometry_covariance", odometry_covariance,
           "joint: the odometry between anchors weighs by its covariance propagated along the samples (propagated: "
           "sideways error from the heading error) | diagonal (x, y, yaw independent random walks)")
      .add("odometry_std_lateral_m", odometry_std_lateral,
           "propagated: sideways slip of the odometry, m per sqrt(m) travelled")
      .add("odometry_huber", odometry_huber,
           "joint: > 0, an odometry link beyond this Mahalanobis distance costs linearly (Huber: a slip is an "
           "outlier); 0: quadratic")
      .add("travel_scale_std", travel_scale_std,
           "joint: > 0, the window's travel scale (true over odometry travel: wheel slip) is a further unknown with "
           "the prior N(1, this^2); 0: off")
      .add("travel_scale_min_chi2", travel_scale_min_chi2,
           "joint, travel_scale_std > 0: the scale is estimated only where its score test (chi^2, 1 dof: the cost "
           "it saves) reaches this; 0: always")
      .add("output", output,
           "the rfid tracker's trajectory: causal (each pose as estimated then) | filtered (causal: a per-read "
           "phase filter started and kept in check by the segment estimates) | smoothed (fixed-lag: each pose once "
           "the window no longer moves it)")
      .add("filter_rssi_multipath", filter_rssi_multipath,
           "filtered: the reads' multipath variance from the RSSI, added to phase_std_rad^2: off | window (the last "
           "joint window's, needs rssi_multipath) | link (each link's RSSI over its last length_m of travel)")
      .add("filter_link_multipath", filter_link_multipath,
           "filtered: off | residuals (each link's reads weigh by at least their own error, measured from the link's "
           "innovations over its last length_m of antenna travel)")
      .add("filter_link_prior_reads", filter_link_prior_reads,
           "filter_link_multipath = residuals: reads of phase_std_rad^2 the link's measured error is shrunk to")
      .add("filter_restart_nis", filter_restart_nis,
           "filtered: a contradicting segment estimate counts towards a restart only when the filter's reads since "
           "the previous one have at least this mean innovation^2 over its variance; 0: always")
      .add("filter_health", filter_health,
           "filtered: the phase filter's health (its reads' innovation^2 over their own variance over the last "
           "filter_health_window_m of travel, against its chi^2 bound) decides: off | restart (in place of "
           "filter_restart_nis) | weigh (the fused filter leaves an inconsistent phase filter's pose out) | both")
      .add("filter_health_window_m", filter_health_window_m,
           "filter_health: the robot's travel (m) over which the health is taken")
      .add("filter_offset_std_rad", filter_offset_std,
           "filtered: > 0, multipath as each phase piece's offset wandering by this, rad per sqrt(m) of antenna "
           "travel (the reads then white); 0: reads share their error over multipath_correlation_m");
}

void WindowOptions::validate(const std::string& source) const {
  if (!(length_m >= 0)) throw Error(source + ": [window] length_m must be >= 0");
  if (refit != "joint" && refit != "rigid" && refit != "none")
    throw Error(source + ": [window] refit: '" + refit + "' is not joint, rigid or none");
  core::require_positive(source, "window", "phase_std_rad", phase_std);
  if (!(rssi_noise_db >= 0)) throw Error(source + ": [window] rssi_noise_db must be >= 0");
  if (rssi_multipath_scope != "piece" && rssi_multipath_scope != "window")
    throw Error(source + ": [window] rssi_multipath_scope: '" + rssi_multipath_scope + "' is not piece or window");
  if (phase_variance != "fixed" && phase_variance != "odometry")
    throw Error(source + ": [window] phase_variance: '" + phase_variance + "' is not fixed or odometry");
  core::require_positive(source, "window", "phase_variance_horizon_m", phase_variance_horizon_m);
  core::require_positive(source, "window", "multipath_correlation_m", multipath_correlation_m);
  if (odometry_covariance != "propagated" && odometry_covariance != "diagonal")
    throw Error(source + ": [window] odometry_covariance: '" + odometry_covariance + "' is not propagated or diagonal");
  if (!(odometry_std_lateral >= 0)) throw Error(source + ": [window] odometry_std_lateral_m must be >= 0");
  if (!(odometry_huber >= 0)) throw Error(source + ": [window] odometry_huber must be >= 0");
  if (!(travel_scale_std >= 0)) throw Error(source + ": [window] travel_scale_std must be >= 0");
  if (!(travel_scale_min_chi2 >= 0)) throw Error(source + ": [window] travel_scale_min_chi2 must be >= 0");
  if (filter_rssi_multipath != "off" && filter_rssi_multipath != "window" && filter_rssi_multipath != "link")
    throw Error(source + ": [window] filter_rssi_multipath: '" + filter_rssi_multipath + "' is not off, window or link");
  if (filter_rssi_multipath == "window" && !rssi_multipath)
    throw Error(source + ": [window] filter_rssi_multipath = window needs rssi_multipath = true (the window's RSSI)");
  if (filter_link_multipath != "off" && filter_link_multipath != "residuals")
    throw Error(source + ": [window] filter_link_multipath: '" + filter_link_multipath + "' is not off or residuals");
  if (!(filter_link_prior_reads >= 0)) throw Error(source + ": [window] filter_link_prior_reads must be >= 0");
  if (!(filter_restart_nis >= 0)) throw Error(source + ": [window] filter_restart_nis must be >= 0");
  if (filter_health != "off" && filter_health != "restart" && filter_health != "weigh" && filter_health != "both")
    throw Error(source + ": [window] filter_health: '" + filter_health + "' is not off, restart, weigh or both");
  core::require_positive(source, "window", "filter_health_window_m", filter_health_window_m);
  if (!(filter_offset_std >= 0)) throw Error(source + ": [window] filter_offset_std_rad must be >= 0");
  if (output != "causal" && output != "smoothed" && output != "filtered")
    throw Error(source + ": [window] output: '" + output + "' is not causal, smoothed or filtered");
}

// The fit data of a stretch of path: reads grouped per link into gap-free,
// unwrapped pieces.
struct SegmentPoseEstimator::Stretch {
  std::vector<PoseFitRead> reads;
  std::vector<int> reference;       // per read
  std::vector<int> antenna;         // per read
  std::vector<std::size_t> sample;  // per read
  std::vector<std::size_t> placed;  // per read: index into reads_
  std::vector<double> travel;       // per piece
  std::vector<double> multipath_variance;  // per piece, rad^2, from the RSSI (multipath_variance())
  std::vector<WindowPiece> window;         // per piece: its reads before moving_from
  std::size_t n_pieces = 0, moving = 0, tags = 0;
};

SegmentPoseEstimator::SegmentPoseEstimator(const core::TagMap& tags, core::AntennaMounts mounts, SegmentOptions segment,
                                           WindowOptions window, GlobalStartOptions global,
                                           std::optional<core::Pose2D> start)
    : refs_(tags), mounts_(std::move(mounts)), so_(segment), wo_(window), go_(global), start_(start),
      retry_m_(global.retry_m) {}

void SegmentPoseEstimator::set_mounts(const core::AntennaMounts& mounts) { mounts_ = mounts; }

void SegmentPoseEstimator::add_reads(const std::vector<core::RfidRead>& reads) {
  refs_.keep_reference_reads(reads, pending_, counts_.reads_unknown_epc, counts_.reads_target);
}

core::Pose2D SegmentPoseEstimator::pose() const { return samples_.empty() ? core::Pose2D{} : samples_.back().world; }

std::size_t SegmentPoseEstimator::window_start(std::size_t from_abs, double length) const {
  const double limit = at(from_abs).travel - length;
  std::size_t s = from_abs;
  while (s > base_ && at(s - 1).travel >= limit - 1e-12) --s;
  return s;
}

void SegmentPoseEstimator::place_pending() {
  if (samples_.empty()) return;
  std::stable_sort(pending_.begin(), pending_.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  std::size_t used = 0;
  const double t_new = samples_.back().t;
  for (; used < pending_.size() && pending_[used].t <= t_new; ++used) {
    const auto& r = pending_[used];
    int antenna = -1;
    for (std::size_t a = 0; a < mounts_.size(); ++a)
      if (mounts_[a].port == r.antenna) antenna = static_cast<int>(a);
    if (antenna < 0 || r.t < samples_.front().t) {
      ++counts_.reads_unplaced;
      continue;
    }
    // The sample at or before the read: searched from the newest, where reads fall.
    std::size_t s = newest();
    while (s > base_ && at(s).t > r.t) --s;
    if (s == newest()) s = newest() > base_ ? newest() - 1 : newest();
    const double span = at(std::min(s + 1, newest())).t - at(s).t;
    const double frac = span > 0 ? std::clamp((r.t - at(s).t) / span, 0.0, 1.0) : 0.0;
    reads_.push_back({s, frac, refs_.index(r.epc), antenna, r.freq, r.phase, r.t, r.rssi});
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(used));
}

double SegmentPoseEstimator::multipath_variance(const std::vector<std::size_t>& idx, const std::vector<Eigen::Vector2d>& pos,
                                                const std::vector<double>& boresight, std::size_t begin, std::size_t end,
                                                int antenna) const {
  // The piece's own multipath, from its RSSI (rfid/multipath.h): links
  // near a strong reflector weigh less, each as much as its RSSI says.
  if (!wo_.rssi_multipath) return 0.0;
  const auto& m = mounts_[antenna];
  const Eigen::Vector3d tag = refs_.position(reads_[idx[begin]].reference);
  std::vector<RssiSample> rs;
  for (std::size_t j = begin; j < end; ++j)
    rs.push_back(RssiSample::at(reads_[idx[j]].rssi, {pos[j].x(), pos[j].y(), m.z}, boresight[j], tag));
  return multipath_phase_variance(rs, m.beam_width, wo_.rssi_noise_db);
}

SegmentPoseEstimator::Stretch SegmentPoseEstimator::build(std::size_t first, std::size_t moving_from,
                                                          const std::vector<char>& skip) const {
  Stretch st;
  const core::Pose2D anchor = at(newest()).world;
  // Reads per link (reference, antenna, channel), in time order.
  std::map<LinkKey, std::vector<std::size_t>> links;
  for (std::size_t i = 0; i < reads_.size(); ++i) {
    const auto& r = reads_[i];
    if (r.sample < first || r.sample >= newest() || (!skip.empty() && skip[r.reference])) continue;
    links[{r.reference, r.antenna, r.freq}].push_back(i);
  }
  std::vector<char> tag_seen(refs_.size(), 0);
  for (auto& [key, idx] : links) {
    // RFID batches may overlap in time: a link's reads in time order.
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return reads_[a].t < reads_[b].t; });
    // Antenna positions at the reads, from the current pose estimates.
    std::vector<Eigen::Vector2d> pos(idx.size());
    std::vector<double> boresight(idx.size());
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const auto& r = reads_[idx[k]];
      const core::Pose2D& w0 = at(r.sample).world;
      const core::Pose2D step = core::relative(at(r.sample + 1).world, w0);
      const core::Pose2D robot = core::compose(w0, {r.frac * step.x, r.frac * step.y, r.frac * step.yaw});
      const auto& m = mounts_[r.antenna];
      const core::Pose2D a = core::compose(robot, {m.x, m.y, m.yaw});
      pos[k] = {a.x, a.y};
      boresight[k] = a.yaw;
    }
    std::size_t begin = 0;
    for (std::size_t k = 1; k <= idx.size(); ++k) {
      const bool split = k == idx.size() || reads_[idx[k]].t - reads_[idx[k - 1]].t > so_.max_gap_s ||
                         (pos[k] - pos[k - 1]).norm() > so_.max_gap_m;
      if (!split) continue;
      if (k - begin >= so_.min_piece_reads) {
        std::vector<double> wrapped;
        double travel = 0.0;
        for (std::size_t j = begin; j < k; ++j) {
          wrapped.push_back(reads_[idx[j]].phase);
          if (j > begin) travel += (pos[j] - pos[j - 1]).norm();
        }
        const std::vector<double> phase = unwrap_phase(wrapped);
        const int piece = static_cast<int>(st.n_pieces++);
        st.travel.push_back(travel);
        st.multipath_variance.push_back(multipath_variance(idx, pos, boresight, begin, k, std::get<1>(key)));
        WindowPiece window;
        window.wavenumber = round_trip_wavenumber(std::get<2>(key));
        for (std::size_t j = begin; j < k; ++j) {
          const auto& r = reads_[idx[j]];
          PoseFitRead f;
          f.moves = r.sample >= moving_from;
          if (f.moves) {
            const double c = std::cos(anchor.yaw), s = std::sin(anchor.yaw);
            const Eigen::Vector2d d = pos[j - 0] - Eigen::Vector2d(anchor.x, anchor.y);
            f.antenna = {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
            ++st.moving;
          } else {
            f.antenna = pos[j];
          }
          if (!f.moves && so_.min_information > 0) {
            // In time order: the newest so far is the nearest to the anchor.
            const double travel_at = at(r.sample).travel + r.frac * (at(r.sample + 1).travel - at(r.sample).travel);
            const double lever = at(newest()).travel - travel_at;
            if (window.reads++ == 0) window.span_m = lever;
            window.near_m = lever;
            const Eigen::Vector3d tag = refs_.position(r.reference);
            const Eigen::Vector3d u = Eigen::Vector3d(pos[j].x(), pos[j].y(), mounts_[r.antenna].z) - tag;
            const double yaw = at(r.sample).world.yaw;
            window.radial2 = u.head<2>().squaredNorm() / u.squaredNorm();
            window.lateral2 = std::pow(-std::sin(yaw) * u.x() + std::cos(yaw) * u.y(), 2) / u.squaredNorm();
          }
          f.antenna_z = mounts_[r.antenna].z;
          f.tag = refs_.position(r.reference);
          f.wavenumber = round_trip_wavenumber(r.freq);
          f.phase = phase[j - begin];
          f.piece = piece;
          st.reads.push_back(f);
          st.reference.push_back(r.reference);
          st.antenna.push_back(r.antenna);
          st.sample.push_back(r.sample);
          st.placed.push_back(idx[j]);
          tag_seen[r.reference] = 1;
        }
        if (window.reads) window.span_m -= window.near_m;
        st.window.push_back(window);
      }
      begin = k;
    }
  }
  st.tags = static_cast<std::size_t>(std::count(tag_seen.begin(), tag_seen.end(), 1));
  return st;
}

void SegmentPoseEstimator::move_rigidly(std::size_t first, std::size_t last, const core::Pose2D& old_anchor,
                                        const core::Pose2D& new_anchor) {
  for (std::size_t s = first; s <= last; ++s) at(s).world = core::compose(new_anchor, core::relative(at(s).world, old_anchor));
}

void SegmentPoseEstimator::grow_covariance(double ds, const Eigen::Vector2d& step, const core::Pose2D& from,
                                           const core::Pose2D& to) {
  if (so_.prediction_covariance == "propagated") {
    propagate_odometry_step(cov_, from, to, ds, {so_.odometry_std_xy, so_.odometry_std_yaw, wo_.odometry_std_lateral});
  } else {
    const auto grow = [&](int i, double rate) { cov_(i, i) += rate * rate * ds; };
    grow(0, so_.odometry_std_xy);
    grow(1, so_.odometry_std_xy);
    grow(2, so_.odometry_std_yaw);
  }
  // Samples dead-reckoned with a travel scale other than 1: the slip may
  // have ended (the true scale back at 1) or the scale be off by its std,
  // and either error is a bias, the same for every step: its std grows
  // with the path, not its square root. Without this the prediction after
  // a wet patch claimed centimetres while it fell 23 % of each segment
  // behind; the gate then rejected every fit and the estimator was lost
  // (corridor_long seed 4 with odometry_covariance = propagated).
  const double bias2 = (1 - travel_scale_) * (1 - travel_scale_) + travel_scale_std_ * travel_scale_std_;
  if (bias2 > 0) {
    const Eigen::Vector2d next = scaled_path_ + step;
    cov_.topLeftCorner<2, 2>() += bias2 * (next * next.transpose() - scaled_path_ * scaled_path_.transpose());
    scaled_path_ = next;
  }
}

namespace {

double position_std(const Eigen::Matrix3d& c) {
  return std::sqrt(std::max(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(c.topLeftCorner<2, 2>()).eigenvalues().maxCoeff(), 0.0));
}

}  // namespace

Eigen::Matrix3d odometry_walk_covariance(double travel, double yaw, const SegmentOptions& so) {
  const double xy = so.odometry_std_xy * so.odometry_std_xy, th = so.odometry_std_yaw * so.odometry_std_yaw;
  const Eigen::Vector2d left(-std::sin(yaw), std::cos(yaw));
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
  q.topLeftCorner<2, 2>() = xy * travel * Eigen::Matrix2d::Identity() + th * travel * travel * travel / 3 * left * left.transpose();
  q.topRightCorner<2, 1>() = th * travel * travel / 2 * left;
  q.bottomLeftCorner<1, 2>() = q.topRightCorner<2, 1>().transpose();
  q(2, 2) = th * travel;
  return q;
}

double information_over_odometry(const Eigen::Matrix3d& information, double travel, double yaw, const SegmentOptions& so) {
  // The eigenvalues of Q I are those of C^T I C, Q = C C^T.
  const Eigen::Matrix3d q = odometry_walk_covariance(travel, yaw, so);
  const Eigen::Matrix3d c = q.llt().matrixL();
  const Eigen::Matrix3d n = c.transpose() * information * c;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (n + n.transpose()), Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
}

double window_offset_variance(const WindowPiece& w, double phase_std, const SegmentOptions& so) {
  if (w.reads == 0) return std::numeric_limits<double>::infinity();
  const double n = static_cast<double>(w.reads), a = w.near_m, l = w.span_m, m = a + l / 2;
  const double independent = independent_reads(l, n, so.fit.read_correlation_m);
  // The mean over levers spread evenly on [a, a + l] of a random walk W
  // (variance 1 per m) is a + l / 3; of its integral (a heading walk's
  // lateral drift), (m^3 - (l / 2)^3) / 3 + l^3 / 20, m the levers' middle.
  const double position = a + l / 3, lateral = (m * m * m - l * l * l / 8) / 3 + l * l * l / 20;
  const double range = so.odometry_std_xy * so.odometry_std_xy * w.radial2 * position +
                       so.odometry_std_yaw * so.odometry_std_yaw * w.lateral2 * lateral;
  return phase_std * phase_std / independent + w.wavenumber * w.wavenumber * range;
}

std::vector<double> SegmentPoseEstimator::piece_weights(const std::vector<int>& reads, const std::vector<double>& travel,
                                                        double correlation_m, const std::vector<double>* multipath,
                                                        double variance_factor) const {
  // Reads within correlation_m of each other share their multipath error:
  // a piece counts as travel / correlation_m independent reads. Its phase
  // variance: phase_std^2, plus (the joint window) the multipath variance
  // its RSSI shows.
  std::vector<double> w(reads.size());
  for (std::size_t p = 0; p < reads.size(); ++p) {
    const double independent = std::max(1.0, std::min<double>(reads[p], travel[p] / correlation_m));
    const double inflation = std::max(1.0, reads[p] / independent);
    const double variance = wo_.phase_std * wo_.phase_std + (multipath ? (*multipath)[p] : 0.0);
    w[p] = 1.0 / (variance_factor * variance * inflation);
  }
  return w;
}

SegmentEstimate SegmentPoseEstimator::fit_segment() {
  const auto t0 = std::chrono::steady_clock::now();
  SegmentEstimate est;
  est.t = at(newest()).t;
  const core::Pose2D prediction = at(newest()).world;
  est.pose = prediction;
  est.covariance = cov_;
  est.has_prediction = true;
  est.prediction = prediction;
  est.prediction_covariance = cov_;
  const std::size_t first = window_start(segment_start_, wo_.length_m);
  const auto finish = [&](SegmentEstimate& e) -> SegmentEstimate& {
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++counts_.segments;
    if (e.accepted) {
      ++counts_.accepted;
    } else {
      ++counts_.rejected[e.reason];
    }
    return e;
  };

  std::vector<char> skip(refs_.size(), 0);
  Stretch st;
  PoseFit f;
  for (int round = 0;; ++round) {
    st = build(first, segment_start_, skip);
    if (st.moving == 0 || st.moving < so_.min_reads) {
      est.reason = "too few reference reads in the segment";
      push_anchor();
      return finish(est);
    }
    if (st.tags < so_.min_tags) {
      est.reason = "too few reference tags in the window";
      push_anchor();
      return finish(est);
    }
    // A prediction metres unsure (an aisle without references behind it):
    // a fit from it can fall into a wrong minimum that the gate, as wide,
    // accepts; the search over its k-sigma ellipse finds the right one, or
    // says that the phases cannot tell yet.
    if (round == 0 && so_.search_std_m > 0 && position_std(cov_) > so_.search_std_m) {
      const double travel = at(newest()).travel;
      est.reason = "prediction too unsure to fit from";
      if (travel - wide_search_travel_ >= go_.retry_m) {
        auto g = try_global(Search::kWide);
        if (g && g->accepted) {
          wide_search_travel_ = -1e300;
          return *g;
        }
        wide_search_travel_ = travel;
        // No pose of the prediction's ellipse explains the phases: a
        // contradiction, as a residual too large is (a wrong earlier fix
        // must end lost, and searched for globally, not refused forever:
        // warehouse_crowd seed 5, 24 m off at the end without this).
        if (g && g->n_reads > 0 && g->hypotheses > 0 && g->solutions == 0 && doubt()) return finish(est);
      }
      push_anchor();
      return finish(est);
    }
    f = fit_pose(st.reads, st.n_pieces, prediction, so_.fit, st.travel);
    // At most one tag per fit, and only while three remain: with fewer,
    // leaving tags out lets any pose fit.
    if (round >= 1 || st.tags < std::max(3u, so_.min_tags + 1)) break;
    // A tag whose phases the best pose cannot explain (moved since its
    // survey, a strong reflection) is left out rather than allowed to pull.
    const std::vector<double> res = pose_residuals(st.reads, st.n_pieces, f.pose);
    std::vector<double> sum(refs_.size(), 0.0);
    std::vector<std::size_t> n(refs_.size(), 0);
    for (std::size_t i = 0; i < res.size(); ++i) sum[st.reference[i]] += res[i] * res[i], n[st.reference[i]]++;
    int worst = -1;
    double worst_rms = so_.max_tag_residual;
    for (std::size_t r = 0; r < refs_.size(); ++r)
      if (n[r] && std::sqrt(sum[r] / n[r]) > worst_rms) worst = static_cast<int>(r), worst_rms = std::sqrt(sum[r] / n[r]);
    if (worst < 0) break;
    skip[worst] = 1;
    ++counts_.tags_left_out;
    est.reason += (est.reason.empty() ? "" : "; ") + ("tag " + refs_.epc(worst) + " left out");
  }
  est.rms = f.rms;
  est.n_reads = st.reads.size();
  est.n_tags = st.tags;
  const auto quality = [&](const PoseFit& fit) -> std::string {
    if (!(fit.rms <= so_.max_residual)) return "phase residual too large";
    if (!(position_std(fit.covariance) <= so_.max_position_std)) return "position std too large";
    if (!(std::sqrt(std::max(fit.covariance(2, 2), 0.0)) <= so_.max_yaw_std)) return "heading std too large";
    return {};
  };
  const bool joint = wo_.refit == "joint";
  const std::string q = quality(f);
  // In the joint window a weakly determined segment still counts: the
  // odometry to its neighbours carries it. A bad residual never does.
  if (!q.empty() && !(joint && q != "phase residual too large")) {
    est.reason = q;
    // Phases the estimate cannot explain: bad data, or a wrong fix. A
    // streak of them sends the global start looking (cheap when it fails).
    if (q == "phase residual too large" && doubt()) return finish(est);
    push_anchor();
    return finish(est);
  }
  // Too little information of its own ([segment] min_information): no
  // estimate, and no evidence either way, so the doubts stay as they are.
  // Its residual had its say above, so that phases contradicting a wrong
  // track still count towards lost (a wrong global fix 3 m off places the
  // antenna far from the tags it reads, which leaves the segment little
  // information at that pose: refused before the fit, such segments hid
  // the contradiction, corridor_long seed 3: 131 of them, never lost, 18 m
  // off at the end). Whether it agrees with the prediction says nothing:
  // its weak direction is free, and agreeing with the dead reckoning there
  // is what a segment that says nothing does (counted as agreeing, they
  // cancelled the doubts that a wrong track's residuals raised).
  const bool informative = !(so_.min_information > 0) || [&] {
    std::vector<double> offset_variance(st.n_pieces);
    for (std::size_t p = 0; p < st.n_pieces; ++p) offset_variance[p] = window_offset_variance(st.window[p], wo_.phase_std, so_);
    const Eigen::Matrix3d info =
        moving_information(st.reads, st.n_pieces, prediction, wo_.phase_std, so_.fit.read_correlation_m, &offset_variance);
    return information_over_odometry(info, std::max(wo_.length_m, so_.length_m), prediction.yaw, so_) >= so_.min_information;
  }();
  if (!informative) {
    est.reason = "too little information in the segment's reads";
    push_anchor();
    return finish(est);
  }
  const Eigen::Vector3d d(f.pose.x - prediction.x, f.pose.y - prediction.y, core::wrap_to_pi(f.pose.yaw - prediction.yaw));
  const Eigen::Matrix3d S = cov_ + f.covariance;
  if (!(d.dot(S.ldlt().solve(d)) <= so_.gate_chi2)) {
    est.reason = "inconsistent with the odometry (gate)";
    if (!doubt()) push_anchor();
    return finish(est);
  }
  if (doubts_ > 0) --doubts_;
  if (joint) {
    push_anchor();
    if (!smooth(q.empty() ? f.pose : prediction, est, skip)) return finish(est);
    est.accepted = true;
    return finish(est);
  }
  move_rigidly(segment_start_ + 1, newest(), prediction, f.pose);
  PoseFit final_fit = f;
  if (wo_.refit == "rigid" && first < segment_start_) {
    const Stretch all = build(first, first, skip);
    const PoseFit r = fit_pose(all.reads, all.n_pieces, f.pose, so_.fit, all.travel);
    if (quality(r).empty()) {
      move_rigidly(first, newest(), f.pose, r.pose);
      final_fit = r;
      est.n_reads = all.reads.size();
    }
  }
  cov_ = final_fit.covariance;
  est.pose = final_fit.pose;
  est.covariance = final_fit.covariance;
  est.rms = final_fit.rms;
  est.accepted = true;
  return finish(est);
}

bool SegmentPoseEstimator::doubt() {
  // A leaky count of segments whose phases contradict the estimate: when
  // they outweigh the agreeing ones by lost_after, the estimate is lost and
  // the global start takes over on the latest path.
  if (++doubts_ < so_.lost_after) return false;
  tracking_ = false;
  travel_scale_ = 1.0;  // nothing known of the slip any more
  travel_scale_std_ = 0.0;
  relocalizing_ = true;
  relocal_failures_ = 0;
  search_start_ = window_start(newest(), go_.max_travel_m);
  last_attempt_travel_ = -1e300;
  retry_m_ = go_.retry_m;
  if (suspected_) {
    // Lost while a check was due (another sensor saw a kidnap, suspect()):
    // the search that check would have made, global on the path since the
    // suspicion, rather than one around the dead-reckoned pose, which a
    // kidnap defeats (lab_kidnap seed 8 with odometry_covariance =
    // propagated: the phases gave up 0.6 s before the check was due, and
    // three local searches cost 15 s).
    relocalizing_ = false;
    search_start_ = std::max(search_start_, suspect_start_);
    suspected_ = false;
  }
  doubts_ = 0;
  ++counts_.lost;
  anchors_.clear();
  anchor_cov_.clear();
  return true;
}

void SegmentPoseEstimator::start_anchors(std::size_t first) {
  anchors_.clear();
  anchor_cov_.clear();
  // Anchors every segment length along the path already placed, so that
  // the joint window has its previous segments at once.
  std::size_t last = first;
  anchors_.push_back(first);
  for (std::size_t s = first + 1; s <= newest(); ++s)
    if (at(s).travel - at(last).travel >= so_.length_m || s == newest()) {
      if (s != anchors_.back()) anchors_.push_back(s);
      last = s;
    }
  anchor_cov_.assign(anchors_.size(), cov_);
  prior_pose_ = at(anchors_.front()).world;
  prior_cov_ = cov_;
}

void SegmentPoseEstimator::push_anchor() {
  if (anchors_.empty() || anchors_.back() != newest()) {
    anchors_.push_back(newest());
    anchor_cov_.push_back(cov_);
  }
  // Keep the anchors of the window: the oldest at or before its start.
  const double limit = at(newest()).travel - wo_.length_m;
  while (anchors_.size() > 2 && at(anchors_[1]).travel <= limit) {
    anchors_.pop_front();
    anchor_cov_.pop_front();
    // The new oldest keeps what the last solve knew of it as its prior.
    prior_pose_ = at(anchors_.front()).world;
    prior_cov_ = anchor_cov_.front();
  }
}

Eigen::Matrix3d SegmentPoseEstimator::odometry_information(std::size_t from, std::size_t to) const {
  const double ds = std::max(at(to).travel - at(from).travel, 1e-3);
  if (wo_.odometry_covariance == "diagonal") {
    const double vxy = so_.odometry_std_xy * so_.odometry_std_xy * ds, vyaw = so_.odometry_std_yaw * so_.odometry_std_yaw * ds;
    return Eigen::Vector3d(1 / vxy, 1 / vxy, 1 / vyaw).asDiagonal();
  }
  thread_local std::vector<core::Pose2D> path;
  thread_local std::vector<double> travel;
  path.clear();
  travel.clear();
  for (std::size_t s = from; s <= to; ++s) {
    path.push_back(at(s).odometry);
    travel.push_back(s > from ? at(s).travel - at(s - 1).travel : 0.0);
  }
  const Eigen::Matrix3d P = odometry_increment_covariance(path, travel, {so_.odometry_std_xy, so_.odometry_std_yaw, wo_.odometry_std_lateral});
  // A floor for anchors a sample or two apart (a jump in the odometry): one
  // step's sideways error is its heading error, a rank-deficient pair.
  const double floor = 1e-3 * so_.odometry_std_xy * so_.odometry_std_xy * ds;
  return (P + Eigen::Vector3d(floor, floor, 1e-3 * so_.odometry_std_yaw * so_.odometry_std_yaw * ds).asDiagonal().toDenseMatrix())
      .inverse();
}

bool SegmentPoseEstimator::smooth(const core::Pose2D& current_guess, SegmentEstimate& est, const std::vector<char>& skip) {
  const std::size_t A0 = anchors_.front();
  const Stretch st = build(A0, A0, skip);
  WindowProblem pb;
  const std::size_t M = anchors_.size();
  for (std::size_t j = 0; j < M; ++j) pb.poses.push_back(at(anchors_[j]).world);
  pb.poses.back() = current_guess;
  pb.odometry.resize(M);
  pb.odometry_information.resize(M);
  for (std::size_t j = 1; j < M; ++j) {
    pb.odometry[j] = core::relative(at(anchors_[j]).odometry, at(anchors_[j - 1]).odometry);
    pb.odometry_information[j] = odometry_information(anchors_[j - 1], anchors_[j]);
  }
  pb.prior = prior_pose_;
  {
    // The prior's information, safe for a rank-deficient covariance (a
    // filter's cloud handed over by reanchor).
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (prior_cov_ + prior_cov_.transpose()));
    const Eigen::Vector3d ev = eig.eigenvalues().cwiseMax(1e-8);
    pb.prior_information = eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  }
  // Each read hangs off the anchor that ends its segment, by the odometry.
  std::vector<int> piece_reads(st.n_pieces, 0);
  for (std::size_t i = 0; i < st.reads.size(); ++i) {
    const auto& r = reads_[st.placed[i]];
    std::size_t j = 1;
    while (j < M && anchors_[j] < r.sample + 1) ++j;
    if (j >= M) continue;
    const core::Pose2D& o0 = at(r.sample).odometry;
    const core::Pose2D step = core::relative(at(r.sample + 1).odometry, o0);
    const core::Pose2D odo = core::compose(o0, {r.frac * step.x, r.frac * step.y, r.frac * step.yaw});
    const auto& m = mounts_[r.antenna];
    const core::Pose2D from_anchor = core::relative(odo, at(anchors_[j]).odometry);
    const core::Pose2D a = core::compose(from_anchor, {m.x, m.y, m.yaw});
    PoseFitRead f = st.reads[i];
    f.moves = true;
    f.antenna = {a.x, a.y};
    pb.reads.push_back(f);
    pb.read_travel.emplace_back(from_anchor.x, from_anchor.y);
    pb.segment.push_back(static_cast<int>(j));
    piece_reads[f.piece]++;
  }
  pb.n_pieces = st.n_pieces;
  std::vector<double> multipath = st.multipath_variance;
  double window_multipath = 0.0;
  if (wo_.rssi_multipath) {
    double reads = 0.0, sum = 0.0;
    for (std::size_t p = 0; p < st.n_pieces; ++p) reads += piece_reads[p], sum += piece_reads[p] * multipath[p];
    window_multipath = reads > 0 ? sum / reads : 0.0;
  }
  if (wo_.rssi_multipath && wo_.rssi_multipath_scope == "window") std::fill(multipath.begin(), multipath.end(), window_multipath);
  pb.piece_weight = piece_weights(piece_reads, st.travel, wo_.multipath_correlation_m, &multipath, phase_variance_factor_);
  pb.odometry_huber = wo_.odometry_huber;
  pb.travel_scale_std = wo_.travel_scale_std;
  pb.travel_scale_min_chi2 = wo_.travel_scale_min_chi2;
  pb.variance_components = wo_.phase_variance == "odometry";
  WindowSolution sol = smooth_window(pb);
  // A wheel slip makes the robot cover less than its wheels say, or a
  // little more (a skid), never half or twice as much for a window: a
  // scale beyond that is a badly conditioned window, and later samples
  // would be dead-reckoned with it (a negative one backwards).
  constexpr double kMinPlausibleScale = 0.5, kMaxPlausibleScale = 2.0;
  const bool implausible_scale =
      sol.travel_scale_std > 0 && !(sol.travel_scale >= kMinPlausibleScale && sol.travel_scale <= kMaxPlausibleScale);
  if (implausible_scale || (sol.travel_scale_std > 0 && sol.rms > 2 * wo_.phase_std)) {
    // A slip leaves phases that fit as well as ever once the travel is
    // scaled; an RMS still twice the noise the reads weigh with (hundreds
    // of reads: far beyond chance) is something else (a kidnap, a moved
    // tag), which the scale would only hide from the residual test.
    pb.travel_scale_std = 0.0;
    sol = smooth_window(pb);
  }
  const Eigen::Matrix3d cov = sol.covariance.bottomRightCorner<3, 3>();
  est.rms = sol.rms;
  est.n_reads = pb.reads.size();
  if (!(sol.rms <= so_.max_residual)) {
    est.reason = "window: phase residual too large";
    return false;
  }
  if (!(position_std(cov) <= so_.max_position_std)) {
    est.reason = "window: position std too large";
    return false;
  }
  // Place every sample from its segment's anchor by the odometry (its
  // travel scaled); those before the window follow its oldest anchor rigidly.
  const core::Pose2D old0 = at(A0).world;
  for (std::size_t s = base_; s < A0; ++s) at(s).world = core::compose(sol.poses[0], core::relative(at(s).world, old0));
  std::size_t j = 0;
  for (std::size_t s = A0; s <= newest(); ++s) {
    while (anchors_[j] < s) ++j;
    at(s).world = core::compose(sol.poses[j], scale_travel(core::relative(at(s).odometry, at(anchors_[j]).odometry), sol.travel_scale));
  }
  if (wo_.phase_variance == "odometry") pool_phase_variance(sol, at(newest()).travel);
  for (std::size_t k = 0; k < M; ++k) anchor_cov_[k] = sol.covariance.block<3, 3>(3 * k, 3 * k);
  cov_ = cov;
  travel_scale_ = sol.travel_scale;
  travel_scale_std_ = sol.travel_scale_std;
  window_multipath_variance_ = window_multipath;
  scaled_path_.setZero();
  counts_.travel_scaled += sol.travel_scale_std > 0;
  est.pose = sol.poses.back();
  est.covariance = cov;
  est.travel_scale = sol.travel_scale;
  est.travel_scale_std = sol.travel_scale_std;
  return true;
}

void SegmentPoseEstimator::pool_phase_variance(const WindowSolution& sol, double travel) {
  // Helmert's equation of the odometry group, E[chi2_o] = r_o + (f - 1) c,
  // pooled over windows as sums (each window's f weighs by its coupling c,
  // the ratio of sums: a window whose odometry hardly sees its phases says
  // little), scaled by the factor the window was solved with, so that the
  // pool estimates the factor over phase_std^2 itself. Windows overlap, so
  // the pool is a running one over the horizon's travel rather than a sum.
  const double forget = std::exp(-std::max(travel - phase_factor_travel_, 0.0) / wo_.phase_variance_horizon_m);
  phase_factor_travel_ = travel;
  phase_factor_num_ *= forget;
  phase_factor_den_ *= forget;
  if (sol.odometry_phase_coupling > 0) {
    phase_factor_num_ += phase_variance_factor_ * (sol.odometry_chi2 - sol.odometry_redundancy + sol.odometry_phase_coupling);
    phase_factor_den_ += sol.odometry_phase_coupling;
  }
  if (!(phase_factor_den_ > 0)) return;
  // No phase error spreads more than a uniform one: pi / sqrt(3).
  const double most = std::max(1.0, M_PI * M_PI / 3.0 / (wo_.phase_std * wo_.phase_std));
  phase_variance_factor_ = std::clamp(phase_factor_num_ / phase_factor_den_, 1.0, most);
  counts_.phase_variance_factor = phase_variance_factor_;
}

std::optional<SegmentEstimate> SegmentPoseEstimator::try_global(Search mode) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool check = mode == Search::kCheck, wide = mode == Search::kWide;
  if (mode == Search::kStart) last_attempt_travel_ = at(newest()).travel;
  ++counts_.global_attempts;
  if (check) ++counts_.checks;
  if (wide) ++counts_.wide_searches;
  const std::size_t from = check ? suspect_start_ : wide ? base_ : search_start_;
  const std::size_t first = std::max(from, window_start(newest(), go_.max_travel_m));
  const Stretch st = build(first, first, {});
  const core::Pose2D anchor = at(newest()).world;

  GlobalStartProblem pb;
  if (relocalizing_ || wide) {
    pb.prior = anchor;  // dead-reckoned since the estimate was lost, or since the last fix
    pb.prior_covariance = cov_;
  }
  pb.reads = st.reads;
  pb.n_pieces = st.n_pieces;
  pb.piece_travel = st.travel;
  {
    std::vector<int> n(st.n_pieces, 0);
    for (const auto& r : st.reads) n[r.piece]++;
    // Neither the RSSI's multipath variance nor the window's correlation
    // length: measured on pieces placed by a hypothesis the first did not
    // separate the hypotheses better (lab_o at rho = 0.99), and the second
    // shrank the margins so that 3 of 10 lab_o starts came one retry later
    // (docs/DESIGN.md, "RFID tracking").
    pb.piece_weight = piece_weights(n, st.travel, so_.fit.read_correlation_m);
  }
  pb.references = refs_.positions();
  pb.mounts = mounts_;
  pb.reads_per_antenna.assign(mounts_.size(), 0);
  // Detection bins along the path, each as long as go_.bin_m of travel.
  std::vector<std::size_t> bin_of(samples_.size(), 0);
  double bin_start = at(first).travel;
  std::size_t bin_first = first;
  const auto close_bin = [&](std::size_t last) {
    DetectionBin b;
    b.robot = core::relative(at((bin_first + last) / 2).world, anchor);
    b.read.assign(mounts_.size(), std::vector<char>(refs_.size(), 0));
    pb.bins.push_back(std::move(b));
  };
  for (std::size_t s = first; s <= newest(); ++s) {
    if (at(s).travel - bin_start >= go_.bin_m && s > bin_first) {
      close_bin(s - 1);
      bin_start = at(s).travel;
      bin_first = s;
    }
    bin_of[s - base_] = pb.bins.size();
  }
  close_bin(newest());
  std::vector<char> seen(refs_.size(), 0);
  for (std::size_t i = 0; i < st.reads.size(); ++i) {
    pb.bins[bin_of[st.sample[i] - base_]].read[st.antenna[i]][st.reference[i]] = 1;
    pb.reads_per_antenna[st.antenna[i]]++;
    seen[st.reference[i]] = 1;
  }
  for (std::size_t r = 0; r < refs_.size(); ++r)
    if (seen[r]) pb.read_references.push_back(r);

  const GlobalStartResult g = solve_global_start(pb, go_, so_.fit, so_.max_residual);
  counts_.last_margin = g.margin;
  SegmentEstimate est;
  est.global = true;
  est.t = at(newest()).t;
  est.margin = g.margin;
  est.hypotheses = g.hypotheses;
  est.solutions = g.solutions;
  est.n_reads = st.reads.size();
  est.n_tags = st.tags;
  est.rms = g.fix.rms;
  est.pose = g.fix.pose;
  est.covariance = g.fix.covariance;
  std::string why = g.reason;
  if (g.found && !(position_std(g.fix.covariance) <= so_.max_position_std)) why = "position std too large";
  est.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!why.empty() || !g.found) {
    est.reason = (check ? "check: " : wide ? "search: " : "global start: ") + why;
    ++counts_.rejected[est.reason];
    return est;
  }
  if (check) {
    const Eigen::Vector3d d(g.fix.pose.x - anchor.x, g.fix.pose.y - anchor.y, core::wrap_to_pi(g.fix.pose.yaw - anchor.yaw));
    if (d.dot((cov_ + g.fix.covariance).ldlt().solve(d)) <= so_.gate_chi2) {
      est.reason = "check: agrees with the track";
      return est;
    }
    // The tags place the robot elsewhere, sharply and unambiguously: the
    // track was lost without the phases having said so yet.
    ++counts_.lost;
    ++counts_.checks_moved;
    est.reason = "check: the track was elsewhere";
  }
  move_rigidly(base_, newest(), anchor, g.fix.pose);
  tracking_ = true;
  travel_scale_ = 1.0;
  travel_scale_std_ = 0.0;
  relocalizing_ = false;
  segment_start_ = newest();
  cov_ = g.fix.covariance;
  start_anchors(first);
  doubts_ = 0;
  fixed_path_.clear();
  for (std::size_t s = first; s <= newest(); ++s) {
    fixed_path_.push_back({at(s).t, at(s).world});
    at(s).placed = true;
  }
  ++counts_.global_fixes;
  if (wide) ++counts_.wide_fixes;
  est.accepted = true;
  return est;
}

void SegmentPoseEstimator::trim() {
  std::size_t keep = tracking_ ? window_start(segment_start_, wo_.length_m) : window_start(newest(), go_.max_travel_m);
  if (tracking_ && wo_.refit == "joint" && !anchors_.empty()) keep = std::min(keep, anchors_.front());
  if (tracking_ && suspected_) keep = std::min(keep, suspect_start_);
  if (!tracking_) search_start_ = std::max(search_start_, keep);
  const std::size_t from = keep > base_ ? keep - 1 : base_;  // one more: reads interpolate from it
  while (base_ < from) {
    if (samples_.front().placed) settled_.push_back({samples_.front().t, samples_.front().world});
    samples_.pop_front();
    ++base_;
  }
  while (!reads_.empty() && reads_.front().sample < base_) reads_.pop_front();
}

std::optional<SegmentEstimate> SegmentPoseEstimator::add_odometry(double t, const core::Pose2D& odometry) {
  if (!samples_.empty() && !(t > samples_.back().t)) return std::nullopt;
  if (samples_.empty()) {
    samples_.push_back({t, odometry, start_.value_or(core::Pose2D{}), 0.0});
    if (start_) {
      tracking_ = true;
      segment_start_ = newest();
      cov_ = Eigen::Vector3d(so_.initial_std_xy * so_.initial_std_xy, so_.initial_std_xy * so_.initial_std_xy,
                             so_.initial_std_yaw * so_.initial_std_yaw)
                 .asDiagonal();
      start_anchors(newest());
    } else {
      search_start_ = newest();
    }
  } else {
    const Sample& prev = samples_.back();
    const core::Pose2D inc = core::relative(odometry, prev.odometry);
    double reach = 0.0;  // the farthest antenna from the robot's centre sets the travel of a turn
    for (const auto& m : mounts_) reach = std::max(reach, std::hypot(m.x, m.y));
    const double ds = std::hypot(inc.x, inc.y) + reach * std::abs(inc.yaw);
    // Dead reckoning with the last window's travel scale (1 unless
    // [window] travel_scale_std: a slip lasts).
    samples_.push_back({t, odometry, core::compose(prev.world, scale_travel(inc, travel_scale_)), prev.travel + ds});
    // Relocalizing too, when the search around the dead-reckoned pose is as
    // wide as its covariance ([global_start] relocal_sigma).
    if (tracking_ || (relocalizing_ && go_.relocal_sigma > 0)) {
      const double c = std::cos(prev.world.yaw), s = std::sin(prev.world.yaw);
      grow_covariance(ds, Eigen::Vector2d(c * inc.x - s * inc.y, s * inc.x + c * inc.y), prev.world, samples_.back().world);
    }
  }
  samples_.back().placed = tracking_;
  place_pending();
  std::optional<SegmentEstimate> out;
  const double travel = samples_.back().travel;
  if (!tracking_) {
    if (travel - at(search_start_).travel >= go_.initial_travel_m && travel - last_attempt_travel_ >= retry_m_) {
      out = try_global();
      // A failed attempt costs every hypothesis: back off (bad data, a
      // stretch without tags) up to the longest path an attempt uses.
      retry_m_ = out && out->accepted ? go_.retry_m : std::min(2.0 * retry_m_, go_.max_travel_m);
      // Not found near the dead-reckoned pose (a wrong earlier fix, a
      // kidnap): after three tries the search is global again.
      if (out && !out->accepted && relocalizing_ && ++relocal_failures_ >= 3) relocalizing_ = false;
    }
  } else if (suspected_ && travel - at(suspect_start_).travel >= go_.initial_travel_m) {
    // One check per suspicion (the segment due now is fitted with the next
    // sample). Nothing sure: the track stays, and the next suspicion starts
    // a fresh path (this one may straddle what went wrong).
    out = try_global(Search::kCheck);
    suspected_ = false;
  } else if (travel - at(segment_start_).travel >= so_.length_m) {
    out = fit_segment();
    if (tracking_) segment_start_ = newest();
  }
  if (!tracking_) suspected_ = false;  // lost: the global start searches anyway
  trim();
  return out;
}

std::vector<core::TimedPose2D> SegmentPoseEstimator::take_settled(bool all) {
  if (all)
    for (const auto& smp : samples_)
      if (smp.placed) settled_.push_back({smp.t, smp.world});
  std::vector<core::TimedPose2D> out;
  out.swap(settled_);
  return out;
}

void SegmentPoseEstimator::suspect() {
  if (!tracking_ || suspected_ || samples_.empty()) return;
  suspected_ = true;
  suspect_start_ = newest();
}

void SegmentPoseEstimator::reanchor(const core::Pose2D& pose, const Eigen::Matrix3d& covariance) {
  if (samples_.empty()) return;
  const core::Pose2D old = at(newest()).world;
  move_rigidly(base_, newest(), old, pose);
  for (auto& smp : samples_) smp.placed = true;
  prior_pose_ = core::compose(pose, core::relative(prior_pose_, old));
  cov_ = covariance;
  scaled_path_.setZero();
  if (!tracking_) {
    tracking_ = true;
    segment_start_ = newest();
    start_anchors(newest());
  }
}

}  // namespace relock::rfid
