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
  EXPECT_FALSE(a->rotated_frame);  // one offset explains it
  EXPECT_EQ(a->shape, AgreementShape::kFrame);
  EXPECT_TRUE(std::isnan(a->onset_t));  // off from the first pose
  EXPECT_NEAR(a->explained, 1.0, 1e-12);
}

// A track that gave no pose for 3 s (a lost span) covers no reference pose
// inside it: 30 poses of 2.0-4.9 s are left out, however well the straight
// line across the gap would agree.
TEST(TrackAgreement, ATracksLostSpanCoversNoReferencePose) {
  const auto ref = reference_path(80);
  core::Trajectory gappy;
  for (const auto& p : ref.poses())
    if (p.t < 1.95 || p.t > 4.95) gappy.push_back(p);
  const auto all = compare_with_references(gappy, ref, 0.25);
  ASSERT_TRUE(all);
  EXPECT_EQ(all->n, 80u);  // no gap rule: the line across counts
  const auto a = compare_with_references(gappy, ref, 0.25, 10, 2.0);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->n, 50u);
  EXPECT_FALSE(a->disagrees);
  EXPECT_FALSE(compare_with_references(gappy, ref, 0.25, 60, 2.0));  // 50 < 60 covered
}

// A track that agrees (1 cm wobble) for the first 20 reference poses, then
// slips 0.6 m along the path and is never corrected: not a map in another
// frame (the start agrees), a step at the 21st pose's time with the slip
// as its offset.
TEST(TrackAgreement, ASlipAfterTheStartIsAStepNotAFrame) {
  const auto ref = reference_path(50);
  core::Trajectory slipped;
  int sign = 1;
  for (std::size_t i = 0; i < ref.size(); ++i, sign = -sign) {
    const auto& p = ref.poses()[i];
    slipped.push_back({p.t, {p.pose.x + (i >= 20 ? 0.6 : 0.0), p.pose.y + 0.01 * sign, p.pose.yaw}});
  }
  const auto a = compare_with_references(slipped, ref, 0.25);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->disagrees);  // 30 of 50 poses 0.6 m off
  EXPECT_FALSE(a->constant_offset);
  EXPECT_EQ(a->shape, AgreementShape::kStep);
  EXPECT_NEAR(a->onset_t, ref.poses()[20].t, 1e-12);
  EXPECT_NEAR(a->explained, 1.0, 1e-12);
  EXPECT_NEAR(a->late_offset_x, 0.6, 1e-9);
  EXPECT_NEAR(a->late_offset_y, 0.0, 0.01 + 1e-9);
  EXPECT_LE(a->late_spread, 0.02 + 1e-9);
  // The whole path's median offset mixes both parts; the spread about it
  // is the agreeing part's 0.6 m on 40 % of the poses.
  EXPECT_NEAR(a->offset_x, 0.6, 1e-9);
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
  EXPECT_EQ(lost->shape, AgreementShape::kWandering);
  EXPECT_NEAR(lost->median_distance, 0.4, 1e-9);
  EXPECT_EQ(close->shape, AgreementShape::kAgrees);
}

// The path displaced by 0.6 m sin(0.7 i) across it at pose i: a wandering
// difference (median 0.42 m, none shared by the path).
core::Trajectory wandering(const core::Trajectory& ref, double amplitude) {
  core::Trajectory t;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    const auto& p = ref.poses()[i];
    t.push_back({p.t, {p.pose.x, p.pose.y + amplitude * std::sin(0.7 * i), p.pose.yaw}});
  }
  return t;
}

