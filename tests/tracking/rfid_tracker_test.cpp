// RFID-only tracking on simulated runs with known truth: from a known and
// an unknown start, and through each fault the tracker must survive.
#include "relock/tracking/rfid_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "relock/core/error.h"
#include "relock/eval/trajectory_metrics.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/sim/simulator.h"
#include "test_util.h"
#include "tracking/recording.h"

namespace relock::tracking {
namespace {

using test::Recording;

Recording load(const std::string& base) { return test::load_recording(base); }
const Recording& bundled(const std::string& name) { return test::bundled_recording(name); }

std::unique_ptr<RfidTracker> track(const Recording& r, bool known_start, const core::TagMap* tags = nullptr,
                                   const RfidTrackingOptions& o = {}) {
  std::optional<core::Pose2D> start;
  if (known_start) start = r.truth.poses().front().pose;
  auto t = std::make_unique<RfidTracker>(tags ? *tags : r.tags, r.mounts, o, start);
  for (const auto& e : r.events) t->process(e);
  t->finish();
  return t;
}

// Mean position error over the estimate's poses in [t0, t1].
double mean_error(const core::Trajectory& est, const core::Trajectory& truth, double t0, double t1) {
  double sum = 0;
  std::size_t n = 0;
  for (const auto& p : est.poses()) {
    if (p.t < t0 || p.t > t1) continue;
    const auto q = truth.interpolate(p.t);
    if (!q) continue;
    sum += std::hypot(p.pose.x - q->x, p.pose.y - q->y);
    ++n;
  }
  return n ? sum / n : INFINITY;
}

std::size_t rejected(const RfidTracker& t, const std::string& reason) {
  const auto it = t.counts().rejected.find(reason);
  return it == t.counts().rejected.end() ? 0 : it->second;
}

TEST(RfidTracker, NoiselessRunIsTrackedWithinMillimetresFromAnUnknownStart) {
  sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/lab_o.ini",
                                        {"rfid.sigma_phase=0", "rfid.rho=0", "rfid.shadowing_db=0", "odometry.sigma_left=0",
                                         "odometry.sigma_right=0", "lidar.enabled=false", "path.length=4"});
  const auto out = sim::simulate(s, test::temp_dir("rfid_noiseless"));
  const Recording r = load(out.rawlog.substr(0, out.rawlog.size() - 7));
  const auto t = track(r, false);
  ASSERT_EQ(t->counts().global_fixes, 1u);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e);
  // Exact phase, exact odometry: only the reader's 2 pi / 4096 quantization is left.
  EXPECT_LT(e->ate_max, 0.005);
  EXPECT_LT(e->yaw_rmse_deg, 0.3);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);
}

// lab_o: sigma_phase 0.1 rad, rho 0.3 with two reflecting walls, odometry
// 2 mm per wheel per cm (its dead reckoning ends ~0.3 m off). Measured over
// 10 seeds (docs/BENCHMARKS.md): 3.3 cm mean after 1 m, at most 4.8 cm.
TEST(RfidTracker, LabOIsTrackedFromAnUnknownStart) {
  const Recording& r = bundled("lab_o");
  const auto t = track(r, false);
  EXPECT_EQ(t->counts().global_fixes, 1u);
  EXPECT_GT(t->counts().last_margin, RfidTrackingOptions{}.global.min_margin);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e && e->ate_mean_after_1m);
  EXPECT_LT(*e->ate_mean_after_1m, 0.06);
  EXPECT_LT(e->yaw_rmse_deg, 4.0);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);  // the path before the fix is placed by it
}

// lab_desks: 42 reference tags along the corridor; slips of 30 % over 10 cm
// that turn the dead reckoning by ~5 degrees each.
TEST(RfidTracker, LabDesksBeatsOdometryTenfold) {
  const Recording& r = bundled("lab_desks");
  const auto t = track(r, true);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e && e->ate_mean_after_1m);
  EXPECT_LT(*e->ate_mean_after_1m, 0.03);
  EXPECT_GT(t->counts().accepted, 80u);
  EXPECT_EQ(t->counts().reads_target, 38895u);  // the targets' reads are not the tracker's
  for (const auto& est : t->estimates()) {
    if (est.accepted) {
      EXPECT_LT(std::sqrt(est.covariance(0, 0) + est.covariance(1, 1)), 0.1);
    }
  }
}

