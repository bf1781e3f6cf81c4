// relock: the command line. Thin by design: it parses arguments and calls the library.
#include <tclap/ArgException.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <functional>
#include <map>

#include "commands.h"
#include "relock/core/error.h"
#include "relock/core/interrupt.h"

namespace {

struct Command {
  std::function<int(const relock::app::Args&)> run;
  const char* summary;
};

const std::map<std::string, Command>& commands() {
  static const std::map<std::string, Command> c = {
      {"export", {relock::app::export_command, "write a rawlog's odometry, scans and RFID reads as CSV files"}},
      {"import", {relock::app::import_command, "build a rawlog from CSV files (odometry, RFID reads, scans) or a CARMEN log"}},
      {"info", {relock::app::info_command, "summarize a rawlog (classes, sensors, rates, RFID, ground truth)"}},
      {"map", {relock::app::map_command, "build an occupancy grid from a mapping run (graph SLAM with loop closure, RBPF or ICP-SLAM)"}},
      {"run", {relock::app::run_command, "track a recording (odometry, lidar, RFID, ISAR-SAR, fused), localize and correct tags, score, report"}},
      {"tags", {relock::app::tags_command, "localize RFID tags from phase reads and a trajectory (relock, holographic, fingerprint)"}},
      {"simulate", {relock::app::simulate_command, "simulate a run (odometry, lidar, RFID phase) with ground truth"}},
  };
  return c;
}

void usage(std::FILE* out) {
  std::fprintf(out,
               "relock %s: robot tracking and RFID tag localization on MRPT\n\n"
               "usage: relock <command> [options]   (relock <command> --help for its options)\n\n"
               "commands:\n",
               RELOCK_VERSION);
  for (const auto& [name, c] : commands()) std::fprintf(out, "  %-10s %s\n", name.c_str(), c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  if (name == "--version") {
    std::printf("relock %s\n", RELOCK_VERSION);
    return 0;
  }
  const auto it = commands().find(name);
  if (it == commands().end()) {
    std::fprintf(stderr, "error: unknown command '%s' (see 'relock --help')\n", name.c_str());
    return 2;
  }
  relock::app::Args args{"relock " + name};
  for (int i = 2; i < argc; ++i) args.emplace_back(argv[i]);
  // SIGINT and SIGTERM only set a flag; the work loops see it and unwind,
  // removing their temporaries, to the catch below.
  relock::install_interrupt_handlers();
  try {
    return it->second.run(args);
  } catch (const relock::Interrupted& e) {
    std::fprintf(stderr, "error: interrupted\n");
    return 128 + e.signal_number();
  } catch (const TCLAP::ArgException& e) {
    std::fprintf(stderr, "error: %s (see 'relock %s --help')\n", e.error().c_str(), name.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::string msg = relock::concise_message(e);
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    // One printable line: a corrupt file's bytes (a garbage class name) can be in the message.
    for (auto& ch : msg)
      if (ch == '\n' || ch == '\t') ch = ' ';
      else if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) >= 0x7f) ch = '?';
    std::fprintf(stderr, "error: %s\n", msg.c_str());
    return 1;
  }
}
