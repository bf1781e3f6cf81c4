#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <deque>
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

/// One link's phase residuals along its antenna's own travel, over the last
/// `window_m` of it: how much its reads err beyond what a filter predicted
/// of them, and over how much travel that error stays alike. Why from the
/// residuals of the link's own sequence: a reflection's error belongs to
/// one link (tag, antenna, channel) and turns with that antenna's travel
/// (once per lambda / |u_image - u_tag|), while the pose's error is shared
/// by every link and the read's own noise is white; RSSI may say nothing of
/// it (a reader without one, or one that overstates it).
class LinkResiduals {
 public:
  explicit LinkResiduals(double window_m = 1.0) : window_m_(window_m) {}

  /// A residual `r` (rad) at `travel` (m, the antenna's own, not decreasing)
  /// whose variance, the read's own error left out, is predicted to be
  /// `predicted` (rad^2: what the pose's and the offset's uncertainty give).
  void add(double travel, double r, double predicted = 0.0);
  std::size_t size() const { return samples_.size(); }
  /// The travel the residuals span.
  double span_m() const { return samples_.empty() ? 0.0 : samples_.back().travel - samples_.front().travel; }
  /// The reads' own error variance: the mean of r^2 less its predicted part
  /// (an unbiased estimate; it may come out negative). 0 without reads.
  double error_variance() const;
  /// The error's correlation length along the travel: the residuals'
  /// autocovariance (about their mean) at lags `lag_m` and 2 `lag_m`, taken
  /// as an exponential c(h) = s^2 exp(-h / l), l = lag_m / ln(c(lag) /
  /// c(2 lag)); white noise adds to c(0) only, so it does not bias l. 0 when
  /// c(lag) is within twice the scatter white residuals give it (c(0) /
  /// sqrt(pairs)), or with fewer than 3 pairs at either lag; `window_m`
  /// when c shows no decay; at most `lag_m` when c(2 lag) is within that
  /// floor (decayed within two lags).
  double correlation_m(double lag_m) const;

 private:
  struct Sample {
    double travel, r, predicted;
  };
  double autocovariance(double lag_m, double mean, std::size_t& pairs) const;
  double window_m_;
  std::deque<Sample> samples_;
  double sum_r_ = 0.0, sum_excess_ = 0.0;
};

}  // namespace relock::rfid
