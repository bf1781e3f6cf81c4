// RFID-only tracking against odometry-only on simulated runs, many seeds,
// in the same process: position error after the first metre, heading
// error, the global fix's error after 1 m of travel, and timings.
//
//   relock_rfid_track_bench SCENARIO.ini [--seeds N] [--set Section.key=value ...]
//                           [--known-start] [--with-lidar] [--isar] [--run Section.key=value ...] [--trace] [--structure]
//                           [--bound [--bound-phase-std V]] [--nees]
// --set changes the scenario (simulation), --run the tracker's options
// ([segment], [window], [global_start], [fusion], [isar], [filter]). --with-lidar also runs
// the lidar-only and the fused particle filters on the scenario's map.
// --isar also runs the ISAR-SAR tracker (from the true start with
// --known-start, else from the segment estimator's global start) and
// localizes the target tags (Phase ReLock) from its trajectory, the true
// one and the odometry's.
// --structure prints the RFID track's error in the robot's frame (along-track,
// cross-track, heading: mean and spread after 1 m), by phase within the
// segment, for the accepted segment estimates, and what their covariance
// claims; with --isar also where the targets' error comes from (its depth
// and along-path parts, and targets from hybrids of the ISAR and the true
// trajectory).
// --bound also computes, per seed, the posterior Cramer-Rao bound of a
// causal tracker (eval::causal_pose_bound: the scenario's wheel noise, white
// phase noise of the scenario's sigma_phase, or --bound-phase-std V) and
// prints its heading and position std after 1 m (RMS over the poses) beside
// the RFID track's errors: what the data allow a live track.
// --nees prints, per seed, the causal track's normalized estimation error
// squared against the truth after 1 m (e' P^-1 e over x, y, yaw with the
// covariance it claims: 3 on average if consistent), its mean, median and
// per component in the robot's frame (along, cross, yaw: each 1 if
// consistent), split by the robot's motion (moving, turning in place); and
// the reference reads' phase error at the truth and at the track as a
// structure function over the antenna's travel between two reads of a link,
// D(lag) = E[(e(s + lag) - e(s))^2]: at the truth 2 sigma^2 of white noise
// at short lags, growing to 2 (sigma^2 + s_m^2) over the multipath's
// correlation length.
// --trace prints every RFID estimate (time, outcome, error, reason). A
// scenario with [path] kidnap adds each tracker's time to be back within
// 0.3 m for good.
// Every figure against the truth is scored as `relock run` scores it
// (eval::trajectory_errors with [input] sensor_gap_s, 2 s unless --run
// input.sensor_gap_s=V): a span longer than that without a tracker's pose
// is neither scored nor a recovery, and each tracker's coverage (the share
// of the run with a pose) is printed beside its errors.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Dense>
#include <unistd.h>

#include "relock/core/ini_section.h"
#include "relock/eval/causal_bound.h"
#include "relock/eval/statistics.h"
#include "relock/eval/trajectory_metrics.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/core/pose_measurement.h"
#include "relock/pipeline/run_options.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/reference_tags.h"
#include "relock/rfid/tag_localization.h"
#include "relock/sim/simulator.h"
#include "relock/tracking/isar_tracker.h"
#include "relock/tracking/odometry_tracker.h"
#include "relock/tracking/particle_filter_tracker.h"
#include "relock/tracking/rfid_tracker.h"

using namespace relock;
namespace fs = std::filesystem;

namespace {

double mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

// The travel along the true path until t, as eval::trajectory_errors
// counts the 1 m (eval::travel_between: a lift is none).
double travel_at(const core::Trajectory& truth, double t) {
  double s = 0;
  const auto& p = truth.poses();
  for (std::size_t i = 1; i < p.size() && p[i].t <= t; ++i) s += eval::travel_between(p[i - 1], p[i]);
  return s;
}

// The first time the true path has been travelled `s` metres (NAN: never).
// The travel only grows, so "travelled >= s at t" is "t >= this time".
double time_at_travel(const core::Trajectory& truth, double s) {
  const auto& p = truth.poses();
  double travelled = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (i > 0) travelled += eval::travel_between(p[i - 1], p[i]);
    if (travelled >= s) return p[i].t;
  }
  return NAN;
}

// A track's position error at time t (NAN where either has no pose, or the
// track is inside a span of more than gap_s without one).
double error_at(const core::Trajectory& track, const core::Trajectory& truth, double t, double gap_s) {
  if (!std::isfinite(t)) return NAN;
  const auto e = track.interpolate(t, gap_s);
  const auto g = truth.interpolate(t);
  return e && g ? std::hypot(e->x - g->x, e->y - g->y) : NAN;
}

