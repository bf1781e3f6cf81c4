#include <unistd.h>

#include <mrpt/maps/COccupancyGridMap2D.h>

#include <cstdio>
#include <filesystem>

#include "cli.h"
#include "commands.h"
#include "relock/core/error.h"
#include "relock/core/files.h"
#include "relock/core/interrupt.h"
#include "relock/io/map_loader.h"
#include "relock/io/tum.h"
#include "relock/lidar/icp_slam.h"

namespace relock::app {

int map_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Builds an occupancy grid from a mapping run (odometry + 2D lidar) with MRPT's ICP-SLAM, for localizing "
      "on your own site afterwards. Writes the grid (.gridmap.gz), a PNG with a ROS map_server YAML beside it, "
      "and the corrected trajectory (<stem>.tum).",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("rawlog", "the mapping run", true, "", "mapping.rawlog", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the map to write (.gridmap.gz)", true, "", "map.gridmap.gz", cmd);
  TCLAP::ValueArg<double> res("", "resolution", "cell size, m", false, 0.05, "m", cmd);
  TCLAP::ValueArg<double> range("", "max-range", "rays longer than this are left out, m", false, 30.0, "m", cmd);
  if (!parse(cmd, args)) return 0;
  if (!(res.getValue() > 0.0)) throw Error("--resolution must be positive (is " + std::to_string(res.getValue()) + ")");
  if (!(range.getValue() > 0.0)) throw Error("--max-range must be positive (is " + std::to_string(range.getValue()) + ")");
  // One scan alone reaches max-range on every side: a grid finer than the
  // cell limit allows would be allocated by MRPT while mapping.
  const double cells_per_side = 2.0 * range.getValue() / res.getValue();
  io::check_map_cells("--resolution " + std::to_string(res.getValue()) + " with --max-range " +
                          std::to_string(range.getValue()) + ": the area of one scan",
                      cells_per_side, cells_per_side, io::kDefaultMaxMapCells, "of relock's maps");
  const std::string stem = strip_suffixes(out.getValue(), {".gz", ".gridmap"});
  if (stem + ".gridmap.gz" != out.getValue()) throw Error("--out must end in .gridmap.gz (is '" + out.getValue() + "')");
  // The grid, its picture, YAML and trajectory are staged beside the target
  // and moved into place together, the grid last.
  const std::filesystem::path stem_path(stem);
  const std::string name = stem_path.filename().string();
  StagedFiles staged(stem_path.parent_path().string(), name, name + ".gridmap.gz");
  lidar::IcpSlamOptions o;
  o.resolution = res.getValue();
  o.max_range = range.getValue();
  const bool tty = isatty(fileno(stdout));
  const auto result = lidar::build_map_icp_slam(file.getValue(), o, [&](double f) {
    if (tty) std::printf("\rmap: %3.0f %%", 100 * f), std::fflush(stdout);
  });
  if (tty) std::printf("\n");
  io::save_gridmap(staged.path(name + ".gridmap.gz"), *result.grid);
  io::save_map_image(staged.path(name + ".png"), *result.grid, true);
  io::write_tum(staged.path(name + ".tum"), result.path);
  throw_if_interrupted();
  staged.commit();
  std::printf("wrote %s (+ %s.png, %s.yaml, %s.tum): %zu keyframes, %.1f m x %.1f m\n", out.getValue().c_str(), stem.c_str(),
              stem.c_str(), stem.c_str(), result.keyframes, result.grid->getXMax() - result.grid->getXMin(),
              result.grid->getYMax() - result.grid->getYMin());
  return 0;
}

}  // namespace relock::app
