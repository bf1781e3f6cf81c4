#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

// The readers the fuzz targets feed, shared by the libFuzzer targets
// (tests/fuzz/fuzz_target.cpp, clang) and by the regression test of the
// normal suite (tests/fuzz/regressions_test.cpp), which feeds every seed and
// every input the fuzzers once crashed on through the same code.
namespace relock::fuzz {

/// What a reader did with one input. Anything else, an exception of another
/// type than relock::Error or a crash, is a finding.
enum class Outcome { kAccepted, kRefused };

/// One fuzz target: a group of readers of one kind. The input's first byte
/// chooses the reader (modulo the number of readers); the rest is the file.
struct Target {
  const char* name;                       // tests/fuzz/corpus/<name>/, fuzz_<name>
  std::vector<const char*> readers;       // by selector value
  Outcome (*feed)(const uint8_t* data, std::size_t size);
};

Outcome feed_text(const uint8_t* data, std::size_t size);    // reads, odo, scans, tags CSV; TUM; relations
Outcome feed_ini(const uint8_t* data, std::size_t size);     // antennas.ini, lidar.ini, run .ini, scenario .ini
Outcome feed_carmen(const uint8_t* data, std::size_t size);  // CARMEN .clf, both odometry sources
Outcome feed_map(const uint8_t* data, std::size_t size);     // ROS YAML + image, images, gridmap
Outcome feed_rawlog(const uint8_t* data, std::size_t size);  // rawlog: read_recording, summarize_rawlog

const std::vector<Target>& targets();

/// The reader an input goes to (its selector byte), for messages.
std::string reader_of(const Target& target, const uint8_t* data, std::size_t size);

}  // namespace relock::fuzz
