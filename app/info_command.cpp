#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli.h"
#include "commands.h"
#include "relock/io/rawlog_info.h"

namespace relock::app {

int info_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Summarizes a rawlog: duration, entries per observation class and sensor label, odometry "
      "distance, lidar scan rate / rays / field of view, RFID reads per antenna, distinct EPCs, "
      "and whether ground truth (<name>.gt.tum) lies beside it. Reads both rawlog formats, plain "
      "or gzip-compressed.",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("rawlog", "the rawlog to inspect", true, "", "FILE.rawlog", cmd);
  if (!parse(cmd, args)) return 0;

  const io::RawlogInfo in = io::summarize_rawlog(file.getValue());
  const auto& st = in.stats;
  std::printf("file                 : %s (%.1f KiB)\n", in.path.c_str(), in.file_bytes / 1024.0);
  std::printf("format               : %s, %zu entries\n", st.format().c_str(), st.entries);
  if (st.has_time)
    std::printf("time                 : %.6f .. %.6f (duration %.3f s)\n", st.first_time, st.last_time,
                in.duration_s);
  else
    std::printf("time                 : no timestamps\n");
  std::printf("objects by class     :\n");
  for (const auto& [cls, n] : st.per_class)
    std::printf("  %-34s %8zu%s\n", cls.c_str(), n, st.skipped.count(cls) ? "  (not used by relock)" : "");
  std::printf("observations by label:\n");
  for (const auto& [label, n] : st.per_label)
    std::printf("  %-34s %8zu\n", label.empty() ? "(no label)" : label.c_str(), n);
  std::printf("odometry             : %zu samples, %.3f m travelled\n", in.odometry_samples,
              in.odometry_distance_m);
  if (in.scans)
    std::printf("lidar                : %zu scans, %.2f Hz, %zu rays, %.1f deg field of view, max range %.2f m\n",
                in.scans, in.scan_rate_hz, in.scan_rays, in.scan_fov_deg, in.scan_max_range_m);
  else
    std::printf("lidar                : none\n");
  if (in.rfid_reads) {
    std::printf("rfid                 : %zu reads in %zu observations, %zu distinct EPCs, %zu frequencies, %zu antenna mounts\n",
                in.rfid_reads, in.rfid_observations, in.distinct_epcs, in.distinct_frequencies,
                in.antenna_mounts);
    for (const auto& [port, n] : in.reads_per_antenna)
      std::printf("  antenna port %-21d %8zu reads\n", port, n);
  } else {
    std::printf("rfid                 : none\n");
  }
  if (st.unpaired_sensory_frames)
    std::printf("note                 : %zu sensory frames without a preceding action (read; MRPT's "
                "tools skip them)\n",
                st.unpaired_sensory_frames);
  if (st.untimed_events)
    std::printf("note                 : %zu events without a timestamp (given their neighbour's)\n",
                st.untimed_events);
  if (st.time_regressions)
    std::printf("warning              : %zu events older than the previous one of their sensor\n",
                st.time_regressions);
  for (const auto& note : st.notes) {
    // What `relock import` found and did (no-return value, stamps reordered, steps merged, motion model).
    std::printf("import note          :\n");
    std::istringstream lines(note);
    for (std::string line; std::getline(lines, line);)
      if (!line.empty() && line[0] != '#') std::printf("  %s\n", line.c_str());
  }
  std::printf("ground truth         : %s\n", in.ground_truth.empty() ? "none" : in.ground_truth.c_str());
  return 0;
}

}  // namespace relock::app
