#include "relock/rfid/fingerprint.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace relock::rfid {

PhaseProfile Fingerprinting::profile(const TagReads& reads) const {
  PhaseProfile p;
  p.reads = raw_read_count(reads);
  std::vector<PhaseSegment> segs = segment_phase(reads, o_.segmentation);
  std::stable_sort(segs.begin(), segs.end(), [&](const PhaseSegment& a, const PhaseSegment& b) {
    return a.link != b.link ? a.link < b.link : reads.samples[a.index[0]].t < reads.samples[b.index[0]].t;
  });
  std::map<std::pair<std::pair<int, long long>, long>, std::pair<double, double>> sums;
  const PhaseSegment* prev = nullptr;
  double shift = 0.0;
  for (const auto& s : segs) {
    if (prev && prev->link == s.link) {
      // Extrapolate the previous segment's end (slope over its last reads).
      const std::size_t n = prev->index.size(), w = std::min<std::size_t>(n - 1, 5);
      const double t_end = reads.samples[prev->index[n - 1]].t, t_w = reads.samples[prev->index[n - 1 - w]].t;
      const double slope = t_end > t_w ? (prev->phase[n - 1] - prev->phase[n - 1 - w]) / (t_end - t_w) : 0.0;
      const double predicted = prev->phase[n - 1] + shift + slope * (reads.samples[s.index[0]].t - t_end);
      shift = s.phase[0] + 2.0 * M_PI * std::round((predicted - s.phase[0]) / (2.0 * M_PI)) - s.phase[0];
    } else {
      shift = 0.0;
    }
    const auto& l = reads.links[s.link];
    const std::pair<int, long long> key{l.port, std::llround(l.freq)};
    for (std::size_t i = 0; i < s.index.size(); ++i) {
      auto& acc = sums[{key, static_cast<long>(std::floor(reads.samples[s.index[i]].t / o_.g))}];
      const double w = reads.samples[s.index[i]].weight;
      acc.first += w * (s.phase[i] + shift);
      acc.second += w;
    }
    prev = &s;
  }
  std::map<std::pair<int, long long>, double> lowest;
  for (const auto& [k, v] : sums) {
    const double mean = v.first / v.second;
    p.frames[k] = mean;
    auto it = lowest.find(k.first);
    if (it == lowest.end() || mean < it->second) lowest[k.first] = mean;
  }
  for (auto& [k, v] : p.frames) v -= lowest[k.first];
  return p;
}

TagEstimate Fingerprinting::locate(const TagReads& target,
                                   const std::vector<std::pair<core::Tag, PhaseProfile>>& references,
                                   std::optional<double> known_height) const {
  TagEstimate est;
  if (!start_estimate(target, o_.min_reads, o_.min_aperture, est)) return est;
  const PhaseProfile mine = profile(target);
  // The distance between two profiles: the time shift that best aligns them
  // (the RMS of their mean-removed difference over common frames is least),
  // refined between frames by a parabola. Tags side by side along the path
  // are read with the same phase history shifted in time, so the shift
  // measures how far apart they are, and inverse-distance weights then
  // interpolate between the references that bracket the target.
  const auto rms_at = [&](const PhaseProfile& ref, long shift, std::size_t& common) {
    std::map<std::pair<int, long long>, std::array<double, 3>> acc;  // n, sum d, sum d^2
    common = 0;
    for (const auto& [key, value] : mine.frames) {
      const auto it = ref.frames.find({key.first, key.second + shift});
      if (it == ref.frames.end()) continue;
      const double diff = value - it->second;
      auto& a = acc[key.first];
      a[0] += 1, a[1] += diff, a[2] += diff * diff;
      ++common;
    }
    double sum = 0.0;
    for (const auto& [link, a] : acc) sum += a[2] - a[1] * a[1] / a[0];
    return common >= o_.min_common ? std::sqrt(sum / common) : std::numeric_limits<double>::infinity();
  };
  std::vector<std::pair<double, const core::Tag*>> near;
  for (const auto& [tag, prof] : references) {
    if (tag.epc == target.epc || !tag.has_xy()) continue;
    std::vector<double> rms(2 * o_.max_shift + 1);
    long best = -1;
    for (long k = 0; k < static_cast<long>(rms.size()); ++k) {
      std::size_t common = 0;
      rms[k] = rms_at(prof, k - static_cast<long>(o_.max_shift), common);
      if (std::isfinite(rms[k]) && (best < 0 || rms[k] < rms[best])) best = k;
    }
    if (best < 0 || !(rms[best] <= o_.max_rms)) continue;
    double frac = 0.0;
    if (best > 0 && best + 1 < static_cast<long>(rms.size()) && std::isfinite(rms[best - 1]) &&
        std::isfinite(rms[best + 1])) {
      const double den = rms[best - 1] - 2 * rms[best] + rms[best + 1];
      if (den > 0) frac = 0.5 * (rms[best - 1] - rms[best + 1]) / den;
    }
    const double shift_s = (best - static_cast<long>(o_.max_shift) + frac) * o_.g;
    near.emplace_back(shift_s, &tag);
  }
  if (near.empty()) {
    est.reason = "no reference tag read in the same time frames with a matching phase history";
    return est;
  }
  // The k nearest by |shift|; with `bracket`, the nearest before and the
  // nearest after the target in time come first, so that the weights
  // interpolate between them rather than average references on one side.
  std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) { return std::abs(a.first) < std::abs(b.first); });
  std::vector<std::pair<double, const core::Tag*>> chosen;
  if (o_.bracket) {
    const auto before = std::find_if(near.begin(), near.end(), [](const auto& n) { return n.first < 0; });
    const auto after = std::find_if(near.begin(), near.end(), [](const auto& n) { return n.first >= 0; });
    if (before != near.end() && after != near.end()) chosen = {*before, *after};
  }
  for (const auto& n : near)
    if (chosen.size() < o_.k && std::find(chosen.begin(), chosen.end(), n) == chosen.end()) chosen.push_back(n);
  near = chosen;
  double wsum = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (const auto& [d, tag] : near) {
    const double w = 1.0 / std::pow(std::abs(d) + 1e-3, o_.v);
    p += w * Eigen::Vector3d(*tag->x, *tag->y, tag->z.value_or(0.0));
    wsum += w;
  }
  est.position = p / wsum;
  if (known_height) est.position.z() = *known_height;
  est.residual_rms = near.front().first;
  est.status = TagStatus::kLocated;
  return est;
}

}  // namespace relock::rfid
