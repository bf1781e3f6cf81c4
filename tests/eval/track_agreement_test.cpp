#include "relock/eval/track_agreement.h"

#include <gtest/gtest.h>

#include <cmath>

namespace relock::eval {
namespace {

// A reference path along x, one pose per 0.1 s.
core::Trajectory reference_path(std::size_t n) {
  core::Trajectory r;
  for (std::size_t i = 0; i < n; ++i) r.push_back({0.1 * i, {0.05 * i, 1.0, 0.0}});
  return r;
}

// The same path moved by (dx, dy), plus a wobble of `wobble` m alternating in y.
core::Trajectory moved(const core::Trajectory& ref, double dx, double dy, double wobble = 0.0) {
  core::Trajectory t;
  int sign = 1;
  for (const auto& p : ref.poses()) {
    t.push_back({p.t, {p.pose.x + dx, p.pose.y + dy + sign * wobble, p.pose.yaw + 0.01}});
    sign = -sign;
  }
  return t;
}

TEST(TrackAgreement, AShiftedTrackHasItsShiftAsAConstantOffset) {
  const auto ref = reference_path(50);
  const auto a = compare_with_references(moved(ref, 0.5, -0.2, 0.01), ref, 0.25);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->n, 50u);
  EXPECT_NEAR(a->offset_x, 0.5, 1e-9);
  EXPECT_NEAR(a->offset_y, -0.2, 0.01 + 1e-9);  // the median of +-0.01 wobbles
  EXPECT_NEAR(a->yaw_offset, 0.01, 1e-9);
  EXPECT_NEAR(a->median_distance, std::hypot(0.5, 0.2), 0.01);
  EXPECT_LE(a->spread, 0.02 + 1e-9);  // the wobble, peak to peak, at most
  EXPECT_TRUE(a->disagrees);
  EXPECT_TRUE(a->constant_offset);
}

TEST(TrackAgreement, AgreementWithinTheThresholdAndAWanderingTrack) {
  const auto ref = reference_path(50);
  const auto close = compare_with_references(moved(ref, 0.02, 0.0, 0.01), ref, 0.25);
  ASSERT_TRUE(close);
  EXPECT_FALSE(close->disagrees);
  EXPECT_FALSE(close->constant_offset);
  // 0.4 m off, alternately on either side: far, but no offset the path shares.
  const auto lost = compare_with_references(moved(ref, 0.0, 0.0, 0.4), ref, 0.25);
  ASSERT_TRUE(lost);
  EXPECT_TRUE(lost->disagrees);
  EXPECT_FALSE(lost->constant_offset);
  EXPECT_NEAR(lost->median_distance, 0.4, 1e-9);
}

TEST(TrackAgreement, TooFewCoveredReferencePosesGiveNoVerdict) {
  const auto ref = reference_path(50);
  core::Trajectory short_track;
  short_track.push_back({0.0, {0, 1, 0}});
  short_track.push_back({0.5, {0.25, 1, 0}});  // covers the first 6 poses
  EXPECT_FALSE(compare_with_references(short_track, ref, 0.25));
  EXPECT_TRUE(compare_with_references(short_track, ref, 0.25, 6));
  EXPECT_FALSE(compare_with_references(short_track, core::Trajectory(), 0.25, 1));
}

}  // namespace
}  // namespace relock::eval
