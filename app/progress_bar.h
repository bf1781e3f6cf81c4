#pragma once

#include <chrono>
#include <string>

namespace relock::app {

/// A one-line progress bar on stderr: the stage, a bar, the rate and the
/// time left. Drawn only when stderr is a terminal and not quiet, at most
/// ten times a second; a log or a pipe never sees it.
class ProgressBar {
 public:
  explicit ProgressBar(bool quiet);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// `fraction` of `stage` done (NaN: unknown), `done` units of work so far:
  /// "s" are seconds of a recording (the rate reads "x real time").
  void update(const std::string& stage, double fraction, double done, const std::string& unit);
  /// Erases the bar, so that a message can be printed on a clean line.
  void clear();

 private:
  using Clock = std::chrono::steady_clock;
  bool enabled_;
  bool shown_ = false;
  std::string stage_;
  Clock::time_point stage_start_, last_draw_;
};

}  // namespace relock::app