// [window] output = filtered: a per-read phase filter (rfid::PhaseFilter)
// carries the pose between the segment estimates instead of the odometry.
// On lab_desks over seeds 1-10 (docs/BENCHMARKS.md) it took the error after
// 1 m to 0.22-0.65 of the segment chain's and the heading RMSE to
// 0.37-0.72 of it, seed by seed; on the bundled recording both must be
// under 0.8 of the chain's. And causal: each pose is the same whether the
// recording goes on or stops there.
TEST(RfidTracker, FilteredOutputIsCausalAndFollowsThePhasesCloserThanTheChain) {
  const Recording& r = bundled("lab_desks");
  RfidTrackingOptions filtered, chain_options;
  filtered.window.output = "filtered";
  chain_options.window.output = "causal";
  const auto chain = track(r, true, nullptr, chain_options);
  const auto f = track(r, true, nullptr, filtered);
  const auto ec = eval::trajectory_errors(chain->trajectory(), r.truth);
  const auto ef = eval::trajectory_errors(f->trajectory(), r.truth);
  ASSERT_TRUE(ec && ec->ate_mean_after_1m && ef && ef->ate_mean_after_1m);
  EXPECT_LT(*ef->ate_mean_after_1m, 0.8 * *ec->ate_mean_after_1m);
  EXPECT_LT(ef->yaw_rmse_deg, 0.8 * ec->yaw_rmse_deg);
  EXPECT_GT(f->filter_reads(), 10000u);
  // Its reads never contradicted it (no check asked for: a false alarm).
  EXPECT_EQ(f->filter_suspicions(), 0u);
  EXPECT_DOUBLE_EQ(ef->coverage, 1.0);
  // The segment estimates (the fused filter's input) are the chain's.
  ASSERT_EQ(f->estimates().size(), chain->estimates().size());
  for (std::size_t i = 0; i < f->estimates().size(); ++i) EXPECT_EQ(f->estimates()[i].pose.x, chain->estimates()[i].pose.x);
  // Stopped half way, the track so far is the same.
  const double t_half = 0.5 * (r.truth.start_time() + r.truth.end_time());
  RfidTracker part(r.tags, r.mounts, filtered, r.truth.poses().front().pose);
  for (const auto& e : r.events) {
    if (const auto* o = std::get_if<io::OdometryEvent>(&e); o && o->sample.t > t_half) break;
    part.process(e);
  }
  const auto& a = part.trajectory().poses();
  const auto& b = f->trajectory().poses();
  ASSERT_GT(a.size(), 100u);
  ASSERT_LE(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) differ += a[i].t != b[i].t || a[i].pose.x != b[i].pose.x || a[i].pose.yaw != b[i].pose.yaw;
  EXPECT_EQ(differ, 0u);
}

// lab_kidnap: 30 s in, the robot is carried 3 m to the other lane; the
// odometry does not see it. At the pose the filter holds, its reads then
// come from tags behind its antennas or beyond their reach (seed 1: 99 %
// of them in the first second, against 0.2-1.6 % at the right pose on the
// simulated sites), so it asks the estimator for a check, and ~0.5 m of path (2.5 s)
// of the irregular tag field places the robot: 10 seeds back within
// 2.45-2.65 s (docs/BENCHMARKS.md). The segment chain alone waits for
// lost_after contradicting segments, then local searches around the
// dead-reckoned pose, which a 3 m lift defeats: 21-40 s.
TEST(RfidTracker, AKidnappedFilterHasItsTrackCheckedAndIsBackWithinSeconds) {
  const Recording& r = bundled("lab_kidnap");
  RfidTrackingOptions filtered, chain_options;
  filtered.window.output = "filtered";
  chain_options.window.output = "causal";
  const auto f = track(r, true, nullptr, filtered), chain = track(r, true, nullptr, chain_options);
  const double tk = r.truth.start_time() + 30.0;
  EXPECT_LE(eval::time_to_recover(f->trajectory(), r.truth, tk, r.truth.end_time(), 0.3), 5.0);
  EXPECT_GT(eval::time_to_recover(chain->trajectory(), r.truth, tk, r.truth.end_time(), 0.3), 5.0);
  EXPECT_GE(f->filter_suspicions(), 1u);
  EXPECT_GE(f->counts().checks_moved, 1u);
  EXPECT_EQ(chain->counts().checks, 0u);
}

