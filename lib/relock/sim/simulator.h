#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include "relock/sim/scenario.h"

namespace relock::sim {

/// What a simulation wrote, and a few figures about it.
struct SimulationOutput {
  std::string rawlog, ground_truth, tags, antennas, gridmap, map_png, scenario, preview;
  std::size_t odometry_samples = 0, scans = 0, rfid_reads = 0, tags_read = 0;
  double duration_s = 0.0, distance_m = 0.0;
};

/// Simulates the scenario and writes into `out_dir`: `<name>.rawlog`,
/// `<name>.gt.tum`, `<name>.tags.csv`, `<name>.antennas.ini`,
/// `<name>.gridmap.gz` (not when the world map's origin is not on whole
/// cells: MRPT's format would move it; `gridmap` is then empty),
/// `<name>.png` + `<name>.yaml` (the map),
/// `<name>.scenario.ini` (effective) and `<name>.preview.png`.
/// Deterministic: the same scenario and seed give byte-identical files.
/// `log` (may be empty) receives one line per phase.
SimulationOutput simulate(const Scenario& scenario, const std::string& out_dir,
                          const std::function<void(const std::string&)>& log = {});

}  // namespace relock::sim
