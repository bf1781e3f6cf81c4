#include "relock/io/map_loader.h"

#include <mrpt/io/CFileGZInputStream.h>
#include <mrpt/io/CFileGZOutputStream.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CSimpleMap.h>
#include <mrpt/serialization/CArchive.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <opencv2/imgcodecs.hpp>

#include "relock/core/error.h"
#include "relock/core/files.h"
#include "relock/core/ini_section.h"
#include "relock/io/csv.h"
#include "relock/io/png_file.h"

namespace relock::io {
namespace fs = std::filesystem;
using mrpt::maps::COccupancyGridMap2D;

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), ::tolower);
  return s;
}

// MRPT keeps a grid's limits protected, and its setSize() rounds them to
// whole cells. Member pointers formed through a derived type reach them on
// any grid.
struct GridLimits : COccupancyGridMap2D {
  static void place(COccupancyGridMap2D& g, double x_min, double y_min) {
    const double r = g.getResolution();
    g.*(&GridLimits::m_xMin) = static_cast<float>(x_min);
    g.*(&GridLimits::m_yMin) = static_cast<float>(y_min);
    g.*(&GridLimits::m_xMax) = static_cast<float>(x_min + g.getSizeX() * r);
    g.*(&GridLimits::m_yMax) = static_cast<float>(y_min + g.getSizeY() * r);
    g.*(&GridLimits::m_likelihoodCacheOutDated) = true;
  }
};

// The farthest a cell centre, as MRPT computes it in single precision, lies
// from origin + (index + 0.5) * resolution. The corners are the worst:
// there the errors of the origin and of the resolution times the index add up.
double placement_error(const COccupancyGridMap2D& g, double x_min, double y_min, double resolution) {
  double e = 0;
  for (unsigned i : {0u, g.getSizeX() - 1})
    e = std::max(e, std::abs(g.idx2x(i) - (x_min + (i + 0.5) * resolution)));
  for (unsigned j : {0u, g.getSizeY() - 1})
    e = std::max(e, std::abs(g.idx2y(j) - (y_min + (j + 0.5) * resolution)));
  return e;
}

// The shortest decimal that reads back as `v`: a map file written from a
// grid then gives the same single-precision origin and resolution.
std::string shortest_decimal(float v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// An image's width and height from its header, without decoding it
// (PNG, PGM/PPM, BMP, JPEG); false for a format not recognized here.
bool image_size_from_header(const std::string& path, double& width, double& height) {
  std::ifstream f(path, std::ios::binary);
  std::vector<unsigned char> b(64 * 1024);
  f.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size()));
  b.resize(static_cast<std::size_t>(f.gcount()));
  const auto be16 = [&](std::size_t i) { return double((b[i] << 8) | b[i + 1]); };
  const auto be32 = [&](std::size_t i) { return double((uint32_t(b[i]) << 24) | (b[i + 1] << 16) | (b[i + 2] << 8) | b[i + 3]); };
  const auto le32 = [&](std::size_t i) {
    return double(int32_t(uint32_t(b[i]) | (b[i + 1] << 8) | (b[i + 2] << 16) | (uint32_t(b[i + 3]) << 24)));
  };
  if (b.size() >= 24 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G') {
    width = be32(16), height = be32(20);
    return true;
  }
  if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
    width = std::abs(le32(18)), height = std::abs(le32(22));
    return true;
  }
  if (b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') {
    std::string text(b.begin() + 2, b.end());
    std::istringstream is;
    std::string cleaned;  // comments removed
    for (std::size_t i = 0; i < text.size(); ++i) {
      if (text[i] == '#')
        while (i < text.size() && text[i] != '\n') ++i;
      else
        cleaned += text[i];
    }
    is.str(cleaned);
    return static_cast<bool>(is >> width >> height);
  }
  if (b.size() >= 4 && b[0] == 0xFF && b[1] == 0xD8) {
    for (std::size_t i = 2; i + 9 < b.size();) {
      if (b[i] != 0xFF) return false;
      const unsigned char m = b[i + 1];
      if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
        height = be16(i + 5), width = be16(i + 7);
        return true;
      }
      i += 2 + static_cast<std::size_t>(be16(i + 2));
    }
  }
  return false;
}