// [window] odometry_covariance = propagated: the odometry between anchors
// weighs by its covariance propagated along the samples, so that the
// window cannot slide the path sideways without turning it (the sideways
// error of a differential drive is its heading error integrated). On
// lab_desks (2 mm per wheel per sample, slips) it is the better model:
// 10-seed means 1.26 -> 0.90 cm (docs/BENCHMARKS.md); on this recording
// 1.69 -> 0.97 cm.
TEST(RfidTracker, PropagatedOdometryCovarianceTracksLabDesksCloser) {
  const Recording& r = bundled("lab_desks");
  RfidTrackingOptions diagonal, propagated;
  diagonal.window.odometry_covariance = "diagonal";
  propagated.window.odometry_covariance = "propagated";
  // The window's model, measured on the segment chain's track.
  diagonal.window.output = propagated.window.output = "causal";
  const auto d = track(r, true, nullptr, diagonal), p = track(r, true, nullptr, propagated);
  const auto ed = eval::trajectory_errors(d->trajectory(), r.truth), ep = eval::trajectory_errors(p->trajectory(), r.truth);
  ASSERT_TRUE(ed && ep && ed->ate_mean_after_1m && ep->ate_mean_after_1m);
  EXPECT_LT(*ep->ate_mean_after_1m, 0.8 * *ed->ate_mean_after_1m);
  EXPECT_LT(ep->yaw_rmse_deg, ed->yaw_rmse_deg);
  EXPECT_DOUBLE_EQ(ep->coverage, 1.0);
}

// rho = 0.99: reflections nearly as strong as the line of sight, a
// position-dependent phase error of up to ~1 rad. With each piece's
// multipath variance measured from its RSSI the joint window trusts those
// links less and follows the odometry more; with phase_std alone for every
// read it bends the path to fit the multipath (docs/BENCHMARKS.md: 10-seed
// means). Both runs from the same known start, on the same recording.
TEST(RfidTracker, StrongMultipathMeasuredFromTheRssiWeighsLess) {
  sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/lab_o.ini",
                                        {"rfid.rho=0.99", "lidar.enabled=false", "scenario.seed=1"});
  const auto out = sim::simulate(s, test::temp_dir("rfid_rho099"));
  const Recording r = load(out.rawlog.substr(0, out.rawlog.size() - 7));
  RfidTrackingOptions rssi, constant;
  rssi.window.rssi_multipath = true;
  rssi.window.multipath_correlation_m = constant.window.multipath_correlation_m = 0.15;
  const auto measured = track(r, true, nullptr, rssi), flat = track(r, true, nullptr, constant);
  const auto em = eval::trajectory_errors(measured->trajectory(), r.truth);
  const auto ef = eval::trajectory_errors(flat->trajectory(), r.truth);
  ASSERT_TRUE(em && ef && em->ate_mean_after_1m && ef->ate_mean_after_1m);
  EXPECT_LT(*em->ate_mean_after_1m, *ef->ate_mean_after_1m);
  EXPECT_DOUBLE_EQ(em->coverage, 1.0);
}

