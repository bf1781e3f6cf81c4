// The multipath phase variance measured from the RSSI: known answers for one
// reflector of known amplitude along a path whose range and bearing vary.
#include "relock/rfid/multipath.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>
#include <utility>
#include <vector>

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

// A link's residuals over `travel_m` at 1 cm per read: a multipath error of
// variance `s2` correlated as exp(-h / l) along the travel (a first-order
// Gauss-Markov sequence; l = 0: white), white noise of `noise` rad, and a
// part the filter predicts (`predicted` rad^2: the pose's and the offset's
// uncertainty) drawn as such.
LinkResiduals link_residuals(double s2, double l, double noise, double predicted, double travel_m, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double step = 0.01, a = l > 0 ? std::exp(-step / l) : 0.0;
  LinkResiduals out(travel_m);
  double m = std::sqrt(s2) * gauss(rng);
  for (int k = 0; k * step <= travel_m; ++k) {
    if (k > 0) m = a * m + std::sqrt(s2 * (1 - a * a)) * gauss(rng);
    out.add(k * step, m + noise * gauss(rng) + std::sqrt(predicted) * gauss(rng), predicted);
  }
  return out;
}

// White multipath of known variance: the reads' own error variance is it
// plus the noise's (the predicted part taken out), within four standard
// errors of a sample variance (sqrt(2 / n) of it), and no correlation
// length is claimed (c(0.1 m) within the scatter white residuals give it,
// on at least 18 of 20 draws: 2 sigma is passed by 2.3 % of them).
TEST(LinkResiduals, WhiteErrorOfKnownVarianceIsMeasuredWithoutCorrelation) {
  const double s2 = 0.09, noise = 0.1, predicted = 0.02, travel = 20.0;
  int correlated = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const LinkResiduals r = link_residuals(s2, 0.0, noise, predicted, travel, seed);
    const double total = s2 + noise * noise + predicted, n = static_cast<double>(r.size());
    EXPECT_NEAR(r.error_variance(), s2 + noise * noise, 4 * total * std::sqrt(2.0 / n));
    if (r.correlation_m(0.1) > 0) ++correlated;
  }
  EXPECT_LE(correlated, 2);
}

// Multipath correlated over l = 0.3 m (a ripple of about 1 m): over 20
// draws of 50 m each the mean estimated length is l within four standard
// errors of that mean (the draws' own scatter), plus the bias of removing
// each draw's mean (it takes about 2 l / 50 m of the variance from every
// lag: under 2 % of l); the error variance within four of its standard
// errors likewise.
TEST(LinkResiduals, CorrelatedErrorGivesItsCorrelationLength) {
  const double s2 = 0.09, l = 0.3, noise = 0.1, travel = 50.0;
  const int draws = 20;
  std::vector<double> lengths, variances;
  for (unsigned seed = 1; seed <= draws; ++seed) {
    const LinkResiduals r = link_residuals(s2, l, noise, 0.0, travel, seed);
    lengths.push_back(r.correlation_m(0.1));
    variances.push_back(r.error_variance());
  }
  const auto mean_se = [](const std::vector<double>& v) {
    double s = 0, s2 = 0;
    for (double x : v) s += x, s2 += x * x;
    const double n = static_cast<double>(v.size()), mean = s / n;
    return std::make_pair(mean, std::sqrt((s2 / n - mean * mean) / (n - 1)));
  };
  const auto [l_mean, l_se] = mean_se(lengths);
  EXPECT_NEAR(l_mean, l, 4 * l_se + 0.02 * l);
  EXPECT_GT(l_se, 0.0);
  const auto [v_mean, v_se] = mean_se(variances);
  EXPECT_NEAR(v_mean, s2 + noise * noise, 4 * v_se);
  // White residuals of the same variance give none.
  EXPECT_EQ(link_residuals(s2 + noise * noise, 0.0, 0.0, 0.0, travel, 99).correlation_m(0.1), 0.0);
}

}  // namespace
}  // namespace relock::rfid
