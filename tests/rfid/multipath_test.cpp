// The multipath phase variance measured from the RSSI: known answers for one
// reflector of known amplitude along a path whose range and bearing vary.
#include "relock/rfid/multipath.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>

namespace relock::rfid {
namespace {

constexpr double kBeam = 100.0 * M_PI / 180;

// A tag passed by an antenna: n reads, the range from 1 to 2 m and the
// bearing from -40 to +40 degrees, one reflection of amplitude `a` whose
// phase turns through `cycles` full turns. Returns the reads and, in
// `phase_error`, the multipath phase error 2 arg g of each.
std::vector<RssiSample> pass(double a, int n, int cycles, double noise_db, std::vector<double>& phase_error,
                             unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_db);
  std::vector<RssiSample> out;
  phase_error.clear();
  for (int j = 0; j < n; ++j) {
    const double u = static_cast<double>(j) / n;
    const double d = 1.0 + u, angle = (-40.0 + 80.0 * u) * M_PI / 180;
    const std::complex<double> g = 1.0 + std::polar(a, 2 * M_PI * cycles * u);
    const double beam_db = -12.0 * std::pow(angle / kBeam, 2);
    const double rssi = -45.0 - 40.0 * std::log10(d) + 2.0 * beam_db + 20.0 * std::log10(std::norm(g)) +
                        (noise_db > 0 ? noise(rng) : 0.0);
    out.push_back({rssi, d, angle});
    phase_error.push_back(2.0 * std::arg(g));
  }
  return out;
}

double variance(const std::vector<double>& v) {
  double s = 0, s2 = 0;
  for (double x : v) s += x, s2 += x * x;
  return (s2 - s * s / v.size()) / (v.size() - 1.0);
}

TEST(MultipathPhaseVariance, EqualsThePhaseErrorsVarianceForOneReflector) {
  for (double a : {0.1, 0.3, 0.6, 0.9}) {
    std::vector<double> phase_error;
    const auto reads = pass(a, 720, 6, 0.0, phase_error);
    // One reflector: Var(2 arg g) = 4 sum_k a^2k / (2 k^2).
    double series = 0;
    for (int k = 1; k < 200; ++k) series += 4.0 * std::pow(a, 2 * k) / (2.0 * k * k);
    const double v = multipath_phase_variance(reads, kBeam, 0.0);
    // Whole turns sampled evenly (120 reads per turn): the identity holds
    // but for the harmonics from the 120th on, which alias (a^120 of the
    // variance: 3e-6 at a = 0.9, nothing below).
    EXPECT_NEAR(v, variance(phase_error), 1e-9 + v * std::pow(a, 120)) << a;
    // The sample variance (n - 1) of an evenly sampled population variance.
    EXPECT_NEAR(v, series * 720.0 / 719.0, 1e-9 + v * std::pow(a, 120)) << a;
  }
}

TEST(MultipathPhaseVariance, PathLossAndBeamAloneMeasureNoMultipath) {
  std::vector<double> phase_error;
  EXPECT_NEAR(multipath_phase_variance(pass(0.0, 100, 1, 0.0, phase_error), kBeam, 0.0), 0.0, 1e-12);
  // RSSI noise alone, told: clamped at zero, never negative.
  const auto noisy = pass(0.0, 4000, 1, 2.0, phase_error);
  EXPECT_GE(multipath_phase_variance(noisy, kBeam, 2.0), 0.0);
  // Fewer than three reads: nothing measured.
  EXPECT_EQ(multipath_phase_variance({{-60, 1, 0}, {-70, 1, 0}}, kBeam, 0.0), 0.0);
}

TEST(MultipathPhaseVariance, RssiNoiseOfKnownSpreadIsTakenOut) {
  const double a = 0.5, sigma = 2.0;
  const int n = 4000;
  std::vector<double> phase_error;
  const auto reads = pass(a, n, 10, sigma, phase_error, 3);
  const double truth = variance(phase_error);
  // The sample variance of n reads of (multipath + noise) scatters by
  // sqrt((2 sigma^4 + 4 sigma^2 V) / n) dB^2, V the multipath's variance in
  // dB^2 (the multipath part itself is sampled evenly): four of those.
  const double per_db = std::log(10.0) / 20.0;
  const double v_db = truth / (per_db * per_db);
  const double tol = 4.0 * std::sqrt((2 * std::pow(sigma, 4) + 4 * sigma * sigma * v_db) / n) * per_db * per_db;
  EXPECT_NEAR(multipath_phase_variance(reads, kBeam, sigma), truth, tol);
  // Not taken out, the noise reads as multipath: sigma^2 dB^2 too much.
  EXPECT_NEAR(multipath_phase_variance(reads, kBeam, 0.0), truth + sigma * sigma * per_db * per_db, tol);
}

}  // namespace
}  // namespace relock::rfid
