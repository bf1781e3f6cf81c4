#include "relock/rfid/phase_relock.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>

#include "rfid/synthetic.h"

namespace relock::rfid {
namespace {

using test::line;
using test::synthetic_reads;

TEST(PhaseReLock, NoiselessStraightPathGivesTheTagWithinAMillimetre) {
  std::mt19937_64 rng(1);
  for (double dist : {0.3, 0.5, 0.8, 1.1, 1.5}) {
    for (double x_tag : {1.0, 1.37, 2.0}) {
      const Eigen::Vector3d tag(x_tag, dist, 0.8);
      const TagReads r = synthetic_reads(line(-0.5, 3.5, 0.0, 0.01), 0.8, M_PI / 2, tag, 0.0, rng);
      const TagEstimate e = PhaseReLock().locate(r, 0.8);
      ASSERT_EQ(e.status, TagStatus::kLocated) << dist << " " << e.reason;
      EXPECT_LT((e.position - tag).norm(), 1e-3) << "tag at distance " << dist << ", x " << x_tag;
      EXPECT_LT(e.residual_rms, 1e-6);
    }
  }
}

TEST(PhaseReLock, TheTagOnTheOtherSideIsFoundByTheBeamDirection) {
  std::mt19937_64 rng(2);
  const Eigen::Vector3d tag(1.2, -0.7, 0.8);
  const TagReads r = synthetic_reads(line(0, 3, 0.0, 0.01), 0.8, -M_PI / 2, tag, 0.0, rng);
  const TagEstimate e = PhaseReLock().locate(r, 0.8);
  EXPECT_LT((e.position - tag).norm(), 1e-3);
}

TEST(PhaseReLock, ErrorsAgreeWithTheReportedCovariance) {
  // sigma = 0.1 rad, no multipath, 200 random tags: the error falls inside the
  // 95 % ellipse of the reported covariance in about 95 % of the cases; at
  // least 90 % must (the binomial 5th percentile of 200 draws at 0.95 is 0.92).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(0.5, 2.5), uy(0.3, 1.5);
  int inside = 0, n = 200;
  const double chi2_95_2dof = 5.991;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d tag(ux(rng), uy(rng), 0.8);
    const TagReads r = synthetic_reads(line(-0.5, 3.5, 0.0, 0.01), 0.8, M_PI / 2, tag, 0.1, rng);
    const TagEstimate e = PhaseReLock().locate(r, 0.8);
    const Eigen::Vector2d err = (e.position - tag).head<2>();
    const Eigen::Matrix2d C = e.covariance.topLeftCorner<2, 2>();
    inside += err.dot(C.ldlt().solve(err)) <= chi2_95_2dof;
  }
  std::printf("%d of %d errors inside the 95 %% ellipse\n", inside, n);
  EXPECT_GE(inside, 180) << inside << " of " << n;
}

TEST(PhaseReLock, UnwrapsAcrossGapsAndSlalomMinima) {
  std::mt19937_64 rng(4);
  const double sigma = 0.1;
  // A straight pass with two gaps of 0.6 and 1.0 m without reads.
  std::vector<Eigen::Vector2d> pts;
  for (const auto& p : line(-1.0, 4.0, 0.0, 0.01))
    if (!(p.x() > 0.3 && p.x() < 0.9) && !(p.x() > 2.0 && p.x() < 3.0)) pts.push_back(p);
  // A slalom: the distance to the tag has several minima.
  std::vector<Eigen::Vector2d> slalom;
  for (double x = -0.5; x <= 3.5; x += 0.01) slalom.emplace_back(x, 0.3 * std::sin(2 * M_PI * x / 1.5));
  for (const auto* path : {&pts, &slalom}) {
    const Eigen::Vector3d tag(1.5, 0.9, 0.8);
    const TagReads r = synthetic_reads(*path, 0.8, M_PI / 2, tag, sigma, rng);
    const TagEstimate e = PhaseReLock().locate(r, 0.8);
    EXPECT_GT(e.n_segments, path == &pts ? 2u : 0u);
    // The fitted model stays within 3 sigma of every read: no read was put
    // 2 pi off. Fit the offset at the estimate and check each read.
    double offset_c = 0, offset_s = 0;
    for (const auto& s : r.samples) {
      const double res = s.theta - round_trip_phase((s.antenna - e.position).norm(), s.freq);
      offset_c += std::cos(res), offset_s += std::sin(res);
    }
    const double c = std::atan2(offset_s, offset_c);
    std::size_t outside = 0;
    for (const auto& s : r.samples) {
      const double res = core::wrap_to_pi(s.theta - round_trip_phase((s.antenna - e.position).norm(), s.freq) - c);
      outside += std::abs(res) > 3 * sigma;
    }
    // 3 sigma holds for 99.7 % of Gaussian reads: allow that share.
    EXPECT_LE(outside, r.samples.size() * 0.003 + 3) << (path == &pts ? "gaps" : "slalom");
    EXPECT_LT((e.position - tag).norm(), 0.02);
    EXPECT_EQ(e.status, TagStatus::kLocated) << e.reason;
  }
}

TEST(PhaseReLock, OneSidedTagsAreFlaggedAndTooFewReadsAreNotLocated) {
  std::mt19937_64 rng(5);
  const Eigen::Vector3d tag(2.0, 0.8, 0.8);
  // The antenna stops 0.5 m before the closest approach.
  const TagReads r = synthetic_reads(line(-1.0, 1.5, 0.0, 0.01), 0.8, M_PI / 2, tag, 0.1, rng);
  const TagEstimate e = PhaseReLock().locate(r, 0.8);
  EXPECT_TRUE(e.one_sided) << e.reason << " at " << e.position.transpose();
  EXPECT_EQ(e.status, TagStatus::kUnreliable);
  EXPECT_NE(e.reason.find("one side"), std::string::npos);
  const TagReads few = synthetic_reads(line(1.9, 2.05, 0.0, 0.01), 0.8, M_PI / 2, tag, 0.1, rng);
  const TagEstimate n = PhaseReLock().locate(few, 0.8);
  EXPECT_EQ(n.status, TagStatus::kNotLocated);
  EXPECT_NE(n.reason.find("too few reads"), std::string::npos);
}

TEST(PhaseReLock, HeightIsFittedWhenTheAntennaHeightVaries) {
  std::mt19937_64 rng(6);
  const Eigen::Vector3d tag(1.5, 0.7, 1.1);
  // Two passes at different antenna heights make z observable ...
  TagReads a = synthetic_reads(line(0, 3, 0, 0.01), 0.5, M_PI / 2, tag, 0.0, rng);
  TagReads b = synthetic_reads(line(0, 3, 0, 0.01), 1.3, M_PI / 2, tag, 0.0, rng, 866.9e6, 1.234, 0.05);
  std::vector<PhaseSample> both = a.samples;
  for (auto s : b.samples) {
    s.t += 1000;
    s.port = 2;
    both.push_back(s);
  }
  const TagEstimate e = PhaseReLock().locate(make_tag_reads("T", both), std::nullopt);
  EXPECT_TRUE(e.height_estimated);
  EXPECT_LT((e.position - tag).norm(), 1e-3) << e.position.transpose();
  // ... one pass does not: the height is assumed and said so.
  const TagEstimate f = PhaseReLock().locate(a, std::nullopt);
  EXPECT_FALSE(f.height_estimated);
  EXPECT_NE(f.reason.find("height not observable"), std::string::npos);
  EXPECT_DOUBLE_EQ(f.position.z(), PhaseReLockOptions().default_height);
}

}  // namespace
}  // namespace relock::rfid
