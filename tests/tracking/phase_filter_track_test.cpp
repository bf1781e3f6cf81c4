// rfid::PhaseFilterTrack's mark: the prior of the information the fused
// filter takes from the phase filter ([fusion] rfid_source = filter).
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "relock/rfid/phase_filter_track.h"
#include "relock/rfid/segment_pose_estimator.h"
#include "tracking/recording.h"

namespace relock::rfid {
namespace {

// Carried from a mark by the odometry alone, the pose marginal is never
// sharper than the filter's, which took the reads since (P_prior - P_post
// positive semidefinite), and the reads add something (not equal); a
// restart or unmark() leaves no mark (the next pose then weighs whole).
TEST(PhaseFilterTrack, TheMarkCarriedByTheOdometryIsTheFiltersPriorForTheReadsSince) {
  const auto& r = test::bundled_recording("lab_desks");
  const auto start = r.truth.poses().front().pose;
  SegmentOptions so;
  WindowOptions wo;
  const GlobalStartOptions go;
  SegmentPoseEstimator estimator(r.tags, r.mounts, so, wo, go, start);
  PhaseFilterTrack track(r.tags, r.mounts, so, wo, go);
  std::size_t checked = 0, gained = 0, starts = 0;
  for (const auto& ev : r.events) {
    if (const auto* rf = std::get_if<io::RfidEvent>(&ev)) {
      estimator.add_reads(rf->reads);
      track.add_reads(rf->reads);
    } else if (const auto* o = std::get_if<io::OdometryEvent>(&ev)) {
      const auto e = estimator.add_odometry(o->sample.t, o->sample.pose);
      track.step(o->sample.t, o->sample.pose, e, estimator);
      if (!e || !e->accepted || !track.live()) continue;
      if (track.starts() != starts) {
        EXPECT_FALSE(track.since_mark()) << "a mark from before the filter started again";
        starts = track.starts();
      } else if (const auto prior = track.since_mark()) {
        const Eigen::Matrix3d gain = prior->second - track.covariance();
        const double scale = prior->second.trace();
        EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(gain).eigenvalues().minCoeff(), -1e-9 * scale);
        gained += gain.trace() > 1e-6 * scale;
        ++checked;
      }
      track.mark();
    }
  }
  EXPECT_GT(checked, 50u);
  EXPECT_GT(gained, checked / 2);
  track.unmark();
  EXPECT_FALSE(track.since_mark());
}

}  // namespace
}  // namespace relock::rfid