// [window] filter_rssi_multipath: the phase filter's reads weigh with the
// multipath variance their RSSI measures, as the window's pieces do. At
// rho = 0.99 the filter's reads weighing phase_std alone bend the filtered
// track to fit the multipath (10 seeds, docs/BENCHMARKS.md: 8.1 cm; 6.7 cm
// with each link's RSSI, 5.0 cm with the window's mean and 0.15 m
// correlation; here, seed 1 from the true start: 6.5, 5.3 and 6.2 cm with
// the default correlation). Only the filter's weights differ between the
// runs, so the window's segment estimates are the same. Where there is no
// multipath the RSSI measures none beyond rssi_noise_db (the simulator's
// 2 dB shadowing): the reads weigh as before, the tracks agree. A filter
// weighing the window's RSSI needs the window to measure it.
TEST(RfidTracker, FilteredReadsWeighWithTheMultipathTheirRssiMeasures) {
  RfidTrackingOptions off, link;
  off.window.output = link.window.output = "filtered";
  off.window.rssi_multipath = link.window.rssi_multipath = true;
  link.window.filter_rssi_multipath = "link";
  RfidTrackingOptions window = off;
  window.window.filter_rssi_multipath = "window";
  {
    sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/lab_o.ini",
                                          {"rfid.rho=0.99", "lidar.enabled=false", "scenario.seed=1"});
    const auto out = sim::simulate(s, test::temp_dir("rfid_rho099_filter"));
    const Recording r = load(out.rawlog.substr(0, out.rawlog.size() - 7));
    const auto a = track(r, true, nullptr, off), b = track(r, true, nullptr, link), c = track(r, true, nullptr, window);
    const auto ea = eval::trajectory_errors(a->trajectory(), r.truth), eb = eval::trajectory_errors(b->trajectory(), r.truth);
    const auto ec = eval::trajectory_errors(c->trajectory(), r.truth);
    ASSERT_TRUE(ea && eb && ec && ea->ate_mean_after_1m && eb->ate_mean_after_1m && ec->ate_mean_after_1m);
    EXPECT_LT(*eb->ate_mean_after_1m, *ea->ate_mean_after_1m);
    EXPECT_LT(*ec->ate_mean_after_1m, *ea->ate_mean_after_1m);
    EXPECT_GT(b->filter_reads(), 5000u);
    ASSERT_EQ(a->estimates().size(), b->estimates().size());
    for (std::size_t i = 0; i < a->estimates().size(); ++i) EXPECT_EQ(a->estimates()[i].pose.x, b->estimates()[i].pose.x);
  }
  {
    sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/lab_o.ini",
                                          {"rfid.rho=0", "lidar.enabled=false", "scenario.seed=1", "path.length=4"});
    const auto out = sim::simulate(s, test::temp_dir("rfid_rho0_filter"));
    const Recording r = load(out.rawlog.substr(0, out.rawlog.size() - 7));
    const auto a = track(r, true, nullptr, off), b = track(r, true, nullptr, link);
    const auto ea = eval::trajectory_errors(a->trajectory(), r.truth), eb = eval::trajectory_errors(b->trajectory(), r.truth);
    ASSERT_TRUE(ea && eb && ea->ate_mean_after_1m && eb->ate_mean_after_1m);
    EXPECT_NEAR(*eb->ate_mean_after_1m, *ea->ate_mean_after_1m, 0.1 * *ea->ate_mean_after_1m);
  }
  RfidTrackingOptions window_without = off;
  window_without.window.rssi_multipath = false;
  window_without.window.filter_rssi_multipath = "window";
  EXPECT_THROW(window_without.window.validate("x.ini"), Error);
  window_without.window.filter_rssi_multipath = "lnk";
  EXPECT_THROW(window_without.window.validate("x.ini"), Error);
}

// [window] output = smoothed: each pose as the window left it, about 1 m
// of travel after the causal estimate (the heading then has the next
// segments' reads and the path's direction to them). The causal track is
// the same as with output = causal; the smoothed one lags until the
// recording ends, then covers it.
TEST(RfidTracker, SmoothedOutputSettlesEachPoseOnceTheWindowHasPassedIt) {
  const Recording& r = bundled("lab_o");
  RfidTrackingOptions o, causal_options;
  o.window.output = "smoothed";
  causal_options.window.output = "causal";
  const auto causal = track(r, true, nullptr, causal_options);
  RfidTracker t(r.tags, r.mounts, o, r.truth.poses().front().pose);
  for (const auto& e : r.events) t.process(e);
  ASSERT_FALSE(t.smoothed_trajectory().empty());
  // Before the end: settled about window.length_m (1 m, 5 s at 0.2 m/s) behind.
  EXPECT_LT(t.smoothed_trajectory().end_time(), t.causal_trajectory().end_time() - 3.0);
  EXPECT_GT(t.smoothed_trajectory().end_time(), t.causal_trajectory().end_time() - 10.0);
  t.finish();
  EXPECT_EQ(&t.trajectory(), &t.smoothed_trajectory());
  EXPECT_DOUBLE_EQ(t.smoothed_trajectory().end_time(), t.causal_trajectory().end_time());
  ASSERT_EQ(causal->trajectory().size(), t.causal_trajectory().size());
  EXPECT_DOUBLE_EQ(causal->trajectory().poses().back().pose.x, t.causal_trajectory().poses().back().pose.x);
  const auto ec = eval::trajectory_errors(t.causal_trajectory(), r.truth), es = eval::trajectory_errors(t.trajectory(), r.truth);
  ASSERT_TRUE(ec && es && ec->ate_mean_after_1m && es->ate_mean_after_1m);
  EXPECT_DOUBLE_EQ(es->coverage, 1.0);
  // Bundled lab_o, known start: causal 3.81 cm, 2.12 deg; smoothed 3.66 cm, 1.49 deg.
  EXPECT_LT(es->yaw_rmse_deg, ec->yaw_rmse_deg);
  EXPECT_LT(*es->ate_mean_after_1m, *ec->ate_mean_after_1m);
}

