// ISAR-SAR RFID-only tracking on simulated runs with known truth: a
// noiseless known-answer pass, noisy runs, and the faults it must survive.
#include "relock/tracking/isar_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "relock/core/error.h"
#include "relock/eval/trajectory_metrics.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/tag_localization.h"
#include "relock/sim/simulator.h"
#include "relock/tracking/odometry_tracker.h"
#include "test_util.h"
#include "tracking/recording.h"

namespace relock::tracking {
namespace {

using test::Recording;

std::unique_ptr<IsarTracker> track(const Recording& r, bool known_start, const rfid::IsarOptions& o = {}) {
  std::optional<core::Pose2D> start;
  if (known_start) start = r.truth.poses().front().pose;
  auto t = std::make_unique<IsarTracker>(r.tags, r.mounts, o, RfidTrackingOptions{}, start);
  for (const auto& e : r.events) t->process(e);
  t->finish();
  return t;
}

Recording simulate(const std::string& config, const std::vector<std::string>& set, const std::string& name) {
  const sim::Scenario s = sim::Scenario::load(std::string(RELOCK_SOURCE_DIR) + "/config/" + config, set);
  const auto out = sim::simulate(s, test::temp_dir(name));
  return test::load_recording(out.rawlog.substr(0, out.rawlog.size() - 7));
}

std::size_t followed(const IsarTracker& t, const std::string& reason) {
  const auto& steps = t.isar().candidates()[t.isar().chosen()].steps;
  const auto it = steps.followed.find(reason);
  return it == steps.followed.end() ? 0 : it->second;
}

// The largest error over the estimate's poses (against the truth at their times).
double max_error(const core::Trajectory& est, const core::Trajectory& truth, double t0 = -1e300, double t1 = 1e300) {
  double worst = 0;
  for (const auto& p : est.poses()) {
    if (p.t < t0 || p.t > t1) continue;
    const auto q = truth.interpolate(p.t);
    if (q) worst = std::max(worst, std::hypot(p.pose.x - q->x, p.pose.y - q->y));
  }
  return worst;
}

std::vector<core::RfidRead> all_reads(const Recording& r) {
  std::vector<core::RfidRead> reads;
  for (const auto& e : r.events)
    if (const auto* rf = std::get_if<io::RfidEvent>(&e)) reads.insert(reads.end(), rf->reads.begin(), rf->reads.end());
  return reads;
}

// Mean error of the located target tags localized from a trajectory.
double target_error(const Recording& r, const core::Trajectory& trajectory) {
  double sum = 0;
  std::size_t n = 0;
  for (const auto& res : rfid::locate_tags(all_reads(r), trajectory, r.mounts, r.tags, rfid::TagLocalizationOptions{}))
    if (res.tag.role == core::TagRole::kTarget && res.estimate.status != rfid::TagStatus::kNotLocated)
      if (const auto e = rfid::position_error(res.tag, res.estimate.position)) sum += *e, ++n;
  return n ? sum / n : INFINITY;
}

OdometryTracker dead_reckoning(const Recording& r) {
  OdometryTracker odo(r.truth.poses().front().pose);
  for (const auto& e : r.events) odo.process(e);
  return odo;
}

// Whether each pose of `est` in (t0, t1] follows the previous one by the
// odometry's increment between the same times.
bool follows_odometry(const core::Trajectory& est, const core::Trajectory& odo, double t0, double t1) {
  const auto& p = est.poses();
  std::size_t n = 0;
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (p[i - 1].t <= t0 || p[i].t > t1) continue;
    const auto a = odo.interpolate(p[i - 1].t), b = odo.interpolate(p[i].t);
    if (!a || !b) return false;
    const core::Pose2D inc = core::relative(*b, *a), got = core::relative(p[i].pose, p[i - 1].pose);
    if (std::hypot(inc.x - got.x, inc.y - got.y) > 1e-6 || std::abs(core::wrap_to_pi(inc.yaw - got.yaw)) > 1e-6) return false;
    ++n;
  }
  return n > 0;
}

TEST(IsarOptions, BadValuesAreRefusedNamingTheKey) {
  const auto refused = [](const std::function<void(rfid::IsarOptions&)>& edit, const std::string& key) {
    rfid::IsarOptions o;
    edit(o);
    try {
      o.validate("run.ini");
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("run.ini: [isar] " + key), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << key << " accepted";
  };
  refused([](auto& o) { o.length_cells = 4; }, "length_cells");
  refused([](auto& o) { o.heading_ranges_deg = {"2", "x"}; }, "heading_ranges_deg");
  refused([](auto& o) { o.length_ranges_m = {}; }, "length_ranges_m");
  refused([](auto& o) { o.length_ranges_m = {"0"}; }, "length_ranges_m");
  refused([](auto& o) { o.prior = "gps"; }, "prior");
  refused([](auto& o) { o.reference = "last"; }, "reference");
  refused([](auto& o) { o.step_m = 0; }, "step_m");
  refused([](auto& o) { o.passes = 0; }, "passes");
  refused([](auto& o) { o.read_correlation_m = 0; }, "read_correlation_m");
  EXPECT_NO_THROW(rfid::IsarOptions{}.validate("run.ini"));
}

// A straight pass along the bench, exact phase (every bench tag a
// reference: tags ahead, abeam and behind fix both coordinates) and exact
// odometry but for a wet patch where both wheels read 20 % long for 1 m:
// the odometry is 20 cm off at the end. Each step's end can then only be as
// far from the truth as the move grid allows: a cell is dl = 2 L / 10
// along the move and l dh = step 2 H / 10 across it; a step the slip ends
// in has its odometry shape wrong by up to one more length cell.
TEST(IsarTracker, NoiselessStraightPassIsTrackedWithinTheMoveGrid) {
  const Recording r = simulate("corridor_bench.ini",
                               {"rfid.sigma_phase=0", "rfid.rho=0", "rfid.shadowing_db=0", "odometry.sigma_left=0",
                                "odometry.sigma_right=0", "path.length=5", "odometry.slips=2.7 1.7 1.0 0.2 1",
                                "tags.reference_every=1"},
                               "isar_noiseless");
  const rfid::IsarOptions o;
  const auto t = track(r, true, o);
  const auto& chosen = t->isar().candidates()[t->isar().chosen()];
  // 2 cm per 10 cm step of slip: the loop must keep a trajectory whose
  // length range covers it; those of +-1 cm lose the track, and their SAR
  // references show it.
  EXPECT_GE(chosen.length_range, 0.02 - 1e-12);
  for (const auto& c : t->isar().candidates()) {
    if (c.length_range < 0.015) {
      EXPECT_GT(c.sar_error_m, 3 * chosen.sar_error_m);
    }
  }
  const double dl = 2 * chosen.length_range / (o.length_cells - 1);
  const double across = o.step_m * 2 * chosen.heading_range / (o.heading_cells - 1);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);
  EXPECT_LT(max_error(t->trajectory(), r.truth), std::hypot(dl, across) + dl);
  EXPECT_LT(e->ate_mean, dl / 2);
  EXPECT_GT(max_error(dead_reckoning(r).trajectory(), r.truth), 0.19);  // what the ISAR corrected

  // Later passes replay the run with every link's reference fixed from the
  // first pass's trajectory: a trajectory within the grid of the truth
  // gives references that keep the replay within the same bound.
  rfid::IsarOptions o3 = o;
  o3.passes = 2;
  const auto t3 = track(r, true, o3);
  const auto& chosen3 = t3->isar().candidates()[t3->isar().chosen()];
  const double dl3 = 2 * chosen3.length_range / (o.length_cells - 1);
  const double across3 = o.step_m * 2 * chosen3.heading_range / (o.heading_cells - 1);
  const auto e3 = eval::trajectory_errors(t3->trajectory(), r.truth);
  ASSERT_TRUE(e3);
  EXPECT_DOUBLE_EQ(e3->coverage, 1.0);
  EXPECT_EQ(chosen3.steps.steps, chosen.steps.steps);
  EXPECT_LT(max_error(t3->trajectory(), r.truth), std::hypot(dl3, across3) + dl3);
  EXPECT_LT(e3->ate_mean, dl3 / 2);
}

// Exact phases and exact odometry: every step's centre move is the true one
// and scores highest, so the first pass is exact, the references a replay
// takes from it are the true ones, and the replays are exact too: any other
// move of the grid is a cell (2 L / 10 >= 2 mm) off.
TEST(IsarTracker, ReplaysOfAnExactTrackStayExact) {
  const Recording r = simulate("corridor_bench.ini",
                               {"rfid.sigma_phase=0", "rfid.rho=0", "rfid.shadowing_db=0", "odometry.sigma_left=0",
                                "odometry.sigma_right=0", "path.length=2", "tags.reference_every=1"},
                               "isar_replay_exact");
  rfid::IsarOptions o;
  o.passes = 2;
  const auto t = track(r, true, o);
  const auto& chosen = t->isar().candidates()[t->isar().chosen()];
  const double cell = 2 * chosen.length_range / (o.length_cells - 1);
  EXPECT_GT(chosen.steps.matched, 0u);
  EXPECT_LT(max_error(t->trajectory(), r.truth), cell / 2);
}

// Exact phases, no multipath, noisy odometry (lab_o's 2 mm per wheel per
// 1 cm sample): the matching function's joint optimum over all steps is the
// truth but for the odometry's shape within each 0.1 m step (a few mm) and
// the robot's heading, held from the causal pass (its error turns the
// antennas' 0.2 m lever), so the refinement must come closer to the truth
// than the causal pass, which fixes each step against references that carry
// the track's past error. (Measured: 2.5 cm causal, 1.5 cm refined, 0.3 cm
// with the heading step; yaw 2.2 -> 1.0 deg.)
TEST(IsarTracker, TheJointRefinementComesCloserToTheTruthWithExactPhases) {
  const Recording r = simulate("lab_o.ini", {"rfid.sigma_phase=0", "rfid.rho=0", "rfid.shadowing_db=0", "path.length=4"},
                               "isar_refine_exact");
  rfid::IsarOptions forward, refine;
  forward.refine_iterations = 0;
  refine.refine_heading = false;  // the heading held, as the comment above has it
  const auto causal_tracker = track(r, true, forward);
  const auto causal = eval::trajectory_errors(causal_tracker->trajectory(), r.truth);
  const auto refined = eval::trajectory_errors(track(r, true, refine)->trajectory(), r.truth);
  // And with the heading from the refined track's centred chord (the default).
  const auto headed_tracker = track(r, true);
  const auto headed = eval::trajectory_errors(headed_tracker->trajectory(), r.truth);
  // Each run is reported (summary.json): none when off; two by default, the
  // first gaining and stopping by convergence, not at the iteration limit,
  // with exact phases (5-10 steps measured).
  EXPECT_TRUE(causal_tracker->isar().refinements().empty());
  const auto& runs = headed_tracker->isar().refinements();
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].stopped_by, "converged");
  EXPECT_GT(runs[0].iterations, 0u);
  EXPECT_GT(runs[0].objective_gain, 0.0);
  EXPECT_GT(runs[0].free_boundaries, 0u);
  EXPECT_GE(runs[1].objective_gain, 0.0);
  ASSERT_TRUE(headed);
  ASSERT_TRUE(causal && refined);
  EXPECT_LT(refined->ate_mean, causal->ate_mean);
  // The held heading was the rest: taken from the refined positions it is
  // better than the causal chord's, and so are the positions refined with it.
  EXPECT_LT(headed->yaw_rmse_deg, causal->yaw_rmse_deg);
  EXPECT_LT(headed->ate_mean, refined->ate_mean);
}

