#include "relock/io/map_loader.h"

#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <opencv2/imgcodecs.hpp>

#include "relock/core/error.h"
#include "test_util.h"

namespace relock::io {
namespace {

// A 40 x 20 pixel image: free (white) with a black wall in column 10 and a
// grey (unknown) block in the top-right corner.
std::string write_image(const std::string& path) {
  cv::Mat img(20, 40, CV_8UC1, cv::Scalar(254));
  img.col(10).setTo(0);
  img(cv::Rect(30, 0, 10, 5)).setTo(205);
  cv::imwrite(path, img);
  return path;
}

TEST(MapLoader, RosYamlHonoursOriginResolutionAndImageOrientation) {
  const std::string d = test::temp_dir("map_yaml");
  write_image(d + "/site.pgm");
  test::write_text(d + "/site.yaml",
                   "image: site.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const LoadedMap m = load_occupancy_grid(d + "/site.yaml");
  ASSERT_TRUE(m.grid);
  EXPECT_TRUE(m.warnings.empty());
  const auto& g = *m.grid;
  EXPECT_NEAR(g.getResolution(), 0.1, 1e-6);
  EXPECT_NEAR(g.getXMin(), -1.0, 1e-6);
  EXPECT_NEAR(g.getYMin(), 2.0, 1e-6);
  EXPECT_EQ(g.getSizeX(), 40u);
  EXPECT_EQ(g.getSizeY(), 20u);
  // The wall: pixel column 10 is x in [0.0, 0.1).
  EXPECT_LT(g.getPos(0.05, 3.0), 0.1f);
  EXPECT_GT(g.getPos(0.25, 3.0), 0.9f);
  // Image row 0 is the top of the map: the unknown block is at high y.
  EXPECT_NEAR(g.getPos(2.5, 2.0 + 1.95), 0.5f, 0.02f);
  EXPECT_GT(g.getPos(2.5, 2.05), 0.9f);
}

TEST(MapLoader, NegateAndThresholdsAndYawWarning) {
  const std::string d = test::temp_dir("map_negate");
  write_image(d + "/site.png");
  test::write_text(d + "/neg.yaml", "image: site.png\nresolution: 0.05\norigin: [0, 0, 0.3]\nnegate: 1\n");
  const LoadedMap m = load_occupancy_grid(d + "/neg.yaml");
  // Negated: white reads as occupied, black as free.
  EXPECT_LT(m.grid->getPos(0.025, 0.5), 0.1f);
  EXPECT_GT(m.grid->getPos(0.525, 0.5), 0.9f);
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_NE(m.warnings[0].find("origin yaw"), std::string::npos);
  // With occupied_thresh above grey's occupancy (0.2) and free_thresh above it too, grey is free.
  test::write_text(d + "/thr.yaml",
                   "image: site.png\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.9\nfree_thresh: 0.25\n");
  EXPECT_GT(load_occupancy_grid(d + "/thr.yaml").grid->getPos(1.75, 0.95), 0.9f);
}

TEST(MapLoader, PlainImageAndGridmapRoundTripAndPng) {
  const std::string d = test::temp_dir("map_img");
  ImageMapOptions o;
  o.resolution = 0.05;
  o.origin_x = 3.0;
  o.origin_y = -1.0;
  const LoadedMap m = load_occupancy_grid(write_image(d + "/plain.png"), o);
  EXPECT_NEAR(m.grid->getXMin(), 3.0, 1e-6);
  save_gridmap(d + "/out.gridmap.gz", *m.grid);
  const LoadedMap back = load_occupancy_grid(d + "/out.gridmap.gz");
  ASSERT_EQ(back.grid->getSizeX(), m.grid->getSizeX());
  ASSERT_EQ(back.grid->getSizeY(), m.grid->getSizeY());
  for (unsigned y = 0; y < m.grid->getSizeY(); ++y)
    for (unsigned x = 0; x < m.grid->getSizeX(); ++x)
      ASSERT_NEAR(back.grid->getCell(x, y), m.grid->getCell(x, y), 0.01f);
  save_map_image(d + "/out.png", *m.grid, true);
  const LoadedMap again = load_occupancy_grid(d + "/out.yaml");
  EXPECT_NEAR(again.grid->getXMin(), 3.0, 1e-6);
  EXPECT_NEAR(again.grid->getPos(3.0 + 0.525, 0.0), m.grid->getPos(3.0 + 0.525, 0.0), 0.01f);
  EXPECT_NEAR(again.grid->getPos(3.0 + 1.75, -1.0 + 0.95), 0.5f, 0.02f);
}

// A room drawn by hand as a ROS map: 60 x 40 pixels of 5 cm, walls on the
// border, a wall along pixel column 20 and one along pixel row 12 (from
// the top), a pillar at pixel (45, 30). Wall pixel (i, r) of the image is
// the wall at x = origin_x + (i + 0.5) * res, y = origin_y + (39 - r + 0.5) * res.
constexpr int kRoomW = 60, kRoomH = 40;
constexpr double kRoomRes = 0.05;
bool room_wall(int i, int r) {
  return i == 0 || r == 0 || i == kRoomW - 1 || r == kRoomH - 1 || i == 20 || r == 12 || (i == 45 && r == 30);
}

std::string write_room(const std::string& dir, const std::string& name, double origin_x, double origin_y) {
  cv::Mat img(kRoomH, kRoomW, CV_8UC1);
  for (int r = 0; r < kRoomH; ++r)
    for (int i = 0; i < kRoomW; ++i) img.at<uint8_t>(r, i) = room_wall(i, r) ? 0 : 254;
  cv::imwrite(dir + "/" + name + ".pgm", img);
  std::ostringstream y;
  y << std::setprecision(17) << "image: " << name << ".pgm\nresolution: " << kRoomRes << "\norigin: [" << origin_x
    << ", " << origin_y << ", 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  return test::write_text(dir + "/" + name + ".yaml", y.str());
}

// Acceptance of issue 14: origins 0, 0.1, 0.25, 0.5 and 0.9 of a cell off
// whole cells (MRPT's setSize rounded them, moving the map by up to half a
// cell). Every occupied cell is a wall pixel with its centre within 1 mm of
// that wall, every wall pixel an occupied cell, and the cell edges fall
// where the YAML puts them.
TEST(MapLoader, RosMapOffWholeCellsHasItsCellsWhereTheYamlSays) {
  const std::string d = test::temp_dir("map_offset");
  for (const double f : {0.0, 0.1, 0.25, 0.5, 0.9}) {
    SCOPED_TRACE("origin offset " + std::to_string(f) + " cell");
    const double ox = -1.0 + f * kRoomRes, oy = 2.0 - f * kRoomRes;  // -y: the other rounding direction
    const LoadedMap m = load_occupancy_grid(write_room(d, "room" + std::to_string(int(f * 100)), ox, oy));
    const auto& g = *m.grid;
    ASSERT_EQ(g.getSizeX(), unsigned(kRoomW));
    ASSERT_EQ(g.getSizeY(), unsigned(kRoomH));
    EXPECT_NEAR(g.getXMin(), ox, 1e-6);
    EXPECT_NEAR(g.getYMin(), oy, 1e-6);
    std::size_t walls = 0;
    for (int cy = 0; cy < kRoomH; ++cy)
      for (int cx = 0; cx < kRoomW; ++cx) {
        const bool wall = room_wall(cx, kRoomH - 1 - cy);
        walls += wall;
        ASSERT_EQ(g.getCell(cx, cy) < 0.1f, wall) << "cell " << cx << ", " << cy;
        if (!wall) continue;
        const double wx = ox + (cx + 0.5) * kRoomRes, wy = oy + (cy + 0.5) * kRoomRes;
        ASSERT_NEAR(g.idx2x(cx), wx, 1e-3);
        ASSERT_NEAR(g.idx2y(cy), wy, 1e-3);
        // Looked up by position: the wall's cell, 0.4 cell either side of its centre.
        ASSERT_LT(g.getPos(wx + 0.4 * kRoomRes, wy - 0.4 * kRoomRes), 0.1f);
        ASSERT_LT(g.getPos(wx - 0.4 * kRoomRes, wy + 0.4 * kRoomRes), 0.1f);
      }
    EXPECT_EQ(walls, 2u * kRoomW + 2u * (kRoomH - 2) + (kRoomH - 2) + (kRoomW - 3) + 1);
    // The interior wall x = ox + 20.5 res: 0.6 cell beside it is free.
    EXPECT_GT(g.getPos(ox + 21.1 * kRoomRes, oy + 5.5 * kRoomRes), 0.9f);
    EXPECT_GT(g.getPos(ox + 19.9 * kRoomRes, oy + 5.5 * kRoomRes), 0.9f);
  }
}

// The cases of the report: -0.275 at 5 cm (half a cell) and -0.27 at 2 cm.
TEST(MapLoader, TheReportedOriginsLoadWhereTheYamlSays) {
  const std::string d = test::temp_dir("map_reported");
  write_image(d + "/site.pgm");
  for (const auto& [res, origin] : {std::pair{0.05, -0.275}, std::pair{0.02, -0.27}}) {
    std::ostringstream y;
    y << "image: site.pgm\nresolution: " << res << "\norigin: [" << origin << ", " << origin << ", 0]\n";
    test::write_text(d + "/site.yaml", y.str());
    const auto g = load_occupancy_grid(d + "/site.yaml").grid;
    EXPECT_EQ(g->getSizeX(), 40u);
    EXPECT_NEAR(g->idx2x(0), origin + res / 2, 1e-6);
    EXPECT_NEAR(g->idx2y(0), origin + res / 2, 1e-6);
    EXPECT_LT(g->getPos(origin + 10.5 * res, origin + 3.5 * res), 0.1f);  // the wall, pixel column 10
  }
}

// `relock map` and the simulator write PNG + YAML: loading them gives the
// very same cells at the very same positions, on whole cells or not, with
// the origin and resolution written as a person would (0.05, not 0.0500000007).
TEST(MapLoader, SavedYamlRoundTripsToTheSameCells) {
  const std::string d = test::temp_dir("map_yaml_roundtrip");
  for (const auto& [ox, oy] : {std::pair{-12.35, 3.0}, std::pair{-0.275, 1.013}, std::pair{7.0001, -4.449}}) {
    auto g = make_placed_grid(ox, oy, 37, 23, 0.05, 1.0f);
    for (int i = 0; i < 37; ++i) g->setCell(i, 5, 0.0f);
    for (int j = 0; j < 23; ++j) g->setCell(30, j, 0.5f);
    save_map_image(d + "/m.png", *g, true);
    std::ifstream in(d + "/m.yaml");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("resolution: 0.05\n"), std::string::npos) << text;
    std::ostringstream origin;
    origin << "origin: [" << ox << ", " << oy << ", 0.0]";
    EXPECT_NE(text.find(origin.str()), std::string::npos) << text;
    const auto back = load_occupancy_grid(d + "/m.yaml").grid;
    ASSERT_EQ(back->getSizeX(), 37u);
    ASSERT_EQ(back->getSizeY(), 23u);
    EXPECT_EQ(back->getXMin(), g->getXMin());  // the same single-precision value, bit for bit
    EXPECT_EQ(back->getYMin(), g->getYMin());
    EXPECT_EQ(back->getResolution(), g->getResolution());
    for (int j = 0; j < 23; ++j)
      for (int i = 0; i < 37; ++i) ASSERT_NEAR(back->getCell(i, j), g->getCell(i, j), 0.01f) << i << ", " << j;
  }
}

// MRPT's gridmap reader rounds the origin to whole cells: a grid off them
// is refused, not written to come back moved; one on them round-trips.
TEST(MapLoader, GridmapRefusesAnOriginOffWholeCells) {
  const std::string d = test::temp_dir("map_gridmap_offset");
  const auto off = make_placed_grid(-0.275, 0.0, 10, 10, 0.05, 1.0f);
  EXPECT_FALSE(origin_on_whole_cells(*off));
  try {
    save_gridmap(d + "/off.gridmap.gz", *off);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("off.gridmap.gz: the map's origin (-0.275, 0) is not a whole number"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(d + "/off.gridmap.gz"));
  const auto on = make_placed_grid(-0.3, 1.25, 10, 10, 0.05, 1.0f);
  EXPECT_TRUE(origin_on_whole_cells(*on));
  save_gridmap(d + "/on.gridmap.gz", *on);
  const auto back = load_occupancy_grid(d + "/on.gridmap.gz").grid;
  EXPECT_NEAR(back->getXMin(), -0.3, 1e-6);
  EXPECT_NEAR(back->getYMin(), 1.25, 1e-6);
  EXPECT_EQ(back->getSizeX(), 10u);
}

TEST(MapLoader, SimplemapIsRenderedToAGrid) {
  const std::string sm = std::string(RELOCK_SOURCE_DIR) + "/maps/mrpt_localization_demo.simplemap.gz";
  const LoadedMap m = load_occupancy_grid(sm);
  ASSERT_TRUE(m.grid);
  std::size_t occupied = 0, free = 0;
  for (unsigned y = 0; y < m.grid->getSizeY(); ++y)
    for (unsigned x = 0; x < m.grid->getSizeX(); ++x) {
      const float p = m.grid->getCell(x, y);
      occupied += p < 0.3f;
      free += p > 0.7f;
    }
  EXPECT_GT(occupied, 100u);
  EXPECT_GT(free, 1000u);
}

std::string error_of(const std::string& path) {
  try {
    load_occupancy_grid(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(MapLoader, BadInput) {
  const std::string d = test::temp_dir("map_bad");
  EXPECT_NE(error_of(d + "/none.yaml").find("none.yaml: no such file"), std::string::npos);
  test::write_text(d + "/a.yaml", "image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n");
  EXPECT_NE(error_of(d + "/a.yaml").find("a.yaml: key 'image' names"), std::string::npos) << error_of(d + "/a.yaml");
  EXPECT_NE(error_of(d + "/a.yaml").find("missing.pgm"), std::string::npos);
  test::write_text(d + "/b.yaml", "image: x.pgm\norigin: [0, 0, 0]\n");
  EXPECT_NE(error_of(d + "/b.yaml").find("b.yaml: missing key 'resolution'"), std::string::npos);
  test::write_text(d + "/c.yaml", "image: x.pgm\nresolution: 0.05\norigin: [0, 0]\n");
  EXPECT_NE(error_of(d + "/c.yaml").find("origin' must be [x, y, yaw]"), std::string::npos);
  test::write_text(d + "/bad.png", "not a png");
  EXPECT_NE(error_of(d + "/bad.png").find("bad.png: not an image"), std::string::npos);
  test::write_text(d + "/bad.gridmap.gz", "garbage");
  EXPECT_NE(error_of(d + "/bad.gridmap.gz").find("bad.gridmap.gz: corrupt or truncated map file"),
            std::string::npos)
      << error_of(d + "/bad.gridmap.gz");
  // So far from (0, 0) that MRPT's single-precision grid cannot place the
  // cells within 0.1 mm: refused, not moved.
  write_image(d + "/far.pgm");
  test::write_text(d + "/far.yaml", "image: far.pgm\nresolution: 0.05\norigin: [100000.3, 0, 0]\n");
  EXPECT_NE(error_of(d + "/far.yaml").find("far.yaml: key 'origin': origin (100000.3, 0) with resolution 0.05"),
            std::string::npos)
      << error_of(d + "/far.yaml");
  test::write_text(d + "/x.map", "?");
  EXPECT_NE(error_of(d + "/x.map").find("unknown map type"), std::string::npos);
}

// A gridmap header as MRPT's archive writes it (class name, version 6, 16 bits
// per cell, the sizes MRPT ignores, then the limits and the resolution it
// sizes the grid by), and no cells after it.
std::string gridmap_header(float x_max, float y_max, float resolution) {
  const std::string name = "mrpt::maps::COccupancyGridMap2D";
  std::string b;
  b += char(0x80 | name.size());
  b += name;
  b += char(6);
  b += char(16);
  const uint32_t sizes[2] = {7, 7};
  b.append(reinterpret_cast<const char*>(sizes), sizeof sizes);
  const float limits[5] = {0.0f, x_max, 0.0f, y_max, resolution};
  b.append(reinterpret_cast<const char*>(limits), sizeof limits);
  return b;
}

// MRPT allocates and fills what the header asks for before reading a cell:
// relock reads the header first. Without that, these end as MRPT's own
// "truncated" after allocating (2 * 10^8 cells: 400 MB; the fuzzer's input
// asked for 14 GB).
TEST(MapLoader, AGridmapHeaderAskingForTooManyCellsIsRefusedBeforeAnyAllocation) {
  const std::string d = test::temp_dir("map_header");
  const std::string big = test::write_text(d + "/big.gridmap", gridmap_header(1000.0f, 1000.0f, 0.05f));
  EXPECT_NE(error_of(big).find("big.gridmap: the map has 20000 x 20000 = 400000000 cells, more than the limit of"),
            std::string::npos)
      << error_of(big);
  const std::string zero = test::write_text(d + "/zero.gridmap", gridmap_header(10.0f, 10.0f, 0.0f));
  EXPECT_NE(error_of(zero).find("zero.gridmap: corrupt map file (resolution 0"), std::string::npos) << error_of(zero);
  const std::string nan = test::write_text(d + "/nan.gridmap", gridmap_header(NAN, 10.0f, 0.05f));
  EXPECT_NE(error_of(nan).find("nan.gridmap: corrupt map file (a limit or the resolution is not finite)"),
            std::string::npos)
      << error_of(nan);
  const std::string inverted = test::write_text(d + "/inverted.gridmap", gridmap_header(-10.0f, 10.0f, 0.05f));
  EXPECT_NE(error_of(inverted).find("inverted.gridmap: corrupt map file (a maximum limit below its minimum)"),
            std::string::npos)
      << error_of(inverted);
  // Far more cells than a size_t along x, none along y: no product to hide behind.
  const std::string flat = test::write_text(d + "/flat.gridmap", gridmap_header(1e30f, 0.01f, 0.05f));
  EXPECT_NE(error_of(flat).find("flat.gridmap: corrupt map file (a grid without cells)"), std::string::npos)
      << error_of(flat);
  // A small header passes on to MRPT's reader, which finds no cells.
  const std::string small = test::write_text(d + "/small.gridmap", gridmap_header(1.0f, 1.0f, 0.05f));
  EXPECT_NE(error_of(small).find("small.gridmap: corrupt or truncated map file"), std::string::npos) << error_of(small);
}

// Every shipped gridmap passes the header check and loads.
TEST(MapLoader, EveryBundledGridmapLoads) {
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(RELOCK_SOURCE_DIR "/maps")) {
    if (e.path().string().find(".gridmap") == std::string::npos) continue;
    SCOPED_TRACE(e.path().string());
    const auto m = load_occupancy_grid(e.path().string());
    EXPECT_GT(m.grid->getSizeX() * m.grid->getSizeY(), 0u);
    ++n;
  }
  EXPECT_GE(n, 7u);
}

// The likelihood options' OWA weights come after the cells, with a count
// MRPT allocates as read: a saved map with that count corrupted is refused.
TEST(MapLoader, AGridmapAskingForBillionsOfOwaWeightsIsRefused) {
  const std::string d = test::temp_dir("map_owa");
  const auto g = make_placed_grid(0.0, 0.0, 37, 23, 0.05, 1.0f);
  save_gridmap(d + "/g.gridmap.gz", *g);
  std::string out;
  ASSERT_EQ(test::run("gzip -dc " + d + "/g.gridmap.gz > " + d + "/g.gridmap", out), 0) << out;
  EXPECT_NO_THROW(load_occupancy_grid(d + "/g.gridmap"));
  std::string bytes;
  {
    std::ifstream in(d + "/g.gridmap", std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    bytes = os.str();
  }
  // Header: name length, name, version, bits per cell, 2 sizes, 5 floats;
  // then the cells and 78 bytes of options before the count.
  const std::size_t header = 1 + (static_cast<unsigned char>(bytes[0]) & 0x7F) + 1 + 1 + 8 + 20;
  const std::size_t bits = static_cast<unsigned char>(bytes[header - 29]);
  ASSERT_TRUE(bits == 8 || bits == 16) << bits;
  const std::size_t at = header + g->getSizeX() * g->getSizeY() * (bits / 8) + 78;
  ASSERT_LE(at + 4, bytes.size());
  uint32_t count = 0;
  std::memcpy(&count, bytes.data() + at, 4);
  EXPECT_EQ(count, g->likelihoodOptions.OWA_weights.size());  // the format as MRPT writes it
  count = 0xF0000000u;
  std::memcpy(bytes.data() + at, &count, 4);
  std::ofstream(d + "/owa.gridmap", std::ios::binary) << bytes;
  EXPECT_NE(error_of(d + "/owa.gridmap").find("owa.gridmap: corrupt map file (4026531840 OWA likelihood weights)"),
            std::string::npos)
      << error_of(d + "/owa.gridmap");
}

// The ROS map_server subset relock reads itself: quoting, comments, CRLF, a
// document marker; and what it refuses by line (the general parser under
// MRPT's reader loops for ever on a fuzzed directive line).
TEST(MapLoader, RosYamlSubsetAndWhatItRefuses) {
  const std::string d = test::temp_dir("map_yaml_subset");
  write_image(d + "/m.pgm");
  const auto ok = load_occupancy_grid(test::write_text(
      d + "/ok.yaml", "---\r\n# a map\r\nimage: \"m.pgm\"   # quoted\r\nresolution: 0.1\r\norigin: [ -1.0, 2.0 , 0 ]\r\n"
                      "negate: 0\r\noccupied_thresh: 0.65\r\nfree_thresh: 0.196\r\nmode: 'trinary'\r\n"));
  EXPECT_NEAR(ok.grid->getXMin(), -1.0, 1e-6);
  EXPECT_NEAR(ok.grid->getYMin(), 2.0, 1e-6);
  EXPECT_NEAR(ok.grid->getResolution(), 0.1, 1e-7);
  test::write_text(d + "/dir.yaml", "image: m.pgm\nresolution: 0.05\n%o2igin: x\n");
  EXPECT_NE(error_of(d + "/dir.yaml").find("dir.yaml:3: not a ROS map YAML line"), std::string::npos) << error_of(d + "/dir.yaml");
  test::write_text(d + "/block.yaml", "image: m.pgm\nresolution: 0.05\norigin:\n  - 0\n  - 0\n  - 0\n");
  EXPECT_NE(error_of(d + "/block.yaml").find("block.yaml:4: not a ROS map YAML line"), std::string::npos)
      << error_of(d + "/block.yaml");
  test::write_text(d + "/twice.yaml", "image: m.pgm\nresolution: 0.05\nresolution: 0.1\norigin: [0, 0, 0]\n");
  EXPECT_NE(error_of(d + "/twice.yaml").find("twice.yaml:3: key 'resolution' given twice"), std::string::npos);
  test::write_text(d + "/open.yaml", "image: m.pgm\nresolution: 0.05\norigin: [0, 0,\n 0]\n");
  EXPECT_NE(error_of(d + "/open.yaml").find("open.yaml:3: key 'origin': a list must end in ']' on its line"),
            std::string::npos);
  test::write_text(d + "/nan.yaml", "image: m.pgm\nresolution: abc\norigin: [0, 0, 0]\n");
  EXPECT_NE(error_of(d + "/nan.yaml").find("nan.yaml: key 'resolution': 'abc' is not a number"), std::string::npos);
}

}  // namespace
}  // namespace relock::io
