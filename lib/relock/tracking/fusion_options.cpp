#include "relock/tracking/fusion_options.h"

#include <cmath>

#include "relock/core/error.h"

namespace relock::tracking {

void FusionOptions::bind(core::IniSection& s) {
  s.add("gate_chi2", gate_chi2, "Mahalanobis^2 of an RFID segment pose against the filter; above: rejected")
      .add("outlier_weight", outlier_weight, "heavy tail: share of the likelihood a far particle keeps")
      .add("min_std_xy", min_std_xy, "m, floor of a segment pose's position std")
      .add_degrees("min_std_yaw_deg", min_std_yaw, "floor of a segment pose's heading std")
      .add("covariance_scale", covariance_scale, "segment covariances are multiplied by this")
      .add("segment_information", segment_information,
           "increment: each segment weighs with what it adds to the estimator's prediction; channel: with what it "
           "adds to the last pose the filter weighed, carried by the filter's motion model; posterior: with its "
           "whole pose")
      .add("rfid_source", rfid_source,
           "segments: the RFID poses are the segment estimates; filter: the per-read phase filter's, each weighing "
           "with the information gained since the last one weighed")
      .add("filter_pose_at", filter_pose_at,
           "rfid_source = filter: the phase filter's pose is taken at each accepted segment (segments) or at every "
           "update of the fused filter (updates)")
      .add("filter_covariance_scale", filter_covariance_scale,
           "rfid_source = filter: the phase filter's increments weigh with their covariance times this (no min_std floor)")
      .add("rfid_proposal", rfid_proposal,
           "filter_pose_at = updates: the phase filter's pose weighs the moved particles (weights) or moves each "
           "by a Kalman update of its motion prior, weighed by the predictive likelihood (optimal)")
      .add("proposal_motion", proposal_motion,
           "rfid_proposal = optimal: each particle's prior for the phase filter's increment moves by the phase "
           "filter's own prediction since the last update (filter) or by this filter's motion model (model)")
      .add("proposal_kld_bin_xy", proposal_kld_bin_xy,
           "m; rfid_proposal = optimal: the fused filter's KLD bin in place of [filter] kld_bin_xy")
      .add_degrees("proposal_kld_bin_yaw_deg", proposal_kld_bin_yaw,
                   "rfid_proposal = optimal: the fused filter's KLD bin in place of [filter] kld_bin_yaw_deg")
      .add("between_updates", between_updates,
           "between two updates the fused track follows the odometry (odometry) or, with rfid_source = filter, the "
           "phase filter's motion (filter)")
      .add("unmeasured_std_xy", unmeasured_std_xy, "m, an increment's std in a direction the segment did not measure")
      .add_degrees("unmeasured_std_yaw_deg", unmeasured_std_yaw, "an increment's heading std where it measured none")
      .add("anchor_on_filter", anchor_on_filter, "the RFID window is taken from the filter while they agree")
      .add("anchor_max_spread", anchor_max_spread, "m; a wider particle cloud does not anchor the RFID window")
      .add("inject_after", inject_after, "consecutive rejected segment poses after which particles go there")
      .add("inject_fraction", inject_fraction, "share of the particles then replaced")
      .add("inject_shape", inject_shape,
           "cloud: injected particles are the filter's cloud moved onto the RFID pose; gaussian: drawn around it")
      .add("inject_max_std_m", inject_max_std, "only RFID poses this sharp (position std, m) count towards injecting")
      .add("inject_min_fit_ratio", inject_min_fit_ratio,
           "an injection where the tags disagree needs the last scan to fit their pose (ICP-aligned) at least this "
           "share as well as the filter's mean (likelihood field, geometric mean per ray; 0: not asked)")
      .add("max_wait_s", max_wait_s, "a segment pose waits at most this for a scan, then the filter predicts alone")
      .add("suspect_ratio", suspect_ratio,
           "three scans in a row whose fit at the filter's mean is below this share of the recent average make "
           "the RFID estimator check its own track (0: never)")
      .add("suspect_alpha", suspect_alpha, "weight of each scan in that recent average")
      .add("degenerate_std", degenerate_std,
           "m; an ICP pose std above this along its weakest direction: the lidar does not see that direction, "
           "and sharp RFID poses move the cloud along it (0: off)")
      .add("degenerate_odometry_std", degenerate_odometry_std,
           "m per m of travel: the odometry's error along that direction, growing linearly while the lidar is blind to it")
      .add("scan_std_hit", scan_std_hit, "m; the fused filter's likelihood field std (0: [filter] lf_std_hit)")
      .add("scan_independence", scan_independence,
           "travel: each scan's likelihood field and ICP pose weigh by the share of its map error that is new (its "
           "rays' end points' travel since the last update over the map's resolution, at most 1); none: whole")
      .add("seed_std_xy", seed_std_xy, "m, spread of the particles around the RFID global fix")
      .add_degrees("seed_std_yaw_deg", seed_std_yaw, "heading spread around the RFID global fix");
}

void FusionOptions::validate(const std::string& source) const {
  const auto positive = [&](const char* key, double v) { core::require_positive(source, "fusion", key, v); };
  positive("gate_chi2", gate_chi2);
  positive("min_std_xy", min_std_xy);
  positive("min_std_yaw_deg", min_std_yaw);
  positive("covariance_scale", covariance_scale);
  positive("filter_covariance_scale", filter_covariance_scale);
  positive("anchor_max_spread", anchor_max_spread);
  positive("max_wait_s", max_wait_s);
  positive("inject_max_std_m", inject_max_std);
  positive("seed_std_xy", seed_std_xy);
  positive("seed_std_yaw_deg", seed_std_yaw);
  positive("unmeasured_std_xy", unmeasured_std_xy);
  positive("proposal_kld_bin_xy", proposal_kld_bin_xy);
  positive("proposal_kld_bin_yaw_deg", proposal_kld_bin_yaw);
  positive("unmeasured_std_yaw_deg", unmeasured_std_yaw);
  if (inject_shape != "cloud" && inject_shape != "gaussian")
    throw Error(source + ": [fusion] inject_shape must be cloud or gaussian, not '" + inject_shape + "'");
  if (segment_information != "increment" && segment_information != "posterior" && segment_information != "channel")
    throw Error(source + ": [fusion] segment_information must be channel, increment or posterior, not '" + segment_information +
                "'");
  if (rfid_source != "segments" && rfid_source != "filter")
    throw Error(source + ": [fusion] rfid_source must be segments or filter, not '" + rfid_source + "'");
  if (filter_pose_at != "segments" && filter_pose_at != "updates")
    throw Error(source + ": [fusion] filter_pose_at must be segments or updates, not '" + filter_pose_at + "'");
  if (rfid_proposal != "weights" && rfid_proposal != "optimal")
    throw Error(source + ": [fusion] rfid_proposal must be weights or optimal, not '" + rfid_proposal + "'");
  if (proposal_motion != "filter" && proposal_motion != "model")
    throw Error(source + ": [fusion] proposal_motion must be filter or model, not '" + proposal_motion + "'");
  if (scan_independence != "travel" && scan_independence != "none")
    throw Error(source + ": [fusion] scan_independence must be travel or none, not '" + scan_independence + "'");
  if (between_updates != "odometry" && between_updates != "filter")
    throw Error(source + ": [fusion] between_updates must be odometry or filter, not '" + between_updates + "'");
  // Keys that act only in another key's mode are refused off their
  // defaults outside it: a run that names one would otherwise be the run
  // without it, unsaid. At their defaults they simply do not act (the
  // defaults are the phase filter's mode, and a run that sets rfid_source =
  // segments alone must not have to unset four keys).
  const FusionOptions defaults;
  if (rfid_source != "filter" && filter_pose_at != defaults.filter_pose_at)
    throw Error(source + ": [fusion] filter_pose_at = " + filter_pose_at + " needs rfid_source = filter");
  if (rfid_source == "filter" && segment_information == "increment")
    throw Error(source + ": [fusion] segment_information = increment needs rfid_source = segments (the phase filter's "
                         "poses weigh their own increment)");
  const auto set = [](double v, double d) { return std::abs(v - d) > 1e-9 * d; };  // a config.ini's round trip is no setting
  if (!optimal_proposal() &&
      (proposal_motion != defaults.proposal_motion || set(proposal_kld_bin_xy, defaults.proposal_kld_bin_xy) ||
       set(proposal_kld_bin_yaw, defaults.proposal_kld_bin_yaw)))
    throw Error(source + ": [fusion] proposal_motion and proposal_kld_bin_* act only with the optimal proposal: "
                         "rfid_proposal = optimal, rfid_source = filter, filter_pose_at = updates, segment_information "
                         "other than channel");
  if (!(outlier_weight > 0 && outlier_weight < 1)) throw Error(source + ": [fusion] outlier_weight must be in (0, 1)");
  if (!(inject_fraction > 0 && inject_fraction <= 1)) throw Error(source + ": [fusion] inject_fraction must be in (0, 1]");
  if (!(suspect_ratio >= 0 && suspect_ratio < 1)) throw Error(source + ": [fusion] suspect_ratio must be in [0, 1)");
  if (!(suspect_alpha > 0 && suspect_alpha <= 1)) throw Error(source + ": [fusion] suspect_alpha must be in (0, 1]");
  if (!(degenerate_std >= 0)) throw Error(source + ": [fusion] degenerate_std must be >= 0");
  positive("degenerate_odometry_std", degenerate_odometry_std);
  if (!(inject_min_fit_ratio >= 0 && inject_min_fit_ratio <= 1))
    throw Error(source + ": [fusion] inject_min_fit_ratio must be in [0, 1]");
  if (!(scan_std_hit >= 0)) throw Error(source + ": [fusion] scan_std_hit must be >= 0");
  if (inject_after < 1) throw Error(source + ": [fusion] inject_after must be >= 1");
}

}  // namespace relock::tracking
