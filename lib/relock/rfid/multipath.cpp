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

void LinkResiduals::add(double travel, double r, double predicted) {
  samples_.push_back({travel, r, predicted});
  sum_r_ += r;
  sum_excess_ += r * r - predicted;
  while (samples_.front().travel < travel - window_m_) {
    const Sample& s = samples_.front();
    sum_r_ -= s.r;
    sum_excess_ -= s.r * s.r - s.predicted;
    samples_.pop_front();
  }
}

double LinkResiduals::error_variance() const {
  return samples_.empty() ? 0.0 : sum_excess_ / static_cast<double>(samples_.size());
}

double LinkResiduals::autocovariance(double lag_m, double mean, std::size_t& pairs) const {
  // Each residual with the first one at least lag_m of travel further, if
  // that one is within a quarter lag of it (reads are irregular in travel).
  double sum = 0.0;
  pairs = 0;
  std::size_t j = 0;
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < samples_.size() && samples_[j].travel - samples_[i].travel < lag_m) ++j;
    if (j == samples_.size()) break;
    if (samples_[j].travel - samples_[i].travel > 1.25 * lag_m) continue;
    sum += (samples_[i].r - mean) * (samples_[j].r - mean);
    ++pairs;
  }
  return pairs > 0 ? sum / static_cast<double>(pairs) : 0.0;
}

double LinkResiduals::correlation_m(double lag_m) const {
  if (samples_.size() < 3 || !(lag_m > 0)) return 0.0;
  const double n = static_cast<double>(samples_.size()), mean = sum_r_ / n;
  double c0 = 0.0;
  for (const auto& s : samples_) c0 += (s.r - mean) * (s.r - mean);
  c0 /= n;
  std::size_t n1 = 0, n2 = 0;
  const double c1 = autocovariance(lag_m, mean, n1), c2 = autocovariance(2 * lag_m, mean, n2);
  if (n1 < 3 || n2 < 3) return 0.0;
  // Below twice its scatter for white residuals (c0 / sqrt(pairs)) an
  // autocovariance is not told from none: no correlation at lag_m, or
  // (at 2 lag_m) one that has decayed to that floor at most.
  if (c1 <= 2 * c0 / std::sqrt(static_cast<double>(n1))) return 0.0;
  if (c2 >= c1) return window_m_;
  const double floor2 = 2 * c0 / std::sqrt(static_cast<double>(n2));
  if (c2 > floor2) return std::min(window_m_, lag_m / std::log(c1 / c2));
  // Decayed to the floor within two lags: shorter than about one.
  return c1 > floor2 ? std::min(lag_m, lag_m / std::log(c1 / floor2)) : lag_m;
}

}  // namespace relock::rfid
