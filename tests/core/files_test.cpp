#include "relock/core/files.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <ostream>

#include "relock/core/error.h"
#include "test_util.h"

namespace relock {
namespace {
namespace fs = std::filesystem;

// As root, renaming a finished output over /dev/full replaced the device with
// a CSV file: an output replaces a regular file or nothing.
TEST(Files, AnOutputNeverReplacesAFifoOrADevice) {
  const std::string d = test::temp_dir("files_fifo");
  const std::string fifo = d + "/out.csv";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THROW(write_file_atomically(fifo, [](std::ostream& o) { o << "x\n"; }), Error);
  EXPECT_THROW(StagedFiles(d, "out", "out.csv"), Error);
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_FALSE(fs::exists(fifo + ".tmp"));

  const std::string file = d + "/table.csv";
  std::ofstream(file) << "old\n";
  write_file_atomically(file, [](std::ostream& o) { o << "new\n"; });  // a regular file is replaced
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "new");
}

}  // namespace
}  // namespace relock
