#include "relock/tracking/particle_filter_tracker.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/math/distributions.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/slam/CMonteCarloLocalization2D.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include <Eigen/Dense>

#include "relock/io/mrpt_motion_noise.h"
#include "relock/lidar/icp_matcher.h"
#include "relock/lidar/likelihood_grid.h"
#include "relock/rfid/phase_filter_track.h"
#include "relock/rfid/segment_pose_estimator.h"
#include "relock/tracking/odometry_tracker.h"
#include "relock/tracking/sensor_model.h"

namespace relock::tracking {

namespace {
Eigen::Matrix3d diagonal(double a, double b, double c) { return Eigen::Vector3d(a, b, c).asDiagonal(); }
}  // namespace

struct ParticleFilterTracker::Impl {
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;  // MRPT wants a mutable map for its caches
  FilterOptions o;
  std::optional<core::Pose2D> start;
  mrpt::slam::CMonteCarloLocalization2D pdf;  // the particles (MRPT's container; relock's steps, below)
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions motion;
  std::unique_ptr<lidar::IcpMatcher> icp;
  std::unique_ptr<lidar::ScanMapAgreement> scan_map;  // the scans against the map at the estimate
  std::mt19937_64 rng;  // every draw of this filter, seeded by FilterOptions::seed_for(name)
  bool initialized = false;
  std::optional<core::Pose2D> odo_now, odo_at_update;
  double odo_now_t = 0, odo_at_update_t = 0;  // their times (the motion model's time-driven noise)
  core::Pose2D estimate;
  double w_slow = 0, w_fast = 0;
  double fit_avg = 0;  // fused: the scans' recent fit at the filter's mean (suspect_ratio)
  unsigned poor_fits = 0;  // consecutive scans fitting below suspect_ratio of it
  double last_odo_t = -std::numeric_limits<double>::infinity();
  core::Trajectory traj;
  TrackerReport report;
  double last_update_t = -std::numeric_limits<double>::infinity();

  // Fused tracking: the RFID segment estimator and its poses waiting for an update.
  struct PendingPose {
    core::PoseMeasurement m;
    core::Pose2D odometry;  // the odometry pose at the measurement's time
    bool relocalization;    // a global fix of a lost estimator, not a segment
    std::optional<core::PoseMeasurement> increment;  // what the segment adds to the estimator's prediction
    // rfid_source = filter splits the two roles: the segment estimates only
    // gate and inject (weigh false), the phase filter's poses only weigh
    // (streak false).
    bool weigh = true;
    bool streak = true;
  };
  std::unique_ptr<rfid::SegmentPoseEstimator> rfid;
  std::unique_ptr<rfid::PhaseFilterTrack> phase;  // rfid_source = filter
  RfidFusion fusion;
  FusionCounts fc;
  std::vector<PendingPose> pending;
  unsigned disagreements = 0;
  bool rfid_agrees = false;
  // segment_information = channel: the RFID information the filter holds,
  // the last segment pose it weighed (its weighing covariance) carried to
  // now by the odometry and grown by the filter's own motion model.
  struct Channel {
    core::Pose2D pose;
    Eigen::Matrix3d covariance;
  };
  std::optional<Channel> channel;
  Eigen::Matrix3d motion_cov = Eigen::Matrix3d::Zero();  // the last step's motion noise, robot frame
  Eigen::Matrix3d motion_rest_cov = Eigen::Matrix3d::Zero();  // its part that does not grow with the travel
  std::optional<core::Pose2D> motion_mean;  // the last step's mean motion, robot frame (Gaussian model only)
  bool filter_pose_proposed = false;  // this update's phase-filter pose went into the proposal
  bool filter_pose_agreed = false;    // this update's phase-filter pose passed the gate
  std::optional<std::pair<core::Pose2D, std::size_t>> phase_at_update;  // its pose and starts() at the last update
  double phase_marked_t = -std::numeric_limits<double>::infinity();  // odometry time of the phase filter's last mark
  // Fused, degenerate_std: the direction (unit, map frame) the lidar did
  // not see at the last scan, and the std the odometry has put along it
  // since the lidar or a sharp RFID pose last fixed it.
  std::optional<Eigen::Vector2d> blind_axis;
  double blind_std = 0;
  // Fused: the scan of the last update (none after predicting without one),
  // for the lidar's say on an injection where the tags disagree.
  mrpt::obs::CObservation2DRangeScan::Ptr last_scan;

  std::vector<core::Pose2D> particles() const {
    std::vector<core::Pose2D> out;
    for (const auto& p : pdf.m_particles) out.push_back({p.d.x, p.d.y, p.d.phi});
    return out;
  }

  void initialize(const mrpt::obs::CObservation2DRangeScan& scan) {
    if (start)
      initialize_at_start();
    else
      seed_global(scan);
    initialized = true;
  }

  // Particles around the known start, spread by the initial uncertainty.
  void initialize_at_start() {
    pdf.resetDeterministic(mrpt::math::TPose2D(start->x, start->y, start->yaw), o.particles);
    std::normal_distribution<double> nxy(0.0, o.initial_std_xy), nyaw(0.0, o.initial_std_yaw);
    for (auto& p : pdf.m_particles) {
      p.d.x += nxy(rng);
      p.d.y += nxy(rng);
      p.d.phi = core::wrap_to_pi(p.d.phi + nyaw(rng));
      p.log_w = 0;
    }
    initialized = true;
  }

  // A global start: the first scan's likelihood over a grid of poses on the
  // free space (global_grid_xy, global_grid_yaw); the particles start around
  // the best global_seeds poses. Uniform particles would need far more of
  // them to put one near the true pose with the right heading.
  void seed_global(const mrpt::obs::CObservation2DRangeScan& scan) {
    std::vector<std::pair<double, core::Pose2D>> scored;
    const double step = o.global_grid_xy;
    const int n_yaw = std::max(1, static_cast<int>(std::lround(2 * M_PI / o.global_grid_yaw)));
    for (double y = grid->getYMin() + step / 2; y < grid->getYMax(); y += step)
      for (double x = grid->getXMin() + step / 2; x < grid->getXMax(); x += step) {
        if (grid->getPos(x, y) < 0.7f) continue;
        for (int k = 0; k < n_yaw; ++k) {
          const double yaw = -M_PI + 2 * M_PI * k / n_yaw;
          scored.emplace_back(grid->computeObservationLikelihood(scan, mrpt::poses::CPose3D(x, y, 0, yaw, 0, 0)),
                              core::Pose2D{x, y, yaw});
        }
      }
    if (scored.empty()) throw std::runtime_error("global start: the map has no free cell");
    const std::size_t seeds = std::min<std::size_t>(o.global_seeds, scored.size());
    std::partial_sort(scored.begin(), scored.begin() + seeds, scored.end(),
                      [](const auto& a, const auto& b) { return a.first > b.first; });
    const std::size_t per_seed = std::max<std::size_t>(1, o.global_particles / seeds);
    pdf.resetDeterministic(mrpt::math::TPose2D(0, 0, 0), seeds * per_seed);
    std::normal_distribution<double> nxy(0.0, step / 2), nyaw(0.0, o.global_grid_yaw / 2);
    std::size_t i = 0;
    for (std::size_t s = 0; s < seeds; ++s)
      for (std::size_t k = 0; k < per_seed; ++k, ++i) {
        auto& p = pdf.m_particles[i];
        const auto& q = scored[s].second;
        p.d = mrpt::math::TPose2D(q.x + nxy(rng), q.y + nxy(rng), core::wrap_to_pi(q.yaw + nyaw(rng)));
        p.log_w = 0;
      }
  }