// The error's structure in the robot's frame (--structure): along-track,
// cross-track and heading, their mean (bias) and spread, once 1 m has been
// travelled; for the causal trajectory by phase within the segment (time
// since the last accepted segment estimate over the segment's duration), and
// for the accepted segment estimates themselves.
struct ErrorStats {
  std::vector<double> along, cross, yaw;
  void add(const core::Pose2D& est, const core::Pose2D& truth) {
    const core::Pose2D r = core::relative(est, truth);
    along.push_back(r.x);
    cross.push_back(r.y);
    yaw.push_back(r.yaw * 180 / M_PI);
  }
  static std::pair<double, double> mean_std(const std::vector<double>& v) {
    if (v.empty()) return {NAN, NAN};
    const double m = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
    double q = 0;
    for (double x : v) q += (x - m) * (x - m);
    return {m, std::sqrt(q / v.size())};
  }
  void print(const char* what) const {
    const auto [am, as] = mean_std(along);
    const auto [cm, cs] = mean_std(cross);
    const auto [ym, ys] = mean_std(yaw);
    std::printf("        %-22s n %5zu  along %+7.2f +- %5.2f cm  cross %+7.2f +- %5.2f cm  yaw %+6.2f +- %5.2f deg\n", what,
                along.size(), 100 * am, 100 * as, 100 * cm, 100 * cs, ym, ys);
  }
};

// --nees: the causal track's error weighed by the covariance it claims.
struct NeesStats {
  std::vector<double> all, moving, in_place;  // e' P^-1 e
  double along = 0, cross = 0, yaw = 0;       // sums of each component's squared z-score, robot frame
  std::size_t n = 0;
  void add(const core::Pose2D& est, const core::Pose2D& truth, const Eigen::Matrix3d& P, bool turning_in_place) {
    const Eigen::Vector3d e(est.x - truth.x, est.y - truth.y, core::wrap_to_pi(est.yaw - truth.yaw));
    const double v = e.dot(P.ldlt().solve(e));
    all.push_back(v);
    (turning_in_place ? in_place : moving).push_back(v);
    const core::Pose2D r = core::relative(est, truth);  // the error in the robot's frame
    const Eigen::Vector3d er(r.x, r.y, r.yaw);
    const Eigen::Matrix3d Pr = core::rotate_covariance(P, -truth.yaw);
    along += er(0) * er(0) / Pr(0, 0), cross += er(1) * er(1) / Pr(1, 1), yaw += er(2) * er(2) / Pr(2, 2), ++n;
  }
  void merge(const NeesStats& o) {
    all.insert(all.end(), o.all.begin(), o.all.end());
    moving.insert(moving.end(), o.moving.begin(), o.moving.end());
    in_place.insert(in_place.end(), o.in_place.begin(), o.in_place.end());
    along += o.along, cross += o.cross, yaw += o.yaw, n += o.n;
  }
  double mean() const { return all.empty() ? NAN : std::accumulate(all.begin(), all.end(), 0.0) / all.size(); }
  void print(const char* what) const {
    const auto avg = [](const std::vector<double>& v) { return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
    std::vector<double> sorted = all;
    std::printf("        %s %.2f (median %.2f; chi2_3: 3, 2.37), along %.2f cross %.2f yaw %.2f (1 each); "
                "moving %.2f (%zu poses), turning in place %.2f (%zu)\n",
                what, mean(), sorted.empty() ? NAN : eval::percentile(sorted, 0.5), along / n, cross / n, yaw / n,
                avg(moving), moving.size(), avg(in_place), in_place.size());
  }
};

// --nees: the reference reads' phase error at a trajectory (the truth: the
// multipath and noise the filter weighs; the track: what its own residuals
// would show), less each link's circular mean, as a structure function over
// the antenna's travel between two reads of one link (tag, port, channel).
struct StructureFunction {
  static constexpr int kLags = 9;
  static constexpr double kLag[kLags] = {0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0};  // m
  double sum[kLags] = {}, count[kLags] = {};
  double var = 0, nvar = 0;
  void add(const std::vector<core::RfidRead>& reads, const core::Trajectory& at, const core::TagMap& tags,
           const core::AntennaMounts& mounts, double gap_s) {
    const rfid::ReferenceTags refs(tags);
    struct Read {
      Eigen::Vector2d antenna;
      double error;
    };
    std::map<std::tuple<int, int, double>, std::vector<Read>> links;
    for (const auto& r : reads) {
      const int tag = refs.index(r.epc);
      const auto* m = core::find_antenna(mounts, r.antenna);
      const auto p = at.interpolate(r.t, gap_s);
      if (tag < 0 || !m || !p) continue;
      const core::Pose2D a = core::compose(*p, {m->x, m->y, m->yaw});
      const Eigen::Vector3d d = Eigen::Vector3d(a.x, a.y, m->z) - refs.position(static_cast<std::size_t>(tag));
      links[{tag, r.antenna, r.freq}].push_back({{a.x, a.y}, r.phase - rfid::round_trip_wavenumber(r.freq) * d.norm()});
    }
    for (const auto& [key, v] : links) {
      double c = 0, sn = 0;
      for (const auto& r : v) c += std::cos(r.error), sn += std::sin(r.error);
      const double mean_error = std::atan2(sn, c);
      std::vector<std::pair<double, double>> se;  // travel, error
      double s = 0;
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (i > 0) s += (v[i].antenna - v[i - 1].antenna).norm();
        se.push_back({s, std::remainder(v[i].error - mean_error, 2 * M_PI)});
        var += se.back().second * se.back().second, ++nvar;
      }
      // Each read against the first read at least `lag` of travel later
      // (within 20 % of it).
      for (int k = 0; k < kLags; ++k) {
        std::size_t j = 0;
        for (std::size_t i = 0; i < se.size(); ++i) {
          j = std::max(j, i + 1);
          while (j < se.size() && se[j].first - se[i].first < kLag[k]) ++j;
          if (j >= se.size()) break;
          if (se[j].first - se[i].first > 1.2 * kLag[k]) continue;
          const double de = std::remainder(se[j].second - se[i].second, 2 * M_PI);
          sum[k] += de * de, ++count[k];
        }
      }
    }
  }
  void merge(const StructureFunction& o) {
    for (int k = 0; k < kLags; ++k) sum[k] += o.sum[k], count[k] += o.count[k];
    var += o.var, nvar += o.nvar;
  }
  void print(const char* at) const {
    std::printf("        phase error at the %s: variance about each link's mean %.4f rad^2; D(lag) / 2 over the antenna's travel:",
                at, var / nvar);
    for (int k = 0; k < kLags; ++k) std::printf(" %g m %.4f", kLag[k], count[k] ? sum[k] / count[k] / 2 : NAN);
    std::printf("\n");
  }
};
}  // namespace

