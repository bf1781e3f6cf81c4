// The MIT CSAIL log of the SLAM benchmark (Kümmerle et al. 2009), scored with
// its relations: odometry, relock map's builders (ICP-SLAM and graph; rbpf
// with --rbpf) and lidar-only tracking on each builder's map, side by side.
//
//   relock_slam_bench [DIR] [--rbpf | --no-build] [--png PREFIX] [NAME=trajectory.tum ...]   (DIR: ../shared/data/slam-benchmark-2d)
//
// --png PREFIX writes each builder's map as PREFIX<method>.png.
// Each NAME=FILE (a TUM trajectory, e.g. MRPT's rbpf-slam path converted to
// TUM, docs/BENCHMARKS.md) is scored with the same relations, beside.
#include <mrpt/maps/COccupancyGridMap2D.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "relock/eval/relations.h"
#include "relock/io/carmen.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tum.h"
#include "relock/io/map_loader.h"
#include "relock/lidar/map_builder.h"
#include "relock/tracking/odometry_tracker.h"
#include "relock/tracking/particle_filter_tracker.h"

using namespace relock;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : "../shared/data/slam-benchmark-2d";
  std::vector<std::pair<std::string, std::string>> extra;  // name, TUM file
  std::vector<std::string> methods{"icp", "graph"};
  std::string png;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--no-build") {  // only score the given trajectories (and odometry)
      methods.clear();
      continue;
    }
    if (a == "--rbpf") {
      methods.push_back("rbpf");
      continue;
    }
    if (a == "--png" && i + 1 < argc) {
      png = argv[++i];
      continue;
    }
    const auto eq = a.find('=');
    if (eq == std::string::npos) return std::printf("expected NAME=trajectory.tum, got '%s'\n", argv[i]), 1;
    extra.emplace_back(a.substr(0, eq), a.substr(eq + 1));
  }
  const std::string clf = dir + "/original/mit-csail.clf", rel = dir + "/relations/mit-csail.relations";
  if (!fs::exists(clf)) {
    std::printf("no %s\n", clf.c_str());
    return 1;
  }
  const fs::path tmp = fs::temp_directory_path() / "relock_slam_bench";
  fs::create_directories(tmp);
  const std::string rawlog = (tmp / "mit-csail.rawlog").string();
  io::CarmenReport import;
  const auto rec = io::read_carmen(clf, {}, &import);
  std::printf("import: no return %.2f m (from %s, %zu readings), %zu scans reordered\n", import.no_return_m,
              import.no_return_from.c_str(), import.no_return_readings, import.scans_reordered);
  io::write_rawlog(rec, rawlog, io::RawlogFormat::kObservationsOnly);
  const auto relations = eval::read_relations(rel);

  struct Built {
    std::string method;
    lidar::IcpSlamResult map;
    double seconds;
    std::unique_ptr<tracking::ParticleFilterTracker> lidar, lidar_carmen;
  };
  std::vector<Built> built;
  for (const auto& m : methods) {
    lidar::MapOptions mo;
    mo.method = m;
    const auto t0 = std::chrono::steady_clock::now();
    auto map = lidar::build_map(rawlog, mo);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!png.empty()) io::save_map_image(png + m + ".png", *map.grid, false);
    std::printf("%s: %zu keyframes, %zu loop closures, %zu candidates refused, %.1f s\n", m.c_str(), map.keyframes,
                map.loop_closures, map.loop_rejected, secs);
    built.push_back({m, std::move(map), secs, nullptr, nullptr});
  }
  if (built.empty() && extra.empty()) return std::printf("nothing to score\n"), 1;
  tracking::OdometryTracker odo(built.empty() ? io::read_tum(extra.front().second).poses().front().pose
                                              : built.front().map.path.poses().front().pose);
  tracking::FilterOptions fo;
  // The motion noise relock import --carmen writes into the actions (its
  // [motion_model] defaults): this robot's odometry is off by tens of
  // degrees in fast turns, far more than the filter's defaults allow.
  tracking::FilterOptions fo_carmen = fo;
  fo_carmen.motion_a1 = 0.10, fo_carmen.motion_a2 = 0.002, fo_carmen.motion_a3 = 5.0, fo_carmen.motion_a4 = 0.1;
  for (auto& b : built) {
    const auto start = b.map.path.poses().front().pose;
    b.lidar = std::make_unique<tracking::ParticleFilterTracker>("lidar", b.map.grid, fo, start);
    b.lidar_carmen = std::make_unique<tracking::ParticleFilterTracker>("lidar", b.map.grid, fo_carmen, start);
  }
  io::RawlogReader reader(rawlog);
  io::RawlogEvent ev;
  while (reader.next(ev)) {
    odo.process(ev);
    for (auto& b : built) b.lidar->process(ev), b.lidar_carmen->process(ev);
  }
  const double duration = rec.scans.back().t - rec.scans.front().t;
  std::printf("== MIT CSAIL (%zu scans, %.0f s, %zu relations), relations metric: mean (std)\n", rec.scans.size(), duration,
              relations.size());
  std::printf("%-40s %22s %22s %16s %10s %8s\n", "trajectory", "translation m", "rotation deg", "median m / deg", "relations",
              "time s");
  const auto row = [&](const char* name, const core::Trajectory& t, double secs) {
    const auto e = eval::relation_errors(t, relations);
    if (!e) return std::printf("%-34s (no relation covered)\n", name), void();
    std::printf("%-40s %10.3f (%9.3f) %10.2f (%9.2f) %7.3f / %6.2f %10zu %8.2f\n", name, e->trans_mean, e->trans_std,
                e->rot_mean * 180 / M_PI, e->rot_std * 180 / M_PI, e->trans_median, e->rot_median * 180 / M_PI, e->used,
                secs);
  };
  row("odometry", odo.trajectory(), 0.0);
  for (const auto& b : built) {
    row(("relock map --method " + b.method).c_str(), b.map.path, b.seconds);
    row(("  lidar PF on the " + b.method + " map").c_str(), b.lidar->trajectory(), b.lidar->report().seconds);
    row(("  lidar PF, CARMEN noise, " + b.method + " map").c_str(), b.lidar_carmen->trajectory(),
        b.lidar_carmen->report().seconds);
  }
  for (const auto& [name, file] : extra) row(name.c_str(), io::read_tum(file), 0.0);
  for (const auto& b : built)
    std::printf("%s map builder: %.1f x real time; lidar PF on its map: %.0f x real time (%.2f ms per scan)\n",
                b.method.c_str(), duration / b.seconds, duration / b.lidar->report().seconds,
                1e3 * b.lidar->report().seconds / rec.scans.size());
  return 0;
}
