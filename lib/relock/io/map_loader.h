#pragma once

#include <memory>
#include <string>
#include <vector>

namespace mrpt::maps {
class COccupancyGridMap2D;
}

namespace relock::io {

/// The most cells a loaded map may have unless configured otherwise
/// ([input] max_map_cells): 5e7 cells are 354 m x 354 m at 5 cm, about
/// tens of MB per copy of the grid (the lidar tracker keeps a padded copy
/// and MRPT a per-cell likelihood cache), on a machine that runs several
/// jobs. A larger map is refused before it is allocated.
constexpr double kDefaultMaxMapCells = 5e7;

/// How a map that is only an image is placed in the world.
struct ImageMapOptions {
  double max_cells = kDefaultMaxMapCells;  // of any map type; checked before the grid is allocated
  double resolution = 0.05;              // metres per pixel
  double origin_x = 0.0, origin_y = 0.0;  // world position of the lower-left pixel
  double occupied_thresh = 0.65;          // as ROS map_server
  double free_thresh = 0.196;
  bool negate = false;
};

struct LoadedMap {
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;
  std::vector<std::string> warnings;  // for the caller to show; the library prints nothing
};

/// How far, m, a cell centre of a loaded map may lie from where its file
/// puts it. MRPT's grid holds its origin and resolution in single
/// precision: a map it cannot place this well (an origin of UTM
/// magnitude) is refused, not moved.
constexpr double kMaxCellPlacementError = 1e-4;

/// Loads an occupancy grid, choosing the reader by the file name:
/// `.gridmap[.gz]` (MRPT), `.simplemap[.gz]` (rendered into a grid of
/// `image.resolution`), `.yaml` (ROS map_server: image, resolution, origin,
/// negate, occupied_thresh, free_thresh honoured, trinary mode), or an image
/// (`.png`, `.pgm`, `.jpg`, `.bmp`) placed by `image`. Pixel (i, j) from
/// the lower left is the cell centred at origin + ((i, j) + 0.5) *
/// resolution, whatever the origin (see make_placed_grid).
/// Throws relock::Error naming the file (and key) on bad input.
LoadedMap load_occupancy_grid(const std::string& path, const ImageMapOptions& image = {});

/// Throws relock::Error "<source>: the map has W x H = N cells, more than
/// the limit of M (<limit_name>)" when W x H > max_cells.
void check_map_cells(const std::string& source, double size_x, double size_y, double max_cells,
                     const std::string& limit_name = "[input] max_map_cells");

/// A grid of `size_x` x `size_y` cells of `resolution`, filled with
/// `p_free`, whose lower-left corner is at (x_min, y_min) exactly.
/// MRPT's own setSize() rounds the corner to a whole number of cells from
/// (0, 0), which would move a ROS map by up to half a cell; MRPT reads the
/// corner only through differences (cell index <-> position, likelihood
/// field, ray casting), so a grid placed anywhere behaves as one on whole
/// cells. Only growing it (inserting a scan beyond its edge) or MRPT's
/// gridmap reader round the corner again: see save_gridmap.
std::shared_ptr<mrpt::maps::COccupancyGridMap2D> make_placed_grid(double x_min, double y_min, unsigned size_x,
                                                                  unsigned size_y, double resolution,
                                                                  float p_free);

/// Whether the grid's lower-left corner lies a whole number of cells from
/// (0, 0) (within kMaxCellPlacementError): only such a grid survives MRPT's
/// gridmap format, whose reader rounds the corner to whole cells.
bool origin_on_whole_cells(const mrpt::maps::COccupancyGridMap2D& grid);

/// Writes a grid as MRPT `.gridmap.gz`, completely or not at all. Refuses
/// (relock::Error) a grid whose origin is not on whole cells: MRPT would read
/// it back moved (save_map_image keeps it).
void save_gridmap(const std::string& path, const mrpt::maps::COccupancyGridMap2D& grid);

/// Writes the grid as a PNG image, free white, occupied black, unknown grey,
/// and beside it `<stem>.yaml` for ROS map_server when `with_yaml`. The
/// YAML's origin and resolution are the shortest decimals that read back
/// as the grid's own (single-precision) values: loading it gives the same
/// cells at the same positions.
void save_map_image(const std::string& png_path, const mrpt::maps::COccupancyGridMap2D& grid,
                    bool with_yaml);

}  // namespace relock::io
