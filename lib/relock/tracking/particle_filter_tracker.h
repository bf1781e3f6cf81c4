#pragma once

#include <memory>
#include <optional>

#include "relock/core/tag.h"
#include "relock/lidar/scan_map_agreement.h"
#include "relock/tracking/filter_options.h"
#include "relock/tracking/fusion_options.h"
#include "relock/tracking/rfid_tracker.h"
#include "relock/tracking/tracker.h"

namespace mrpt::maps {
class COccupancyGridMap2D;
}

namespace relock::tracking {

/// The RFID side of fused tracking: the site's tags and the antennas (may
/// be empty when the recording carries them), the segment estimator's
/// options and how the filter takes its poses.
struct RfidFusion {
  core::TagMap tags;
  core::AntennaMounts mounts;
  RfidTrackingOptions rfid;
  FusionOptions fusion;
};

/// What the fused filter did with the RFID segment poses.
struct FusionCounts {
  std::size_t used = 0;            // weighed the particles
  std::size_t down_weighted = 0;   // of those, beyond the 95 % ellipse of the filter: the heavy tail held them
  std::size_t rejected_gate = 0;   // beyond the gate: not used
  std::size_t injected = 0;        // particles put where the tags say (lidar collapse or persistent disagreement)
  std::size_t refused_by_lidar = 0;  // injections the last scan refused (inject_min_fit_ratio)
  std::size_t moved_along_blind_axis = 0;  // moved the cloud along a direction the lidar does not see (degenerate_std)
  bool seeded_from_rfid = false;   // a global start seeded from the RFID fix
};

/// Lidar tracking: MRPT's CMonteCarloLocalization2D in a CParticleFilter on
/// the occupancy grid (KLD sampling, the chosen resampling scheme and motion
/// model, the grid's likelihood field), with MRPT's CICP scan-to-map pose as
/// a further observation (PoseMeasurementModel) in tandem. One update per
/// scan, the odometry since the last one as the motion; between scans the
/// estimate follows the odometry. A collapsing scan fit injects particles
/// over the free space (AMCL's alpha_slow / alpha_fast).
///
/// With `rfid` (fused tracking) the RFID segment estimator runs inside:
/// each accepted segment pose is carried to the filter's next update by the
/// odometry, gated against the filter and weighed with a heavy tail
/// (RobustPoseMeasurementModel); without scans for max_wait_s the filter
/// predicts alone to take it (with `rfid_source = filter` the per-read
/// phase filter's pose instead, weighing what it gained since the last one
/// weighed). A global start seeds from the RFID fix, then
/// the scans weigh. Lost and found injects around the RFID pose rather than
/// over the free space, and so do inject_after consecutive rejected RFID
/// poses. Scans that stop fitting where the filter is (a kidnap) make the
/// estimator check its own track with a global search on the path from
/// there; a relocalized estimator's fix injects at once. While they agree,
/// the estimator takes its window from the filter.
class ParticleFilterTracker : public Tracker {
 public:
  /// `start`: the initial pose, or nullopt for a global start.
  ParticleFilterTracker(std::string name, std::shared_ptr<const mrpt::maps::COccupancyGridMap2D> grid,
                        const FilterOptions& options, std::optional<core::Pose2D> start,
                        std::optional<RfidFusion> rfid = std::nullopt);
  ~ParticleFilterTracker() override;
  std::string name() const override { return name_; }
  void process(const io::RawlogEvent& event) override;
  const core::Trajectory& trajectory() const override;
  const TrackerReport& report() const override;
  /// Particles now (for tests and pictures).
  std::size_t particle_count() const;
  /// Fused tracking only (else nullptr): the RFID poses' fate, the estimator's counts.
  const FusionCounts* fusion_counts() const;
  const rfid::EstimatorCounts* rfid_counts() const;
  /// How the scans agreed with the map from the filter's estimate after
  /// each update (cells seen through in at least `min_scans` scans persist).
  lidar::ScanMapSummary scan_map(unsigned min_scans) const;

 private:
  struct Impl;
  std::string name_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace relock::tracking
