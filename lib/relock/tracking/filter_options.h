#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "relock/core/ini_section.h"

namespace relock::tracking {

/// [filter]: the particle filter, its motion model, the lidar likelihood
/// field, the ICP pose model and the lost-and-found recovery.
struct FilterOptions {
  unsigned particles = 500;       // initial / fixed particle count
  bool adaptive = true;           // KLD sampling
  unsigned min_particles = 100;   // KLD bounds
  unsigned max_particles = 5000;
  unsigned global_particles = 5000;   // for a global (unknown) start, around the best seed poses
  unsigned global_seeds = 100;        // best poses of the first scan's likelihood grid
  double global_grid_xy = 0.1;        // m, that grid's spacing
  double global_grid_yaw = 5.0 * M_PI / 180;
  double kld_bin_xy = 0.1;        // m
  double kld_bin_yaw = 5.0 * M_PI / 180;
  double kld_delta = 0.02, kld_epsilon = 0.05;
  std::string resampling = "multinomial";  // multinomial | residual | stratified | systematic (fixed count only)
  std::string motion_model = "gaussian";  // gaussian | thrun (MRPT's defaults for its noise; see docs/BENCHMARKS.md)
  double motion_a1 = 0.05;        // gaussian model: m of xy std per m travelled
  double motion_a2 = 1.75e-5;     // m per deg turned (1 mm per rad: turning in place barely moves the centre)
  double motion_a3 = 2.0;         // deg per m travelled
  double motion_a4 = 0.05;        // deg per deg turned
  double motion_min_std_xy = 0.005, motion_min_std_yaw = 0.1 * M_PI / 180;  // per update
  // Noise that grows with the time between updates, not with the travel:
  // wheel encoders' noise per sample walks the heading and the travel even
  // at rest. Per sqrt(s); 0: off. It belongs to the robot, so the defaults
  // add none; the bundled simulated robots (2 mm per wheel per 50 ms sample,
  // 0.35 m base: 0.0081 rad, 1.4 mm per sample) state theirs in config/*_run.ini
  // (2 deg and 6.3 mm per sqrt(s), the per-update xy floor 2 mm).
  double motion_time_std_yaw = 0.0;  // rad per sqrt(s)
  double motion_time_std_xy = 0.0;   // m per sqrt(s)
  double initial_std_xy = 0.1;    // around a given start
  double initial_std_yaw = 5.0 * M_PI / 180;
  double lf_std_hit = 0.05;       // m, likelihood field
  unsigned lf_decimation = 4;     // every Nth ray
  double lf_max_corr_distance = 0.3;
  bool icp = true;                // ICP scan-to-map pose as an extra observation
  double icp_min_std_xy = 0.02;   // m, floor of the ICP pose's std
  double icp_min_std_yaw = 1.0 * M_PI / 180;
  double icp_min_goodness = 0.8;  // below: the ICP pose is not used
  double icp_max_spread = 0.3;    // m; a wider particle cloud is not refined by ICP
  bool recovery = true;           // inject particles when the fit collapses (AMCL)
  double alpha_slow = 0.001, alpha_fast = 0.1;
  unsigned seed = 1;

  /// The seed of one tracker's own random generator: splitmix64 of `seed`
  /// XOR the 64-bit FNV-1a hash of the tracker's name. Each particle filter
  /// draws from its own generator, so its result does not depend on which
  /// other trackers run (nor on the order they run in), and filters run
  /// concurrently.
  std::uint64_t seed_for(const std::string& tracker) const;

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

}  // namespace relock::tracking