// Who is the odd one out. Lidar slipped, fused on the references: the lidar
// is told as the step, the fused as agreeing. RFID poses wandering off the
// true path, lidar and fused on it (1 cm apart): the references are
// astray, for both. Lidar and fused wandering off the references on either
// side: they disagree with each other too, so nothing says the references
// are wrong.
TEST(TrackAgreement, TheTrackThatDisagreesWithTheOthers) {
  const auto path = reference_path(50);
  const auto slip = moved(path, 0.6, 0.0);
  core::Trajectory lidar_slipped;
  for (std::size_t i = 0; i < path.size(); ++i) lidar_slipped.push_back(i < 20 ? path.poses()[i] : slip.poses()[i]);
  const auto fused_on = moved(path, 0.01, 0.0);
  const auto one = diagnose_agreement({{"lidar", &lidar_slipped}, {"fused", &fused_on}}, path, 0.25);
  ASSERT_EQ(one.size(), 2u);
  ASSERT_TRUE(one[0].second && one[1].second);
  EXPECT_EQ(one[0].first, "lidar");
  EXPECT_EQ(one[0].second->shape, AgreementShape::kStep);
  EXPECT_FALSE(one[0].second->references_astray);
  EXPECT_FALSE(one[1].second->disagrees);

  const auto astray_refs = wandering(path, 0.6);
  const auto lidar_on = moved(path, 0.0, 0.0);
  const auto both = diagnose_agreement({{"lidar", &lidar_on}, {"fused", &fused_on}}, astray_refs, 0.25);
  for (const auto& [name, a] : both) {
    ASSERT_TRUE(a) << name;
    EXPECT_TRUE(a->disagrees) << name;
    EXPECT_EQ(a->shape, AgreementShape::kWandering) << name;
    EXPECT_TRUE(a->references_astray) << name;
  }
  // One map-based track alone cannot outvote the references.
  const auto alone = diagnose_agreement({{"lidar", &lidar_on}}, astray_refs, 0.25);
  ASSERT_TRUE(alone[0].second);
  EXPECT_FALSE(alone[0].second->references_astray);

  const auto up = wandering(path, 0.6), down = wandering(path, -0.6);
  const auto apart = diagnose_agreement({{"lidar", &up}, {"fused", &down}}, path, 0.25);
  for (const auto& [name, a] : apart) {
    ASSERT_TRUE(a) << name;
    EXPECT_EQ(a->shape, AgreementShape::kWandering) << name;
    EXPECT_FALSE(a->references_astray) << name;
  }
}

// A map rotated against the tag survey: the track is the references turned
// by 20 deg about the path's middle (1.2, 1) (headings too), shifted 0.3 m
// along it, with a 1 cm wobble. The offsets change along the 2.45 m path
// (up to 0.42 m across it at the ends), so no single offset explains them
// (their spread exceeds half the median offset), but one rotation does: a
// frame, with the rotation recovered. With the positions alone rotated and
// the headings not, the same differences are no rigid frame.
TEST(TrackAgreement, ARotatedMapIsAFrameWithItsRotation) {
  const auto ref = reference_path(50);
  const double angle = 20.0 * M_PI / 180.0, c = std::cos(angle), s = std::sin(angle);
  auto rotated = [&](double heading_turn) {
    core::Trajectory t;
    int sign = 1;
    for (const auto& p : ref.poses()) {
      const double x = p.pose.x - 1.2, y = p.pose.y - 1.0;
      t.push_back({p.t, {1.2 + c * x - s * y + 0.3, 1.0 + s * x + c * y + 0.01 * sign, p.pose.yaw + heading_turn}});
      sign = -sign;
    }
    return t;
  };
  const auto a = compare_with_references(rotated(angle), ref, 0.25);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->disagrees);
  EXPECT_GT(a->spread, 0.5 * std::hypot(a->offset_x, a->offset_y));  // no constant offset
  EXPECT_EQ(a->shape, AgreementShape::kFrame);
  EXPECT_TRUE(a->constant_offset);
  EXPECT_TRUE(a->rotated_frame);
  // The wobble alternates about the rotated line: it tilts the fit by less
  // than its own size over the path's half length (0.01 m over 1.2 m).
  EXPECT_NEAR(a->frame_rotation, angle, 0.01 / 1.2);
  EXPECT_LE(a->frame_residual, 0.01 + 1e-3);
  EXPECT_NEAR(a->yaw_offset, angle, 1e-9);

  const auto positions_only = compare_with_references(rotated(0.0), ref, 0.25);
  ASSERT_TRUE(positions_only);
  EXPECT_EQ(positions_only->shape, AgreementShape::kWandering);
  EXPECT_NEAR(positions_only->frame_rotation, angle, 0.01 / 1.2);  // fitted, but the headings do not turn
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
