#include <mrpt/config/CConfigFileMemory.h>

#include <cstdio>
#include <filesystem>

#include "cli.h"
#include "commands.h"
#include "relock/core/error.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/carmen.h"
#include "relock/io/csv_recording.h"
#include "relock/io/odometry_csv.h"
#include "relock/io/reads_csv.h"

namespace relock::app {

namespace {

// `--motion key=value` options as the [motion_model] section.
io::MotionModelOptions motion_model_from(const std::vector<std::string>& settings) {
  mrpt::config::CConfigFileMemory cfg;
  for (const auto& kv : settings) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--motion '" + kv + "': expected key=value");
    cfg.write("motion_model", kv.substr(0, eq), kv.substr(eq + 1));
  }
  io::MotionModelOptions m;
  core::IniSection section("motion_model");
  m.bind(section);
  section.load(cfg, "--motion");
  m.validate("--motion");
  return m;
}

}  // namespace

int import_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Builds a rawlog from CSV files (docs/FORMATS.md): wheel odometry (absolute poses t,x,y,theta "
      "or wheel increments t,d_left,d_right), RFID phase reads, optional 2D lidar scans, and the "
      "antenna mounts, merged in time order; or from a CARMEN log (--carmen). The rawlog appears only "
      "when complete, with a note of what the import did (shown by 'relock info').",
      ' ', RELOCK_VERSION);
  TCLAP::ValueArg<std::string> odo("", "odometry",
                                   "odometry CSV; with --carmen, where the odometry comes from: flaser (the laser "
                                   "lines' odometry pose, default) or odom (the ODOM lines)",
                                   false, "", "odo.csv|flaser|odom", cmd);
  TCLAP::ValueArg<std::string> reads("", "reads", "RFID reads CSV", false, "", "reads.csv", cmd);
  TCLAP::ValueArg<std::string> carmen("", "carmen", "a CARMEN log (.clf or .clf.gz: FLASER, ROBOTLASER1, ODOM) instead of the CSV files; "
                                      "keeps its timestamps", false, "", "log.clf", cmd);
  TCLAP::ValueArg<double> no_return("", "no-return",
                                    "with --carmen: ranges at or above this mean no return (default 0: from the log's "
                                    "ROBOTLASER1 or PARAM lines, or the one maximum value its readings repeat)",
                                    false, 0.0, "m", cmd);
  TCLAP::ValueArg<double> window("", "reorder-window",
                                 "with --carmen: stamps going back by up to this are put in order; further is an error",
                                 false, io::CarmenOptions{}.reorder_window_s, "s", cmd);
  TCLAP::MultiArg<std::string> motion("", "motion",
                                      "the odometry noise written into each action ([motion_model] key, "
                                      "docs/FORMATS.md), e.g. --motion a1=0.1 --motion model=thrun",
                                      false, "key=value", cmd);
  TCLAP::ValueArg<std::string> scans("", "scans", "2D lidar scans CSV", false, "", "scans.csv", cmd);
  TCLAP::ValueArg<std::string> antennas("", "antennas", "antenna mounts, stored in every RFID report", false, "",
                                        "antennas.ini", cmd);
  TCLAP::ValueArg<std::string> lidar("", "lidar", "the lidar mount ([lidar] x, y, z, yaw_deg); default at the robot origin",
                                     false, "", "lidar.ini", cmd);
  TCLAP::ValueArg<double> wheel_base("", "wheel-base", "wheel base in metres, for wheel-increment odometry", false,
                                     0.0, "m", cmd);
  TCLAP::SwitchArg actions("", "actions-observations",
                           "write the actions-observations format, one action + sensory frame per observation frame "
                           "(default: observations-only)", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the rawlog to write", true, "", "recording.rawlog", cmd);
  if (!parse(cmd, args)) return 0;

  io::ActionOptions action_options;
  action_options.motion = motion_model_from(motion.getValue());
  action_options.one_step_per_frame = true;
  io::CsvRecording rec;
  std::string note;
  io::CarmenReport report;
  if (carmen.isSet()) {
    if (reads.isSet() || scans.isSet()) throw Error("--carmen replaces --reads and --scans");
    io::CarmenOptions co;
    if (odo.isSet()) co.odometry = odo.getValue();
    co.no_return_m = no_return.getValue();
    co.reorder_window_s = window.getValue();
    rec = io::read_carmen(carmen.getValue(), co, &report);
    note = report.ini();
  } else {
    if (!odo.isSet() || !reads.isSet()) throw Error("import needs --odometry and --reads (or --carmen)");
    if (no_return.isSet() || window.isSet()) throw Error("--no-return and --reorder-window go with --carmen");
    rec.odometry = io::read_odometry_csv(odo.getValue(), wheel_base.getValue());
    rec.reads = io::read_reads_csv(reads.getValue());
    note = "[import]\nsource = " + odo.getValue() + " " + reads.getValue() + "\n";
  }
  if (scans.isSet()) rec.scans = io::read_scans_csv(scans.getValue());
  if (antennas.isSet()) rec.antennas = io::read_antennas_ini(antennas.getValue());
  if (lidar.isSet()) rec.lidar = io::read_lidar_ini(lidar.getValue());
  if (!rec.antennas.empty()) core::require_known_ports(rec.reads, rec.antennas, reads.getValue(), antennas.getValue());
  const auto format = actions.getValue() ? io::RawlogFormat::kActionsObservations : io::RawlogFormat::kObservationsOnly;
  const auto written = io::write_rawlog(rec, out.getValue(), format, 0.05, 1, action_options, note);
  std::printf("wrote %s: %zu odometry samples, %zu scans, %zu RFID reads\n", out.getValue().c_str(),
              rec.odometry.size(), rec.scans.size(), rec.reads.size());
  if (carmen.isSet()) {
    std::printf("no return          : %.2f m (from %s), %zu readings dropped\n", report.no_return_m,
                report.no_return_from.c_str(), report.no_return_readings);
    std::printf("stamps reordered   : %zu scans, %zu odometry (largest step back %.3f s), %zu repeated stamps dropped\n",
                report.scans_reordered, report.odometry_reordered, report.largest_step_back_s, report.duplicate_stamps);
    if (report.scans_reordered + report.odometry_reordered > 0)
      std::fprintf(stderr, "warning: %s: %zu stamps went back (up to %.3f s) and were put in order\n",
                   carmen.getValue().c_str(), report.scans_reordered + report.odometry_reordered,
                   report.largest_step_back_s);
  }
  if (format == io::RawlogFormat::kActionsObservations)
    std::printf("actions            : %zu (%zu odometry samples merged into the next scan's step, %zu interpolated "
                "at scan times), motion model %s\n",
                written.actions, written.steps_merged, written.odometry_interpolated,
                action_options.motion.model.c_str());
  return 0;
}

int export_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Writes the odometry (odo.csv, absolute poses), RFID reads (reads.csv), lidar scans (scans.csv + "
      "lidar.ini) and antenna mounts (antennas.ini) of a rawlog as the CSV files that 'relock import' "
      "reads.",
      ' ', RELOCK_VERSION);
  TCLAP::UnlabeledValueArg<std::string> file("rawlog", "the rawlog to export", true, "", "FILE.rawlog", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the folder to write into", true, "", "DIR", cmd);
  if (!parse(cmd, args)) return 0;
  const io::CsvRecording rec = io::read_recording(file.getValue());
  io::write_csv_files(rec, out.getValue());
  std::printf("wrote %s: %zu odometry samples, %zu scans, %zu RFID reads\n", out.getValue().c_str(),
              rec.odometry.size(), rec.scans.size(), rec.reads.size());
  return 0;
}

}  // namespace relock::app
