// Reference-tag drift correction on synthetic estimates with a known error.
#include "relock/correction/drift_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace relock::correction {
namespace {

// A straight 10 m path along x; references every 2 m at y = 1, targets
// halfway between them; every estimate = truth + error(x).
struct Field {
  core::Trajectory path;
  std::vector<rfid::TagResult> results;
};

Field field(const std::function<Eigen::Vector3d(double x)>& error) {
  Field f;
  for (int i = 0; i <= 100; ++i) f.path.push_back({0.1 * i, {0.1 * i, 0.0, 0.0}});
  const auto add = [&](const std::string& epc, double x, core::TagRole role) {
    rfid::TagResult r;
    r.tag.epc = epc;
    r.tag.x = x, r.tag.y = 1.0, r.tag.z = 0.8;
    r.tag.role = role;
    r.estimate.status = rfid::TagStatus::kLocated;
    r.estimate.height_estimated = true;
    r.estimate.position = Eigen::Vector3d(x, 1.0, 0.8) + error(x);
    f.results.push_back(r);
  };
  for (int k = 0; k <= 5; ++k) add("R" + std::to_string(k), 2.0 * k, core::TagRole::kReference);
  for (int k = 0; k < 5; ++k) add("T" + std::to_string(k), 2.0 * k + 1.0, core::TagRole::kTarget);
  return f;
}

double mean_target_error(const Field& f, const std::map<std::string, Eigen::Vector3d>& corrected) {
  double sum = 0;
  int n = 0;
  for (const auto& r : f.results)
    if (r.tag.role == core::TagRole::kTarget) sum += *rfid::position_error(r.tag, corrected.at(r.tag.epc)), ++n;
  return sum / n;
}

TEST(DriftCorrection, AConstantOffsetIsRemovedByBoth) {
  const Field f = field([](double) { return Eigen::Vector3d(0.10, -0.05, 0.0); });
  const auto c = correct_drift(f.results, f.path, CorrectionOptions{});
  ASSERT_TRUE(c);
  EXPECT_EQ(c->references.size(), 6u);
  EXPECT_NEAR(c->mean_error.x(), 0.10, 1e-12);
  EXPECT_LT(mean_target_error(f, c->mean_corrected), 1e-9);
  EXPECT_LT(mean_target_error(f, c->local_corrected), 1e-9);
  EXPECT_FALSE(c->local_rotation());  // every candidate predicts it exactly: the simplest wins
  ASSERT_TRUE(c->leave_one_out);
  EXPECT_NEAR(c->leave_one_out->raw_m, std::hypot(0.10, 0.05), 1e-12);
  EXPECT_LT(c->leave_one_out->local_m, 1e-9);
}

// Reference R3 (x = 6) stands 1 m from its survey: its error is 1 m off
// the smooth drift of the others, so it is left out, and the targets are
// corrected as if it were not there.
TEST(DriftCorrection, AMovedReferenceIsLeftOutNotAveragedIn) {
  const auto drift = [](double x) { return Eigen::Vector3d(0.02 * x, 0.0, 0.0); };
  Field f = field(drift);
  const Field clean = field(drift);
  for (auto& r : f.results)
    if (r.tag.epc == "R3") *r.tag.y += 1.0;  // surveyed 1 m off where it stands
  const auto c = correct_drift(f.results, f.path, CorrectionOptions{});
  ASSERT_TRUE(c);
  ASSERT_EQ(c->rejected.size(), 1u);
  EXPECT_EQ(c->rejected[0].reference.epc, "R3");
  EXPECT_NEAR(c->rejected[0].residual_m, 1.0, 0.05);  // 1 m, less what the others' drift predicts wrongly there
  EXPECT_EQ(c->references.size(), 5u);
  // Without R3 the local correction is what it is on the clean field less that reference.
  Field without = clean;
  without.results.erase(without.results.begin() + 3);
  const auto w = correct_drift(without.results, without.path, CorrectionOptions{});
  ASSERT_TRUE(w);
  EXPECT_NEAR(mean_target_error(f, c->local_corrected), mean_target_error(without, w->local_corrected), 1e-12);
  // The clean field keeps every reference.
  const auto k = correct_drift(clean.results, clean.path, CorrectionOptions{});
  ASSERT_TRUE(k);
  EXPECT_TRUE(k->rejected.empty());
}

// An odometry-like drift, metres that bend along the 10 m path: the others
// predict each reference only to decimetres, and none is a moved one.
TEST(DriftCorrection, ADriftingTrajectoryKeepsItsReferences) {
  const Field f = field([](double x) { return Eigen::Vector3d(0.02 * x * x, 0.8 * std::sin(0.5 * x), 0.0); });
  const auto c = correct_drift(f.results, f.path, CorrectionOptions{});
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->rejected.empty()) << c->rejected.size() << " left out, the first at " << c->rejected[0].residual_m
                                   << " m";
  EXPECT_EQ(c->references.size(), 6u);
}

