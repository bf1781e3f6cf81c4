#pragma once

#include <Eigen/Core>
#include <vector>

namespace relock::rfid {

/// One read of a phase piece, for multipath_phase_variance: what the reader
/// reported and where the antenna was.
struct RssiSample {
  double rssi_db = 0.0;
  double distance_m = 1.0;   // antenna to tag
  double off_boresight = 0.0;  // rad, the tag's bearing from the antenna's boresight

  /// A read of `rssi_db` by an antenna at `antenna` (map, z its height)
  /// facing `boresight` (rad) of the tag at `tag`.
  static RssiSample at(double rssi_db, const Eigen::Vector3d& antenna, double boresight, const Eigen::Vector3d& tag);
};

/// The multipath phase variance (rad^2) of one link along a stretch of
/// path, measured from its RSSI. Multipath multiplies the line-of-sight
/// channel by g = 1 + sum_k a_k e^{i delta_k}, and the reader sees ln g^2
/// (the round trip): its real part as the RSSI, 20 log10 |g|^2 dB, its
/// imaginary part as the phase error, 2 arg g. For reflections of random
/// phase and sum a_k < 1, ln(1 + z) is analytic in the unit disc, so both
/// parts have the same variance (for one reflector a^2/2 + a^4/8 + ...
/// each). The RSSI's spread over the stretch, less what the free-space path
/// loss (40 log10 d for a backscatter link) and a parabolic beam (two-way
/// 2 x -12 (angle / beam width)^2 dB) explain, less `noise_db`^2 of spread
/// that is not multipath (shadowing, the reader's RSSI noise), is that
/// variance in dB^2. Fewer than 3 reads: 0 (nothing measured).
double multipath_phase_variance(const std::vector<RssiSample>& reads, double beam_width, double noise_db);

}  // namespace relock::rfid
