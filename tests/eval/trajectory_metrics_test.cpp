#include "relock/eval/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace relock::eval {
namespace {

TEST(TrajectoryMetrics, KnownAnswers) {
  core::Trajectory truth, est;
  for (int i = 0; i <= 100; ++i) {
    truth.push_back({0.1 * i, {0.05 * i, 0.0, 0.0}});          // 5 m in 10 s
    if (i >= 50) est.push_back({0.1 * i, {0.05 * i, 0.03, 0.01}});  // the second half, 3 cm off
  }
  const auto e = trajectory_errors(est, truth);
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->ate_rmse, 0.03, 1e-12);
  EXPECT_NEAR(e->ate_mean, 0.03, 1e-12);
  EXPECT_NEAR(e->ate_max, 0.03, 1e-12);
  EXPECT_NEAR(e->final_error, 0.03, 1e-12);
  EXPECT_NEAR(e->yaw_rmse_deg, 0.01 * 180 / M_PI, 1e-9);
  EXPECT_NEAR(e->coverage, 0.5, 1e-9);
  ASSERT_TRUE(e->ate_mean_after_1m);
  EXPECT_EQ(e->samples, 51u);
  EXPECT_FALSE(trajectory_errors(core::Trajectory(), truth));
}

// A tracker lost from 3 s to 7 s of a 10 s run gives no pose there; the
// straight line joining its poses across, 1 m off the truth's detour, is
// not an estimate: with max_gap_s = 2 the 4 s count neither as covered nor
// in the errors, and the error series breaks once.
TEST(TrajectoryMetrics, ASpanWithoutAPoseIsNotCovered) {
  core::Trajectory truth, est;
  for (int i = 0; i <= 100; ++i) {
    const double t = 0.1 * i;
    const double detour = t > 3.0 && t < 7.0 ? 1.0 : 0.0;  // the truth leaves the line while the tracker is lost
    truth.push_back({t, {0.5 * t, detour, 0.0}});
    if (t <= 3.0 + 1e-9 || t >= 7.0 - 1e-9) est.push_back({t, {0.5 * t, 0.02, 0.0}});
  }
  const auto joined = trajectory_errors(est, truth);
  ASSERT_TRUE(joined);
  EXPECT_NEAR(joined->coverage, 1.0, 1e-9);
  EXPECT_GT(joined->ate_max, 0.9);  // the line across the detour
  const auto e = trajectory_errors(est, truth, 2.0);
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->coverage, 0.6, 1e-9);
  EXPECT_EQ(e->samples, 62u);  // 31 poses up to 3 s, 31 from 7 s
  EXPECT_NEAR(e->ate_max, 0.02, 1e-12);
  EXPECT_NEAR(e->ate_rmse, 0.02, 1e-12);
  EXPECT_TRUE(trajectory_errors(est, truth, 4.1));  // a gap shorter than max_gap_s is joined
  EXPECT_NEAR(trajectory_errors(est, truth, 4.1)->coverage, 1.0, 1e-9);

  const auto along = error_along_path(est, truth, 2.0);
  ASSERT_EQ(along.size(), 63u);  // 62 points and one break
  std::size_t breaks = 0;
  for (std::size_t i = 0; i < along.size(); ++i) {
    if (std::isnan(along[i].first)) {
      ++breaks;
      EXPECT_TRUE(std::isnan(along[i].second));
      EXPECT_EQ(i, 31u);
    } else {
      EXPECT_NEAR(along[i].second, 0.02, 1e-12);
    }
  }
  EXPECT_EQ(breaks, 1u);
  for (const auto& [travel, error] : error_along_path(est, truth)) EXPECT_FALSE(std::isnan(travel));
}

