#include <mrpt/maps/COccupancyGridMap2D.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "cli.h"
#include "commands.h"
#include "progress_bar.h"
#include "relock/core/error.h"
#include "relock/core/files.h"
#include "relock/core/interrupt.h"
#include "relock/io/map_loader.h"
#include "relock/io/tum.h"
#include "relock/lidar/map_builder.h"

namespace relock::app {

int map_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Builds an occupancy grid from a mapping run (odometry + 2D lidar), for localizing on your own site "
      "afterwards: --method graph (ICP odometry, verified loop closures, pose-graph optimisation), rbpf (MRPT's "
      "Rao-Blackwellized particle filter) or icp (MRPT's ICP-SLAM, no loop closure). Writes the grid "
      "(.gridmap.gz), a PNG with a ROS map_server YAML beside it, and the builder's trajectory (<stem>.tum, one "
      "pose per scan). Options: a [map] section (docs/FORMATS.md). On a terminal, a progress bar on stderr.",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("rawlog", "the mapping run", true, "", "mapping.rawlog", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the map to write (.gridmap.gz)", true, "", "map.gridmap.gz", cmd);
  TCLAP::ValueArg<std::string> method("", "method", "graph | rbpf | icp (default: [map] method, graph)", false, "", "NAME", cmd);
  TCLAP::ValueArg<std::string> config("", "config", "an .ini file with a [map] section", false, "", "MAP.ini", cmd);
  TCLAP::MultiArg<std::string> set("", "set", "override a key, e.g. --set map.loop_radius=4", false, "map.key=value", cmd);
  TCLAP::ValueArg<std::string> trajectory("", "trajectory", "also write the builder's trajectory here (TUM)", false, "",
                                          "FILE.tum", cmd);
  TCLAP::ValueArg<double> res("", "resolution", "cell size, m (default: [map] resolution, 0.05)", false, 0.05, "m", cmd);
  TCLAP::ValueArg<double> range("", "max-range", "rays longer than this are left out, m (default: [map] max_range, 30)",
                                false, 30.0, "m", cmd);
  TCLAP::ValueArg<std::string> save("", "save-options", "write the effective [map] options to this .ini first", false, "",
                                    "MAP.ini", cmd);
  TCLAP::SwitchArg quiet("q", "quiet", "no progress bar and no closing line", cmd);
  if (!parse(cmd, args)) return 0;
  const std::string stem = strip_suffixes(out.getValue(), {".gz", ".gridmap"});
  if (stem + ".gridmap.gz" != out.getValue()) throw Error("--out must end in .gridmap.gz (is '" + out.getValue() + "')");
  if (res.isSet() && !(res.getValue() > 0.0))
    throw Error("--resolution must be positive (is " + std::to_string(res.getValue()) + ")");
  if (range.isSet() && !(range.getValue() > 0.0))
    throw Error("--max-range must be positive (is " + std::to_string(range.getValue()) + ")");
  std::vector<std::string> overrides = set.getValue();
  if (method.isSet()) overrides.push_back("map.method=" + method.getValue());
  if (res.isSet()) overrides.push_back("map.resolution=" + std::to_string(res.getValue()));
  if (range.isSet()) overrides.push_back("map.max_range=" + std::to_string(range.getValue()));
  const auto options = lidar::load_map_options(config.getValue(), overrides);
  // One scan alone reaches max-range on every side: a grid finer than the
  // cell limit allows would be allocated by MRPT while mapping.
  const double cells_per_side = 2.0 * options.max_range / options.resolution;
  io::check_map_cells("--resolution " + std::to_string(options.resolution) + " with --max-range " +
                          std::to_string(options.max_range) + ": the area of one scan",
                      cells_per_side, cells_per_side, io::kDefaultMaxMapCells, "of relock's maps");
  if (save.isSet()) lidar::save_map_options(save.getValue(), options);
  // The grid, its picture, YAML and trajectory are staged beside the target
  // and moved into place together, the grid last.
  const std::filesystem::path stem_path(stem);
  const std::string name = stem_path.filename().string();
  StagedFiles staged(stem_path.parent_path().string(), name, name + ".gridmap.gz");
  ProgressBar bar(quiet.getValue());
  const auto t0 = std::chrono::steady_clock::now();
  const auto result = lidar::build_map(file.getValue(), options,
                                       [&](double f) { bar.update("map (" + options.method + ")", f, f, ""); });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bar.clear();
  io::save_gridmap(staged.path(name + ".gridmap.gz"), *result.grid);
  io::save_map_image(staged.path(name + ".png"), *result.grid, true);
  io::write_tum(staged.path(name + ".tum"), result.path);
  throw_if_interrupted();
  staged.commit();
  if (trajectory.isSet()) io::write_tum(trajectory.getValue(), result.path);
  if (quiet.getValue()) return 0;
  std::printf("wrote %s (+ %s.png, %s.yaml, %s.tum): %s, %zu keyframes", out.getValue().c_str(), stem.c_str(), stem.c_str(),
              stem.c_str(), options.method.c_str(), result.keyframes);
  if (options.method == "graph") std::printf(", %zu loop closures (%zu candidates refused)", result.loop_closures, result.loop_rejected);
  std::printf(", %.1f m x %.1f m, %.1f s\n", result.grid->getXMax() - result.grid->getXMin(),
              result.grid->getYMax() - result.grid->getYMin(), secs);
  return 0;
}

}  // namespace relock::app