// ROS map_server semantics: a pixel's occupancy is (255 - v) / 255 (v / 255
// when negated); above occupied_thresh it is occupied, below free_thresh free,
// otherwise unknown. MRPT cells hold the probability of being free.
// `origin_source` names where the origin comes from, for the error when
// MRPT's grid cannot hold it.
std::shared_ptr<COccupancyGridMap2D> grid_from_image(const std::string& image_path, const ImageMapOptions& o,
                                                     const std::string& origin_source) {
  require_readable_file(image_path);
  double header_w = 0, header_h = 0;
  if (image_size_from_header(image_path, header_w, header_h)) check_map_cells(image_path, header_w, header_h, o.max_cells);
  const cv::Mat img = cv::imread(image_path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw Error(image_path + ": not an image OpenCV can read");
  check_map_cells(image_path, img.cols, img.rows, o.max_cells);
  if (!(o.resolution > 0.0)) throw Error(image_path + ": resolution must be positive");
  if (!(o.free_thresh >= 0.0 && o.free_thresh < o.occupied_thresh && o.occupied_thresh <= 1.0))
    throw Error(image_path + ": thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1");
  if (!std::isfinite(o.origin_x) || !std::isfinite(o.origin_y)) throw Error(origin_source + ": origin must be finite");
  const int w = img.cols, h = img.rows;
  auto grid = make_placed_grid(o.origin_x, o.origin_y, w, h, o.resolution, 0.5f);
  const double e = placement_error(*grid, o.origin_x, o.origin_y, o.resolution);
  if (!(e <= kMaxCellPlacementError)) {
    std::ostringstream msg;
    msg << std::setprecision(10) << origin_source << ": origin (" << o.origin_x << ", " << o.origin_y
        << ") with resolution " << o.resolution << " and " << w << " x " << h
        << " pixels: MRPT's single-precision grid would put cells up to " << std::setprecision(3) << e * 1000
        << " mm from where the map says (at most " << kMaxCellPlacementError * 1000
        << " mm allowed); move the origin nearer (0, 0)";
    throw Error(msg.str());
  }
  for (int cy = 0; cy < h; ++cy) {
    const uint8_t* row = img.ptr<uint8_t>(h - 1 - cy);  // image row 0 is the top
    for (int cx = 0; cx < w; ++cx) {
      const double occ = o.negate ? row[cx] / 255.0 : (255 - row[cx]) / 255.0;
      const float p_free = occ > o.occupied_thresh ? 0.0f : (occ < o.free_thresh ? 1.0f : 0.5f);
      grid->setCell(cx, cy, p_free);
    }
  }
  return grid;
}

// A ROS map_server YAML is a flat mapping of scalars and one flow sequence
// (`origin: [x, y, yaw]`). relock reads that subset itself: the general
// YAML parser under MRPT's reader (libfyaml) loops for ever on some
// malformed directive lines (found by fuzzing; a hang that ignores SIGTERM)
// and leaks on others. Anything outside the subset is refused by line.
struct RosMapYaml {
  std::map<std::string, std::string> scalars;
  std::map<std::string, std::vector<std::string>> sequences;
  bool has(const std::string& k) const { return scalars.count(k) || sequences.count(k); }
};

std::string unquote(const std::string& v) {
  if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front()) return v.substr(1, v.size() - 2);
  return v;
}

RosMapYaml read_ros_map_yaml(const std::string& path) {
  constexpr std::uintmax_t kMaxBytes = 1 << 20;  // a map's YAML is a few lines
  std::error_code ec;
  if (fs::file_size(path, ec) > kMaxBytes) throw Error(path + ": not a ROS map YAML (larger than 1 MB)");
  std::ifstream in(path, std::ios::binary);
  RosMapYaml y;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (n == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    // A comment: from a '#' at the start or after a blank, outside quotes.
    bool quoted = false;
    char quote = 0;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quoted) {
        if (c == quote) quoted = false;
      } else if (c == '"' || c == '\'') {
        quoted = true, quote = c;
      } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
        line.erase(i);
        break;
      }
    }
    const std::string t = trim(line);
    if (t.empty() || t == "---" || t == "...") continue;
    const auto colon = line.find(':');
    const std::string key = colon == std::string::npos ? std::string() : line.substr(0, colon);
    const bool key_ok = !key.empty() && (std::isalpha(static_cast<unsigned char>(key[0])) || key[0] == '_') &&
                        std::all_of(key.begin(), key.end(), [](char c) {
                          return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
                        });
    if (!key_ok || (colon + 1 < line.size() && line[colon + 1] != ' ' && line[colon + 1] != '\t'))
      throw Error(path + ":" + std::to_string(n) + ": not a ROS map YAML line (expected 'key: value')");
    if (y.has(key)) throw Error(path + ":" + std::to_string(n) + ": key '" + key + "' given twice");
    const std::string v = trim(line.substr(colon + 1));
    if (!v.empty() && v.front() == '[') {
      if (v.back() != ']') throw Error(path + ":" + std::to_string(n) + ": key '" + key + "': a list must end in ']' on its line");
      std::vector<std::string> items;
      const std::string body = v.substr(1, v.size() - 2);
      if (!trim(body).empty())
        for (const auto& item : split_csv_line(body)) items.push_back(unquote(item));
      y.sequences[key] = items;
    } else {
      y.scalars[key] = unquote(v);
    }
  }
  if (in.bad()) throw Error(path + ": read error");
  return y;
}