// The causal pass alone, the refinement with the causal heading held, and
// with the heading step too, against the truth (rigid steps as `rigid`).
struct Refinements {
  std::optional<eval::TrajectoryErrors> causal, refined, headed;
  rfid::IsarRefinement run;  // the held-heading refinement's report
  std::size_t steps = 0;     // its chosen trajectory's steps
};
Refinements refinements(const Recording& r, bool rigid) {
  rfid::IsarOptions forward, refine, headed;
  forward.refine_iterations = 0;
  refine.refine_heading = false;
  refine.refine_rigid_steps = headed.refine_rigid_steps = rigid;
  Refinements out;
  out.causal = eval::trajectory_errors(track(r, true, forward)->trajectory(), r.truth);
  const auto refined = track(r, true, refine);
  out.refined = eval::trajectory_errors(refined->trajectory(), r.truth);
  out.run = refined->isar().refinements().at(0);
  out.steps = refined->isar().candidates()[refined->isar().chosen()].steps.steps;
  out.headed = eval::trajectory_errors(track(r, true, headed)->trajectory(), r.truth);
  return out;
}

// The same with turns in place (a 1 m square driven by waypoints, 90 degrees
// on the spot at each corner): a turn's steps have no chord (the antennas
// travel, the robot's centre does not), so they cannot scale; the chain of
// boundaries must still run through them, or each corner pins the causal
// error it reached and the refinement gains only between corners.
TEST(IsarTracker, TheJointRefinementRunsThroughTurnsInPlace) {
  const Recording r = simulate("lab_o.ini",
                               {"rfid.sigma_phase=0", "rfid.rho=0", "rfid.shadowing_db=0", "path.type=waypoints",
                                "path.waypoints=3.5 0.9; 3.5 1.9; 2.5 1.9; 2.5 0.9"},
                               "isar_refine_turns");
  const Refinements e = refinements(r, true);
  ASSERT_TRUE(e.causal && e.refined && e.headed);
  ASSERT_TRUE(std::isfinite(e.refined->ate_max) && std::isfinite(e.headed->ate_max));
  // Every boundary but the given start moves: none is pinned by a corner.
  EXPECT_EQ(e.run.free_boundaries, e.steps);
  EXPECT_LT(e.refined->ate_mean, e.causal->ate_mean);
  EXPECT_LT(e.headed->ate_mean, e.causal->ate_mean);
}

