#include <unistd.h>

#include <cstdio>

#include "cli.h"
#include "commands.h"
#include "relock/pipeline/run.h"

namespace relock::app {

int run_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Runs the trackers side by side over a recording (odometry-only, lidar-only and RFID-only; "
      "[trackers] enabled), "
      "localizes the tags from each trajectory, scores everything against the ground truth when there is one, "
      "and writes summary.json, metrics.csv, trajectories/*.tum, tags_<tracker>.csv, images/, config.ini and "
      "report.md into --out (docs/FORMATS.md).",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("config", "the run configuration (.ini)", true, "", "CONFIG.ini", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the folder to write (replaced when complete)", false, "relock_out", "DIR", cmd);
  TCLAP::MultiArg<std::string> set("", "set", "override a key, e.g. --set filter.particles=1000", false, "Section.key=value", cmd);
  TCLAP::ValueArg<unsigned> seed("", "seed", "seed of the filters' random draws (default: [filter] seed)", false, 1, "N", cmd);
  if (!parse(cmd, args)) return 0;
  std::vector<std::string> overrides = set.getValue();
  if (seed.isSet()) overrides.push_back("filter.seed=" + std::to_string(seed.getValue()));
  const auto options = pipeline::RunOptions::load(file.getValue(), overrides);
  const bool tty = isatty(fileno(stdout));
  pipeline::RunCallbacks cb;
  cb.progress = [&](double f) {
    if (tty) std::printf("\rrun: %3.0f %%", 100 * f), std::fflush(stdout);
  };
  cb.warning = [&](const std::string& w) { std::fprintf(stderr, "%swarning: %s\n", tty ? "\n" : "", w.c_str()); };
  pipeline::run(options, out.getValue(), cb);
  if (tty) std::printf("\n");
  std::printf("wrote %s (summary.json, metrics.csv, trajectories/)\n", out.getValue().c_str());
  return 0;
}

}  // namespace relock::app
