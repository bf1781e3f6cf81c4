#include "relock/rfid/multipath.h"

#include <algorithm>
#include <cmath>

#include "relock/core/pose.h"

namespace relock::rfid {

RssiSample RssiSample::at(double rssi_db, const Eigen::Vector3d& antenna, double boresight, const Eigen::Vector3d& tag) {
  return {rssi_db, (antenna - tag).norm(),
          core::wrap_to_pi(std::atan2(tag.y() - antenna.y(), tag.x() - antenna.x()) - boresight)};
}

double multipath_phase_variance(const std::vector<RssiSample>& reads, double beam_width, double noise_db) {
  if (reads.size() < 3) return 0.0;
  double sum = 0.0, sum2 = 0.0;
  for (const auto& r : reads) {
    const double beam_db = -12.0 * std::pow(r.off_boresight / beam_width, 2);
    const double y = r.rssi_db + 40.0 * std::log10(std::max(r.distance_m, 0.05)) - 2.0 * beam_db;
    sum += y, sum2 += y * y;
  }
  const double n = static_cast<double>(reads.size());
  const double var_db = std::max(0.0, (sum2 - sum * sum / n) / (n - 1.0) - noise_db * noise_db);
  const double neper_per_db = std::log(10.0) / 20.0;  // ln |g|^2 per dB of 20 log10 |g|^2
  return var_db * neper_per_db * neper_per_db;
}

}  // namespace relock::rfid