int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENARIO.ini [--seeds N] [--set S.k=v ...] [--run S.k=v ...] [--known-start]\n", argv[0]);
    return 2;
  }
  std::string scenario_path = argv[1];
  unsigned seeds = 10;
  bool known_start = false, with_lidar = false, with_isar = false, trace = false, structure = false, bound = false,
       nees = false;
  double bound_phase_std = NAN;  // NAN: the scenario's sigma_phase
  std::vector<std::string> sets, runs;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) seeds = static_cast<unsigned>(std::stoul(argv[++i]));
    else if (a == "--set" && i + 1 < argc) sets.push_back(argv[++i]);
    else if (a == "--run" && i + 1 < argc) runs.push_back(argv[++i]);
    else if (a == "--known-start") known_start = true;
    else if (a == "--with-lidar") with_lidar = true;
    else if (a == "--isar") with_isar = true;
    else if (a == "--trace") trace = true;
    else if (a == "--structure") structure = true;
    else if (a == "--bound") bound = true;
    else if (a == "--nees") nees = true;
    else if (a == "--bound-phase-std" && i + 1 < argc) bound_phase_std = std::stod(argv[++i]);
    else {
      std::fprintf(stderr, "error: unknown argument '%s'\n", a.c_str());
      return 2;
    }
  }
  tracking::RfidTrackingOptions o;
  tracking::FusionOptions fusion;
  tracking::FilterOptions filter;
  rfid::IsarOptions isar_options;
  pipeline::InputOptions input;  // only sensor_gap_s: the span without a pose that relock run does not score
  {
    const std::string ini = (fs::temp_directory_path() / ("relock_rfid_bench_run_" + std::to_string(::getpid()) + ".ini")).string();
    std::FILE* f = std::fopen(ini.c_str(), "w");
    std::fclose(f);
    std::vector<core::IniSection> sec{core::IniSection("segment"), core::IniSection("window"), core::IniSection("global_start"),
                                      core::IniSection("fusion"), core::IniSection("isar"),
                                      core::IniSection("filter"), core::IniSection("input")};
    o.segment.bind(sec[0]);
    o.window.bind(sec[1]);
    o.global.bind(sec[2]);
    fusion.bind(sec[3]);
    isar_options.bind(sec[4]);
    filter.bind(sec[5]);
    input.bind(sec[6]);
    core::load_ini_file(ini, runs, sec);
    fs::remove(ini);
    isar_options.validate("--run");
    filter.validate("--run");
    fusion.validate("--run");
    if (!(input.sensor_gap_s > 0)) throw std::runtime_error("--run: [input] sensor_gap_s must be positive");
  }
  const double gap_s = input.sensor_gap_s;
  std::printf("scenario %s, %u seeds, %s start\n", scenario_path.c_str(), seeds, known_start ? "known" : "global");
  std::printf("scored as relock run does: no span of more than %.2f s without a pose ([input] sensor_gap_s)\n", gap_s);
  std::printf("%5s %9s %9s %9s %9s %9s %8s %8s %9s %7s %7s %8s\n", "seed", "odo_m", "rfid_m", "rfid_yaw", "err_at_1m", "fix_at_m",
              "accept", "reject", "seg_ms", "glob_s", "x_rt", "rfid_cov");
  std::vector<double> bound_yaw, bound_xy;  // --bound: RMS std after 1 m, deg and m
  NeesStats nees_all;                       // --nees: over every seed
  std::vector<double> nees_seed;
  StructureFunction sf_all;
  std::vector<double> odo_err, rfid_err, rfid_yaw, rfid_yaw1, fix_err, seg_ms, glob_s, rt, lidar_err, fused_err;
  std::vector<double> rfid_cov, lidar_cov, fused_cov, isar_cov;  // share of each run with a pose
  unsigned lidar_right_2m = 0, fused_right_2m = 0;
  std::vector<double> isar_err, isar_ate, isar_yaw, isar_rt, tags_isar, tags_truth, tags_odo, isar_lr, isar_hr;
  // ATE RMSE over the whole run, and the time to be back within 0.3 m after each kidnap ([path] kidnap).
  std::vector<double> odo_rmse, rfid_rmse, lidar_rmse, fused_rmse, rfid_back, lidar_back, fused_back;
  const auto rmse = [](const std::optional<eval::TrajectoryErrors>& e) { return e ? e->ate_rmse : NAN; };
  std::size_t fixes_ok = 0, fixes = 0, wrong = 0;
  // One folder per process: benches running side by side must not overwrite each other's recordings.
  const std::string dir = (fs::temp_directory_path() / ("relock_rfid_bench_" + std::to_string(::getpid()))).string();
  for (unsigned seed = 1; seed <= seeds; ++seed) {
    auto args = sets;
    args.push_back("scenario.seed=" + std::to_string(seed));
    const sim::Scenario s = sim::Scenario::load(scenario_path, args);
    const auto out = sim::simulate(s, dir);
    const auto truth = io::read_tum(out.ground_truth);
    const double after_1m_t = time_at_travel(truth, 1.0);  // the truth has travelled 1 m from here on (NAN: never)
    const auto tags = io::read_tags_csv(out.tags);
    const auto mounts = io::read_antennas_ini(out.antennas);
    std::optional<core::Pose2D> start;
    if (known_start) start = truth.poses().front().pose;
    tracking::RfidTracker rfid(tags, mounts, o, start);
    tracking::OdometryTracker odo(truth.poses().front().pose);
    std::unique_ptr<tracking::ParticleFilterTracker> lidar, fused;
    std::unique_ptr<tracking::IsarTracker> isar;
    if (with_isar) isar = std::make_unique<tracking::IsarTracker>(tags, mounts, isar_options, o, start);
    std::vector<core::RfidRead> reads;
    const bool keep_reads = with_isar || bound || nees;
    if (with_lidar) {
      const auto grid = io::load_occupancy_grid(out.gridmap).grid;
      lidar = std::make_unique<tracking::ParticleFilterTracker>("lidar", grid, filter, start);
      fused = std::make_unique<tracking::ParticleFilterTracker>("fused", grid, filter, start,
                                                                tracking::RfidFusion{tags, mounts, o, fusion});
    }
    io::RawlogReader r(out.rawlog);
    io::RawlogEvent e;
    while (r.next(e)) {
      odo.process(e);
      rfid.process(e);
      if (lidar) lidar->process(e), fused->process(e);
      if (isar) isar->process(e);
      if (keep_reads)
        if (const auto* rf = std::get_if<io::RfidEvent>(&e)) reads.insert(reads.end(), rf->reads.begin(), rf->reads.end());
    }
    rfid.finish();
    if (isar) {
      isar->finish();
      const auto ei = eval::trajectory_errors(isar->trajectory(), truth, gap_s);
      // Target tags from a trajectory: the mean error of the located ones.
      const auto tag_error = [&](const core::Trajectory& tr) {
        std::vector<double> err;
        for (const auto& res : rfid::locate_tags(reads, tr, mounts, tags, rfid::TagLocalizationOptions{}))
          if (res.tag.role == core::TagRole::kTarget && res.estimate.status != rfid::TagStatus::kNotLocated)
            if (const auto er = rfid::position_error(res.tag, res.estimate.position)) err.push_back(*er);
        return std::make_pair(mean(err), err.size());
      };
      const auto [ti, ni] = tag_error(isar->trajectory());
      if (structure) {
        // Where the targets' error comes from (--structure): the part a rigid
        // shift of each tag's read stretch explains (the trajectory's mean
        // antenna-position error over the tag's reads), the error towards
        // the path's closest approach (depth: from the phase curve's
        // curvature) and along it; and the targets from hybrids of the ISAR
        // and the true trajectory: its positions with the true heading and
        // the reverse, its along-track error alone and its cross-track alone.
        std::vector<double> tag_e, offset_e, depth_e, across_e;
        for (const auto& res : rfid::locate_tags(reads, isar->trajectory(), mounts, tags, rfid::TagLocalizationOptions{})) {
          if (res.tag.role != core::TagRole::kTarget || res.estimate.status == rfid::TagStatus::kNotLocated || !res.tag.has_xy())
            continue;
          double ox = 0, oy = 0;
          std::size_t n = 0;
          for (const auto& rd : reads) {
            if (rd.epc != res.tag.epc) continue;
            const auto* m = core::find_antenna(mounts, rd.antenna);
            const auto pe = isar->trajectory().interpolate(rd.t, gap_s);
            const auto pt = truth.interpolate(rd.t);
            if (!m || !pe || !pt) continue;
            const auto at = [&](const core::Pose2D& q) {
              return std::make_pair(q.x + std::cos(q.yaw) * m->x - std::sin(q.yaw) * m->y,
                                    q.y + std::sin(q.yaw) * m->x + std::cos(q.yaw) * m->y);
            };
            const auto [ex, ey] = at(*pe);
            const auto [tx, ty] = at(*pt);
            ox += ex - tx, oy += ey - ty, ++n;
          }
          if (!n) continue;
          ox /= n, oy /= n;
          const double dx = res.estimate.position.x() - *res.tag.x, dy = res.estimate.position.y() - *res.tag.y;
          double closest = INFINITY, nx = 0, ny = 0;  // unit vector from the tag to the true path's closest point
          for (const auto& q : truth.poses())
            if (const double d = std::hypot(q.pose.x - *res.tag.x, q.pose.y - *res.tag.y); d < closest && d > 0)
              closest = d, nx = (q.pose.x - *res.tag.x) / d, ny = (q.pose.y - *res.tag.y) / d;
          tag_e.push_back(std::hypot(dx, dy));
          offset_e.push_back(std::hypot(ox, oy));
          depth_e.push_back(dx * nx + dy * ny);
          across_e.push_back(-dx * ny + dy * nx);
        }
        const auto rms = [](const std::vector<double>& v) {
          double q = 0;
          for (double x : v) q += x * x;
          return v.empty() ? NAN : std::sqrt(q / v.size());
        };
        std::printf("        isar targets (%zu): mean error %.4f m; the trajectory's mean antenna offset at their reads %.4f m; "
                    "RMS depth %.4f m, along the path %.4f m\n",
                    tag_e.size(), mean(tag_e), mean(offset_e), rms(depth_e), rms(across_e));
        core::Trajectory xy_only, yaw_only, along_only, cross_only;
        for (const auto& q : isar->trajectory().poses())
          if (const auto pt = truth.interpolate(q.t)) {
            const double dx = q.pose.x - pt->x, dy = q.pose.y - pt->y, c = std::cos(pt->yaw), sn = std::sin(pt->yaw);
            const double al = c * dx + sn * dy, cr = -sn * dx + c * dy;
            xy_only.push_back({q.t, {q.pose.x, q.pose.y, pt->yaw}});
            yaw_only.push_back({q.t, {pt->x, pt->y, q.pose.yaw}});
            along_only.push_back({q.t, {pt->x + c * al, pt->y + sn * al, pt->yaw}});
            cross_only.push_back({q.t, {pt->x - sn * cr, pt->y + c * cr, pt->yaw}});
          }
        std::printf("        targets from isar positions + true heading %.4f m, true positions + isar heading %.4f m, "
                    "isar along-track error alone %.4f m, cross-track alone %.4f m; from the rfid track %.4f m\n",
                    tag_error(xy_only).first, tag_error(yaw_only).first, tag_error(along_only).first,
                    tag_error(cross_only).first, tag_error(rfid.trajectory()).first);
      }
      const auto [tt, nt] = tag_error(truth);
      const auto [to, no] = tag_error(odo.trajectory());
      const auto& ch = isar->isar().candidates()[isar->isar().chosen()];
      const double xrt = out.duration_s / std::max(isar->report().seconds, 1e-9);
      std::printf("        isar: mean %.4f after 1 m %.4f yaw %.2f deg, %zu of %zu steps matched, loop chose +-%.3f m +-%.1f deg "
                  "(SAR reference error %.4f m); targets (%zu) from isar %.4f truth %.4f odometry %.4f (%zu, %zu); %.0fx real time; "
                  "coverage %.3f\n",
                  ei ? ei->ate_mean : NAN, ei && ei->ate_mean_after_1m ? *ei->ate_mean_after_1m : NAN,
                  ei ? ei->yaw_rmse_deg : NAN, ch.steps.matched, ch.steps.steps, ch.length_range,
                  ch.heading_range * 180 / M_PI, ch.sar_error_m, ni, ti, tt, to, nt, no, xrt, ei ? ei->coverage : 0.0);
      if (ei) isar_ate.push_back(ei->ate_mean), isar_yaw.push_back(ei->yaw_rmse_deg);
      isar_cov.push_back(ei ? ei->coverage : 0.0);
      if (ei && ei->ate_mean_after_1m) isar_err.push_back(*ei->ate_mean_after_1m);
      if (std::isfinite(ti)) tags_isar.push_back(ti);
      if (std::isfinite(tt)) tags_truth.push_back(tt);
      if (std::isfinite(to)) tags_odo.push_back(to);
      isar_rt.push_back(xrt);
      isar_lr.push_back(ch.length_range);
      isar_hr.push_back(ch.heading_range * 180 / M_PI);
    }
    const auto eo = eval::trajectory_errors(odo.trajectory(), truth, gap_s);
    const auto er = eval::trajectory_errors(rfid.trajectory(), truth, gap_s);
    if (lidar) {
      const auto el = eval::trajectory_errors(lidar->trajectory(), truth, gap_s);
      const auto ef = eval::trajectory_errors(fused->trajectory(), truth, gap_s);
      const double l = el && el->ate_mean_after_1m ? *el->ate_mean_after_1m : NAN, f = ef && ef->ate_mean_after_1m ? *ef->ate_mean_after_1m : NAN;
      lidar_cov.push_back(el ? el->coverage : 0.0);
      fused_cov.push_back(ef ? ef->coverage : 0.0);
      std::printf("        lidar %.4f fused %.4f (fused / better of lidar and rfid: %.2f); coverage lidar %.3f fused %.3f\n", l, f,
                  f / std::min(l, er && er->ate_mean_after_1m ? *er->ate_mean_after_1m : INFINITY), lidar_cov.back(),
                  fused_cov.back());
      lidar_err.push_back(l);
      fused_err.push_back(f);
      lidar_rmse.push_back(rmse(el));
      fused_rmse.push_back(rmse(ef));
      std::printf("        ATE RMSE: odometry %.4f lidar %.4f rfid %.4f fused %.4f\n", rmse(eo), rmse(el), rmse(er), rmse(ef));
      // Issue 9's test of an unknown start: right (< 0.3 m) once 2 m have been travelled.
      const double t2 = time_at_travel(truth, 2.0);
      const double l2 = error_at(lidar->trajectory(), truth, t2, gap_s), f2 = error_at(fused->trajectory(), truth, t2, gap_s);
      std::printf("        error at 2 m of travel: lidar %.3f fused %.3f\n", l2, f2);
      lidar_right_2m += l2 < 0.3, fused_right_2m += f2 < 0.3;
    }
    odo_rmse.push_back(rmse(eo));
    rfid_rmse.push_back(rmse(er));
    if (bound) {
      eval::CausalBoundOptions bo;
      bo.wheel_std = std::max(s.odometry.sigma_left, s.odometry.sigma_right);
      bo.wheel_base = s.odometry.wheel_base;
      bo.phase_std = std::isfinite(bound_phase_std) ? bound_phase_std : s.rfid.sigma_phase;
      bo.max_gap_s = o.segment.max_gap_s;
      bo.max_gap_m = o.segment.max_gap_m;
      const auto P = eval::causal_pose_bound(truth, reads, tags, mounts, bo);
      double sy = 0, sxy = 0;
      std::size_t n = 0;
      for (std::size_t i = 0; i < P.size(); ++i)
        if (truth.poses()[i].t >= after_1m_t) sy += P[i](2, 2), sxy += P[i](0, 0) + P[i](1, 1), ++n;
      bound_yaw.push_back(n ? std::sqrt(sy / n) * 180 / M_PI : NAN);
      bound_xy.push_back(n ? std::sqrt(sxy / n) : NAN);
      std::printf("        causal bound after 1 m (phase std %.3f rad, white): yaw %.2f deg, position %.2f cm (RMS std); "
                  "rfid track: yaw RMSE %.2f deg\n", bo.phase_std, bound_yaw.back(), 100 * bound_xy.back(),
                  er && er->yaw_rmse_after_1m_deg ? *er->yaw_rmse_after_1m_deg : NAN);
    }
    if (nees) {
      NeesStats n;
      const auto& poses = rfid.causal_trajectory().poses();
      const auto& cov = rfid.causal_covariances();
      for (std::size_t i = 0; i < poses.size() && i < cov.size(); ++i) {
        const double t = poses[i].t;
        const auto g = truth.interpolate(t);
        if (!g || !cov[i].allFinite() || !(t >= after_1m_t)) continue;
        // The robot's motion at t: over the truth's samples around it.
        const auto g0 = truth.interpolate(t - 0.25), g1 = truth.interpolate(t + 0.25);
        const bool in_place = g0 && g1 && std::hypot(g1->x - g0->x, g1->y - g0->y) < 0.01 &&
                              std::abs(core::wrap_to_pi(g1->yaw - g0->yaw)) > 0.01;
        n.add(poses[i].pose, *g, cov[i], in_place);
      }
      nees_seed.push_back(n.mean());
      n.print("nees");
      nees_all.merge(n);
      StructureFunction sf, sf_track;
      sf.add(reads, truth, tags, mounts, gap_s);
      sf.print("truth");
      sf_all.merge(sf);
      sf_track.add(reads, rfid.causal_trajectory(), tags, mounts, gap_s);
      sf_track.print("track");
    }
    if (trace)  // each RFID estimate: time, outcome, error against the truth
      for (const auto& est : rfid.estimates()) {
        const auto tp = truth.interpolate(est.t);
        std::printf("        t %7.2f %s %-3s err %6.3f rms %.3f n %zu  %s\n", est.t - truth.start_time(), est.global ? "global " : "segment",
                    est.accepted ? "ok" : "no", tp ? std::hypot(est.pose.x - tp->x, est.pose.y - tp->y) : NAN, est.rms, est.n_reads, est.reason.c_str());
      }
    if (structure) {
      constexpr int kPhases = 5;
      std::vector<ErrorStats> by_phase(kPhases);
      ErrorStats all, segments, all_runs;
      std::vector<double> seg_t;
      for (const auto& est : rfid.estimates())
        if (est.accepted && !est.global) seg_t.push_back(est.t);
      for (const auto& p : rfid.causal_trajectory().poses()) {
        const auto tp = truth.interpolate(p.t);
        if (!tp || !(p.t >= after_1m_t)) continue;
        all.add(p.pose, *tp);
        const auto next = std::upper_bound(seg_t.begin(), seg_t.end(), p.t - 1e-9);
        if (next == seg_t.begin() || next == seg_t.end()) continue;
        const double phase = (p.t - *(next - 1)) / (*next - *(next - 1));
        by_phase[std::min(kPhases - 1, static_cast<int>(phase * kPhases))].add(p.pose, *tp);
      }
      for (const auto& est : rfid.estimates())
        if (est.accepted && !est.global && est.t >= after_1m_t)
          if (const auto tp = truth.interpolate(est.t)) segments.add(est.pose, *tp);
      all.print("causal track after 1 m");
      ErrorStats smoothed;
      for (const auto& p : rfid.smoothed_trajectory().poses())
        if (const auto tp = truth.interpolate(p.t); tp && p.t >= after_1m_t) smoothed.add(p.pose, *tp);
      smoothed.print("smoothed track");
      for (int k = 0; k < kPhases; ++k) {
        char what[64];
        std::snprintf(what, sizeof what, "  segment phase %.1f-%.1f", double(k) / kPhases, double(k + 1) / kPhases);
        by_phase[k].print(what);
      }
      segments.print("segment estimates");
      {
        double sx = 0, sy = 0;
        std::size_t n = 0;
        for (const auto& est : rfid.estimates())
          if (est.accepted && !est.global && est.t >= after_1m_t)
            sx += est.covariance(2, 2), sy += est.covariance(0, 0) + est.covariance(1, 1), ++n;
        // What the estimates claim (the RMS of their covariance): against the spread above, whether the
        // error is what the data allow or a modelling error the covariance does not know of.
        std::printf("        %-22s yaw std %.2f deg, position std %.2f cm\n", "claimed by them", std::sqrt(sx / n) * 180 / M_PI,
                    100 * std::sqrt(sy / n));
      }

    }
    const auto kidnaps = sim::parse_rows(s.path.kidnap, 4);
    for (std::size_t k = 0; k < kidnaps.size(); ++k) {
      const double tk = truth.start_time() + kidnaps[k][0];
      const double tend = k + 1 < kidnaps.size() ? truth.start_time() + kidnaps[k + 1][0] : truth.end_time();
      const double b_rfid = eval::time_to_recover(rfid.trajectory(), truth, tk, tend, 0.3, gap_s);
      rfid_back.push_back(b_rfid);
      std::printf("        kidnap at %.1f s: back within 0.3 m after rfid %.2f s", kidnaps[k][0], b_rfid);
      if (lidar) {
        lidar_back.push_back(eval::time_to_recover(lidar->trajectory(), truth, tk, tend, 0.3, gap_s));
        fused_back.push_back(eval::time_to_recover(fused->trajectory(), truth, tk, tend, 0.3, gap_s));
        std::printf(" lidar %.2f s fused %.2f s", lidar_back.back(), fused_back.back());
      }
      std::printf("\n");
    }
    if (const auto* fc = fused ? fused->fusion_counts() : nullptr)
      std::printf("        fused: %zu RFID poses used (%zu down-weighted), %zu beyond the gate, %zu injections, %zu lidar "
                  "collapses; estimator: %zu checks (%zu moved the track), %zu lost, %zu windows with a travel scale\n",
                  fc->used, fc->down_weighted, fc->rejected_gate, fc->injected, fused->report().relocalizations,
                  fused->rfid_counts()->checks, fused->rfid_counts()->checks_moved, fused->rfid_counts()->lost,
                  fused->rfid_counts()->travel_scaled);
    // The global start's outcome as the acceptance states it: the error
    // once the robot has travelled 1 m (the first fix comes before).
    double fe = NAN, fat = NAN;
    for (const auto& est : rfid.estimates())
      if (est.global && est.accepted) {
        fat = travel_at(truth, est.t);
        break;
      }
    if (std::isfinite(fat) && !rfid.trajectory().empty()) {
      fe = error_at(rfid.trajectory(), truth, after_1m_t, gap_s);
      if (std::isfinite(fe)) {
        ++fixes;
        if (fe < 0.3) ++fixes_ok; else ++wrong;
      }
    }
    std::vector<double> ms;
    double gs = 0;
    for (const auto& est : rfid.estimates()) (est.global ? gs : (ms.push_back(1e3 * est.seconds), gs)) += est.global ? est.seconds : 0;
    const double seg = ms.empty() ? NAN : eval::percentile(ms, 0.5);
    std::size_t rej = 0;
    for (const auto& [k, v] : rfid.counts().rejected) rej += v;
    const double real_time = out.duration_s / std::max(rfid.report().seconds, 1e-9);
    const double em = er && er->ate_mean_after_1m ? *er->ate_mean_after_1m : NAN;
    const double om = eo && eo->ate_mean_after_1m ? *eo->ate_mean_after_1m : NAN;
    rfid_cov.push_back(er ? er->coverage : 0.0);
    std::printf("%5u %9.4f %9.4f %9.3f %9.4f %9.3f %8zu %8zu %9.3f %7.3f %7.0f %8.3f\n", seed, om, em, er ? er->yaw_rmse_deg : NAN,
                fe, fat, rfid.counts().accepted, rej, seg, gs, real_time, rfid_cov.back());
    for (const auto& [k, v] : rfid.counts().rejected) std::printf("        rejected %zu: %s\n", v, k.c_str());
    if (o.window.phase_variance != "fixed")
      std::printf("        phase variance factor at the end %.2f (phase std %.3f rad)\n", rfid.counts().phase_variance_factor,
                  o.window.phase_std * std::sqrt(rfid.counts().phase_variance_factor));
    if (o.window.output == "filtered")
      std::printf("        phase filter: %zu reads taken, %zu gated out, %zu restarts from a segment estimate, "
                  "%zu suspicions; estimator: %zu checks (%zu moved the track)\n",
                  rfid.filter_reads(), rfid.filter_gated(), rfid.filter_restarts(), rfid.filter_suspicions(),
                  rfid.counts().checks, rfid.counts().checks_moved);
    if (std::isfinite(om)) odo_err.push_back(om);
    if (std::isfinite(em)) rfid_err.push_back(em);
    if (er) rfid_yaw.push_back(er->yaw_rmse_deg);
    rfid_yaw1.push_back(er && er->yaw_rmse_after_1m_deg ? *er->yaw_rmse_after_1m_deg : NAN);
    if (std::isfinite(fe)) fix_err.push_back(fe);
    if (std::isfinite(seg)) seg_ms.push_back(seg);
    glob_s.push_back(gs);
    rt.push_back(real_time);
  }
  std::printf("mean  %9.4f %9.4f %9.3f %9.4f %9s %8s %8s %9.3f %7.3f %7.0f %8.3f\n", mean(odo_err), mean(rfid_err), mean(rfid_yaw),
              mean(fix_err), "", "", "", mean(seg_ms), mean(glob_s), mean(rt), mean(rfid_cov));
  std::printf("error < 0.3 m after 1 m of travel: %zu of %u seeds (%zu wrong, %u without a fix by then)\n", fixes_ok, seeds, wrong,
              seeds - static_cast<unsigned>(fixes));
  fs::remove_all(dir);
  std::printf("rfid / odometry mean error after 1 m: %.3f\n", mean(rfid_err) / mean(odo_err));
  std::printf("rfid yaw RMSE after 1 m: %.3f deg (whole run: %.3f deg)\n", mean(rfid_yaw1), mean(rfid_yaw));
  if (bound)
    std::printf("causal bound after 1 m: yaw %.3f deg, position %.2f cm (RMS std over the poses, mean over seeds)\n",
                mean(bound_yaw), 100 * mean(bound_xy));
  if (nees) {
    std::printf("NEES after 1 m, mean over the seeds' means: %.2f (per seed:", mean(nees_seed));
    for (double v : nees_seed) std::printf(" %.2f", v);
    std::printf(")\n");
    nees_all.print("NEES, every pose of every seed:");
    sf_all.print("truth");
  }
  if (with_isar)
    std::printf("isar: mean %.4f m, after 1 m %.4f m, yaw %.2f deg; targets from isar %.4f m, truth %.4f m, odometry %.4f m "
                "(%zu, %zu, %zu seeds); loop's choice: +-%.4f m, +-%.2f deg on average; %.0fx real time; coverage %.3f\n",
                mean(isar_ate), mean(isar_err), mean(isar_yaw), mean(tags_isar), mean(tags_truth), mean(tags_odo),
                tags_isar.size(), tags_truth.size(), tags_odo.size(), mean(isar_lr), mean(isar_hr), mean(isar_rt),
                mean(isar_cov));
  if (with_lidar) {
    std::printf("mean after 1 m: lidar %.4f  rfid %.4f  fused %.4f   fused / lidar %.2f, fused / rfid %.2f\n", mean(lidar_err),
                mean(rfid_err), mean(fused_err), mean(fused_err) / mean(lidar_err), mean(fused_err) / mean(rfid_err));
    std::printf("mean ATE RMSE: odometry %.4f  lidar %.4f  rfid %.4f  fused %.4f\n", mean(odo_rmse), mean(lidar_rmse),
                mean(rfid_rmse), mean(fused_rmse));
    std::printf("mean coverage: lidar %.3f  rfid %.3f  fused %.3f\n", mean(lidar_cov), mean(rfid_cov), mean(fused_cov));
    std::printf("error < 0.3 m at 2 m of travel: lidar %u of %u seeds, fused %u of %u\n", lidar_right_2m, seeds,
                fused_right_2m, seeds);
  }
  // Times to recover: the mean over the seeds that did, and how many did within 5 s.
  const auto recovery = [&](const char* name, const std::vector<double>& v) {
    if (v.empty()) return;
    std::vector<double> finite;
    std::size_t within5 = 0;
    for (double x : v) {
      if (std::isfinite(x)) finite.push_back(x);
      within5 += x <= 5.0;
    }
    std::printf("after the kidnap, %-6s back within 0.3 m: %zu of %zu within 5 s; mean %.2f s, median %.2f s, worst %.2f s over the %zu that recovered\n",
                name, within5, v.size(), mean(finite), finite.empty() ? NAN : eval::percentile(finite, 0.5),
                finite.empty() ? NAN : *std::max_element(finite.begin(), finite.end()), finite.size());
  };
  recovery("rfid", rfid_back);
  recovery("lidar", lidar_back);
  recovery("fused", fused_back);
  std::error_code ignored;
  fs::remove_all(dir, ignored);
  return 0;
}

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
