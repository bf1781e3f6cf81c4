#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "cli.h"
#include "commands.h"
#include "relock/core/error.h"
#include "relock/eval/statistics.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/reads_csv.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/rfid/tag_localization.h"

namespace relock::app {

int tags_command(const Args& args) {
  TCLAP::CmdLine cmd(
      "Localizes RFID tags from their phase reads and the robot trajectory: Phase ReLock (unwrapping + "
      "non-linear fit, the default), the holographic / SAR grid search, or phase fingerprinting against the "
      "reference tags (which needs no trajectory). Writes one row per tag: estimate, truth and error where "
      "tags.csv has it, status (located | unreliable | not_located:<reason>).",
      ' ', RELOCK_VERSION);
  TCLAP::ValueArg<std::string> reads("", "reads", "RFID reads", true, "", "reads.csv", cmd);
  TCLAP::ValueArg<std::string> traj("", "trajectory", "robot trajectory (TUM); the antenna positions follow from it",
                                    true, "", "traj.tum", cmd);
  TCLAP::ValueArg<std::string> tags("", "tags", "tags: reference positions, target truth and heights", true, "",
                                    "tags.csv", cmd);
  TCLAP::ValueArg<std::string> antennas("", "antennas", "antenna mounts (default: one antenna at the robot origin "
                                        "facing left, 100 deg beam)", false, "", "antennas.ini", cmd);
  std::vector<std::string> methods{"relock", "holographic", "fingerprint"};
  TCLAP::ValuesConstraint<std::string> allowed(methods);
  TCLAP::ValueArg<std::string> method("", "method", "localization method", false, "relock", &allowed, cmd);
  TCLAP::ValueArg<double> spacing("", "grid", "holographic: cell spacing in m", false, 0.01, "m", cmd);
  TCLAP::ValueArg<std::string> out("", "out", "the estimates (CSV)", true, "", "estimates.csv", cmd);
  if (!parse(cmd, args)) return 0;
  if (!(spacing.getValue() > 0.0)) throw Error("--grid must be a positive cell spacing (is " + std::to_string(spacing.getValue()) + ")");

  rfid::TagLocalizationOptions o;
  o.method = rfid::parse_tag_method(method.getValue());
  o.holographic.spacing = spacing.getValue();
  const auto r = io::read_reads_csv(reads.getValue());
  if (r.empty()) throw Error(reads.getValue() + ": no reads: nothing to localize");
  const auto t = io::read_tum(traj.getValue());
  const auto tm = io::read_tags_csv(tags.getValue());
  core::AntennaMounts mounts{core::AntennaMount{1, 0, 0, 0, M_PI / 2, 100 * M_PI / 180}};
  if (antennas.isSet()) mounts = io::read_antennas_ini(antennas.getValue());
  core::require_known_ports(r, mounts, reads.getValue(),
                            antennas.isSet() ? antennas.getValue() : "the default mount (port 1; give --antennas)");
  const bool tty = isatty(fileno(stdout));
  const auto results = rfid::locate_tags(r, t, mounts, tm, o, [&](std::size_t done, std::size_t total) {
    if (tty) std::printf("\rtags: %zu / %zu", done, total), std::fflush(stdout);
  });
  if (tty) std::printf("\n");
  const auto rows = rfid::result_rows(results);
  io::write_tag_results(out.getValue(), rows);
  std::size_t located = 0, unreliable = 0, with_error = 0;
  std::vector<double> errors;
  for (const auto& row : rows) {
    located += row.status == "located";
    unreliable += row.status == "unreliable";
    if (row.error && row.status == "located" && row.role == "target") errors.push_back(*row.error);
  }
  with_error = errors.size();
  std::printf("wrote %s: %zu tags, %zu located, %zu unreliable, %zu not located", out.getValue().c_str(), rows.size(),
              located, unreliable, rows.size() - located - unreliable);
  if (with_error) std::printf("; located targets: median error %.3f m over %zu", eval::percentile(errors, 0.5), with_error);
  std::vector<double> seconds;
  for (const auto& res : results) seconds.push_back(res.seconds);
  if (!seconds.empty()) std::printf("; %.2f ms per tag (median)", 1e3 * eval::percentile(seconds, 0.5));
  std::printf("\n");
  return 0;
}

}  // namespace relock::app