LoadedMap load_ros_yaml(const std::string& path, double max_cells) {
  LoadedMap out;
  const RosMapYaml y = read_ros_map_yaml(path);
  const auto need = [&](const char* key) {
    if (!y.has(key)) throw Error(path + ": missing key '" + key + "'");
  };
  const auto scalar = [&](const char* key) -> const std::string& {
    const auto it = y.scalars.find(key);
    if (it == y.scalars.end()) throw Error(path + ": key '" + key + "' must be a single value");
    return it->second;
  };
  const auto number = [&](const char* what, const std::string& text) {
    try {
      return core::parse_double(text);
    } catch (const std::invalid_argument&) {
      throw Error(path + ": key '" + what + "': '" + text + "' is not a number");
    }
  };
  ImageMapOptions o;
  o.max_cells = max_cells;
  std::string image;
  need("image");
  need("resolution");
  need("origin");
  image = scalar("image");
  o.resolution = number("resolution", scalar("resolution"));
  const auto origin = y.sequences.find("origin");
  if (origin == y.sequences.end() || origin->second.size() != 3)
    throw Error(path + ": key 'origin' must be [x, y, yaw]");
  o.origin_x = number("origin", origin->second[0]);
  o.origin_y = number("origin", origin->second[1]);
  const double yaw = number("origin", origin->second[2]);
  if (std::abs(yaw) > 1e-9)
    out.warnings.push_back(path + ": origin yaw " + std::to_string(yaw) +
                           " rad is ignored (as most ROS tools do); the map is used unrotated");
  if (y.has("negate")) o.negate = number("negate", scalar("negate")) != 0;
  if (y.has("occupied_thresh")) o.occupied_thresh = number("occupied_thresh", scalar("occupied_thresh"));
  if (y.has("free_thresh")) o.free_thresh = number("free_thresh", scalar("free_thresh"));
  if (y.has("mode") && scalar("mode") != "trinary")
    out.warnings.push_back(path + ": mode '" + scalar("mode") + "' is read as trinary (free / occupied / unknown)");
  const std::string img = resolve_path(image, fs::path(path).parent_path().string());
  if (!fs::exists(img)) throw Error(path + ": key 'image' names '" + img + "', which does not exist");
  out.grid = grid_from_image(img, o, path + ": key 'origin'");
  return out;
}

