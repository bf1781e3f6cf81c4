// relock's lidar tracker against MRPT's pf-localization on MRPT's shipped
// datasets with ground truth: the same rawlog, map, initial region, particle
// count and likelihood-field options, one run each, in the same process.
//
//   relock_pf_compare [--particles N]      (datasets from mrpt-common)
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <sys/resource.h>

#include <ctime>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "relock/core/ini_section.h"
#include "relock/eval/trajectory_metrics.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_reader.h"
#include "relock/lidar/likelihood_grid.h"
#include "relock/tracking/particle_filter_tracker.h"

using namespace relock;
namespace fs = std::filesystem;
const std::string kData = "/usr/share/mrpt/datasets";

namespace {

// Every event, and the frames with no action before them (pf-localization's
// steps skip those, so its k-th step is the scan after them).
std::vector<io::RawlogEvent> load(const std::string& rawlog, std::size_t& unpaired_frames) {
  std::vector<io::RawlogEvent> out;
  io::RawlogReader r(rawlog);
  io::RawlogEvent e;
  while (r.next(e)) out.push_back(e);
  unpaired_frames = r.stats().unpaired_sensory_frames;
  return out;
}

std::vector<double> scan_times(const std::vector<io::RawlogEvent>& ev) {
  std::vector<double> t;
  for (const auto& e : ev)
    if (const auto* s = std::get_if<io::ScanEvent>(&e)) t.push_back(s->t);
  return t;
}

// "t x y phi" (times) or "k x y phi" (the k-th action/frame pair, whose scan
// is the (k+1)-th when the rawlog starts with an unpaired frame).
core::Trajectory read_gt(const std::string& path, const std::vector<double>& scans, std::size_t pair_offset) {
  std::ifstream in(path);
  core::Trajectory gt;
  double a, x, y, phi;
  std::vector<std::array<double, 4>> rows;
  while (in >> a >> x >> y >> phi) rows.push_back({a, x, y, phi});
  const bool timed = rows.size() > 1 && std::floor(rows[0][0]) != rows[0][0];
  for (const auto& r : rows) {
    double t = r[0];
    if (!timed) {
      const std::size_t k = static_cast<std::size_t>(r[0]) + pair_offset;
      if (k >= scans.size()) continue;
      t = scans[k];
    }
    if (gt.empty() || t > gt.end_time()) gt.push_back({t, {r[1], r[2], r[3]}});
  }
  return gt;
}

// A map from the ground truth and the scans, for datasets shipped without one.
std::string map_from_gt(const std::vector<io::RawlogEvent>& ev, const core::Trajectory& gt, const std::string& out) {
  mrpt::maps::COccupancyGridMap2D grid(-10, 10, -10, 10, 0.05f);
  for (const auto& e : ev)
    if (const auto* s = std::get_if<io::ScanEvent>(&e))
      if (const auto p = gt.interpolate(s->t)) {
        const mrpt::poses::CPose3D pose(p->x, p->y, 0, p->yaw, 0, 0);
        grid.insertObservation(*s->scan, pose);
      }
  io::save_gridmap(out, grid);
  return out;
}

struct Result {
  std::optional<eval::TrajectoryErrors> err;
  double seconds = 0, step_seconds = 0, cpu_seconds = 0;
  std::size_t steps = 0;
};

// User + system time of this process's waited-for children so far.
double children_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

Result run_pf_localization(const std::string& rawlog, const std::string& map, const core::Pose2D& start,
                           const tracking::FilterOptions& o, const std::vector<double>& scans, std::size_t pair_offset,
                           const core::Trajectory& gt, const fs::path& dir) {
  std::ifstream tin("/usr/share/mrpt/config_files/pf-localization/localization_demo.ini");
  std::stringstream ss;
  ss << tin.rdbuf();
  std::string ini = ss.str();
  const auto set = [&](const std::string& key, const std::string& value) {
    ini = std::regex_replace(ini, std::regex("\n" + key + "\\s*=[^\n]*"), "\n" + key + "=" + value);
  };
  set("map_file", map);
  set("rawlog_file", rawlog);
  set("logOutput_dir", (dir / "pf_log").string());
  set("3DSceneFrequency", "-1");
  set("SHOW_PROGRESS_3D_REAL_TIME", "false");
  set("particles_count", std::to_string(o.particles));
  set("init_PDF_mode", "1");
  set("init_PDF_min_x", std::to_string(start.x - o.initial_std_xy));
  set("init_PDF_max_x", std::to_string(start.x + o.initial_std_xy));
  set("init_PDF_min_y", std::to_string(start.y - o.initial_std_xy));
  set("init_PDF_max_y", std::to_string(start.y + o.initial_std_xy));
  ini += "\n[LocalizationExperiment]\ninit_PDF_min_yaw_deg=" + std::to_string((start.yaw - o.initial_std_yaw) * 180 / M_PI) +
         "\ninit_PDF_max_yaw_deg=" + std::to_string((start.yaw + o.initial_std_yaw) * 180 / M_PI) + "\n";
  set("KLD_binSize_XY", std::to_string(o.kld_bin_xy));
  set("KLD_binSize_PHI_deg", std::to_string(o.kld_bin_yaw * 180 / M_PI));
  set("KLD_delta", std::to_string(o.kld_delta));
  set("KLD_epsilon", std::to_string(o.kld_epsilon));
  set("KLD_minSampleSize", std::to_string(o.min_particles));
  set("KLD_maxSampleSize", std::to_string(o.max_particles));
  set("adaptiveSampleSize", o.adaptive ? "1" : "0");
  set("LF_decimation", std::to_string(o.lf_decimation));
  set("LF_stdHit", std::to_string(o.lf_std_hit));
  set("LF_maxCorrsDistance", std::to_string(o.lf_max_corr_distance));
  set("resolution", "0.05");
  const fs::path cfg = dir / "pf-localization.ini";
  std::ofstream(cfg) << ini;
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = children_cpu_seconds();
  const int rc = std::system(("pf-localization '" + cfg.string() + "' </dev/null >'" + (dir / "pf.out").string() + "' 2>&1").c_str());
  Result res;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.cpu_seconds = children_cpu_seconds() - cpu0;  // the shell and pf-localization
  if (rc != 0) {
    std::printf("pf-localization failed (exit %d), see %s\n", rc, (dir / "pf.out").c_str());
    return res;
  }
  // "PDF estimation: (x,y,phi_deg)" once per step; step k is the k-th pair.
  std::ifstream out(dir / "pf.out");
  std::string line;
  const std::regex est("PDF estimation: \\(([-0-9.eE]+),([-0-9.eE]+),([-0-9.eE]+)deg\\)");
  core::Trajectory traj;
  std::size_t k = 0;
  while (std::getline(out, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, est)) continue;
    const std::size_t i = k++ + pair_offset;
    if (i >= scans.size()) break;
    if (traj.empty() || scans[i] > traj.end_time())
      traj.push_back({scans[i], {std::stod(m[1]), std::stod(m[2]), std::stod(m[3]) * M_PI / 180}});
  }
  res.steps = k;
  res.err = eval::trajectory_errors(traj, gt);
  // Its own per-step filter times (exec_times.txt), without start-up and map loading.
  char sub[64];
  std::snprintf(sub, sizeof sub, "pf_log_000_%07u", o.particles);
  std::ifstream times(dir / sub / "exec_times.txt");
  for (double v; times >> v;) res.step_seconds += v;
  return res;
}

