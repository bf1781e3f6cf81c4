#include <cstdio>

#include "cli.h"
#include "commands.h"
#include "progress_bar.h"
#include "relock/pipeline/run.h"

namespace relock::app {

int run_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Runs the trackers side by side over a recording (odometry-only, lidar-only, RFID-only, ISAR-SAR and fused; "
      "[trackers] enabled), localizes the tags from each trajectory, corrects their drift with the reference "
      "tags, scores everything against the ground truth when there is one, and writes summary.json, "
      "metrics.csv, trajectories/*.tum, tags_<tracker>.csv, images/, config.ini and report.md into --out "
      "(docs/FORMATS.md). The folder appears only when complete. On a terminal, a progress bar on stderr.",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("config", "the run configuration (.ini)", true, "", "CONFIG.ini", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the folder to write (replaced when complete)", false, "relock_out", "DIR", cmd);
  TCLAP::MultiArg<std::string> set("", "set", "override a key, e.g. --set filter.particles=1000", false, "Section.key=value", cmd);
  TCLAP::SwitchArg quiet("q", "quiet", "no progress bar and no closing line (warnings and errors still go to stderr)", cmd);
  TCLAP::ValueArg<std::string> seed("", "seed", "seed of the filters' random draws (default: [filter] seed)", false, "", "N", cmd);
  if (!parse(cmd, args)) return 0;
  std::vector<std::string> overrides = set.getValue();
  if (seed.isSet()) overrides.push_back("filter.seed=" + seed.getValue());
  const auto options = pipeline::RunOptions::load(file.getValue(), overrides);
  ProgressBar bar(quiet.getValue());
  pipeline::RunCallbacks cb;
  cb.progress = [&](const pipeline::Progress& p) { bar.update(p.stage, p.fraction, p.done, p.unit); };
  cb.warning = [&](const std::string& w) {
    bar.clear();
    std::fprintf(stderr, "warning: %s\n", w.c_str());
  };
  pipeline::run(options, out.getValue(), cb);
  bar.clear();
  if (!quiet.getValue()) std::printf("wrote %s (report.md, summary.json, metrics.csv, trajectories/, images/)\n", out.getValue().c_str());
  return 0;
}

}  // namespace relock::app