// Reversing (the simulator drives forward only, so the run is built here):
// lab_o's tags and antennas, 1 cm odometry samples at 0.2 m/s with a
// seeded error of 0.6 mm and 0.1 degree per sample, one exact-phase read
// per reference tag within 3.5 m and antenna per sample. The robot drives
// 1.05 m forward, 0.3 m back, 1.05 m forward, 0.3 m back, 0.6 m forward:
// a 0.1 m step then holds each reversal in its middle, its chord ~0.
TEST(IsarTracker, TheJointRefinementHoldsReversalsInsideAStep) {
  const Recording lab = simulate("lab_o.ini", {"path.length=0.1"}, "isar_refine_reversals");
  Recording r;
  r.tags = lab.tags, r.mounts = lab.mounts;
  std::mt19937 rng(7);
  std::normal_distribution<double> along(0.0, 0.0006), turn(0.0, 0.1 * M_PI / 180);
  core::Pose2D truth{1.5, 1.0, 0.0}, odo = truth;
  double t = 100.0;
  std::vector<core::TimedPose2D> poses{{t, truth}};
  r.events.push_back(io::OdometryEvent{{t, odo}, ""});
  for (const double leg : {1.05, -0.3, 1.05, -0.3, 0.6}) {
    for (int i = 0; i < static_cast<int>(std::round(std::abs(leg) / 0.01)); ++i) {
      const double ds = std::copysign(0.01, leg);
      truth = core::compose(truth, {ds, 0.0, 0.0});
      odo = core::compose(odo, {ds + along(rng), 0.0, turn(rng)});
      t += 0.05;
      poses.push_back({t, truth});
      r.events.push_back(io::OdometryEvent{{t, odo}, ""});
      io::RfidEvent reads{t, {}, {}, ""};
      for (const auto& m : r.mounts) {
        const core::Pose2D a = core::compose(truth, {m.x, m.y, m.yaw});
        for (const auto& tag : r.tags.tags()) {
          if (tag.role != core::TagRole::kReference) continue;
          const double d = std::sqrt(std::pow(a.x - *tag.x, 2) + std::pow(a.y - *tag.y, 2) + std::pow(m.z - *tag.z, 2));
          if (d > 3.5) continue;
          core::RfidRead read;
          read.t = t, read.epc = tag.epc, read.antenna = m.port;
          read.phase = std::fmod(rfid::round_trip_phase(d, read.freq), 2 * M_PI);
          if (read.phase < 0) read.phase += 2 * M_PI;
          reads.reads.push_back(read);
        }
      }
      r.events.push_back(reads);
    }
  }
  r.truth = core::Trajectory(std::move(poses));
  const Refinements e = refinements(r, true);
  ASSERT_TRUE(e.causal && e.refined && e.headed);
  ASSERT_TRUE(std::isfinite(e.refined->ate_max) && std::isfinite(e.headed->ate_max));
  EXPECT_GT(e.run.objective_gain, 0.0);
  EXPECT_LT(e.refined->ate_mean, e.causal->ate_mean);
  EXPECT_LT(e.refined->ate_max, e.causal->ate_max);
  EXPECT_LT(e.headed->ate_mean, e.causal->ate_mean);
}

