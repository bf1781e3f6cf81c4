#include "fuzz_inputs.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "relock/core/error.h"
#include "relock/eval/relations.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/carmen.h"
#include "relock/io/csv_recording.h"
#include "relock/io/map_loader.h"
#include "relock/io/odometry_csv.h"
#include "relock/io/rawlog_info.h"
#include "relock/io/reads_csv.h"
#include "relock/io/scans_csv.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/pipeline/run_options.h"
#include "relock/sim/scenario.h"

namespace relock::fuzz {
namespace fs = std::filesystem;

namespace {

// Readers take paths: each input becomes a file in a folder of this process
// (removed at exit), overwritten by the next input.
const fs::path& scratch_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("relock-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("relock-fuzz-" + std::to_string(::getpid())), ec);
    });
    return d;
  }();
  return dir;
}

std::string write_input(const std::string& name, const uint8_t* data, std::size_t size) {
  const std::string path = (scratch_dir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// relock's clean refusal is an outcome; every other exception propagates, and
// libFuzzer (or the regression test) reports it.
template <class Read>
Outcome outcome_of(Read&& read) {
  try {
    read();
    return Outcome::kAccepted;
  } catch (const relock::Error&) {
    return Outcome::kRefused;
  }
}

// Splits an input at its first NUL byte: a text file and the binary file it
// names (the ROS YAML and its image).
std::pair<std::size_t, std::size_t> split_at_nul(const uint8_t* data, std::size_t size) {
  std::size_t i = 0;
  while (i < size && data[i] != 0) ++i;
  return {i, i < size ? i + 1 : size};
}

}  // namespace

Outcome feed_text(const uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kRefused;
  const uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  switch (data[0] % 6) {
    case 0:
      return outcome_of([&] { io::read_reads_csv(write_input("reads.csv", body, n)); });
    case 1:  // the header chooses poses or wheel increments
      return outcome_of([&] { io::read_odometry_csv(write_input("odo.csv", body, n), 0.35); });
    case 2:
      return outcome_of([&] { io::read_scans_csv(write_input("scans.csv", body, n)); });
    case 3:
      return outcome_of([&] { io::read_tags_csv(write_input("tags.csv", body, n)); });
    case 4:
      return outcome_of([&] { io::read_tum(write_input("trajectory.tum", body, n)); });
    default:
      return outcome_of([&] { eval::read_relations(write_input("log.relations", body, n)); });
  }
}

Outcome feed_ini(const uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kRefused;
  const uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  switch (data[0] % 4) {
    case 0:
      return outcome_of([&] { io::read_antennas_ini(write_input("antennas.ini", body, n)); });
    case 1:
      return outcome_of([&] { io::read_lidar_ini(write_input("lidar.ini", body, n)); });
    case 2: {
      // A run's [input] rawlog must exist: the seeds name this one, so that
      // the fuzzer gets past that check into the other sections.
      write_input("run.rawlog", nullptr, 0);
      return outcome_of([&] { pipeline::RunOptions::load(write_input("run.ini", body, n)); });
    }
    default:
      return outcome_of([&] { sim::Scenario::load(write_input("scenario.ini", body, n)); });
  }
}

Outcome feed_carmen(const uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kRefused;
  io::CarmenOptions options;
  options.odometry = (data[0] & 1) ? "odom" : "flaser";
  options.no_return_m = (data[0] & 2) ? 8.0 : 0.0;  // given, or found in the log
  const std::string path = write_input("log.clf", data + 1, size - 1);
  return outcome_of([&] {
    io::CarmenReport report;
    io::read_carmen(path, options, &report);
    (void)report.ini();
  });
}

Outcome feed_map(const uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kRefused;
  const uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  switch (data[0] % 4) {
    case 0: {
      // YAML text, a NUL, then the image's bytes: the seeds' YAML names
      // map.pgm, which the fuzzer may rename.
      const auto parts = split_at_nul(body, n);  // YAML end, image begin
      write_input("map.pgm", body + parts.second, n - parts.second);
      const std::string yaml = write_input("map.yaml", body, parts.first);
      return outcome_of([&] { io::load_occupancy_grid(yaml); });
    }
    case 1:
      return outcome_of([&] { io::load_occupancy_grid(write_input("image.png", body, n)); });
    case 2:
      return outcome_of([&] { io::load_occupancy_grid(write_input("image.pgm", body, n)); });
    default:
      return outcome_of([&] { io::load_occupancy_grid(write_input("grid.gridmap", body, n)); });
  }
}

Outcome feed_rawlog(const uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kRefused;
  const std::string path = write_input("log.rawlog", data + 1, size - 1);
  if (data[0] % 2 == 0) return outcome_of([&] { io::read_recording(path); });  // what `relock export` reads
  return outcome_of([&] { io::summarize_rawlog(path); });                      // what `relock info` reads
}

const std::vector<Target>& targets() {
  static const std::vector<Target> t = {
      {"text", {"reads.csv", "odo.csv", "scans.csv", "tags.csv", "tum", "relations"}, feed_text},
      {"ini", {"antennas.ini", "lidar.ini", "run.ini", "scenario.ini"}, feed_ini},
      {"carmen", {"flaser", "odom", "flaser+no_return", "odom+no_return"}, feed_carmen},
      {"map", {"yaml+pgm", "png", "pgm", "gridmap"}, feed_map},
      {"rawlog", {"read_recording", "summarize_rawlog"}, feed_rawlog},
  };
  return t;
}

std::string reader_of(const Target& target, const uint8_t* data, std::size_t size) {
  if (size == 0) return "(empty input)";
  return target.readers[data[0] % target.readers.size()];
}

}  // namespace relock::fuzz