// MRPT's gridmap reader allocates the cells its header asks for before it
// reads a single one (a corrupt header once asked for 14 GB). So relock
// reads the header first, as MRPT's archive writes it: the class name
// (MRPT >= 0.5.5: length | 0x80, name, int8 version; older: length, three
// zero bytes, name, int32 version), then for COccupancyGridMap2D versions
// 0-6 the bits per cell (version >= 2), size_x, size_y (uint32, which MRPT
// ignores) and x_min, x_max, y_min, y_max, resolution (float), from which
// setSize() computes the cell count. A header that does not parse so far is
// left to MRPT's reader, which refuses it.
void check_gridmap_header(const std::string& path, double max_cells) {
  mrpt::io::CFileGZInputStream f(path);
  auto read = [&f](void* to, std::size_t n) { return f.Read(to, n) == n; };
  uint8_t name_length = 0;
  if (!read(&name_length, 1)) return;
  const bool old_format = !(name_length & 0x80);
  if (old_format) {
    uint8_t zeros[3];
    if (!read(zeros, 3)) return;
  }
  name_length &= 0x7F;
  std::string name(name_length, '\0');
  if (!read(name.data(), name.size())) return;
  // MRPT's class registry also finds a class by its name without the
  // namespace (older datasets), whatever namespace the file gives.
  const auto sep = name.rfind("::");
  if ((sep == std::string::npos ? name : name.substr(sep + 2)) != "COccupancyGridMap2D") return;
  int version = 0;
  if (old_format) {
    int32_t v = 0;
    if (!read(&v, sizeof v)) return;
    version = v;
  } else {
    int8_t v = 0;
    if (!read(&v, sizeof v)) return;
    version = v;
  }
  if (version < 0 || version > 6) return;
  uint8_t bits_per_cell = 0;
  if (version >= 2 && !read(&bits_per_cell, 1)) return;
  uint32_t size_x = 0, size_y = 0;
  float limits[5];  // x_min, x_max, y_min, y_max, resolution
  if (!read(&size_x, 4) || !read(&size_y, 4) || !read(limits, sizeof limits)) return;
  for (const float v : limits)
    if (!std::isfinite(v)) throw Error(path + ": corrupt map file (a limit or the resolution is not finite)");
  const double resolution = limits[4];
  if (!(resolution > 0.0)) throw Error(path + ": corrupt map file (resolution " + std::to_string(resolution) + ")");
  // setSize(): the limits rounded to whole cells, the count from their span,
  // in MRPT's single precision (the count decides where the cells end).
  const float res = limits[4];
  auto cells = [res](float lo, float hi) {
    const float lo_r = res * std::round(lo / res), hi_r = res * std::round(hi / res);
    return std::round((hi_r - lo_r) / res);
  };
  const float cells_x = cells(limits[0], limits[1]), cells_y = cells(limits[2], limits[3]);
  if (!(limits[1] > limits[0]) || !(limits[3] > limits[2]) || cells_x < 0 || cells_y < 0)
    throw Error(path + ": corrupt map file (a maximum limit below its minimum)");
  // Each side bounded before their product (0 cells on one side and 10^32 on the other pass it).
  if (cells_x < 1 || cells_y < 1) throw Error(path + ": corrupt map file (a grid without cells)");
  check_map_cells(path, cells_x, cells_y, max_cells);
  // After the cells, the options; the likelihood options end with a vector
  // of OWA weights whose count MRPT also allocates as read (a fuzzed file
  // asked for 3.5 GB). Versions >= 1: insertion options (20 bytes: float,
  // bool, float, float, bool, uint16, float), the likelihood method (int32)
  // and 13 four-byte and 2 one-byte likelihood options before the count.
  if (version < 1) return;
  std::size_t cell_bytes = sizeof(COccupancyGridMap2D::cellType);
  if (version >= 2) {
    if (bits_per_cell != 8 && bits_per_cell != 16)
      throw Error(path + ": corrupt map file (" + std::to_string(bits_per_cell) + " bits per cell)");
    cell_bytes = bits_per_cell / 8;
  }
  std::size_t skip = static_cast<std::size_t>(cells_x) * static_cast<std::size_t>(cells_y) * cell_bytes + 20 + 4 + 54;
  std::vector<char> chunk(1 << 16);
  while (skip > 0) {
    const std::size_t n = std::min(skip, chunk.size());
    if (!read(chunk.data(), n)) return;  // truncated: MRPT's reader says so
    skip -= n;
  }
  uint32_t owa_weights = 0;
  if (!read(&owa_weights, 4)) return;
  // OWA weights weigh a scan's rays: a handful in practice, at most one per ray.
  constexpr uint32_t kMaxOwaWeights = 1u << 16;
  if (owa_weights > kMaxOwaWeights)
    throw Error(path + ": corrupt map file (" + std::to_string(owa_weights) + " OWA likelihood weights)");
}

}  // namespace

LoadedMap load_occupancy_grid(const std::string& path, const ImageMapOptions& image) {
  require_readable_file(path);
  const std::string name = lower(path);
  try {
    if (ends_with(name, ".gridmap") || ends_with(name, ".gridmap.gz")) {
      check_gridmap_header(path, image.max_cells);
      mrpt::io::CFileGZInputStream f(path);
      auto grid = std::make_shared<COccupancyGridMap2D>();
      mrpt::serialization::archiveFrom(f) >> *grid;
      // What MRPT made of it (setSize rounds the limits to whole cells).
      check_map_cells(path, grid->getSizeX(), grid->getSizeY(), image.max_cells);
      return {grid, {}};
    }
    if (ends_with(name, ".simplemap") || ends_with(name, ".simplemap.gz")) {
      mrpt::maps::CSimpleMap sm;
      if (!sm.loadFromFile(path)) throw Error(path + ": cannot read as an MRPT simplemap");
      if (sm.empty()) throw Error(path + ": simplemap holds no keyframes");
      auto grid = std::make_shared<COccupancyGridMap2D>(-1.0f, 1.0f, -1.0f, 1.0f,
                                                       static_cast<float>(image.resolution));
      grid->loadFromSimpleMap(sm);
      check_map_cells(path, grid->getSizeX(), grid->getSizeY(), image.max_cells);
      return {grid, {}};
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path + ": corrupt or truncated map file (" +
                concise_message(e) + ")");
  }
  if (ends_with(name, ".yaml") || ends_with(name, ".yml")) return load_ros_yaml(path, image.max_cells);
  for (const char* ext : {".png", ".pgm", ".jpg", ".jpeg", ".bmp"})
    if (ends_with(name, ext)) return {grid_from_image(path, image, path), {}};
  throw Error(path + ": unknown map type (expected .gridmap[.gz], .simplemap[.gz], .yaml or an image)");
}

