#pragma once

#include <random>

#include "relock/rfid/phase_model.h"
#include "relock/sim/rfid_channel.h"
#include "relock/rfid/tag_reads.h"

namespace relock::test {

// Reads of a tag by an antenna moving along `points` (x, y at height z_a),
// boresight `boresight`, phase = 4 pi d / lambda + offset + N(0, sigma), wrapped.
inline rfid::TagReads synthetic_reads(const std::vector<Eigen::Vector2d>& points, double z_a, double boresight,
                                      const Eigen::Vector3d& tag, double sigma, std::mt19937_64& rng,
                                      double freq = 866.9e6, double offset = 1.234, double dt = 0.05) {
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<rfid::PhaseSample> s;
  for (std::size_t i = 0; i < points.size(); ++i) {
    rfid::PhaseSample p;
    p.t = i * dt;
    p.antenna = {points[i].x(), points[i].y(), z_a};
    p.boresight = boresight;
    p.freq = freq;
    p.rssi = -50;
    p.port = 1;
    const double d = (p.antenna - tag).norm();
    p.theta = rfid::wrap_phase(rfid::round_trip_phase(d, freq) + offset + (sigma > 0 ? noise(rng) : 0.0));
    s.push_back(p);
  }
  return rfid::make_tag_reads("TAG", std::move(s));
}

// The same with one coherent reflection: the wall y = wall_y mirrors the
// tag (the simulator's image-source model, sim::RfidChannel, reflectors = 1,
// amplitude ratio rho, reflection phase from `seed`), and the reader hops
// over `freqs`, one offset per channel.
inline rfid::TagReads multipath_reads(const std::vector<Eigen::Vector2d>& points, double z_a, double boresight,
                                      const Eigen::Vector3d& tag, double wall_y, double rho, double sigma,
                                      std::mt19937_64& rng, std::uint64_t seed,
                                      const std::vector<double>& freqs = {866.9e6}) {
  sim::RfidSection rs;
  rs.rho = rho;
  rs.reflectors = 1;
  const sim::RfidChannel channel(rs, sim::Room{-1e3, -1e3, 1e3, wall_y}, seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::uniform_real_distribution<double> offset(0.0, 2.0 * M_PI);
  std::vector<double> offsets;
  for (std::size_t c = 0; c < freqs.size(); ++c) offsets.push_back(offset(rng));
  std::vector<rfid::PhaseSample> s;
  for (std::size_t i = 0; i < points.size(); ++i) {
    rfid::PhaseSample p;
    const std::size_t c = i % freqs.size();
    p.t = i * 0.05;
    p.antenna = {points[i].x(), points[i].y(), z_a};
    p.boresight = boresight;
    p.freq = freqs[c];
    p.rssi = -50;
    const auto link = channel.sample(p.antenna.x(), p.antenna.y(), z_a, boresight, 0, tag.x(), tag.y(), tag.z(), p.freq);
    p.theta = rfid::wrap_phase(rfid::round_trip_phase(link.distance, p.freq) + offsets[c] + link.multipath_phase +
                               noise(rng));
    s.push_back(p);
  }
  return rfid::make_tag_reads("TAG", std::move(s));
}

// A straight line along x from x0 to x1 at y, one point per `step`.
inline std::vector<Eigen::Vector2d> line(double x0, double x1, double y, double step) {
  std::vector<Eigen::Vector2d> pts;
  for (double x = x0; x <= x1 + 1e-12; x += step) pts.emplace_back(x, y);
  return pts;
}

}  // namespace relock::test