// The likelihood field, the filter's cost per particle, against MRPT's own
// in this process: on every scan of the run at 200 poses around the true
// one, relock's table (likelihood_grid) and a plain copy of the same grid
// (MRPT's computation), with the filter's likelihood options.
void likelihood_speed(const std::vector<io::RawlogEvent>& events, const core::Trajectory& gt,
                      const mrpt::maps::COccupancyGridMap2D& map, const tracking::FilterOptions& o) {
  auto table = lidar::likelihood_grid(map);
  mrpt::maps::COccupancyGridMap2D plain(*lidar::likelihood_grid(map));
  for (auto* g : {table.get(), &plain}) {
    auto& lo = g->likelihoodOptions;
    lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
    lo.LF_stdHit = static_cast<float>(o.lf_std_hit);
    lo.LF_decimation = o.lf_decimation;
    lo.LF_maxCorrsDistance = static_cast<float>(o.lf_max_corr_distance);
  }
  double t_table = 0, t_plain = 0, worst = 0;
  std::size_t scans = 0;
  for (const auto& e : events) {
    const auto* s = std::get_if<io::ScanEvent>(&e);
    if (!s) continue;
    const auto p = gt.interpolate(s->t);
    if (!p) continue;
    ++scans;
    double sum[2] = {0, 0};
    for (int which = 0; which < 2; ++which) {
      const mrpt::maps::COccupancyGridMap2D& g = which == 0 ? *table : plain;
      const double t0 = thread_cpu_seconds();
      for (int k = 0; k < 200; ++k)
        sum[which] += g.computeObservationLikelihood(
            *s->scan, mrpt::poses::CPose3D(p->x + 0.001 * (k % 20), p->y + 0.002 * (k / 20), 0, p->yaw, 0, 0));
      (which == 0 ? t_table : t_plain) += thread_cpu_seconds() - t0;
    }
    worst = std::max(worst, std::abs(sum[0] - sum[1]) / std::max(1.0, std::abs(sum[1])));
  }
  std::printf("likelihood field, %zu scans x 200 poses, cpu: relock's table %.3f s (its first call builds it), "
              "MRPT's %.3f s, ratio %.2f; largest relative difference %.1e\n",
              scans, t_table, t_plain, t_table / std::max(t_plain, 1e-9), worst);
}