  // The weighted standard deviation of the particle positions, m.
  double spread() const {
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& p : pdf.m_particles) top = std::max(top, p.log_w);
    double w = 0, mx = 0, my = 0, sxx = 0;
    for (const auto& p : pdf.m_particles) {
      const double wi = std::exp(p.log_w - top);
      w += wi, mx += wi * p.d.x, my += wi * p.d.y;
    }
    mx /= w, my /= w;
    for (const auto& p : pdf.m_particles)
      sxx += std::exp(p.log_w - top) * ((p.d.x - mx) * (p.d.x - mx) + (p.d.y - my) * (p.d.y - my));
    return std::sqrt(sxx / w);
  }

  core::Pose2D mean() const {
    const auto m = pdf.getMeanVal();
    return {m.x(), m.y(), m.phi()};
  }

  // Particle mean and covariance (x, y, yaw; the heading about the mean's).
  Eigen::Matrix3d covariance() const {
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& p : pdf.m_particles) top = std::max(top, p.log_w);
    const core::Pose2D m = mean();
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    double w = 0;
    for (const auto& p : pdf.m_particles) {
      const double wi = std::exp(p.log_w - top);
      const Eigen::Vector3d d(p.d.x - m.x, p.d.y - m.y, core::wrap_to_pi(p.d.phi - m.yaw));
      c += wi * d * d.transpose();
      w += wi;
    }
    return c / w;
  }

  void inject(double fraction) {
    std::uniform_real_distribution<double> ux(grid->getXMin(), grid->getXMax()), uy(grid->getYMin(), grid->getYMax()),
        uyaw(-M_PI, M_PI);
    replace_least_likely(fraction, [&] {
      double x = 0, y = 0;
      for (int tries = 0; tries < 1000; ++tries) {
        x = ux(rng), y = uy(rng);
        if (grid->getPos(x, y) > 0.7f) break;
      }
      return core::Pose2D{x, y, uyaw(rng)};
    });
  }

  // Particles where the tags say the robot is. `keep_shape` false: drawn
  // from the RFID pose's (widened) Gaussian, for a lidar fit that collapsed
  // (the cloud's shape means nothing then). True, for tags that disagree
  // with a filter whose scans still fit (a slip along a corridor, a wrong
  // aisle, a kidnap found by the tags): the filter's own cloud moved
  // rigidly so that its mean lands on the tags' pose, spread by that pose's
  // covariance. It keeps the shape the scans gave it (across a corridor,
  // the heading), so that the next scan does not kill the new particles for
  // the lateral or heading error the tags' wider Gaussian gives most of
  // them; before, those died at the next scan, the next RFID pose was again
  // beyond the gate, and the filter stayed with the slipping odometry.
  void inject_around(const core::Pose2D& z, const Eigen::Matrix3d& cov, double fraction, bool keep_shape) {
    const core::Pose2D m = mean();
    const std::vector<core::Pose2D> cloud = particles();
    std::vector<double> w;
    for (const auto& p : pdf.m_particles) w.push_back(p.log_w);
    const double top = *std::max_element(w.begin(), w.end());
    for (double& x : w) x = std::exp(x - top);
    std::discrete_distribution<std::size_t> pick(w.begin(), w.end());
    const Eigen::Matrix3d L = ((keep_shape ? 1.0 : 4.0) * cov).llt().matrixL();
    std::normal_distribution<double> n01(0.0, 1.0);
    // The tags are evidence, not a chance: the injected particles hold
    // `fraction` of the weight, so the next measurements decide between
    // the two places.
    replace_least_likely(
        fraction,
        [&] {
          const core::Pose2D q = keep_shape ? compose(z, relative(cloud[pick(rng)], m)) : z;
          const Eigen::Vector3d d = L * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
          return core::Pose2D{q.x + d.x(), q.y + d.y(), core::wrap_to_pi(q.yaw + d.z())};
        },
        fraction);
    ++fc.injected;
    if (phase) phase->unmark();  // likewise for the phase filter's poses
    channel.reset();  // the cloud is no longer what the RFID poses made it: the next weighs whole
  }

  // `share` 0: the new particles weigh as the median one; else together
  // they hold that share of the total weight.
  template <class Draw>
  void replace_least_likely(double fraction, Draw draw, double share = 0.0) {
    const std::size_t n = static_cast<std::size_t>(fraction * pdf.m_particles.size());
    if (n == 0) return;
    std::vector<std::size_t> order(pdf.m_particles.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::partial_sort(order.begin(), order.begin() + n, order.end(),
                      [&](std::size_t a, std::size_t b) { return pdf.m_particles[a].log_w < pdf.m_particles[b].log_w; });
    // Injected particles weigh as the median one: a chance, not a verdict.
    std::vector<double> w;
    for (const auto& p : pdf.m_particles) w.push_back(p.log_w);
    std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
    double top = w[w.size() / 2];
    if (share > 0 && share < 1) {
      // log of the kept particles' total weight
      double mx = -std::numeric_limits<double>::infinity(), sum = 0;
      for (std::size_t k = n; k < order.size(); ++k) mx = std::max(mx, pdf.m_particles[order[k]].log_w);
      for (std::size_t k = n; k < order.size(); ++k) sum += std::exp(pdf.m_particles[order[k]].log_w - mx);
      top = mx + std::log(sum * share / (1 - share) / static_cast<double>(n));
    }
    for (std::size_t k = 0; k < n; ++k) {
      const core::Pose2D q = draw();
      auto& p = pdf.m_particles[order[k]];
      p.d = mrpt::math::TPose2D(q.x, q.y, q.yaw);
      p.log_w = top;
    }
  }

  void update(const mrpt::obs::CObservation2DRangeScan::Ptr& scan, double t) {
    std::size_t valid = 0;
    for (std::size_t i = 0; i < scan->getScanSize(); ++i) valid += scan->getScanRangeValidity(i);
    if (valid == 0) {
      report.warnings["scan with no valid ray"]++;
      return;
    }
    if (!odo_now) return;  // no motion reference yet
    if (!initialized && rfid && !start) return;  // fused, global start: the RFID fix seeds the particles
    if (!initialized) initialize(*scan);
    const core::Pose2D moved = odometry_increment();
    const double share = rfid ? scan_share(*scan, last_scan.get(), moved) : 1.0;
    last_scan = scan;
    step(scan.get(), share);
    odo_at_update = odo_now;
    odo_at_update_t = odo_now_t;
    last_update_t = t;
    ++report.updates;

    const core::Pose2D guess = mean();
    if (rfid && fusion.fusion.suspect_ratio > 0) {
      // The scan's fit where the filter is: the geometric mean of the
      // likelihood field per ray used. ICP's share of matched points cannot
      // say this: it re-aligns the scan first, and a kidnapped robot's scan
      // still matches some nearby wall. A fit well below its recent average
      // (a kidnap, a crowd) makes the RFID estimator check its own track on
      // the path from here, independently of the filter.
      const double fit = scan_fit(*scan, guess);
      const auto& f = fusion.fusion;
      // Three poor scans in a row (0.6 s at 5 Hz): one is noise (a person
      // passing, the end of a corridor coming into range).
      poor_fits = fit_avg > 0 && fit < f.suspect_ratio * fit_avg ? poor_fits + 1 : 0;
      if (poor_fits >= 3) rfid->suspect();
      fit_avg = fit_avg == 0 ? fit : fit_avg + f.suspect_alpha * (fit - fit_avg);
    }
    double goodness = 0;
    // ICP refines one mode: while the particles still spread over several
    // (a global start), it would only reinforce whichever the mean fell in.
    const auto m = icp ? icp->align(*scan, guess, &goodness) : std::nullopt;
    const double icp_share = filter_pose_proposed ? share : 1.0;
    if (m && spread() <= o.icp_max_spread && icp_share > 0) {
      std::vector<double> log_w(pdf.m_particles.size());
      for (std::size_t i = 0; i < log_w.size(); ++i) log_w[i] = pdf.m_particles[i].log_w;
      core::PoseMeasurement shared = *m;
      shared.covariance /= icp_share;
      PoseMeasurementModel("icp", shared).weigh(particles(), log_w);
      for (std::size_t i = 0; i < log_w.size(); ++i) pdf.m_particles[i].log_w = log_w[i];
      pdf.normalizeWeights();
    }
    if (rfid && fusion.fusion.degenerate_std > 0) follow_blind_axis(m, std::hypot(moved.x, moved.y));
    if (o.recovery && icp) {
      // AMCL's slow and fast averages of the scan fit (here the share of scan
      // points ICP matches). Particles are injected only when the fit is poor
      // now and the fast average has fallen well below the slow one: a
      // fluctuating fit in open space must not scatter a good estimate.
      const double score = std::max(goodness, 1e-3);
      w_slow = w_slow == 0 ? score : w_slow + o.alpha_slow * (score - w_slow);
      w_fast = w_fast == 0 ? score : w_fast + o.alpha_fast * (score - w_fast);
      const double frac = std::max(0.0, 1.0 - w_fast / w_slow);
      if (goodness < o.icp_min_goodness && frac > 0.5) {
        // Lost: with RFID, where the tags say; else anywhere free.
        if (rfid && rfid->localized())
          inject_around(rfid->pose(), rfid->covariance() + floor_covariance(), std::min(frac, 0.5), false);
        else
          inject(std::min(frac, 0.5));
        ++report.relocalizations;
      }
    }
    if (fusion.fusion.filter_pose_at == "updates" && !filter_pose_proposed) take_filter_pose(*odo_now);
    apply_pending();
    set_estimate();
    scan_map->add(*scan, estimate);
  }

  // The lidar's blind direction from this scan's ICP pose: its weakest
  // position direction, when the likelihood's curvature leaves it a std
  // above degenerate_std (along a featureless corridor). While it stays
  // blind, the odometry's error along it grows with the travel, linearly:
  // a wheel slip overstates every step alike. Without an ICP pose (a poor
  // fit) nothing is known of the geometry, and nothing is moved.
  void follow_blind_axis(const std::optional<core::PoseMeasurement>& m, double ds) {
    const auto& f = fusion.fusion;
    if (!m) return forget_blind_axis();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(m->covariance.topLeftCorner<2, 2>());
    if (!(std::sqrt(std::max(0.0, eig.eigenvalues()(1))) > f.degenerate_std)) return forget_blind_axis();
    Eigen::Vector2d u = eig.eigenvectors().col(1).normalized();
    if (blind_axis && blind_axis->dot(u) < 0) u = -u;
    if (!blind_axis) blind_std = 0;  // the cloud's own spread holds what the lidar gave until now
    blind_axis = u;
    blind_std += f.degenerate_odometry_std * ds;
  }

  // A sharp RFID pose along the lidar's blind direction: the cloud moved
  // rigidly along it by the Kalman share of the difference, the filter's
  // variance there being its cloud's plus what the odometry may have put
  // in since (blind_std). The lidar has nothing to say along it and the
  // cloud has no particles 0.3 m ahead to weigh, so the weights could not
  // move it there (they follow the slipping odometry instead). Returns
  // whether it moved; a difference beyond even that reach (1 dof, 99.9 %)
  // is left to the gate and the injection streak.
  bool move_along_blind_axis(const core::PoseMeasurement& z, const Eigen::Matrix3d& raw_covariance) {
    const auto& f = fusion.fusion;
    const Eigen::Vector2d u = *blind_axis;
    if (std::sqrt(u.dot(raw_covariance.topLeftCorner<2, 2>() * u)) > f.inject_max_std) return false;
    const double r = u.dot(z.covariance.topLeftCorner<2, 2>() * u);
    const core::Pose2D m = mean();
    const double d = u.dot(Eigen::Vector2d(z.pose.x - m.x, z.pose.y - m.y));
    const double cloud = u.dot(covariance().topLeftCorner<2, 2>() * u);
    const double p = cloud + blind_std * blind_std;
    constexpr double kChi2OneDof999 = 10.83;
    if (d * d > kChi2OneDof999 * (p + r)) return false;
    const double k = p / (p + r);
    for (auto& q : pdf.m_particles) q.d.x += k * d * u.x(), q.d.y += k * d * u.y();
    blind_std = std::sqrt(std::max(0.0, (1 - k) * p - cloud));
    ++fc.moved_along_blind_axis;
    return true;
  }

  // The channel carried through one step of the odometry `inc`: its pose
  // composed with it, its covariance through the step's Jacobian (a heading
  // error turns into a sideways one with the travel) plus the motion
  // model's noise, the same as every particle got.
  void carry_channel(const core::Pose2D& inc) {
    const core::Pose2D from = channel->pose, to = compose(from, inc);
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F(0, 2) = -(to.y - from.y);
    F(1, 2) = to.x - from.x;
    channel->pose = to;
    channel->covariance = F * channel->covariance * F.transpose() + core::rotate_covariance(motion_cov, from.yaw);
  }

  // The odometry's motion since the last update, in the robot's frame then.
  core::Pose2D odometry_increment() const { return relative(*odo_now, odo_at_update ? *odo_at_update : *odo_now); }

  // Nothing known of the lidar's blind direction (no scan, or no ICP pose).
  void forget_blind_axis() {
    blind_axis.reset();
    blind_std = 0;
  }

  // The scan's fit (geometric mean of the likelihood field per ray used) at a pose.
  double scan_fit(const mrpt::obs::CObservation2DRangeScan& scan, const core::Pose2D& at) const {
    std::size_t valid = 0;
    for (std::size_t i = 0; i < scan.getScanSize(); ++i) valid += scan.getScanRangeValidity(i);
    const double rays = std::max(1.0, static_cast<double>(valid) / std::max(1u, o.lf_decimation));
    return std::exp(grid->computeObservationLikelihood(scan, mrpt::poses::CPose3D(at.x, at.y, 0, at.yaw, 0, 0)) / rays);
  }

  // Whether the last scan lets particles go to where the tags put the
  // robot: it must fit there at least inject_min_fit_ratio as well as where
  // the filter is; "there" may be refined by ICP from the tags' pose (they
  // are centimetres and degrees off), but only to a pose nearer theirs than
  // the filter's: ICP from a pose 0.6 m off across a corridor converges
  // back to where the filter is. (Within the tags' gate instead was too
  // strict: a relocalized fix a few degrees off was refused on lab_kidnap.)
  // Identical aisles, a featureless corridor, or a kidnapped robot's
  // scan that no longer fits where the filter is, pass; a sharp but wrong
  // RFID pose in a place the scan does not fit (the mirror aisle across a
  // rack, warehouse_crowd) does not. Without a scan (predicting alone) the
  // tags decide.
  bool lidar_allows(const core::PoseMeasurement& z) const {
    const auto& f = fusion.fusion;
    if (!(f.inject_min_fit_ratio > 0) || !last_scan || !icp) return true;
    const core::Pose2D here = mean();
    double there = scan_fit(*last_scan, z.pose);
    if (const auto aligned = icp->align(*last_scan, z.pose)) {
      const auto& a = aligned->pose;
      if (std::hypot(a.x - z.pose.x, a.y - z.pose.y) < std::hypot(a.x - here.x, a.y - here.y))
        there = std::max(there, scan_fit(*last_scan, a));
    }
    return there >= f.inject_min_fit_ratio * scan_fit(*last_scan, here);
  }

  Eigen::Matrix3d floor_covariance() const {
    const auto& f = fusion.fusion;
    return diagonal(f.min_std_xy * f.min_std_xy, f.min_std_xy * f.min_std_xy, f.min_std_yaw * f.min_std_yaw);
  }

  // The share of a scan's information that is new (scan_independence =
  // travel): its likelihood field and ICP pose err by the map's cells
  // (their quantization, the walls as they were mapped), and scan after
  // scan the same rays fall on the same cells until their end points have
  // moved about one cell. Weighed whole each, the scans of one cell's
  // travel count one map error many times over (lab_desks at 8 cm/s: a
  // cell in three scans), and the cloud follows the lidar's bias with a
  // confidence neither sensor has. The end points move by the travel plus
  // the turn times the scan's median range by the odometry, or by the scan
  // itself where that is more (the median change of a ray's range since
  // the previous scan: a frozen odometry says the robot stands). Only where
  // the phase filter's pose moved the particles (its gate passed): where
  // the tags disagree with the cloud (a wrong survey, a lost channel) the
  // scans keep their whole say, against which the injections are checked
  // (a survey 0.6 m off got two injections past the veto with the share:
  // FusedTracker.SharpTagPosesWhereTheScanDoesNotFitGetNoParticles).
  double scan_share(const mrpt::obs::CObservation2DRangeScan& scan, const mrpt::obs::CObservation2DRangeScan* previous,
                    const core::Pose2D& moved) const {
    if (fusion.fusion.scan_independence != "travel") return 1.0;
    if (!previous || previous->getScanSize() != scan.getScanSize()) return 1.0;  // nothing to share with
    std::vector<float> ranges, changes;
    // Finite ranges only: a NaN would break nth_element's order.
    for (std::size_t i = 0; i < scan.getScanSize(); ++i) {
      if (!scan.getScanRangeValidity(i) || !std::isfinite(scan.getScanRange(i))) continue;
      ranges.push_back(scan.getScanRange(i));
      if (previous->getScanRangeValidity(i) && std::isfinite(previous->getScanRange(i)))
        changes.push_back(std::abs(scan.getScanRange(i) - previous->getScanRange(i)));
    }
    const auto median = [](std::vector<float>& v) -> double {
      if (v.empty()) return 0.0;
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    const double by_odometry = std::hypot(moved.x, moved.y) + std::abs(moved.yaw) * median(ranges);
    const double by_scan = changes.empty() ? grid->getResolution() : median(changes);
    const double share = std::max(by_odometry, by_scan) / grid->getResolution();
    return std::isfinite(share) ? std::clamp(share, 0.0, 1.0) : 1.0;
  }

  // One step of the filter, as MRPT's CParticleFilter::executeOn does it on
  // CMonteCarloLocalization2D with the standard proposal: the particles
  // moved by draws of the motion model (KLD sampling: drawn from the
  // weights, as many as the bins they fall in ask for), weighed by the
  // scan's likelihood field, normalized; a fixed count is resampled when
  // its effective sample size falls below half. Written here because MRPT
  // draws from its one global generator: two filters could neither run at
  // once nor give results independent of each other.
  // `share`: the scan's likelihood field weighs with this power (scan_share).
  void step(const mrpt::obs::CObservation2DRangeScan* scan, double share = 1.0) {
    const std::function<core::Pose2D()> motion_draw = motion_sampler();
    if (channel) carry_channel(odometry_increment());
    // The phase filter's pose, where it moves the particles, is decided
    // before they are drawn: KLD then counts its bins on the draws the
    // cloud keeps. The fine bins go with a phase filter that agrees with
    // the cloud, which then holds its posterior (also where the weights
    // take it, along the lidar's blind direction); a lost or disagreeing
    // one leaves the cloud to the lidar and [filter]'s bins.
    bool fine = false;
    const std::optional<FilterProposal> proposal = filter_proposal(fine);
    filter_pose_agreed = filter_pose_proposed = proposal.has_value();
    std::normal_distribution<double> n01(0.0, 1.0);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    // `ancestor()` gives the pose a particle comes from (the motion model's
    // step is drawn first, as MRPT's KLD branch does: the lidar-only stream
    // stays as it was).
    const auto move = [&](const auto& ancestor, mrpt::math::TPose2D& to, double& log_w) {
      if (!proposal) {
        const core::Pose2D step = motion_draw();
        const core::Pose2D q = compose(ancestor(), step);
        to = mrpt::math::TPose2D(q.x, q.y, q.yaw);
        return;
      }
      const core::Pose2D from = ancestor();
      const auto [q, lw] = proposal->draw.draw(compose(from, proposal->motion), core::rotate_covariance(proposal->noise, from.yaw),
                                               Eigen::Vector3d(n01(rng), n01(rng), n01(rng)), u01(rng));
      to = mrpt::math::TPose2D(q.x, q.y, q.yaw);
      log_w += lw;
    };
    if (o.adaptive) {
      predict_kld(move, fine ? fusion.fusion.proposal_kld_bin_xy : o.kld_bin_xy,
                  fine ? fusion.fusion.proposal_kld_bin_yaw : o.kld_bin_yaw);
    } else {
      for (auto& p : pdf.m_particles) {
        const core::Pose2D from{p.d.x, p.d.y, p.d.phi};
        move([&] { return from; }, p.d, p.log_w);
      }
    }
    if (proposal) {
      ++fc.used;
      rfid_agrees = true;
    }
    if (scan)
      for (auto& p : pdf.m_particles)
        p.log_w += (proposal ? share : 1.0) * grid->computeObservationLikelihood(*scan, mrpt::poses::CPose3D(p.d.x, p.d.y, 0, p.d.phi, 0, 0));
    pdf.normalizeWeights();
    if (!o.adaptive && effective_sample_share() < 0.5) resample();
  }

  // Draws of the odometry increment since the last update under the motion
  // model: MRPT's Gaussian model (its mean and covariance; the draw from the
  // eigenvectors scaled by the square roots of the eigenvalues, as MRPT's
  // CPoseRandomSampler), or Thrun's odometry model (Probabilistic Robotics,
  // p. 136, with MRPT's parameters and its additional noise). Either way
  // the pose also takes the odometry's noise that grows with time, not
  // travel (motion_time_std_xy, motion_time_std_yaw): wheel odometry's
  // heading is the difference of two wheels' increments over the wheel
  // base, so each sample's encoder noise turns it by a random walk, even
  // at rest; MRPT's floor is per update, so it would change with the scan
  // rate. A model whose headings spread far less than the odometry's
  // between two scans (the bundled robot: 0.93 deg, against the default
  // 0.1) has every scan weigh the cloud down to a few survivors, and along
  // a direction the scan does not see (an aisle's axis) their mean walks
  // off far faster than the odometry drifts.
  std::function<core::Pose2D()> motion_sampler() {
    const core::Pose2D inc = odometry_increment();
    const double elapsed = odo_at_update ? std::max(0.0, odo_now_t - odo_at_update_t) : 0.0;
    const double time_var_xy = o.motion_time_std_xy * o.motion_time_std_xy * elapsed;
    const double time_var_yaw = o.motion_time_std_yaw * o.motion_time_std_yaw * elapsed;
    if (motion.modelSelection == mrpt::obs::CActionRobotMovement2D::mmGaussian) {
      mrpt::obs::CActionRobotMovement2D act;
      act.computeFromOdometry(mrpt::poses::CPose2D(inc.x, inc.y, inc.yaw), motion);
      const auto& g = dynamic_cast<const mrpt::poses::CPosePDFGaussian&>(*act.poseChange);
      Eigen::Matrix3d cov = g.cov.asEigen();
      cov(0, 0) += time_var_xy;
      cov(1, 1) += time_var_xy;
      cov(2, 2) += time_var_yaw;
      motion_cov = cov;
      motion_rest_cov = diagonal(o.motion_min_std_xy * o.motion_min_std_xy + time_var_xy,
                                 o.motion_min_std_xy * o.motion_min_std_xy + time_var_xy,
                                 o.motion_min_std_yaw * o.motion_min_std_yaw + time_var_yaw);
      motion_mean = core::Pose2D{g.mean.x(), g.mean.y(), g.mean.phi()};
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      const Eigen::Matrix3d Z = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
      const core::Pose2D mean{g.mean.x(), g.mean.y(), g.mean.phi()};
      return [this, Z, mean] {
        std::normal_distribution<double> n01(0.0, 1.0);
        const Eigen::Vector3d d = Z * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
        return core::Pose2D{mean.x + d.x(), mean.y + d.y(), core::wrap_to_pi(mean.yaw + d.z())};
      };
    }
    motion_mean.reset();  // Thrun's model is not Gaussian in the pose: no optimal proposal
    const auto& t = motion.thrunModel;
    const double rot1 = inc.x != 0 || inc.y != 0 ? std::atan2(inc.y, inc.x) : 0.0, trans = std::hypot(inc.x, inc.y);
    const double rot2 = core::wrap_to_pi(inc.yaw - rot1);
    const double s_rot1 = t.alfa1_rot_rot * std::abs(rot1) + t.alfa2_rot_trans * trans;
    const double s_trans = t.alfa3_trans_trans * trans + t.alfa4_trans_rot * (std::abs(rot1) + std::abs(rot2));
    const double s_rot2 = t.alfa1_rot_rot * std::abs(rot2) + t.alfa2_rot_trans * trans;
    const double s_xy = std::sqrt(t.additional_std_XY * t.additional_std_XY + time_var_xy), s_yaw = std::sqrt(t.additional_std_phi * t.additional_std_phi + time_var_yaw);
    // Its covariance to first order (the channel's growth).
    motion_cov = diagonal(s_trans * s_trans + s_xy * s_xy, trans * trans * s_rot1 * s_rot1 + s_xy * s_xy,
                          s_rot1 * s_rot1 + s_rot2 * s_rot2 + s_yaw * s_yaw);
    return [=] {
      std::normal_distribution<double> n01(0.0, 1.0);
      const double r1 = rot1 - s_rot1 * n01(rng), tr = trans - s_trans * n01(rng), r2 = rot2 - s_rot2 * n01(rng);
      const double x = tr * std::cos(r1) + s_xy * n01(rng), y = tr * std::sin(r1) + s_xy * n01(rng);
      return core::Pose2D{x, y, core::wrap_to_pi(r1 + r2 + s_yaw * n01(rng))};
    };
  }

  // The particles' normalized weights (the largest log-weight is 0 after normalizeWeights).
  std::vector<double> weights() const {
    double top = -std::numeric_limits<double>::infinity();
    for (const auto& p : pdf.m_particles) top = std::max(top, p.log_w);
    std::vector<double> w;
    w.reserve(pdf.m_particles.size());
    double sum = 0;
    for (const auto& p : pdf.m_particles) sum += w.emplace_back(std::exp(p.log_w - top));
    for (double& x : w) x /= sum;
    return w;
  }

  // Effective sample size over the particle count, in (0, 1].
  double effective_sample_share() const {
    double sum2 = 0;
    for (const double w : weights()) sum2 += w * w;
    return sum2 > 0 ? 1.0 / (sum2 * static_cast<double>(pdf.m_particles.size())) : 0.0;
  }

  // The index of the particle whose cumulative weight first exceeds u.
  static std::size_t pick(const std::vector<double>& cumulative, double u) {
    const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), u);
    return std::min<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()), cumulative.size() - 1);
  }

  // Fox's KLD sampling (MRPT's ADAPTIVE SAMPLE SIZE branch): particles drawn
  // from the weights and moved by `move` (the motion model, or the phase
  // filter's proposal, whose log-weight it adds), until the bins (bin_xy,
  // bin_yaw) the moved ones occupy are covered to kld_epsilon with
  // probability 1 - kld_delta.
  template <class Move>
  void predict_kld(const Move& move, double bin_xy, double bin_yaw) {
    std::vector<double> cumulative = weights();
    for (std::size_t i = 1; i < cumulative.size(); ++i) cumulative[i] += cumulative[i - 1];
    std::uniform_real_distribution<double> u01(0.0, cumulative.back());
    std::set<std::tuple<long, long, long>> bins;
    std::vector<mrpt::math::TPose2D> next;
    std::vector<double> log_w;
    const double epsilon_1 = 0.5 / o.kld_epsilon, delta_1 = 1.0 - o.kld_delta;
    std::size_t wanted = o.min_particles;
    do {
      auto& q = next.emplace_back();
      move(
          [&] {
            const auto& a = pdf.m_particles[pick(cumulative, u01(rng))].d;
            return core::Pose2D{a.x, a.y, a.phi};
          },
          q, log_w.emplace_back(0.0));
      if (bins.emplace(std::lround(q.x / bin_xy), std::lround(q.y / bin_xy), std::lround(q.phi / bin_yaw)).second &&
          bins.size() > 1)
        wanted = static_cast<std::size_t>(std::lround(epsilon_1 * mrpt::math::chi2inv(delta_1, static_cast<unsigned>(bins.size() - 1))));
    } while (next.size() < std::max<std::size_t>(wanted, o.min_particles) && next.size() < o.max_particles);
    pdf.m_particles.resize(next.size());
    for (std::size_t i = 0; i < next.size(); ++i) pdf.m_particles[i].d = next[i], pdf.m_particles[i].log_w = log_w[i];
  }

  // A fixed count's resampling by the configured scheme; the copies weigh alike.
  void resample() {
    const std::vector<double> w = weights();
    const std::size_t M = w.size();
    std::vector<double> cumulative = w;
    for (std::size_t i = 1; i < M; ++i) cumulative[i] += cumulative[i - 1];
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<std::size_t> idx;
    idx.reserve(M);
    if (o.resampling == "multinomial") {
      for (std::size_t i = 0; i < M; ++i) idx.push_back(pick(cumulative, u01(rng) * cumulative.back()));
    } else if (o.resampling == "residual") {
      // floor(M w) copies of each, the rest drawn from what is left over.
      std::vector<double> rest(M);
      for (std::size_t i = 0; i < M; ++i) {
        const auto copies = static_cast<std::size_t>(std::floor(M * w[i]));
        idx.insert(idx.end(), copies, i);
        rest[i] = M * w[i] - static_cast<double>(copies);
      }
      for (std::size_t i = 1; i < M; ++i) rest[i] += rest[i - 1];
      while (idx.size() < M) idx.push_back(pick(rest, u01(rng) * rest.back()));
    } else {
      // stratified: one draw in each 1/M of the weight; systematic: one draw, M evenly spaced.
      const bool stratified = o.resampling == "stratified";
      const double u0 = u01(rng);
      for (std::size_t i = 0; i < M; ++i)
        idx.push_back(pick(cumulative, (static_cast<double>(i) + (stratified ? u01(rng) : u0)) / M * cumulative.back()));
    }
    auto old = pdf.m_particles;
    for (std::size_t i = 0; i < M; ++i) pdf.m_particles[i].d = old[idx[i]].d, pdf.m_particles[i].log_w = 0;
  }

  // No scan for a while and an RFID pose waiting: predict alone, then weigh.
  void predict_and_apply(double t) {
    // No scan: the lidar sees no direction, and the RFID poses weigh as usual.
    forget_blind_axis();
    last_scan.reset();
    step(nullptr);
    odo_at_update = odo_now;
    odo_at_update_t = odo_now_t;
    last_update_t = t;
    if (fusion.fusion.filter_pose_at == "updates" && !filter_pose_proposed) take_filter_pose(*odo_now);
    apply_pending();
    set_estimate();
  }

  void on_segment(const rfid::SegmentEstimate& e, const core::Pose2D& odometry, double t) {
    if (!e.accepted) return;
    if (!initialized && !start && e.global) {
      // Global start: particles around the RFID fix; the scans weigh them next.
      const auto& f = fusion.fusion;
      const Eigen::Matrix3d c = e.covariance * f.covariance_scale +
                                diagonal(f.seed_std_xy * f.seed_std_xy, f.seed_std_xy * f.seed_std_xy, f.seed_std_yaw * f.seed_std_yaw);
      pdf.resetDeterministic(mrpt::math::TPose2D(e.pose.x, e.pose.y, e.pose.yaw), o.global_particles);
      const Eigen::Matrix3d L = c.llt().matrixL();
      std::normal_distribution<double> n01(0.0, 1.0);
      for (auto& p : pdf.m_particles) {
        const Eigen::Vector3d d = L * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
        p.d = mrpt::math::TPose2D(e.pose.x + d.x(), e.pose.y + d.y(), core::wrap_to_pi(e.pose.yaw + d.z()));
        p.log_w = 0;
      }
      initialized = true;
      odo_at_update = odometry;
      odo_at_update_t = t;
      last_update_t = t;
      estimate = e.pose;
      phase_at_update.reset();
      fc.seeded_from_rfid = true;
      return;
    }
    if (phase && phase->live() && !e.global) {
      // The injections stay with the segment estimate: its own fit and
      // quality checks judge where the tags put the robot, and the phase
      // filter, which follows a wrong survey more readily (a scale on its
      // travel, a restart from a biased estimate), lands between the survey's
      // frame and the true one, where the last scan may well fit: 2
      // injections of a 0.6 m survey error passed the scan's veto with the
      // filter's pose (FusedTracker.SharpTagPosesWhereTheScanDoesNotFitGetNoParticles).
      add_pending({e.measurement(), odometry, false, std::nullopt, false, true});
      if (fusion.fusion.filter_pose_at == "segments") take_filter_pose(odometry);
      return;
    }
    std::optional<core::PoseMeasurement> increment;
    if (fusion.fusion.segment_information == "increment" && e.has_prediction) {
      const auto& f = fusion.fusion;
      increment = information_increment(e.measurement(), e.prediction, e.prediction_covariance, f.unmeasured_std_xy,
                                        f.unmeasured_std_yaw);
    }
    add_pending({e.measurement(), odometry, e.global, increment});
  }

  // rfid_proposal = optimal: the phase filter's pose at this update moves
  // the particles instead of only weighing them. Its increment is a few
  // millimetres sharp and the cloud a few wide after one step's motion:
  // weighed, most particles get almost no weight and the resampling's noise
  // is what the track shows. For a Gaussian pose measurement the optimal
  // proposal is exact: each particle drawn from its motion prior (its pose
  // before the step moved by the step's mean, the step's noise rotated into
  // the map as covariance Q) updated by the measurement (Kalman gain
  // K = Q (Q + R)^-1, covariance (I - K) Q), and weighed by the predictive
  // likelihood N(z; prior mean, Q + R), with the same heavy tail as the
  // weights. Gated against the predicted cloud (whole pose, as always: the
  // cloud moved by the prior's mean, its spread plus Q); beyond it, or
  // along the lidar's blind direction, the pose takes the usual way
  // (apply_pending). nullopt where it is not taken here.
  struct FilterProposal {
    OptimalPoseProposal draw;
    core::Pose2D motion;    // the prior's mean motion, robot frame
    Eigen::Matrix3d noise;  // and its noise Q, robot frame
  };
  // `agrees`: whether the phase filter's pose passed that gate, also where
  // it is not taken here (along the lidar's blind direction).
  std::optional<FilterProposal> filter_proposal(bool& agrees) {
    const auto& f = fusion.fusion;
    agrees = false;
    if (!f.optimal_proposal() || !phase || !phase->weighable() || !motion_mean || !initialized) return std::nullopt;
    // The increment is what the phase filter gained over its own
    // prediction; the prior it updates moves by that prediction too
    // (proposal_motion = filter) when it was marked at the last update,
    // where the particles come from.
    std::optional<std::pair<core::Pose2D, Eigen::Matrix3d>> own;
    if (f.proposal_motion == "filter" && phase_marked_t == odo_at_update_t) own = phase->motion_since_mark();
    core::PoseMeasurement whole;
    whole.pose = phase->pose();
    whole.covariance = phase->covariance();
    const Eigen::Matrix3d gated = whole.covariance * f.covariance_scale + floor_covariance();
    agrees = predicted_chi2(whole.pose, own ? own->first : *motion_mean, own ? own->second : motion_cov, gated) <= f.gate_chi2;
    if (!agrees || blind_axis) return std::nullopt;
    core::PoseMeasurement w = whole;
    w.covariance = gated;
    if (const auto increment = take_phase_increment(whole)) {
      w = *increment;
      w.covariance *= f.filter_covariance_scale;
    } else {
      own.reset();  // a whole pose: its prior is the cloud's own motion
    }
    return FilterProposal{OptimalPoseProposal(w, f.gate_chi2, f.outlier_weight), own ? own->first : *motion_mean,
                          own ? Eigen::Matrix3d(own->second + motion_rest_cov) : motion_cov};
  }

  // Mahalanobis^2 of `z` (covariance R) against the cloud as the step
  // `motion` (noise Q, robot frame) will move it: the particles moved by its
  // mean, their spread plus Q at the mean heading.
  double predicted_chi2(const core::Pose2D& z, const core::Pose2D& motion, const Eigen::Matrix3d& Q,
                        const Eigen::Matrix3d& R) const {
    const std::vector<double> w = weights();
    std::vector<core::Pose2D> moved;
    moved.reserve(w.size());
    double mx = 0, my = 0, sc = 0, ss = 0;
    for (std::size_t i = 0; i < w.size(); ++i) {
      const auto& d = pdf.m_particles[i].d;
      const core::Pose2D& q = moved.emplace_back(compose({d.x, d.y, d.phi}, motion));
      mx += w[i] * q.x, my += w[i] * q.y, sc += w[i] * std::cos(q.yaw), ss += w[i] * std::sin(q.yaw);
    }
    const core::Pose2D m{mx, my, std::atan2(ss, sc)};
    Eigen::Matrix3d c = core::rotate_covariance(Q, m.yaw);
    for (std::size_t i = 0; i < w.size(); ++i) {
      const Eigen::Vector3d d(moved[i].x - m.x, moved[i].y - m.y, core::wrap_to_pi(moved[i].yaw - m.yaw));
      c += w[i] * d * d.transpose();
    }
    const Eigen::Vector3d d(m.x - z.x, m.y - z.y, core::wrap_to_pi(m.yaw - z.yaw));
    return d.dot((c + R).ldlt().solve(d));
  }

  // The filter's estimate after an update, and (between_updates = filter)
  // the phase filter's pose then, from which the track follows it.
  void set_estimate() {
    estimate = mean();
    phase_at_update.reset();
    // Only a phase filter whose pose the gate let in at this update: one
    // that disagrees (lost in an aisle without references, warehouse_crowd)
    // moves wrongly too.
    if (phase && phase->live() && filter_pose_agreed && fusion.fusion.between_updates == "filter")
      phase_at_update = std::make_pair(phase->pose(), phase->starts());
  }

  // The phase filter sharp: its position std at most [fusion]
  // inject_max_std, what makes an RFID pose sharp.
  bool phase_sharp() const {
    const double sharp = fusion.fusion.inject_max_std * fusion.fusion.inject_max_std;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> xy(phase->covariance().topLeftCorner<2, 2>());
    return xy.eigenvalues().maxCoeff() <= sharp;
  }

  // The track between updates: the estimate moved by the odometry since,
  // or (between_updates = filter) by the phase filter's own motion since,
  // which its reads correct sample by sample while the odometry drifts.
  // Only while the phase filter is sharp: an uncertain one corrects its own
  // position between two scans, which is no motion (warehouse_crowd's
  // aisles without references: 0.15 m in 0.05 s at a std of 0.6 m, 1.9 m
  // at worst), and the cloud knows its position better.
  core::Pose2D between_updates() const {
    if (phase_at_update && phase->live() && phase->starts() == phase_at_update->second && phase_sharp())
      return compose(estimate, relative(phase->pose(), phase_at_update->first));
    return compose(estimate, relative(*odo_now, *odo_at_update));
  }

  // The phase filter's pose now, weighing with what it gained since the
  // pose weighed last (that one carried here by the phase filter's own
  // process model, no read). Its first, or the first after it started
  // again or an injection, weighs whole.
  void take_filter_pose(const core::Pose2D& odometry) {
    if (!phase || !phase->weighable()) return;
    core::PoseMeasurement z;
    z.pose = phase->pose();
    z.covariance = phase->covariance();
    std::optional<core::PoseMeasurement> increment = take_phase_increment(z);
    // The channel takes its own increment, against the filter's copy.
    if (fusion.fusion.segment_information == "channel") increment.reset();
    add_pending({z, odometry, false, increment, true, false});
  }

  // What the phase filter's pose `now` gained since the pose weighed last
  // (none for its first, or after it started again or an injection), and
  // `now` marked as the last weighed.
  std::optional<core::PoseMeasurement> take_phase_increment(const core::PoseMeasurement& now) {
    std::optional<core::PoseMeasurement> increment;
    if (const auto prior = phase->since_mark())
      increment = information_increment(now, prior->first, prior->second, fusion.fusion.unmeasured_std_xy,
                                        fusion.fusion.unmeasured_std_yaw);
    phase->mark();
    phase_marked_t = odo_now_t;
    return increment;
  }

  void add_pending(PendingPose p) {
    pending.push_back(std::move(p));
    // A filter that never updates (no valid scan yet) must not hoard them.
    if (pending.size() > 64) pending.erase(pending.begin());
  }

  // The waiting RFID poses, carried by the odometry to the filter's last
  // update, gated and weighed.
  void apply_pending() {
    if (pending.empty() || !initialized || !odo_at_update) return;
    const auto& f = fusion.fusion;
    for (const auto& p : pending) {
      const core::Pose2D shift = relative(*odo_at_update, p.odometry);
      core::PoseMeasurement z = p.m;
      z.pose = compose(p.m.pose, shift);
      const double ds = std::hypot(shift.x, shift.y);
      const auto& so = fusion.rfid.segment;
      const double vxy = so.odometry_std_xy * so.odometry_std_xy * ds, vyaw = so.odometry_std_yaw * so.odometry_std_yaw * ds;
      const Eigen::Matrix3d carried = floor_covariance() + diagonal(vxy, vxy, vyaw);
      z.covariance = p.m.covariance * f.covariance_scale + carried;
      // Along the lidar's blind direction the tags move the cloud; the gate
      // and the weights then take the rest, the weights without that
      // direction (already taken).
      Eigen::Matrix3d blind = Eigen::Matrix3d::Zero();
      bool moved = false;
      if (blind_axis && !p.relocalization && p.weigh) {
        moved = move_along_blind_axis(z, p.m.covariance);
        blind.topLeftCorner<2, 2>() = blind_std * blind_std * (*blind_axis) * blind_axis->transpose();
      }
      const core::Pose2D m = mean();
      const Eigen::Vector3d d(m.x - z.pose.x, m.y - z.pose.y, core::wrap_to_pi(m.yaw - z.pose.yaw));
      const double d2 = d.dot((covariance() + z.covariance + blind).ldlt().solve(d));
      if (!(d2 <= f.gate_chi2)) {
        ++fc.rejected_gate;
        rfid_agrees = false;
        if (!p.streak) {
          filter_pose_agreed = false;
          continue;
        }
        // The tags keep saying elsewhere, sharply: put particles there too
        // (symmetric aisles fool the lidar, not the tags). A vague RFID
        // pose (few tags in view) breaks the streak.
        const double sd = std::sqrt(std::max(p.m.covariance(0, 0), p.m.covariance(1, 1)));
        if (sd > f.inject_max_std) {
          disagreements = 0;
          continue;
        }
        // A lost estimator's new global fix is already the verdict of a
        // streak of contradicting segments and a search with a margin over
        // every other place: it injects at once.
        if (++disagreements >= f.inject_after || p.relocalization) {
          if (!lidar_allows(z)) {
            ++fc.refused_by_lidar;
            disagreements = 0;
            continue;
          }
          inject_around(z.pose, z.covariance, f.inject_fraction, f.inject_shape == "cloud");
          disagreements = 0;
        }
        continue;
      }
      if (p.streak) disagreements = 0;
      if (!p.streak) filter_pose_agreed = true;
      rfid_agrees = true;
      if (!p.weigh) continue;
      if (d2 > 7.81) ++fc.down_weighted;  // beyond the 95 % ellipse (3 dof)
      std::vector<double> log_w(pdf.m_particles.size());
      for (std::size_t i = 0; i < log_w.size(); ++i) log_w[i] = pdf.m_particles[i].log_w;
      // The gate asks whether the two tracks agree (the estimator's whole
      // pose); the weight takes only what this segment adds (increment).
      core::PoseMeasurement w = z;
      if (p.increment) {
        w.pose = compose(p.increment->pose, shift);
        // The phase filter's increments come every update and sum to its
        // information: a floor on each would throw most of it away (the
        // floor is for whole poses, whose errors the next ones share).
        w.covariance = p.streak ? Eigen::Matrix3d(p.increment->covariance * f.covariance_scale + carried)
                                : Eigen::Matrix3d(p.increment->covariance * f.filter_covariance_scale +
                                                  diagonal(vxy, vxy, vyaw));
      }
      if (f.segment_information == "channel") {
        // What this pose adds to the RFID information the filter holds:
        // successive segment poses share their window and their chain, and
        // weighing each whole counts the same phases many times over (the
        // cloud then sure of itself beyond what either sensor says, and too
        // few particles where the scans then fail: warehouse_crowd's
        // crowded aisles). Unlike the estimator's own increment
        // (segment_information = increment) this is taken against the
        // filter's copy of it, grown by the filter's motion model: where the
        // tags are all there is, the filter keeps what the estimator knows.
        const core::PoseMeasurement whole = w;
        if (channel && !p.relocalization)
          w = information_increment(whole, channel->pose, channel->covariance, f.unmeasured_std_xy, f.unmeasured_std_yaw);
        channel = Channel{whole.pose, whole.covariance};
      }
      if (moved) {
        constexpr double kUnmeasured = 1e4;  // m^2: no information along the blind direction
        w.covariance.topLeftCorner<2, 2>() += kUnmeasured * (*blind_axis) * blind_axis->transpose();
      }
      RobustPoseMeasurementModel("rfid", w, f.gate_chi2, f.outlier_weight).weigh(particles(), log_w);
      for (std::size_t i = 0; i < log_w.size(); ++i) pdf.m_particles[i].log_w = log_w[i];
      pdf.normalizeWeights();
      ++fc.used;
    }
    pending.clear();
    // The loop of the publication with the filter in place of the chain,
    // only while the two agree: a disagreeing estimator keeps its own view.
    if (f.anchor_on_filter && rfid_agrees && rfid->localized() && spread() <= f.anchor_max_spread)
      rfid->reanchor(mean(), covariance());
  }
};

