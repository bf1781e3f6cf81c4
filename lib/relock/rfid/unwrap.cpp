#include "relock/rfid/unwrap.h"

#include <cmath>

#include "relock/core/pose.h"

namespace relock::rfid {

std::vector<double> unwrap_phase(const std::vector<double>& wrapped) {
  std::vector<double> out(wrapped.size());
  double offset = 0.0;
  for (std::size_t i = 0; i < wrapped.size(); ++i) {
    if (i > 0) {
      // A step within (-pi, pi] is its own reduction: no remainder() call.
      const double step = wrapped[i] - wrapped[i - 1];
      if (!(step > -M_PI && step <= M_PI)) offset += core::wrap_to_pi(step) - step;
    }
    out[i] = wrapped[i] + offset;
  }
  return out;
}

namespace {

// Least-squares slope of phase over travel, for index range [a, b).
double slope(const TagReads& r, const PhaseSegment& s, std::size_t a, std::size_t b) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(b - a);
  for (std::size_t i = a; i < b; ++i) {
    const double x = r.samples[s.index[i]].travel, y = s.phase[i];
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double den = n * sxx - sx * sx;
  return den > 1e-15 ? (n * sxy - sx * sy) / den : 0.0;
}

void find_minimum(const TagReads& r, PhaseSegment& s, std::size_t w) {
  if (s.index.size() < 2 * w + 1) return;
  // The lowest point whose left window falls and right window rises.
  double best = 0;
  for (std::size_t i = w; i + w < s.index.size(); ++i) {
    if (s.phase[i] > s.phase[i - 1] || s.phase[i] > s.phase[i + 1]) continue;  // not a local low
    if (slope(r, s, i - w, i + 1) < 0 && slope(r, s, i, i + w + 1) > 0 && (s.minimum < 0 || s.phase[i] < best)) {
      s.minimum = static_cast<long>(i);
      best = s.phase[i];
    }
  }
}

}  // namespace

std::vector<PhaseSegment> segment_phase(const TagReads& reads, const SegmentationOptions& o) {
  std::vector<PhaseSegment> out;
  for (std::size_t l = 0; l < reads.links.size(); ++l) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < reads.samples.size(); ++i)
      if (reads.samples[i].link == static_cast<int>(l)) idx.push_back(i);
    std::size_t start = 0;
    for (std::size_t k = 1; k <= idx.size(); ++k) {
      const bool split = k == idx.size() || [&] {
        const auto &a = reads.samples[idx[k - 1]], &b = reads.samples[idx[k]];
        return b.t - last_read_time(a) > o.max_gap_s || b.travel - a.travel > o.max_gap_m;
      }();
      if (!split) continue;
      if (k - start >= o.min_reads) {
        PhaseSegment s;
        s.link = static_cast<int>(l);
        std::vector<double> wrapped;
        for (std::size_t j = start; j < k; ++j) {
          s.index.push_back(idx[j]);
          wrapped.push_back(reads.samples[idx[j]].theta);
          s.mean_rssi += reads.samples[idx[j]].rssi;
        }
        s.mean_rssi /= static_cast<double>(k - start);
        s.phase = unwrap_phase(wrapped);
        find_minimum(reads, s, o.slope_window);
        out.push_back(std::move(s));
      }
      start = k;
    }
  }
  return out;
}

}  // namespace relock::rfid