// A robot driving 0.5 m/s along x for 4 s, lifted 3 m sideways between two
// poses 0.05 s apart (60 m/s), then driving on: 4 m travelled, not 7.
TEST(TrajectoryMetrics, ALiftAddsNoTravel) {
  core::Trajectory truth;
  for (int k = 0; k <= 160; ++k) {
    const double t = 0.05 * k;
    truth.push_back({t, {0.5 * t, t > 4.0 ? 3.0 : 0.0, 0.0}});
  }
  const auto along = error_along_path(truth, truth);
  ASSERT_EQ(along.size(), truth.size());
  EXPECT_NEAR(along.back().first, 4.0 - 0.025, 1e-9);  // the step of the lift moved 2.5 cm along x: not counted
  for (const auto& [travel, error] : along) EXPECT_EQ(error, 0.0);
}

// A truth along x at 1 m/s; the estimate 1 m off from t = 10 s, 0.5 m off
// briefly at 13 s, exact from 14 s on: recovered 4 s after 10 s for good.
TEST(TrajectoryMetrics, TimeToRecoverIsWhenTheErrorStaysBelowTheLimit) {
  core::Trajectory truth, est, early;
  for (int k = 0; k <= 300; ++k) {
    const double t = 0.1 * k;
    truth.push_back({t, {t, 0.0, 0.0}});
    const double off = t >= 10 && t < 12 ? 1.0 : (t >= 12.95 && t < 13.05) || (t >= 13.5 && t < 14) ? 0.5 : 0.0;
    est.push_back({t, {t, off, 0.0}});
    if (t <= 20) early.push_back({t, {t, 0.0, 0.0}});
  }
  EXPECT_NEAR(time_to_recover(est, truth, 10.0, 30.0, 0.3), 4.0, 1e-9);
  EXPECT_NEAR(time_to_recover(est, truth, 10.0, 30.0, 0.6), 2.0, 1e-9);  // the 0.5 m spells are within 0.6 m
  EXPECT_EQ(time_to_recover(early, truth, 10.0, 30.0, 0.3), INFINITY);   // the estimate ends at 20 s
  EXPECT_NEAR(time_to_recover(early, truth, 10.0, 20.0, 0.3), 0.0, 1e-9);
}

// A tracker 1 m off from 8 s, lost (no pose) from 10 s to 14 s, right from
// 14 s on. The straight line joining 10 s to 14 s comes within 0.32 m at
// 12.72 s: joined, the recovery is 4.8 s after 8 s (the first truth pose
// past 12.72 s); with max_gap_s = 2 the lost span is no recovery, 6 s.
TEST(TrajectoryMetrics, ALostSpanIsNoRecovery) {
  core::Trajectory truth, est;
  for (int k = 0; k <= 300; ++k) {
    const double t = 0.1 * k;
    truth.push_back({t, {t, 0.0, 0.0}});
    if (k < 80) est.push_back({t, {t, 0.0, 0.0}});
    else if (k <= 100) est.push_back({t, {t, 1.0, 0.0}});
    else if (k >= 140) est.push_back({t, {t, 0.0, 0.0}});
  }
  EXPECT_NEAR(time_to_recover(est, truth, 8.0, 30.0, 0.32), 4.8, 1e-9);
  EXPECT_NEAR(time_to_recover(est, truth, 8.0, 30.0, 0.32, 2.0), 6.0, 1e-9);
}

// The heading after 1 m leaves out the start's: 0.1 rad off over the first
// metre (2 s at 0.5 m/s), 0.01 rad after.
TEST(TrajectoryMetrics, HeadingAfterTheFirstMetre) {
  core::Trajectory truth, est;
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.1 * k;
    truth.push_back({t, {0.5 * t, 0.0, 0.0}});
    est.push_back({t, {0.5 * t, 0.0, k < 20 ? 0.1 : 0.01}});
  }
  const auto e = trajectory_errors(est, truth);
  ASSERT_TRUE(e && e->yaw_rmse_after_1m_deg);
  EXPECT_NEAR(*e->yaw_rmse_after_1m_deg, 0.01 * 180 / M_PI, 1e-9);
  EXPECT_NEAR(e->yaw_rmse_deg, std::sqrt((20 * 0.01 + 81 * 1e-4) / 101) * 180 / M_PI, 1e-9);
}

}  // namespace
}  // namespace relock::eval