// corridor_long's wet patch: from x = 14 m, for 2 m of travel, both wheels
// read 30 % more than they turn the robot forward, so the true travel is
// 1 / 1.3 of the odometry's. With [window] travel_scale_std the joint
// window estimates that scale: every window wholly on the patch (its 1 m
// of odometry is 0.77 m of floor: the newest anchor beyond x = 14.9 m) gets
// it, within 4 of its own std of 1 / 1.3, and the track there follows the
// floor rather than the wheels. Off the patch the score test leaves the
// scale out of nearly every window (the false alarms of a misspecified
// model: a few per run at most).
TEST(RfidTracker, AWetPatchIsTrackedAsAScaleOnTheTravel) {
  const Recording& r = bundled("corridor_long");
  RfidTrackingOptions scaled, plain_options;
  scaled.window.travel_scale_std = 0.3;
  plain_options.window.travel_scale_std = 0.0;
  const auto plain = track(r, true, nullptr, plain_options), t = track(r, true, nullptr, scaled);
  std::size_t on_patch = 0, off_patch = 0, off_scaled = 0;
  for (const auto& e : t->estimates()) {
    if (!e.accepted || e.global) continue;
    const auto q = r.truth.interpolate(e.t);
    ASSERT_TRUE(q);
    if (q->x > 14.9 && q->x < 16.0) {
      ++on_patch;
      ASSERT_GT(e.travel_scale_std, 0.0) << "t " << e.t - r.truth.start_time();
      EXPECT_NEAR(e.travel_scale, 1.0 / 1.3, 4 * e.travel_scale_std) << "t " << e.t - r.truth.start_time();
    } else if (q->x < 13.0 || q->x > 17.5) {
      ++off_patch;
      off_scaled += e.travel_scale_std > 0;
    }
  }
  EXPECT_GE(on_patch, 5u);
  EXPECT_GT(off_patch, 100u);
  EXPECT_LE(off_scaled, off_patch / 20) << "of " << off_patch;
  EXPECT_GE(t->counts().travel_scaled, on_patch);
  // Over the patch and the metre after it (where the plain window still
  // holds slipped links), the scaled track is several times closer (this
  // recording: 11.4 cm plain, 1.9 cm scaled; 9 windows on the patch, none
  // of 173 off it scaled).
  const double t0 = r.truth.start_time();
  double enter = NAN, leave = NAN;
  for (const auto& p : r.truth.poses()) {
    if (std::isnan(enter) && p.pose.x >= 14.0) enter = p.t;
    if (std::isnan(leave) && p.pose.x >= 17.0) leave = p.t;
  }
  ASSERT_TRUE(std::isfinite(enter) && std::isfinite(leave) && enter > t0);
  const double e_plain = mean_error(plain->trajectory(), r.truth, enter, leave);
  const double e_scaled = mean_error(t->trajectory(), r.truth, enter, leave);
  EXPECT_LT(e_scaled, e_plain / 3) << "plain " << e_plain;
}

// The wet patch's end: the windows on the patch took the travel scale
// (1 / 1.3), and the samples after them are dead-reckoned with it. Once the
// floor is dry again that falls 23 % of each segment behind; the
// prediction's covariance must say so (a bias growing with the path, the
// scale's distance from 1), else the gate rejects every fit after the
// patch and the estimator is lost. Scenario seed 4 with the propagated
// odometry covariance did exactly that before (3 times lost, 0.088 m mean
// error after 1 m, 0.020 m with the bias in the prediction, and 1.6-2.6 cm
// on the other nine seeds: docs/BENCHMARKS.md).
// corridor_long simulated with `sets` into the temporary `dir`.
Recording corridor_long(const std::vector<std::string>& sets, const std::string& dir) {
  const sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/corridor_long.ini", sets);
  const auto out = sim::simulate(s, test::temp_dir(dir));
  return load(out.rawlog.substr(0, out.rawlog.size() - 7));
}

