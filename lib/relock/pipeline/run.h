#pragma once

#include <functional>
#include <string>
#include <vector>

#include "relock/pipeline/run_options.h"

namespace relock::pipeline {

/// Where a run is: its stage and how far into it, from a real position
/// (bytes of the recording read, tags done), never from a guess.
struct Progress {
  std::string stage;   // "tracking", "tags", "report"
  double fraction = 0.0;  // of the stage, [0, 1]; NaN when not known
  double done = 0.0;      // in `unit`: seconds of the recording, tags, ...
  std::string unit;       // "s" (of the recording) | "tags" | ""
};

struct RunCallbacks {
  std::function<void(const Progress&)> progress;
  std::function<void(const std::string&)> warning;    // one line each
};

/// One `relock run`: reads the recording once, feeds the enabled trackers
/// side by side, localizes the tags from each trajectory, scores everything
/// against the ground truth when there is one, and writes `out_dir`
/// (docs/FORMATS.md, "Outputs of relock run") completely or not at all.
void run(const RunOptions& options, const std::string& out_dir, const RunCallbacks& callbacks = {});

}  // namespace relock::pipeline