// The bundled corridor_bench (sigma_phase 0.1 rad, rho 0.3, odometry 2 mm
// per wheel per 5 mm sample: 0.55 m off): over 10 seeds (docs/BENCHMARKS.md,
// with the joint refinement) the ISAR trajectory's mean error is 1.8-4.5 cm
// and the targets from it 1.3-2.6 cm (from the true trajectory: 0.8 cm).
TEST(IsarTracker, CorridorBenchTargetsFromTheIsarTrajectoryWithinFiveCentimetres) {
  const Recording& r = test::bundled_recording("corridor_bench");
  const auto t = track(r, true);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);
  EXPECT_LT(e->ate_mean, 0.08);
  EXPECT_LT(target_error(r, t->trajectory()), 0.05);
  EXPECT_EQ(t->isar().read_counts().target, 0u + [&] {
    std::size_t n = 0;
    for (const auto& read : all_reads(r))
      if (const auto* tag = r.tags.find(read.epc); tag && tag->role == core::TagRole::kTarget) ++n;
    return n;
  }());
}

TEST(IsarTracker, NoReferenceReadFor10sTheTrackGoesOnByOdometryAndIsCounted) {
  Recording r = test::bundled_recording("lab_o");
  const double t0 = r.truth.start_time() + 15, t1 = t0 + 10;
  test::drop_rfid_between(r, t0, t1);
  rfid::IsarOptions forward;  // the causal pass alone (the refinement bends the silence between its ends: below)
  forward.refine_iterations = 0;
  const auto t = track(r, true, forward);
  // 10 s at 0.2 m/s: 20 steps of 0.1 m, less the one each end shares with reads.
  EXPECT_GE(followed(*t, "too few reference reads"), 18u);
  EXPECT_EQ(t->report().warnings.at("ISAR steps that followed their centre (odometry): too few reference reads"),
            followed(*t, "too few reference reads"));
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);
  // Inside the silence (past the steps that still held reads) the pose is the odometry's.
  EXPECT_TRUE(follows_odometry(t->trajectory(), dead_reckoning(r).trajectory(), t0 + 1, t1 - 0.5));
  // The refinement bends the silence's steps so that both its ends meet
  // the reads around it, the odometry's prior spreading the difference:
  // closer to the truth than the causal pass, whose end drifts.
  const auto refined = track(r, true);
  EXPECT_LT(max_error(refined->trajectory(), r.truth, t0, t1), max_error(t->trajectory(), r.truth, t0, t1));
}