TEST(RfidTracker, TheTrackOutlivesTheEndOfAWetPatch) {
  const Recording r = corridor_long({"scenario.seed=4"}, "wet_patch_end");
  RfidTrackingOptions o;
  o.window.odometry_covariance = "propagated";
  const auto t = track(r, true, nullptr, o);
  EXPECT_GT(t->counts().travel_scaled, 0u);
  EXPECT_EQ(t->counts().lost, 0u);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e && e->ate_mean_after_1m);
  EXPECT_LT(*e->ate_mean_after_1m, 0.04);
}

// An aisle without references: corridor_long with its references only
// within 3.5 m of each end, 23 m between (no wet patch, seed 4). Over it
// the dead reckoning drifts 2.6 m sideways before the far references come
// in reach. [segment] prediction_covariance = propagated says so (the
// heading's std turned sideways, ~ travel x sigma_yaw), so those first
// segments are placed by the search over the prediction's 3-sigma ellipse
// (search_std_m, [global_start] relocal_sigma) rather than fitted from a
// pose metres off. Within 2 m of travel (6.7 s at 0.3 m/s) of the first
// far reference read the track must be within 0.1 m of the truth and stay
// there: the search's fix is a few centimetres off (its 2 m of path, the
// phase and wheel noise) and the segments after it close in; 0.1 m is
// ~8 x the tracker's 1.2 cm mean error where the references are in reach
// (the first 3 m, checked below), a fortieth of the drift. Measured: 4.6 s;
// the defaults (diagonal prediction, 1.5 m relocal radius) fit from 2.6 m
// off, are lost twice and back after 9.2 s (docs/BENCHMARKS.md, session 10).
TEST(RfidTracker, AnAisleWithoutReferencesIsFoundAgainWhereTheyComeBack) {
  const Recording r = corridor_long({"scenario.seed=4", "odometry.slips=", "lidar.enabled=false",
                                     "tags.reference_rows=0.5 0.1 3.5 0.1 1.0 0.8; 0.5 2.3 3.5 2.3 1.0 0.8; "
                                     "26.5 0.1 31.5 0.1 1.0 0.8; 26.5 2.3 31.5 2.3 1.0 0.8"},
                                    "aisle");
  double t_far = INFINITY;
  for (const auto& e : r.events)
    if (const auto* f = std::get_if<io::RfidEvent>(&e))
      for (const auto& read : f->reads)
        if (const core::Tag* tag = r.tags.find(read.epc); tag && tag->role == core::TagRole::kReference && *tag->x > 20)
          t_far = std::min(t_far, read.t);
  ASSERT_TRUE(std::isfinite(t_far));
  RfidTrackingOptions o;
  o.window.output = "causal";
  o.segment.prediction_covariance = "propagated";
  o.segment.search_std_m = 0.3;
  o.global.relocal_sigma = 3.0;
  const auto t = track(r, true, nullptr, o);
  const double t0 = r.truth.start_time();
  // The tolerance's base: the track where the references are in reach.
  EXPECT_LT(mean_error(t->trajectory(), r.truth, t0, t0 + 10.0), 0.02);
  EXPECT_LE(eval::time_to_recover(t->trajectory(), r.truth, t_far, r.truth.end_time(), 0.1), 2.0 / 0.3);
  EXPECT_EQ(t->counts().lost, 0u);
  EXPECT_GE(t->counts().wide_fixes, 1u);
}

