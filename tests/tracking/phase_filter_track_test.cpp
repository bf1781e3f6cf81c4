// rfid::PhaseFilterTrack's mark: the prior of the information the fused
// filter takes from the phase filter ([fusion] rfid_source = filter); its
// health: ~1 on a consistent run at two read rates, beyond its bound after
// a lift the odometry does not see, and what it decides then.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "relock/rfid/phase_filter_track.h"
#include "relock/rfid/segment_pose_estimator.h"
#include "relock/sim/scenario.h"
#include "relock/sim/simulator.h"
#include "test_util.h"
#include "tracking/recording.h"

namespace relock::rfid {
namespace {

// A recording through a segment estimator started at the true pose and
// the phase filter beside it; `each(t, estimate)` after every odometry sample.
template <class Each>
void feed(const test::Recording& r, const WindowOptions& window, PhaseFilterTrack& track, Each each) {
  SegmentPoseEstimator estimator(r.tags, r.mounts, SegmentOptions{}, window, GlobalStartOptions{},
                                 r.truth.poses().front().pose);
  for (const auto& ev : r.events) {
    if (const auto* rf = std::get_if<io::RfidEvent>(&ev)) {
      estimator.add_reads(rf->reads);
      track.add_reads(rf->reads);
    } else if (const auto* o = std::get_if<io::OdometryEvent>(&ev)) {
      const auto e = estimator.add_odometry(o->sample.t, o->sample.pose);
      track.step(o->sample.t, o->sample.pose, e, estimator);
      each(o->sample.t, e);
    }
  }
}

// The bundled lab_desks recording; `at_segment` sees the track after each
// accepted segment while the filter is live (and may mark it).
template <class AtSegment>
void at_each_segment(PhaseFilterTrack& track, AtSegment at_segment) {
  feed(test::bundled_recording("lab_desks"), WindowOptions{}, track, [&](double, const auto& e) {
    if (e && e->accepted && track.live()) at_segment();
  });
}

PhaseFilterTrack lab_desks_track() {
  const auto& r = test::bundled_recording("lab_desks");
  return PhaseFilterTrack(r.tags, r.mounts, SegmentOptions{}, WindowOptions{}, GlobalStartOptions{});
}

// Carried from a mark by the odometry alone, the pose marginal is never
// sharper than the filter's, which took the reads since (P_prior - P_post
// positive semidefinite), and the reads add something (not equal); a
// restart or unmark() leaves no mark (the next pose then weighs whole).
TEST(PhaseFilterTrack, TheMarkCarriedByTheOdometryIsTheFiltersPriorForTheReadsSince) {
  PhaseFilterTrack track = lab_desks_track();
  std::size_t checked = 0, gained = 0, starts = 0;
  at_each_segment(track, [&] {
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
  });
  EXPECT_GT(checked, 50u);
  EXPECT_GT(gained, checked / 2);
  track.unmark();
  EXPECT_FALSE(track.since_mark());
}

// The motion since a mark (the fused filter's prior for the increment with
// proposal_motion = filter) is the part of since_mark() the odometry adds:
// the marked pose moved by it is since_mark()'s pose, and since_mark()'s
// covariance is the marked one carried through the motion's Jacobian (a
// heading error turns into a sideways one with the travel since) plus that
// noise, turned from the marked pose's frame into the map's.
TEST(PhaseFilterTrack, TheMotionSinceTheMarkIsThePriorWithoutTheMarkedUncertainty) {
  PhaseFilterTrack track = lab_desks_track();
  std::optional<std::pair<core::Pose2D, Eigen::Matrix3d>> marked;
  std::size_t checked = 0, starts = 0;
  at_each_segment(track, [&] {
    const auto prior = track.since_mark();
    const auto motion = track.motion_since_mark();
    EXPECT_EQ(prior.has_value(), motion.has_value());
    if (track.starts() == starts && prior && motion && marked) {
      const core::Pose2D moved = core::compose(marked->first, motion->first);
      EXPECT_NEAR(moved.x, prior->first.x, 1e-9);
      EXPECT_NEAR(moved.y, prior->first.y, 1e-9);
      EXPECT_NEAR(core::wrap_to_pi(moved.yaw - prior->first.yaw), 0.0, 1e-9);
      Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
      F(0, 2) = -(moved.y - marked->first.y);
      F(1, 2) = moved.x - marked->first.x;
      Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
      const double c = std::cos(marked->first.yaw), s = std::sin(marked->first.yaw);
      R.topLeftCorner<2, 2>() << c, -s, s, c;
      const Eigen::Matrix3d expected = F * marked->second * F.transpose() + R * motion->second * R.transpose();
      EXPECT_LE((expected - prior->second).norm(), 1e-9 * prior->second.norm());
      EXPECT_GT(motion->second(0, 0), 0.0);  // the travel's noise is there
      ++checked;
    }
    starts = track.starts();
    track.mark();
    marked = std::make_pair(track.pose(), track.covariance());
  });
  EXPECT_GT(checked, 50u);
  track.unmark();
  EXPECT_FALSE(track.motion_since_mark());
}

// lab_desks simulated with `settings`, cut to 7 m (88 s at 8 cm/s) to keep
// the tests short, fed with `window`; `each(t, track, truth)` after every
// odometry sample.
template <class Each>
void simulated_lab_desks(const std::string& name, std::vector<std::string> settings, const WindowOptions& window,
                         Each each) {
  const std::string d = test::temp_dir("phase_filter_track_" + name);
  settings.push_back("path.length=7");
  sim::simulate(sim::Scenario::load(RELOCK_SOURCE_DIR "/config/lab_desks.ini", settings), d);
  const test::Recording r = test::load_recording(d + "/lab_desks");
  PhaseFilterTrack track(r.tags, r.mounts, SegmentOptions{}, window, GlobalStartOptions{});
  feed(r, window, track, [&](double t, const auto&) { each(t, track, r.truth); });
}

// No multipath (rho 0), the reads weighed by the simulator's white phase
// noise (0.1 rad) and taken as white (multipath_correlation_m 1 mm, under
// the 1-4 cm between a link's reads): the filter's model holds, and its
// health since it last started (a window longer than the run) is 1 within
// three of its standard errors, sqrt(2 / dof), at the bundled read rate
// (measured 1.004, dof 24000) and at a quarter of it (1.06, dof 1100: most
// reads 4 cm apart open a new piece). With the default sharing over 5 cm
// the filter claims more than white reads err, and the health is below 1
// (0.85 at the bundled rate): the bound is one-sided there.
TEST(PhaseFilterTrack, AConsistentRunsHealthIsOneAtEitherReadRate) {
  WindowOptions w;
  w.filter_health = "weigh";  // kept only where asked; weigh leaves the filter's own track as it is
  w.phase_std = 0.1;
  w.filter_health_window_m = 1000.0;
  w.multipath_correlation_m = 0.001;
  for (const std::string round_s : {"0.01", "0.04"}) {
    SCOPED_TRACE("rfid.round_s = " + round_s);
    double statistic = 0.0, dof = 0.0;
    simulated_lab_desks("clean_" + round_s, {"rfid.rho=0", "rfid.round_s=" + round_s}, w,
                        [&](double, const PhaseFilterTrack& track, const core::Trajectory&) {
                          statistic = track.health().statistic();
                          dof = track.health().dof();
                        });
    ASSERT_GT(dof, 100.0);
    EXPECT_NEAR(statistic, 1.0, 3 * std::sqrt(2.0 / dof)) << "dof " << dof;
  }
}

// Lifted 5.7 cm at 40 s (the odometry does not see it: a slip sideways),
// the filter's reads contradict it: its health (window 1 m) is within its
// bound before the lift and beyond it within 0.3 m of travel after (0.63
// before, 1.95 at the first estimate after, against a bound of 1.28).
// filter_health = both: the fused filter may weigh the filter's pose only
// once its reads judged it and while they find it consistent, so not from
// then until the filter started again from a segment estimate (within 1 m,
// lost_after contradicting estimates), after which it ends nearer the
// truth than the lift put it. The old rule
// (filter_restart_nis) does not restart here: the mean innovation^2 over
// the shared variance is 1.3 at the first estimate after the lift, then
// 0.15-0.3 (the filter's own reads pull it back more slowly).
TEST(PhaseFilterTrack, ALiftTheOdometryMissesMakesItUnhealthyAndRestartsIt) {
  WindowOptions w;
  w.filter_health = "both";
  double travel_at_lift = -1.0, travel = 0.0, last_x = 0.0, last_y = 0.0;
  bool first = true, unhealthy_before = false;
  double left_out_at = -1.0, restarted_at = -1.0, end_error = 1.0;
  std::size_t restarts_before = 0;
  simulated_lab_desks("lift", {"path.kidnap=40 0.04 0.04 0"}, w,
                      [&](double t, const PhaseFilterTrack& track, const core::Trajectory& truth) {
                        const auto at = truth.interpolate(t);
                        if (!at) return;
                        const core::Pose2D g = *at;
                        if (!first) travel += std::hypot(g.x - last_x, g.y - last_y);
                        first = false;
                        last_x = g.x, last_y = g.y;
                        if (!track.live()) return;
                        if (t < truth.poses().front().t + 40.0) {  // the lift's time from the start
                          // Not weighed before its reads judge it (one independent read).
                          EXPECT_EQ(track.weighable(), track.health().judged());
                          unhealthy_before = unhealthy_before || !track.health().consistent();
                          restarts_before = track.restarts();
                          return;
                        }
                        if (travel_at_lift < 0) travel_at_lift = travel;
                        if (left_out_at < 0 && !track.health().consistent()) {
                          EXPECT_FALSE(track.weighable());
                          left_out_at = travel - travel_at_lift;
                        }
                        if (restarted_at < 0 && track.restarts() > restarts_before) restarted_at = travel - travel_at_lift;
                        end_error = std::hypot(track.pose().x - g.x, track.pose().y - g.y);
                      });
  EXPECT_FALSE(unhealthy_before);
  EXPECT_EQ(restarts_before, 0u);
  ASSERT_GE(left_out_at, 0.0) << "never judged inconsistent after the lift";
  EXPECT_LT(left_out_at, 0.3);
  ASSERT_GE(restarted_at, 0.0) << "never restarted after the lift";
  EXPECT_LT(restarted_at, 1.0);
  EXPECT_LT(end_error, 0.04 * std::sqrt(2.0));
}

}  // namespace
}  // namespace relock::rfid