TEST(DriftCorrection, ADriftAlongThePathIsRemovedLocallyNotByTheMean) {
  // 2 cm of x error per metre travelled: the mean leaves up to 10 cm.
  const Field f = field([](double x) { return Eigen::Vector3d(0.02 * x, 0.0, 0.0); });
  CorrectionOptions o;
  o.radius_m = 1.5;
  o.path_scale_m = 1.5;
  const auto c = correct_drift(f.results, f.path, o);
  ASSERT_TRUE(c);
  const double raw = mean_target_error(f, [&] {
    std::map<std::string, Eigen::Vector3d> m;
    for (const auto& r : f.results) m[r.tag.epc] = r.estimate.position;
    return m;
  }());
  const double mean = mean_target_error(f, c->mean_corrected), local = mean_target_error(f, c->local_corrected);
  EXPECT_NEAR(raw, 0.10, 1e-9);   // targets at 1, 3, 5, 7, 9 m
  EXPECT_NEAR(mean, 0.048, 1e-9); // |0.02 x - 0.10|
  EXPECT_LT(local, 0.25 * mean);
  // The leave-one-out on the references tells the same without target truth.
  ASSERT_TRUE(c->leave_one_out);
  EXPECT_LT(c->leave_one_out->local_m, c->leave_one_out->mean_m);
  EXPECT_LT(c->leave_one_out->mean_m, c->leave_one_out->raw_m + 1e-12);
}

// A heading drift: the whole trajectory, and so every tag localized from
// it, rotated by 3 degrees about the start. References on both sides of the
// path err in opposite directions across it; a weighted mean of their
// errors averages that away (about 5 cm left at the targets, 1 m off the
// path), a rotation about the target does not.
TEST(DriftCorrection, AHeadingDriftIsRemovedByTheLocalRotation) {
  const double yaw = 3.0 * M_PI / 180.0;
  const auto rotated = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(std::cos(yaw) * p.x() - std::sin(yaw) * p.y(), std::sin(yaw) * p.x() + std::cos(yaw) * p.y(),
                           p.z());
  };
  Field f;
  for (int i = 0; i <= 100; ++i) f.path.push_back({0.1 * i, {0.1 * i, 0.0, 0.0}});
  const auto add = [&](const std::string& epc, double x, double y, core::TagRole role) {
    rfid::TagResult r;
    r.tag.epc = epc;
    r.tag.x = x, r.tag.y = y, r.tag.z = 0.8;
    r.tag.role = role;
    r.estimate.status = rfid::TagStatus::kLocated;
    r.estimate.height_estimated = true;
    r.estimate.position = rotated({x, y, 0.8});
    f.results.push_back(r);
  };
  for (int k = 0; k <= 5; ++k) {
    add("L" + std::to_string(k), 2.0 * k, 1.0, core::TagRole::kReference);
    add("R" + std::to_string(k), 2.0 * k, -1.0, core::TagRole::kReference);
  }
  for (int k = 0; k < 5; ++k) add("T" + std::to_string(k), 2.0 * k + 1.0, 1.0, core::TagRole::kTarget);
  const auto c = correct_drift(f.results, f.path, CorrectionOptions{});
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->rejected.empty());
  EXPECT_TRUE(c->local_rotation());
  // The translation prior (weight 0.05 against ~2.5 of near references)
  // pulls t towards the mean error by ~2 % of their difference (<= 0.2 m).
  EXPECT_LT(mean_target_error(f, c->local_corrected), 0.005);
  ASSERT_TRUE(c->leave_one_out);
  EXPECT_LT(c->leave_one_out->local_m, 0.2 * c->leave_one_out->mean_m);
}

TEST(DriftCorrection, TwoReferencesKeepTheLocalFieldConstant) {
  Field f = field([](double x) { return Eigen::Vector3d(0.0, 0.02 * x, 0.0); });
  for (auto& r : f.results)
    if (r.tag.role == core::TagRole::kReference && r.tag.epc != "R1" && r.tag.epc != "R4")
      r.estimate.status = rfid::TagStatus::kUnreliable;
  const auto c = correct_drift(f.results, f.path, CorrectionOptions{});
  ASSERT_TRUE(c);
  EXPECT_EQ(c->references.size(), 2u);
  EXPECT_FALSE(c->local_rotation());  // too few to score a rotation on
}

TEST(DriftCorrection, NoLocatedReferenceNoCorrection) {
  Field f = field([](double) { return Eigen::Vector3d(0.1, 0, 0); });
  for (auto& r : f.results)
    if (r.tag.role == core::TagRole::kReference) r.estimate.status = rfid::TagStatus::kUnreliable;
  EXPECT_FALSE(correct_drift(f.results, f.path, CorrectionOptions{}));
}

TEST(DriftCorrection, PathPositionIsTheArclengthOfTheClosestApproach) {
  core::Trajectory l;
  l.push_back({0, {0, 0, 0}});
  l.push_back({1, {2, 0, 0}});
  l.push_back({2, {2, 3, 0}});
  EXPECT_NEAR(path_position(l, {1.0, 0.5}), 1.0, 1e-12);
  EXPECT_NEAR(path_position(l, {2.5, 2.0}), 4.0, 1e-12);
}

}  // namespace
}  // namespace relock::correction
