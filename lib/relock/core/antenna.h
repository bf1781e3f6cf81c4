#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "relock/core/rfid_read.h"

namespace relock::core {

/// A reader antenna's mount on the robot: position in the robot frame
/// (metres), boresight heading relative to the robot's x axis, and the
/// half-power beam width (full angle).
struct AntennaMount {
  int port = 1;
  double x = 0.0, y = 0.0, z = 0.0;
  double yaw = 0.0;                       // radians
  double beam_width = 100.0 * M_PI / 180;  // radians
};

using AntennaMounts = std::vector<AntennaMount>;

/// The mount of a port, or nullptr.
const AntennaMount* find_antenna(const AntennaMounts& mounts, int port);

/// Throws relock::Error "<reads_source>: antenna port N is not in <mounts_source>"
/// for the first read from a port that `mounts` does not describe: its reads
/// could not be placed, and would be dropped without a word.
void require_known_ports(const std::vector<RfidRead>& reads, const AntennaMounts& mounts,
                         const std::string& reads_source, const std::string& mounts_source);

}  // namespace relock::core