void check_map_cells(const std::string& source, double size_x, double size_y, double max_cells,
                     const std::string& limit_name) {
  const double cells = size_x * size_y;
  if (cells <= max_cells) return;
  std::ostringstream msg;
  msg << source << ": the map has " << std::setprecision(12) << size_x << " x " << size_y << " = " << cells
      << " cells, more than the limit of " << max_cells << " (" << limit_name << ")";
  throw Error(msg.str());
}

std::shared_ptr<COccupancyGridMap2D> make_placed_grid(double x_min, double y_min, unsigned size_x, unsigned size_y,
                                                      double resolution, float p_free) {
  if (!(resolution > 0.0) || size_x == 0 || size_y == 0)
    throw std::invalid_argument("make_placed_grid: a grid needs cells and a positive resolution");
  auto g = std::make_shared<COccupancyGridMap2D>();
  // From (0, 0) the limits are whole cells already: setSize keeps the count.
  g->setSize(0.0f, static_cast<float>(size_x * resolution), 0.0f, static_cast<float>(size_y * resolution),
             static_cast<float>(resolution), p_free);
  if (g->getSizeX() != size_x || g->getSizeY() != size_y)
    throw std::logic_error("make_placed_grid: MRPT changed the cell count");
  GridLimits::place(*g, x_min, y_min);
  return g;
}

bool origin_on_whole_cells(const COccupancyGridMap2D& grid) {
  const double r = grid.getResolution();
  for (const double v : {double(grid.getXMin()), double(grid.getYMin())})
    if (std::abs(v - r * std::round(v / r)) > kMaxCellPlacementError) return false;
  return true;
}

void save_gridmap(const std::string& path, const COccupancyGridMap2D& grid) {
  if (!origin_on_whole_cells(grid)) {
    std::ostringstream msg;
    msg << path << ": the map's origin (" << grid.getXMin() << ", " << grid.getYMin() << ") is not a whole number of "
        << grid.getResolution() << " m cells from (0, 0), and MRPT's gridmap reader would move it to one; "
        << "write the map as an image with a ROS .yaml instead";
    throw Error(msg.str());
  }
  const std::string tmp = path + ".tmp";
  {
    mrpt::io::CFileGZOutputStream f;
    if (!f.open(tmp)) throw Error(path + ": cannot write");
    mrpt::serialization::archiveFrom(f) << grid;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw Error(path + ": cannot replace (" + ec.message() + ")");
}

void save_map_image(const std::string& png_path, const COccupancyGridMap2D& grid, bool with_yaml) {
  const int w = static_cast<int>(grid.getSizeX()), h = static_cast<int>(grid.getSizeY());
  cv::Mat img(h, w, CV_8UC1);
  for (int cy = 0; cy < h; ++cy) {
    auto* row = img.ptr<uint8_t>(h - 1 - cy);
    for (int cx = 0; cx < w; ++cx) {
      const float p_free = grid.getCell(cx, cy);
      row[cx] = p_free > 0.65f ? 254 : (p_free < 0.35f ? 0 : 205);
    }
  }
  write_png(png_path, img);
  if (!with_yaml) return;
  const fs::path yaml = fs::path(png_path).replace_extension(".yaml");
  write_file_atomically(yaml.string(), [&](std::ostream& out) {
    out << "image: " << fs::path(png_path).filename().string() << "\n"
        << "resolution: " << shortest_decimal(grid.getResolution()) << "\n"
        << "origin: [" << shortest_decimal(grid.getXMin()) << ", " << shortest_decimal(grid.getYMin()) << ", 0.0]\n"
        << "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";
  });
}

}  // namespace relock::io
