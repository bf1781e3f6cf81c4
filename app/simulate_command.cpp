#include <cstdio>

#include "cli.h"
#include "commands.h"
#include "relock/sim/scenario.h"
#include "relock/sim/simulator.h"

namespace relock::app {

int simulate_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Simulates a run of an RFID-equipped robot from a scenario file: the room or map, the tags, the path, "
      "noisy wheel odometry, 2D lidar (with walking people) and RFID phase reads with multipath. Writes the "
      "rawlog, the ground truth (<name>.gt.tum), the tags, the antenna mounts, the map, the effective scenario "
      "and a preview picture into --out. The same scenario and seed give byte-identical files.",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("scenario", "the scenario (.ini)", true, "", "SCENARIO.ini", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the folder to write into", true, "", "DIR", cmd);
  TCLAP::ValueArg<std::string> seed("", "seed", "seed of every random draw (default: [scenario] seed)", false, "", "N", cmd);
  TCLAP::MultiArg<std::string> set("", "set", "override a key, e.g. --set path.speed=0.2", false, "Section.key=value", cmd);
  TCLAP::SwitchArg quiet("q", "quiet", "print nothing but errors", cmd);
  if (!parse(cmd, args)) return 0;
  std::vector<std::string> overrides = set.getValue();
  if (seed.isSet()) overrides.push_back("scenario.seed=" + seed.getValue());
  const sim::Scenario scenario = sim::Scenario::load(file.getValue(), overrides);
  const auto log = [&](const std::string& m) {
    if (!quiet.getValue()) std::printf("simulate: %s\n", m.c_str()), std::fflush(stdout);
  };
  const sim::SimulationOutput o = sim::simulate(scenario, out.getValue(), log);
  if (!quiet.getValue())
    std::printf("wrote %s: %.1f s, %.2f m, %zu odometry samples, %zu scans, %zu RFID reads of %zu tags\n",
                o.rawlog.c_str(), o.duration_s, o.distance_m, o.odometry_samples, o.scans, o.rfid_reads, o.tags_read);
  return 0;
}

}  // namespace relock::app