// A reader a quarter as fast (88 reference reads/s: 12 per 0.15 m
// segment at 0.3 m/s): each link is still read more than once per
// correlation length, so the segments carry nearly the information of the
// bundled rate, and [segment] min_information = 1 (without the count)
// accepts them. Under the count (min_reads = 20, the default) the tracker
// refuses all 209 segments and its track is the odometry's, 1.8 m off
// (docs/BENCHMARKS.md, session 9: 4.4 cm RMSE with the information).
TEST(RfidTracker, AQuarterOfTheReadRateStillFixesOnTheSegmentsInformation) {
  const Recording r = corridor_long({"rfid.round_s=0.04"}, "quarter_rate");
  RfidTrackingOptions o;
  o.segment.min_reads = 0;
  o.segment.min_information = 1.0;
  const auto t = track(r, true, nullptr, o);
  EXPECT_GT(2 * t->counts().accepted, t->counts().segments);
  EXPECT_EQ(t->counts().lost, 0u);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e && e->ate_mean_after_1m);
  // A tenth of the odometry's error: a track of the odometry's fails it.
  EXPECT_LT(*e->ate_mean_after_1m, 0.18);
  // The count refuses every segment.
  const auto counted = track(r, true);
  EXPECT_EQ(counted->counts().accepted, 0u);
}

TEST(RfidTracker, RfidSilentFor30sTheTrackGoesOnByOdometryAndRelocks) {
  const Recording& clean = bundled("lab_desks");
  Recording r = clean;
  const double t0 = r.truth.start_time() + 40, t1 = t0 + 30;
  test::drop_rfid_between(r, t0, t1);
  const auto t = track(r, true);
  EXPECT_GT(rejected(*t, "too few reference reads in the segment"), 5u);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);
  // The covariance grew through the silence.
  double std_in_gap = 0;
  for (const auto& est : t->estimates())
    if (est.t > t1 - 1 && est.t < t1) std_in_gap = std::sqrt(est.covariance(0, 0));
  EXPECT_GT(std_in_gap, 0.03);
  EXPECT_LT(mean_error(t->trajectory(), r.truth, t1 + 10, t1 + 30), 0.04);
}

TEST(RfidTracker, OneAntennaStillTracksWithKnownStart) {
  Recording r = bundled("lab_desks");
  r.mounts.resize(1);
  const auto t = track(r, true);
  EXPECT_GT(t->counts().reads_unplaced, 0u);  // port 2's reads have no mount now
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e && e->ate_mean_after_1m);
  EXPECT_LT(*e->ate_mean_after_1m, 0.05);
}

TEST(RfidTracker, AReferenceTagSurveyedOneMetreOffIsLeftOut) {
  const Recording& r = bundled("lab_desks");
  core::TagMap moved;
  int k = 0;
  for (auto tag : r.tags.tags()) {
    if (tag.role == core::TagRole::kReference && ++k == 10) *tag.x += 1.0;
    moved.add(tag);
  }
  const auto t = track(r, true, &moved);
  EXPECT_GT(t->counts().tags_left_out, 0u);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e && e->ate_mean_after_1m);
  EXPECT_LT(*e->ate_mean_after_1m, 0.04);
}

TEST(RfidTracker, ReadsOfUnknownEpcsAreCountedAndChangeNothing) {
  const Recording& clean = bundled("lab_desks");
  Recording r = clean;
  std::size_t injected = 0;
  for (auto& e : r.events)
    if (auto* rf = std::get_if<io::RfidEvent>(&e); rf && !rf->reads.empty()) {
      core::RfidRead stray = rf->reads.front();
      stray.epc = "DEADBEEF0000000000000000";
      rf->reads.push_back(stray);
      ++injected;
    }
  const auto a = track(clean, true), b = track(r, true);
  EXPECT_EQ(b->counts().reads_unknown_epc, injected);
  ASSERT_EQ(a->trajectory().size(), b->trajectory().size());
  EXPECT_DOUBLE_EQ(a->trajectory().poses().back().pose.x, b->trajectory().poses().back().pose.x);
}

TEST(RfidTracker, GarbagePhaseMakesSegmentsRejectedNotFollowed) {
  Recording r = bundled("lab_desks");
  const double t0 = r.truth.start_time() + 50, t1 = t0 + 6;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  for (auto& e : r.events)
    if (auto* rf = std::get_if<io::RfidEvent>(&e))
      for (auto& read : rf->reads)
        if (read.t > t0 && read.t < t1) read.phase = phase(rng);
  const auto t = track(r, true);
  std::size_t bad = 0;
  for (const auto& est : t->estimates())
    if (est.t > t0 && est.t < t1 + 1.5 && !est.accepted) ++bad;
  EXPECT_GE(bad, 3u);
  EXPECT_LT(mean_error(t->trajectory(), r.truth, t0, t1 + 20), 0.05);
}

}  // namespace
}  // namespace relock::tracking
