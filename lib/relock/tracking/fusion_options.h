#pragma once

#include <cmath>
#include <string>

#include "relock/core/ini_section.h"

namespace relock::tracking {

/// [fusion]: how the fused filter takes the RFID segment poses.
struct FusionOptions {
  double gate_chi2 = 16.27;        // Mahalanobis^2 of a segment pose against the filter (3 dof, 99.9 %); above: rejected
  double outlier_weight = 0.05;    // the heavy tail: share of the likelihood kept however far a particle is
  double min_std_xy = 0.03;        // m, floor of a segment pose's std
  double min_std_yaw = 1.5 * M_PI / 180;
  double covariance_scale = 2.0;   // segment covariances are multiplied by this (they are optimistic; docs/BENCHMARKS.md)
  // What weighs the particles: "increment", what each segment adds to the
  // estimator's own prediction (successive segment poses share their window
  // and chain: their whole posteriors are not independent); "channel", what
  // it adds to the RFID information the filter already holds (the last pose
  // it weighed, carried by the odometry and grown by the filter's own motion
  // model, so that where the tags are all there is the filter keeps what the
  // estimator knows); or "posterior", each segment's whole pose (the
  // default: the increment helps lab_desks but hurts warehouse_blind; the
  // channel takes the bundled warehouse_crowd run below the lidar's but
  // makes warehouse_crowd worse over 10 seeds: docs/BENCHMARKS.md
  // "Correlated segment poses" and "The fused filter and the propagated
  // window").
  std::string segment_information = "posterior";
  // What the RFID poses are: "segments", the segment estimates; "filter",
  // the per-read phase filter's pose at each accepted segment's time (the
  // filter [window] output = filtered runs), weighing only the information
  // it gained since the last pose the fused filter weighed: its pose
  // marginal then, carried to now by the odometry alone with the phase
  // filter's own process model, is the prior of the increment (its
  // consecutive poses share their reads; whole, each would count them
  // again). The gate, injections and the global fixes stay with the whole
  // pose and the segments as before. The default since session 9, with
  // the pose at every update and the optimal proposal below: better than
  // the segment poses on every case measured (docs/BENCHMARKS.md
  // "Session 9").
  std::string rfid_source = "filter";
  // When the fused filter takes the phase filter's pose: "segments", at each
  // accepted segment's time (every segment.length_m of travel); "updates",
  // at every update of its own (each scan, or each prediction without one).
  // The phase filter corrects the pose with every read, so between two
  // segments (0.75 s at 0.2 m/s) the fused track would otherwise ride on
  // the odometry while the RFID-only one does not.
  std::string filter_pose_at = "updates";
  // The phase filter's increments weigh with their covariance times this,
  // without the min_std floor (which stays on whole poses and the gate).
  double filter_covariance_scale = 1.0;
  // How the phase filter's pose at an update (filter_pose_at = updates)
  // enters: "weights", it weighs the moved particles; "optimal", each
  // particle is drawn from its motion prior updated by it (the optimal
  // proposal for a Gaussian pose measurement) and weighed by its predictive
  // likelihood. Gaussian motion model only (Thrun's: weights). Acts only
  // where optimal_proposal() holds.
  std::string rfid_proposal = "optimal";
  // The optimal proposal's prior for the phase filter's increment: "filter",
  // each particle moved by the phase filter's own prediction since the last
  // update (its odometry model, travel scale included: the one the
  // increment was taken against); "model", by this filter's motion model
  // ([filter] motion_*). Two models of one odometry in one update make the
  // cloud's heading follow neither (docs/BENCHMARKS.md "The fused filter
  // under the default [filter]").
  std::string proposal_motion = "filter";
  // KLD's bins of the fused filter with rfid_proposal = optimal, in place
  // of [filter] kld_bin_*: its cloud is the phase filter's posterior, a few
  // millimetres and about a degree wide (lab_desks), one [filter] bin.
  double proposal_kld_bin_xy = 0.01;                // m
  double proposal_kld_bin_yaw = 0.5 * M_PI / 180;
  // Between two updates the track follows "odometry", or the phase
  // filter's "filter" motion (rfid_source = filter; its reads correct each
  // odometry sample) while the phase filter is sharp (position std within
  // inject_max_std): where it is lost (warehouse_crowd's aisles without
  // references) its corrections jump between two scans, to 1.9 m, and the
  // track followed them (bundled warehouse_crowd 3.42 cm ATE RMSE against
  // 1.34 with the odometry, 1.22 with the sharpness rule). The default
  // since session 10: riding the odometry for a scan period (its noise
  // there, ~3 mm in 0.2 s on the bundled robots, is the phase filter's
  // whole error) was most of what the fused track lost against the
  // filtered RFID-only one (docs/BENCHMARKS.md "Session 10").
  std::string between_updates = "filter";
  double unmeasured_std_xy = 1.0;  // m: an increment's std where the segment added nothing
  double unmeasured_std_yaw = 30.0 * M_PI / 180;
  bool anchor_on_filter = false;   // the estimator takes its window from the filter while the two agree (the published loop; docs/BENCHMARKS.md)
  double anchor_max_spread = 0.1;  // m; a wider particle cloud does not anchor it
  unsigned inject_after = 2;       // consecutive sharp segment poses beyond the gate: particles injected there
  double inject_fraction = 0.5;    // share of the particles replaced
  // Particles injected where the tags disagree: "cloud", the filter's cloud
  // moved rigidly onto the tags' pose and spread by its covariance; "gaussian",
  // the tags' pose with four times its covariance (the default; cloud measured
  // only together with the increment).
  std::string inject_shape = "gaussian";
  double inject_max_std = 0.05;    // m; only RFID poses this sharp (position std) count towards injecting
  double inject_min_fit_ratio = 0.5;  // the last scan must fit the tags' pose this share as well as the filter's mean (0: not asked)
  double max_wait_s = 0.5;         // a segment pose waits at most this for a scan, then the filter predicts alone
  double suspect_ratio = 0.5;      // 3 scans in a row fitting worse than this share of the recent average: the estimator checks its track (0: never)
  double suspect_alpha = 0.05;     // weight of each scan in that average (about the last 20 scans)
  // The lidar's blind direction (a featureless corridor's axis): where the
  // ICP pose's std along its weakest direction exceeds degenerate_std, the
  // filter's confidence along it comes from the odometry alone, whose error
  // there (wheel slip) is taken to grow by degenerate_odometry_std per m of
  // travel, linearly (a slip is a bias, not a random walk). Sharp RFID
  // poses then move the whole cloud along that direction by the Kalman
  // share of their difference, gated by that growing std (1 dof). 0: off.
  // Measured (docs/BENCHMARKS.md, "Fused tracking"): corridor_long 0.116 ->
  // 0.071 m ATE RMSE over 10 seeds, no case worse; flat for an odometry
  // error of 0.2-0.4 per m (0.1: 0.079 m, 1: 0.080 m).
  double degenerate_std = 0.1;           // m
  double degenerate_odometry_std = 0.2;  // m per m of travel
  // The fused filter's likelihood field std (m; 0: [filter] lf_std_hit).
  // Each scan weighs as if its rays and the scans one after another were
  // independent: a few millimetres per scan, where the lidar's error is a
  // centimetre that the map's same walls repeat scan after scan. Beside
  // the phase filter's millimetre posterior that pulls the fused track to
  // the lidar's bias. 0.1 (one scan then claims about the cells' 1.4 cm)
  // brings lab_desks closer to the filtered RFID-only track but makes
  // corridor_long, lab_o and warehouse_crowd worse: off (docs/BENCHMARKS.md
  // "Session 9").
  double scan_std_hit = 0.0;
  // How much of each scan the fused filter weighs: "travel", the share of
  // its map error that is new, the travel of its rays' end points since the
  // last update (travel plus turn times the median range) over the map's
  // resolution, at most 1; "none", every scan whole (the lidar-only
  // filter's way). docs/BENCHMARKS.md "Session 10".
  std::string scan_independence = "travel";
  double seed_std_xy = 0.15;       // m, particles around the RFID global fix (global start)
  double seed_std_yaw = 8.0 * M_PI / 180;

  /// Whether the phase filter's pose at every update moves the particles
  /// (rfid_proposal = optimal, with the keys it needs): with the defaults,
  /// a run that sets rfid_source = segments, filter_pose_at = segments or
  /// segment_information = channel runs without it, and the keys that act
  /// only with it (proposal_motion, proposal_kld_bin_*) are then refused
  /// off their defaults.
  bool optimal_proposal() const {
    return rfid_proposal == "optimal" && rfid_source == "filter" && filter_pose_at == "updates" &&
           segment_information != "channel";
  }

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

}  // namespace relock::tracking