void compare(const std::string& name, const std::string& rawlog, const std::string& gt_file, std::string map,
             unsigned particles) {
  const fs::path dir = fs::temp_directory_path() / ("relock_pf_compare_" + name);
  fs::create_directories(dir);
  std::size_t pair_offset = 0;
  const auto events = load(rawlog, pair_offset);
  const auto scans = scan_times(events);
  const core::Trajectory gt = read_gt(gt_file, scans, pair_offset);
  if (map.empty()) map = map_from_gt(events, gt, (dir / "map_from_gt.gridmap.gz").string());
  tracking::FilterOptions o;
  o.particles = particles;
  o.max_particles = std::max(o.max_particles, particles);
  o.lf_std_hit = 0.10;
  o.lf_decimation = 10;
  if (const char* v = std::getenv("RELOCK_BENCH_FILTER")) {
    // Further [filter] keys for relock's side, as `--set` takes them: "key=value key=value".
    std::vector<std::string> overrides;
    std::istringstream words(v);
    for (std::string w; words >> w;) overrides.push_back("filter." + w);
    core::IniSection section("filter");
    o.bind(section);
    core::load_ini_text("", "RELOCK_BENCH_FILTER", overrides, {section});
    o.validate("RELOCK_BENCH_FILTER");
  }
  if (const char* v = std::getenv("RELOCK_BENCH_ICP")) o.icp = std::string(v) == "1";
  if (const char* v = std::getenv("RELOCK_BENCH_RECOVERY")) o.recovery = std::string(v) == "1";
  const core::Pose2D start = gt.poses().front().pose;

  const Result pf = run_pf_localization(rawlog, map, start, o, scans, pair_offset, gt, dir);
  auto grid = io::load_occupancy_grid(map).grid;
  const double cpu0 = thread_cpu_seconds();
  tracking::ParticleFilterTracker lidar("lidar", grid, o, start);
  for (const auto& ev : events) lidar.process(ev);
  const double cpu = thread_cpu_seconds() - cpu0;  // the tracker's set-up (likelihood table, ICP map) and updates
  const auto mine = eval::trajectory_errors(lidar.trajectory(), gt);
  std::printf("== %s (%zu scans, %u particles, LF stdHit %.2f, decimation %u)\n", name.c_str(), scans.size(), particles,
              o.lf_std_hit, o.lf_decimation);
  std::printf("%-16s %12s %12s %12s %14s %12s\n", "", "mean err m", "p95 err m", "rmse m", "wall time s", "cpu time s");
  if (pf.err)
    std::printf("%-16s %12.3f %12.3f %12.3f %14.2f %12.2f (process; its filter steps alone %.2f s, %zu steps)\n",
                "pf-localization", pf.err->ate_mean, pf.err->ate_p95, pf.err->ate_rmse, pf.seconds, pf.cpu_seconds,
                pf.step_seconds, pf.steps);
  if (mine)
    std::printf("%-16s %12.3f %12.3f %12.3f %14.2f %12.2f (tracker, %zu relocalizations)\n", "relock lidar",
                mine->ate_mean, mine->ate_p95, mine->ate_rmse, lidar.report().seconds, cpu,
                lidar.report().relocalizations);
  if (pf.err && mine)
    std::printf("ratio relock / pf-localization: mean error %.2f, p95 error %.2f, wall time %.2f, cpu time %.2f "
                "(wall vs its filter steps %.2f)\n\n",
                mine->ate_mean / pf.err->ate_mean, mine->ate_p95 / pf.err->ate_p95, lidar.report().seconds / pf.seconds,
                cpu / std::max(pf.cpu_seconds, 1e-9), lidar.report().seconds / std::max(pf.step_seconds, 1e-9));
  likelihood_speed(events, gt, *grid, o);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  unsigned particles = 2000;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--particles") particles = static_cast<unsigned>(std::stoul(argv[i + 1]));
  const std::string simul = kData + "/graphslam-engine-demos/action_observations_map/simul.rawlog";
  compare("simul", simul, simul + ".GT.txt", "", particles);
  compare("uwb_ro-localization_demo", kData + "/uwb_ro-localization_demo.rawlog", kData + "/uwb_ro-localization_demo_GT.txt",
          kData + "/uwb_ro-localization_demo_map.gridmap.gz", particles);
  return 0;
}
