#pragma once

#include <memory>
#include <string>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/tag.h"
#include "relock/core/trajectory.h"
#include "relock/io/rawlog_reader.h"

namespace mrpt::maps {
class COccupancyGridMap2D;
}

namespace relock::test {

/// A simulated recording held in memory, to be edited (faults) and fed to
/// trackers: its events, ground truth, tags and antenna mounts, and the map
/// when there is one.
struct Recording {
  std::vector<io::RawlogEvent> events;
  core::Trajectory truth;
  core::TagMap tags;
  core::AntennaMounts mounts;
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;
};

/// `<base>.rawlog`, `.gt.tum`, `.tags.csv`, `.antennas.ini`, and `map` when given.
Recording load_recording(const std::string& base, const std::string& map = {});

/// Removes the RFID events strictly between t0 and t1 (a reader gone silent).
void drop_rfid_between(Recording& r, double t0, double t1);

/// A bundled recording (rawlogs/NAME, maps/NAME.gridmap.gz), loaded once per process.
const Recording& bundled_recording(const std::string& name);

}  // namespace relock::test
