#include "relock/rfid/tag_reads.h"

#include <algorithm>
#include <cmath>

#include "relock/core/error.h"
#include "relock/core/pose.h"
#include "relock/rfid/phase_model.h"

namespace relock::rfid {

TagReads make_tag_reads(std::string epc, std::vector<PhaseSample> samples) {
  TagReads out;
  out.epc = std::move(epc);
  const auto earlier = [](const PhaseSample& a, const PhaseSample& b) { return a.t < b.t; };
  // Reads arrive in time order: checking is linear, a merge sort of 10^6
  // samples moves them all ~20 times.
  if (!std::is_sorted(samples.begin(), samples.end(), earlier)) std::stable_sort(samples.begin(), samples.end(), earlier);
  std::vector<Eigen::Vector3d> last;
  std::vector<double> travel;
  for (auto& s : samples) {
    // A read the models cannot use is refused, never fitted.
    if (!(s.theta >= 0.0 && s.theta < 2.0 * M_PI))
      throw Error("tag " + out.epc + ": read at t=" + std::to_string(s.t) + " has phase " + std::to_string(s.theta) +
                  " outside [0, 2*pi)");
    if (!(s.freq > 0.0) || !std::isfinite(s.freq))
      throw Error("tag " + out.epc + ": read at t=" + std::to_string(s.t) + " has frequency " + std::to_string(s.freq) +
                  " Hz, not positive");
    if (!std::isfinite(s.t) || !s.antenna.allFinite())
      throw Error("tag " + out.epc + ": read with a non-finite time or antenna position");
    auto it = std::find_if(out.links.begin(), out.links.end(),
                           [&](const Link& l) { return l.port == s.port && l.freq == s.freq; });
    if (it == out.links.end()) {
      out.links.push_back({s.port, s.freq});
      last.push_back(s.antenna);
      travel.push_back(0.0);
      it = out.links.end() - 1;
    }
    s.link = static_cast<int>(it - out.links.begin());
    travel[s.link] += (s.antenna - last[s.link]).head<2>().norm();
    last[s.link] = s.antenna;
    s.travel = travel[s.link];
  }
  out.samples = std::move(samples);
  return out;
}

namespace {

// The reads of one link gathered into one bin.
struct Bin {
  Eigen::Vector3d antenna = Eigen::Vector3d::Zero();
  double cos_sum = 0, sin_sum = 0, bore_offset = 0, rssi = 0;
  double start_travel = 0, last_t = 0;
  std::size_t n = 0;
  const PhaseSample* first = nullptr;

  void add(const PhaseSample& s) {
    if (n == 0) first = &s, start_travel = s.travel;
    // A sample may already stand for several reads: it counts as many.
    const double m = static_cast<double>(s.n_reads);
    antenna += m * s.antenna;
    cos_sum += m * std::cos(s.theta), sin_sum += m * std::sin(s.theta);
    // The boresights' mean as offsets from the first read's, reduced to
    // (-pi, pi]: within a bin they differ little, and no trigonometry per read.
    double offset = s.boresight - first->boresight;
    if (offset > M_PI || offset <= -M_PI) offset = core::wrap_to_pi(offset);
    bore_offset += m * offset;
    rssi += m * s.rssi;
    last_t = last_read_time(s);
    n += s.n_reads;
  }

  PhaseSample sample(const ReadCompressionOptions& o) const {
    const double m = static_cast<double>(n);
    PhaseSample p = *first;
    p.antenna = antenna / m;
    p.span = last_t - first->t;
    p.theta = wrap_phase(std::atan2(sin_sum, cos_sum));
    // The same boresight throughout (a straight pass) needs no reduction.
    const double bore = first->boresight + bore_offset / m;
    p.boresight = bore > -M_PI && bore <= M_PI ? bore : core::wrap_to_pi(bore);
    p.rssi = rssi / m;
    p.n_reads = n;
    // -2 ln R is the variance of a wrapped normal whose mean resultant
    // length is R; n / (n - 1) undoes the small-sample bias of R.
    const double resultant = std::hypot(cos_sum, sin_sum) / m;
    p.phase_var = n >= 2 ? -2.0 * std::log(std::max(resultant, 1e-12)) * m / (m - 1.0)
                         : o.read_phase_std * o.read_phase_std;
    p.weight = 1.0 / (p.phase_var / m + o.floor_phase_std * o.floor_phase_std);
    return p;
  }
};

}  // namespace

TagReads compress_reads(const TagReads& reads, const ReadCompressionOptions& o) {
  std::vector<Bin> open(reads.links.size());
  std::vector<double> length(reads.links.size());  // each link's bin length, m
  for (std::size_t l = 0; l < reads.links.size(); ++l) length[l] = o.bin_wavelengths * wavelength(reads.links[l].freq);
  std::vector<PhaseSample> out;
  for (const auto& s : reads.samples) {
    Bin& b = open[s.link];
    if (b.n > 0 && (s.travel - b.start_travel >= length[s.link] || s.t - b.last_t > o.max_gap_s)) {
      out.push_back(b.sample(o));
      b = Bin();
    }
    b.add(s);
  }
  for (const auto& b : open)
    if (b.n > 0) out.push_back(b.sample(o));
  double mean_weight = 0.0;
  for (const auto& p : out) mean_weight += p.weight;
  mean_weight /= std::max<std::size_t>(out.size(), 1);
  for (auto& p : out) p.weight /= mean_weight;
  return make_tag_reads(reads.epc, std::move(out));
}

std::size_t raw_read_count(const TagReads& reads) {
  std::size_t n = 0;
  for (const auto& s : reads.samples) n += s.n_reads;
  return n;
}

double aperture_extent(const TagReads& reads) {
  if (reads.samples.empty()) return 0.0;
  Eigen::Vector3d lo = reads.samples.front().antenna, hi = lo;
  for (const auto& s : reads.samples) lo = lo.cwiseMin(s.antenna), hi = hi.cwiseMax(s.antenna);
  return (hi - lo).norm();
}

std::map<std::string, TagReads> assemble_tag_reads(const std::vector<core::RfidRead>& reads,
                                                   const core::Trajectory& trajectory,
                                                   const core::AntennaMounts& mounts, std::size_t* dropped) {
  // Each tag's samples allocated once: 10^6 reads of a tag would otherwise
  // be copied ~20 times as the vector grows.
  std::map<std::string, std::vector<PhaseSample>> per_tag;
  {
    std::map<std::string, std::size_t> count;
    for (const auto& r : reads) ++count[r.epc];
    for (const auto& [epc, n] : count) per_tag[epc].reserve(n);
  }
  std::size_t n_dropped = 0;
  for (const auto& r : reads) {
    const auto* m = core::find_antenna(mounts, r.antenna);
    const auto pose = trajectory.interpolate(r.t);
    if (!m || !pose) {
      ++n_dropped;
      continue;
    }
    const core::Pose2D a = core::compose(*pose, {m->x, m->y, m->yaw});
    PhaseSample ps;
    ps.t = r.t;
    ps.antenna = {a.x, a.y, m->z};
    ps.boresight = a.yaw;
    ps.theta = r.phase;
    ps.freq = r.freq;
    ps.rssi = r.rssi;
    ps.port = r.antenna;
    per_tag[r.epc].push_back(ps);
  }
  if (dropped) *dropped = n_dropped;
  std::map<std::string, TagReads> out;
  for (auto& [epc, samples] : per_tag) out.emplace(epc, make_tag_reads(epc, std::move(samples)));
  return out;
}

}  // namespace relock::rfid
