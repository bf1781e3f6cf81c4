// unwrap_phase and segment_phase on known phase histories: a tag passed by
// one antenna, its round-trip phase 4 pi d / lambda wrapped to [0, 2 pi).
#include "relock/rfid/unwrap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace relock::rfid {
namespace {

constexpr double kFreq = 866.9e6;
const double kLambda = 299792458.0 / kFreq;

double wrap_2pi(double a) {
  a = std::fmod(a, 2 * M_PI);
  return a < 0 ? a + 2 * M_PI : a;
}

// A straight pass along x at 1 mm per read, the tag at (tag_x, distance).
std::vector<PhaseSample> pass(double from, double to, double tag_x, double distance, int port = 1) {
  std::vector<PhaseSample> s;
  for (double x = from; x <= to + 1e-12; x += 0.001) {
    PhaseSample p;
    p.t = 10.0 * x;  // 10 cm/s
    p.antenna = {x, 0, 0};
    p.freq = kFreq;
    p.port = port;
    p.theta = wrap_2pi(4 * M_PI * std::hypot(x - tag_x, distance) / kLambda);
    s.push_back(p);
  }
  return s;
}

TEST(UnwrapPhase, RestoresAContinuousPhaseUpToOneMultipleOf2Pi) {
  // Steps of up to 0.9 pi in either direction, across many turns.
  std::vector<double> truth, wrapped;
  for (int i = 0; i < 400; ++i) {
    truth.push_back(-20.0 + 0.9 * M_PI * std::sin(0.05 * i) * i / 40.0);
    wrapped.push_back(wrap_2pi(truth.back()));
  }
  const auto u = unwrap_phase(wrapped);
  ASSERT_EQ(u.size(), truth.size());
  const double k = std::round((u[0] - truth[0]) / (2 * M_PI));
  for (std::size_t i = 0; i < u.size(); ++i) EXPECT_NEAR(u[i], truth[i] + 2 * M_PI * k, 1e-9) << i;
  EXPECT_TRUE(unwrap_phase({}).empty());
  EXPECT_EQ(unwrap_phase({1.0}), std::vector<double>{1.0});
}

TEST(UnwrapPhase, AStepOfMoreThanPiIsTakenTheShortWay) {
  // Aliasing: a true step of 1.2 pi reads as -0.8 pi. The unwrapper cannot
  // know; this pins the convention that reads must be dense (< lambda / 8 apart).
  const auto u = unwrap_phase({0.0, 1.2 * M_PI});
  EXPECT_NEAR(u[1], -0.8 * M_PI, 1e-12);
}

TEST(SegmentPhase, ANoiselessPassUnwrapsToTheRangeAndFindsTheClosestApproach) {
  const auto reads = make_tag_reads("T", pass(0.0, 2.0, 1.0, 0.7));
  const auto segments = segment_phase(reads, SegmentationOptions{});
  ASSERT_EQ(segments.size(), 1u);
  const auto& s = segments[0];
  ASSERT_EQ(s.index.size(), reads.samples.size());
  // Unwrapped phase = 4 pi d / lambda + a constant multiple of 2 pi.
  const double d0 = std::hypot(reads.samples[s.index[0]].antenna.x() - 1.0, 0.7);
  const double k = std::round((s.phase[0] - 4 * M_PI * d0 / kLambda) / (2 * M_PI));
  for (std::size_t i = 0; i < s.index.size(); ++i) {
    const double d = std::hypot(reads.samples[s.index[i]].antenna.x() - 1.0, 0.7);
    ASSERT_NEAR(s.phase[i], 4 * M_PI * d / kLambda + 2 * M_PI * k, 1e-9) << i;
  }
  // The phase minimum is where the antenna passes the tag: x = 1.0 m, to 1 mm.
  ASSERT_GE(s.minimum, 0);
  EXPECT_NEAR(reads.samples[s.index[s.minimum]].antenna.x(), 1.0, 0.001 + 1e-9);
}

TEST(SegmentPhase, GapsInTimeOrTravelSplitAndShortPiecesAreDropped) {
  auto samples = pass(0.0, 0.5, 1.0, 0.7);
  const auto later = pass(0.6, 1.0, 1.0, 0.7);   // 10 cm of travel without reads: a split
  samples.insert(samples.end(), later.begin(), later.end());
  auto b = pass(1.2, 1.201, 1.0, 0.7);           // 2 reads: shorter than min_reads
  samples.insert(samples.end(), b.begin(), b.end());
  SegmentationOptions o;
  o.min_reads = 3;
  const auto segments = segment_phase(make_tag_reads("T", samples), o);
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_EQ(segments[0].index.size(), 501u);
  EXPECT_EQ(segments[1].index.size(), 401u);
  // A pause in time at the same place splits too.
  auto paused = pass(0.0, 0.3, 1.0, 0.7);
  auto resumed = pass(0.301, 0.6, 1.0, 0.7);
  for (auto& p : resumed) p.t += 5.0;  // > max_gap_s
  paused.insert(paused.end(), resumed.begin(), resumed.end());
  EXPECT_EQ(segment_phase(make_tag_reads("T", paused), o).size(), 2u);
  // Two ports are two links, each with its own segment.
  auto two = pass(0.0, 0.5, 1.0, 0.7, 1);
  const auto other = pass(0.0, 0.5, 1.0, 0.9, 2);
  two.insert(two.end(), other.begin(), other.end());
  const auto by_link = segment_phase(make_tag_reads("T", two), o);
  ASSERT_EQ(by_link.size(), 2u);
  EXPECT_NE(by_link[0].link, by_link[1].link);
}

TEST(SegmentPhase, PhaseNoiseBelowTheUnwrappingLimitKeepsEveryTurn) {
  // sigma 0.1 rad per read, 1 mm apart (0.04 rad of true change per read at
  // most): a slip of one turn would need a 3 pi deviation, which a Gaussian of
  // 0.1 rad never reaches; the unwrapped phase stays within 6 sigma of the truth.
  auto samples = pass(0.0, 2.0, 1.0, 0.7);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<double> clean;
  for (auto& p : samples) {
    clean.push_back(p.theta);
    p.theta = wrap_2pi(p.theta + noise(rng));
  }
  const auto reads = make_tag_reads("T", samples);
  const auto s = segment_phase(reads, SegmentationOptions{});
  ASSERT_EQ(s.size(), 1u);
  const auto truth = unwrap_phase(clean);
  const double k = std::round((s[0].phase[0] - truth[0]) / (2 * M_PI));
  for (std::size_t i = 0; i < truth.size(); ++i) ASSERT_NEAR(s[0].phase[i], truth[i] + 2 * M_PI * k, 0.6) << i;
}

}  // namespace
}  // namespace relock::rfid
