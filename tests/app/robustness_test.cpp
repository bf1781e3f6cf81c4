// The holes scripts/robustness found, pinned: each input ends with one
// printable `error:` line and a non-zero exit, never a hang, a crash or a
// silent success.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <string>

#include "relock/core/error.h"
#include "relock/core/files.h"
#include "relock/io/map_loader.h"
#include "relock/io/scans_csv.h"
#include "test_util.h"

namespace {

#ifdef RELOCK_APP
const std::string kApp = RELOCK_APP;
const std::string kSource = RELOCK_SOURCE_DIR;

int relock(const std::string& args, std::string& out) { return relock::test::run(kApp + " " + args + " 2>&1", out); }

void expect_one_error_line(int status, const std::string& out, const std::string& contains) {
  EXPECT_NE(status, 0) << out;
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_NE(out.find(contains), std::string::npos) << out;
  for (unsigned char c : out) EXPECT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7f)) << "unprintable byte " << int(c);
}

TEST(Robustness, AFifoIsRefusedBeforeItIsOpened) {
  const std::string d = relock::test::temp_dir("robust_fifo");
  const std::string fifo = d + "/reads.csv";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // Opening it would block for ever: no writer ever comes.
  EXPECT_THROW(relock::require_readable_file(fifo), relock::Error);
  std::string out;
  const int s = relock("info " + fifo, out);
  expect_one_error_line(s, out, "not a regular file");
}

TEST(Robustness, ACorruptFilesBytesDoNotReachTheErrorLine) {
  const std::string d = relock::test::temp_dir("robust_bytes");
  std::string bytes;
  for (int i = 0; i < 4096; ++i) bytes += static_cast<char>((i * 7919 + 13) % 256);
  relock::test::write_text(d + "/random.rawlog", bytes);
  std::string out;
  const int s = relock("info " + d + "/random.rawlog", out);
  expect_one_error_line(s, out, "random.rawlog");
}

TEST(Robustness, AScanRowWithAnotherRayCountIsACutRow) {
  const std::string d = relock::test::temp_dir("robust_scans");
  relock::test::write_text(d + "/scans.csv",
                           "t,angle_min_rad,angle_step_rad,max_range_m,ranges\n"
                           "1.0,-1.0,0.5,10,1 2 3 4 5\n"
                           "1.1,-1.0,0.5,10,1 2 3\n");
  try {
    relock::io::read_scans_csv(d + "/scans.csv");
    FAIL() << "accepted";
  } catch (const relock::Error& e) {
    EXPECT_NE(std::string(e.what()).find("scans.csv:3: 3 rays where the first row has 5"), std::string::npos) << e.what();
  }
}

// A float holds up to 3.4e38: a range beyond it would become infinite.
TEST(Robustness, ARangeBeyondAFloatsRangeIsRefused) {
  const std::string d = relock::test::temp_dir("robust_inf_range");
  relock::test::write_text(d + "/scans.csv",
                           "t,angle_min_rad,angle_step_rad,max_range_m,ranges\n"
                           "1.0,-1.0,0.5,10,1 2 1e39 4 5\n");
  try {
    relock::io::read_scans_csv(d + "/scans.csv");
    FAIL() << "accepted";
  } catch (const relock::Error& e) {
    EXPECT_NE(std::string(e.what()).find("scans.csv:2: ranges: 1e39 is beyond a float's range"), std::string::npos)
        << e.what();
  }
}

TEST(Robustness, AMapOf1e8CellsIsRefusedFromTheImageHeader) {
  const std::string d = relock::test::temp_dir("robust_map");
  // A PNG header claiming 10000 x 10000 pixels, with no pixel data: the size
  // is read from the header, so nothing is decoded or allocated.
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0dIHDR", 8);
  png += std::string("\0\0\x27\x10\0\0\x27\x10\x08\0\0\0\0", 13);
  png += std::string(4, '\0');
  std::ofstream(d + "/huge.png", std::ios::binary) << png;
  try {
    relock::io::load_occupancy_grid(d + "/huge.png");
    FAIL() << "accepted";
  } catch (const relock::Error& e) {
    EXPECT_NE(std::string(e.what()).find("10000 x 10000 = 100000000 cells, more than the limit of 50000000"),
              std::string::npos)
        << e.what();
  }
  relock::io::ImageMapOptions o;
  o.max_cells = 10;
  EXPECT_THROW(relock::io::load_occupancy_grid(kSource + "/maps/lab_desks.gridmap.gz", o), relock::Error);
}

TEST(Robustness, CommandLineValuesOutOfRange) {
  const std::string d = relock::test::temp_dir("robust_cli");
  std::string out;
  int s = relock("map " + kSource + "/rawlogs/mrpt_localization_demo.rawlog --resolution 1e-6 --out " + d + "/m.gridmap.gz", out);
  expect_one_error_line(s, out, "more than the limit");
  s = relock("map " + kSource + "/rawlogs/mrpt_localization_demo.rawlog --max-range -5 --out " + d + "/m.gridmap.gz", out);
  expect_one_error_line(s, out, "--max-range must be positive");
  EXPECT_FALSE(relock::test::exists(d + "/m.gridmap.gz"));
  s = relock("run " + kSource + "/config/lab_desks_run.ini --seed -3 -q --out " + d + "/o", out);
  expect_one_error_line(s, out, "seed");
  EXPECT_FALSE(relock::test::exists(d + "/o"));
}

TEST(Robustness, TagsRefusesNoReadsAndReadsFromAPortWithoutAMount) {
  const std::string d = relock::test::temp_dir("robust_tags");
  const std::string header = "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n";
  relock::test::write_text(d + "/none.csv", header);
  relock::test::write_text(d + "/port.csv", header + "1700000001.0,E28011606000000000000001,7,1.0,-60,866900000\n");
  const std::string rest = " --trajectory " + kSource + "/rawlogs/lab_desks.gt.tum --tags " + kSource +
                           "/rawlogs/lab_desks.tags.csv --out " + d + "/est.csv";
  std::string out;
  int s = relock("tags --reads " + d + "/none.csv" + rest, out);
  expect_one_error_line(s, out, "none.csv: no reads");
  s = relock("tags --reads " + d + "/port.csv --antennas " + kSource + "/rawlogs/lab_desks.antennas.ini" + rest, out);
  expect_one_error_line(s, out, "port.csv: antenna port 7 is not in");
  s = relock("tags --reads " + d + "/port.csv --grid -0.01 --method holographic" + rest, out);
  expect_one_error_line(s, out, "--grid must be a positive");
  EXPECT_FALSE(relock::test::exists(d + "/est.csv"));
}
#endif

}  // namespace
