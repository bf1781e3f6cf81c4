#include "relock/tracking/filter_options.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "relock/core/error.h"

namespace relock::tracking {

std::uint64_t FilterOptions::seed_for(const std::string& tracker) const {
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a
  for (const unsigned char c : tracker) h = (h ^ c) * 1099511628211ull;
  std::uint64_t z = (static_cast<std::uint64_t>(seed) ^ h) + 0x9e3779b97f4a7c15ull;  // splitmix64
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

void FilterOptions::bind(core::IniSection& s) {
  s.add("particles", particles, "initial / fixed particle count")
      .add("adaptive", adaptive, "KLD-sampling adaptive particle count")
      .add("min_particles", min_particles, "KLD: fewest particles")
      .add("max_particles", max_particles, "KLD: most particles")
      .add("global_particles", global_particles, "particles spread over the free space for a global start")
      .add("global_seeds", global_seeds, "global start: particles start around this many best poses of the first scan")
      .add("global_grid_xy", global_grid_xy, "global start: position spacing of the pose grid, m")
      .add_degrees("global_grid_yaw_deg", global_grid_yaw, "global start: heading spacing of the pose grid")
      .add("kld_bin_xy", kld_bin_xy, "KLD bin size, m")
      .add_degrees("kld_bin_yaw_deg", kld_bin_yaw, "KLD bin size")
      .add("kld_delta", kld_delta, "KLD delta")
      .add("kld_epsilon", kld_epsilon, "KLD epsilon")
      .add("resampling", resampling, "multinomial | residual | stratified | systematic (the last three with adaptive = false)")
      .add("motion_model", motion_model, "gaussian | thrun")
      .add("motion_a1", motion_a1, "gaussian model: m of xy std per m travelled")
      .add("motion_a2", motion_a2, "gaussian model: m of xy std per deg turned")
      .add("motion_a3", motion_a3, "gaussian model: deg of yaw std per m travelled")
      .add("motion_a4", motion_a4, "gaussian model: deg of yaw std per deg turned")
      .add("motion_min_std_xy", motion_min_std_xy, "m")
      .add_degrees("motion_min_std_yaw_deg", motion_min_std_yaw, "")
      .add("motion_time_std_xy", motion_time_std_xy,
           "m of xy std per sqrt(s) elapsed between updates (the odometry's travel random walk)")
      .add_degrees("motion_time_std_yaw_deg", motion_time_std_yaw,
                   "heading std per sqrt(s) elapsed between updates (the odometry's heading random walk), deg")
      .add("initial_std_xy", initial_std_xy, "m, spread around a given start pose")
      .add_degrees("initial_std_yaw_deg", initial_std_yaw, "spread around a given start heading")
      .add("lf_std_hit", lf_std_hit, "m, likelihood field: std of a hit")
      .add("lf_decimation", lf_decimation, "likelihood field: every Nth ray")
      .add("lf_max_corr_distance", lf_max_corr_distance, "m, likelihood field: farthest correspondence")
      .add("icp", icp, "ICP scan-to-map pose as an extra observation")
      .add("icp_min_std_xy", icp_min_std_xy, "m, floor of the ICP pose std")
      .add_degrees("icp_min_std_yaw_deg", icp_min_std_yaw, "floor of the ICP heading std")
      .add("icp_min_goodness", icp_min_goodness, "share of matched points below which ICP is ignored")
      .add("icp_max_spread", icp_max_spread, "m; ICP is used once the particles' position std is below this")
      .add("recovery", recovery, "inject particles when the scan fit collapses (AMCL alpha_slow / alpha_fast)")
      .add("alpha_slow", alpha_slow, "recovery: slow average rate")
      .add("alpha_fast", alpha_fast, "recovery: fast average rate")
      .add("seed", seed, "random seed of the filter");
}

void FilterOptions::validate(const std::string& src) const {
  const auto bad = [&](const std::string& key, const std::string& why) {
    throw Error(src + ": [filter] " + key + ": " + why);
  };
  if (particles < 1) bad("particles", "must be at least 1");
  if (min_particles < 1 || max_particles < min_particles) bad("max_particles", "must be >= min_particles >= 1");
  if (!(kld_bin_xy > 0) || !(kld_bin_yaw > 0)) bad("kld_bin_xy", "KLD bins must be positive");
  if (!(kld_delta > 0 && kld_delta < 1) || !(kld_epsilon > 0)) bad("kld_delta", "must be in (0, 1), epsilon > 0");
  const std::vector<std::string> rs{"multinomial", "residual", "stratified", "systematic"};
  if (std::find(rs.begin(), rs.end(), resampling) == rs.end()) bad("resampling", "unknown scheme '" + resampling + "'");
  if (adaptive && resampling != "multinomial")
    bad("resampling", "KLD sampling (adaptive = true) draws multinomially; '" + resampling +
                          "' needs adaptive = false");
  if (motion_model != "gaussian" && motion_model != "thrun") bad("motion_model", "'" + motion_model + "' is neither gaussian nor thrun");
  const std::pair<const char*, double> noises[] = {
      {"motion_a1", motion_a1}, {"motion_a2", motion_a2}, {"motion_a3", motion_a3}, {"motion_a4", motion_a4},
      {"motion_min_std_xy", motion_min_std_xy}, {"motion_min_std_yaw_deg", motion_min_std_yaw},
      {"motion_time_std_xy", motion_time_std_xy}, {"motion_time_std_yaw_deg", motion_time_std_yaw},
      {"initial_std_xy", initial_std_xy}, {"initial_std_yaw_deg", initial_std_yaw}};
  for (const auto& [key, v] : noises)
    if (!(v >= 0)) bad(key, "motion and initial noise must not be negative");
  if (global_seeds < 1 || global_particles < global_seeds) bad("global_particles", "must be >= global_seeds >= 1");
  if (!(global_grid_xy > 0) || !(global_grid_yaw > 0)) bad("global_grid_xy", "grid spacings must be positive");
  if (!(lf_std_hit > 0)) bad("lf_std_hit", "must be positive");
  if (lf_decimation < 1) bad("lf_decimation", "must be at least 1");
  if (!(icp_min_std_xy > 0) || !(icp_min_std_yaw > 0)) bad("icp_min_std_xy", "must be positive");
  if (!(alpha_slow > 0 && alpha_slow < alpha_fast && alpha_fast <= 1)) bad("alpha_slow", "need 0 < alpha_slow < alpha_fast <= 1");
}

}  // namespace relock::tracking