ParticleFilterTracker::ParticleFilterTracker(std::string name, std::shared_ptr<const mrpt::maps::COccupancyGridMap2D> grid,
                                             const FilterOptions& o, std::optional<core::Pose2D> start,
                                             std::optional<RfidFusion> rfid)
    : name_(std::move(name)), impl_(std::make_unique<Impl>()) {
  auto& m = *impl_;
  if (rfid) {
    m.fusion = *rfid;
    m.rfid = std::make_unique<rfid::SegmentPoseEstimator>(rfid->tags, rfid->mounts, rfid->rfid.segment, rfid->rfid.window,
                                                          rfid->rfid.global, start);
    if (rfid->fusion.rfid_source == "filter")
      // Its suspicions (suspects()) are not acted on here: the fused
      // filter's own check of the estimator is the lidar's.
      m.phase = std::make_unique<rfid::PhaseFilterTrack>(rfid->tags, rfid->mounts, rfid->rfid.segment, rfid->rfid.window,
                                                         rfid->rfid.global);
  }
  m.o = o;
  m.start = start;
  m.rng.seed(o.seed_for(name_));
  m.grid = lidar::likelihood_grid(*grid);
  m.scan_map = std::make_unique<lidar::ScanMapAgreement>(*m.grid, o.lf_max_corr_distance);
  auto& lo = m.grid->likelihoodOptions;
  lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
  lo.LF_stdHit = static_cast<float>(rfid && rfid->fusion.scan_std_hit > 0 ? rfid->fusion.scan_std_hit : o.lf_std_hit);
  lo.LF_decimation = o.lf_decimation;
  lo.LF_maxCorrsDistance = static_cast<float>(o.lf_max_corr_distance);
  m.motion.modelSelection = o.motion_model == "thrun" ? mrpt::obs::CActionRobotMovement2D::mmThrun
                                                      : mrpt::obs::CActionRobotMovement2D::mmGaussian;
  m.motion.gaussianModel = io::mrpt_gaussian_motion(o.motion_a1, o.motion_a2, o.motion_a3, o.motion_a4,
                                                    o.motion_min_std_xy, o.motion_min_std_yaw);
  if (o.icp) {
    lidar::IcpOptions io;
    io.min_std_xy = o.icp_min_std_xy;
    io.min_std_yaw = o.icp_min_std_yaw;
    io.min_goodness = o.icp_min_goodness;
    m.icp = std::make_unique<lidar::IcpMatcher>(*m.grid, io);
  }
}