TEST(IsarTracker, NoReferenceTagReadAtAllGivesTheOdometryTrack) {
  Recording r = test::bundled_recording("lab_o");
  core::TagMap renamed;  // the surveyed tags under EPCs the reader never reports
  for (auto tag : r.tags.tags()) {
    tag.epc = "FFFF" + tag.epc.substr(4);
    renamed.add(tag);
  }
  r.tags = renamed;
  const auto t = track(r, true);
  EXPECT_EQ(t->isar().read_counts().unknown_epc, all_reads(r).size());
  EXPECT_EQ(t->isar().read_counts().used, 0u);
  const auto& steps = t->isar().candidates()[t->isar().chosen()].steps;
  EXPECT_GT(steps.steps, 90u);  // 10 m of 0.1 m steps
  EXPECT_EQ(followed(*t, "too few reference reads"), steps.steps);
  EXPECT_TRUE(follows_odometry(t->trajectory(), dead_reckoning(r).trajectory(), -1e300, 1e300));
}

// One antenna of two: port 2's reads have no mount and are counted; the
// ISAR goes on with the left antenna's reads, the odometry carrying the
// steps without any, and does better than dead reckoning.
TEST(IsarTracker, OneAntennaGoesOnAndCountsTheUnplacedReads) {
  Recording r = test::bundled_recording("lab_o");
  r.mounts.resize(1);
  std::size_t port2 = 0;
  for (const auto& read : all_reads(r)) port2 += read.antenna == 2 && r.tags.find(read.epc);
  const auto t = track(r, true);
  EXPECT_EQ(t->isar().read_counts().unplaced, port2);
  EXPECT_EQ(t->report().warnings.at("reads from a port without a mount"), port2);
  EXPECT_GT(followed(*t, "too few reference reads"), 0u);
  const auto e = eval::trajectory_errors(t->trajectory(), r.truth);
  const auto eo = eval::trajectory_errors(dead_reckoning(r).trajectory(), r.truth);
  ASSERT_TRUE(e && eo);
  EXPECT_DOUBLE_EQ(e->coverage, 1.0);
  EXPECT_LT(e->ate_mean, eo->ate_mean);
}

}  // namespace
}  // namespace relock::tracking