ParticleFilterTracker::~ParticleFilterTracker() = default;

void ParticleFilterTracker::process(const io::RawlogEvent& event) {
  auto& m = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  if (const auto* o = std::get_if<io::OdometryEvent>(&event)) {
    if (!(o->sample.t > m.last_odo_t)) {
      m.report.warnings["odometry time not increasing"]++;
    } else {
      if (std::isfinite(m.last_odo_t) && o->sample.t - m.last_odo_t > 1.0) m.report.warnings["odometry time jumps over 1 s"]++;
      m.last_odo_t = o->sample.t;
      m.odo_now = o->sample.pose;
      m.odo_now_t = o->sample.t;
      if (!m.initialized && m.start) {
        // A known start needs no scan: the track begins with the odometry,
        // and a robot without a lidar (or one still blind) is tracked from
        // the RFID poses alone.
        m.initialize_at_start();
        m.odo_at_update = m.odo_now;
        m.odo_at_update_t = m.odo_now_t;
        m.last_update_t = o->sample.t;
        m.estimate = m.mean();
      }
      if (m.rfid) {
        const auto e = m.rfid->add_odometry(o->sample.t, o->sample.pose);
        if (m.phase) m.phase->step(o->sample.t, o->sample.pose, e, *m.rfid);
        if (e) m.on_segment(*e, o->sample.pose, o->sample.t);
        if (m.initialized && !m.pending.empty() && o->sample.t - m.last_update_t > m.fusion.fusion.max_wait_s)
          m.predict_and_apply(o->sample.t);
      }
      if (m.initialized && (m.traj.empty() || o->sample.t > m.traj.end_time())) {
        m.traj.push_back({o->sample.t, m.between_updates()});
      }
    }
  } else if (const auto* r = std::get_if<io::RfidEvent>(&event)) {
    if (m.rfid) {
      if (!m.rfid->has_mounts() && !r->antennas.empty()) m.rfid->set_mounts(r->antennas);
      m.rfid->add_reads(r->reads);
      if (m.phase) {
        if (!r->antennas.empty()) m.phase->set_mounts(r->antennas);
        m.phase->add_reads(r->reads);
      }
    }
  } else if (const auto* s = std::get_if<io::ScanEvent>(&event)) {
    // The filter's own copy: MRPT caches the scan's points inside the
    // observation on first use (buildAuxPointsMap), and other trackers read
    // the same event at the same time on other threads.
    m.update(std::make_shared<mrpt::obs::CObservation2DRangeScan>(*s->scan), s->t);
    if (m.initialized && m.odo_at_update) {
      if (m.traj.empty() || s->t > m.traj.end_time())
        m.traj.push_back({s->t, m.estimate});
      else if (s->t == m.traj.end_time())
        m.traj.replace_back(m.estimate);  // odometry and scan of one instant: the update wins
    }
  }
  m.report.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

const core::Trajectory& ParticleFilterTracker::trajectory() const { return impl_->traj; }
const TrackerReport& ParticleFilterTracker::report() const { return impl_->report; }
std::size_t ParticleFilterTracker::particle_count() const { return impl_->pdf.m_particles.size(); }
const FusionCounts* ParticleFilterTracker::fusion_counts() const { return impl_->rfid ? &impl_->fc : nullptr; }
lidar::ScanMapSummary ParticleFilterTracker::scan_map(unsigned min_scans) const {
  return impl_->scan_map->summary(min_scans);
}
const rfid::EstimatorCounts* ParticleFilterTracker::rfid_counts() const {
  return impl_->rfid ? &impl_->rfid->counts() : nullptr;
}

}  // namespace relock::tracking
