// Interrupted commands: a relock child process is stopped mid-way by SIGINT,
// SIGTERM or SIGKILL, and its target must then be absent or complete. The
// signal is sent when a progress marker shows the command at work (its
// staging folder, or its input file open), never after a sleep.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"

namespace {

#ifdef RELOCK_APP
namespace fs = std::filesystem;
const std::string kSource = RELOCK_SOURCE_DIR;

// A relock child with its stdout and stderr in `log`.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> argv;
    static std::string app = RELOCK_APP;
    argv.push_back(app.data());
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(app.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// Polls until `marker` holds or the child has exited; true when the marker
// was seen with the child still at work. `status` is set once it exited.
bool wait_for_marker(pid_t pid, const std::function<bool()>& marker, int& status, bool& exited) {
  exited = false;
  for (;;) {
    if (marker()) return true;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Whether the process has `file` open (it is reading it).
bool has_open(pid_t pid, const std::string& file) {
  std::error_code ec;
  const fs::path want = fs::canonical(file, ec);
  for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::error_code e2;
    if (fs::read_symlink(fd.path(), e2) == want) return true;
  }
  return false;
}

struct Outcome {
  bool marker_seen = false;
  int status = 0;
  std::string log;
};

// Starts `args`, sends `signal_number` once `marker` holds, waits for the end.
Outcome interrupt(const std::vector<std::string>& args, const std::function<bool(pid_t)>& marker, int signal_number,
                  const std::string& log) {
  Outcome o;
  const pid_t pid = spawn(args, log);
  bool exited = false;
  o.marker_seen = wait_for_marker(pid, [&] { return marker(pid); }, o.status, exited);
  if (!exited) {
    kill(pid, signal_number);
    waitpid(pid, &o.status, 0);
  }
  o.log = read_text(log);
  return o;
}

// After SIGINT or SIGTERM: either it finished (exit 0, target complete), or
// it says "error: interrupted" as its last line, exits 128 + the signal,
// and leaves neither the target nor a temporary.
void expect_clean_stop(const Outcome& o, int signal_number, const std::string& target, const std::string& temporary,
                       const std::function<bool()>& complete) {
  ASSERT_TRUE(WIFEXITED(o.status)) << "killed by the signal instead of stopping: " << o.log;
  if (WEXITSTATUS(o.status) == 0) {
    EXPECT_TRUE(complete()) << o.log;
    return;
  }
  EXPECT_EQ(WEXITSTATUS(o.status), 128 + signal_number) << o.log;
  EXPECT_NE(o.log.find("error: interrupted\n"), std::string::npos) << o.log;
  EXPECT_EQ(o.log.size() - o.log.rfind("error: interrupted\n"), std::string("error: interrupted\n").size()) << o.log;
  std::size_t error_lines = 0;
  std::istringstream lines(o.log);
  for (std::string line; std::getline(lines, line);) error_lines += line.rfind("error:", 0) == 0;
  EXPECT_EQ(error_lines, 1u) << o.log;
  EXPECT_FALSE(fs::exists(target)) << target;
  EXPECT_FALSE(fs::exists(temporary)) << temporary;
}

bool run_folder_complete(const std::string& dir) {
  if (!fs::exists(dir + "/summary.json") || !fs::exists(dir + "/report.md") || !fs::exists(dir + "/config.ini"))
    return false;
  std::ifstream f(dir + "/summary.json");
  const auto j = nlohmann::json::parse(f, nullptr, false);
  return !j.is_discarded() && j.contains("trackers") && j.contains("timing");
}

std::vector<std::string> run_args(const std::string& out) {
  return {"run", kSource + "/config/corridor_bench_run.ini", "--out", out, "-q", "--set",
          "trackers.enabled=odometry rfid"};
}

TEST(Interrupt, RunStoppedBySigintOrSigtermLeavesNoOutput) {
  const std::string d = relock::test::temp_dir("interrupt_run");
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig);
    const std::string out = d + "/out" + std::to_string(sig);
    // The staged folder appears before the recording is read.
    const Outcome o = interrupt(run_args(out), [&](pid_t) { return fs::exists(out + ".tmp"); }, sig, d + "/log");
    EXPECT_TRUE(o.marker_seen) << o.log;
    expect_clean_stop(o, sig, out, out + ".tmp", [&] { return run_folder_complete(out); });
  }
}

TEST(Interrupt, RunKilledLeavesOnlyATemporaryThatTheNextRunReplaces) {
  const std::string d = relock::test::temp_dir("interrupt_kill");
  const std::string out = d + "/out";
  const Outcome o = interrupt(run_args(out), [&](pid_t) { return fs::exists(out + ".tmp"); }, SIGKILL, d + "/log");
  ASSERT_TRUE(o.marker_seen) << o.log;
  ASSERT_TRUE(WIFSIGNALED(o.status) || WEXITSTATUS(o.status) == 0) << o.log;
  if (WIFSIGNALED(o.status)) {
    EXPECT_EQ(WTERMSIG(o.status), SIGKILL);
    // No folder under the target's name: only `<target>.tmp`, which no
    // reader takes for a result.
    EXPECT_FALSE(fs::exists(out));
  }
  std::string log;
  ASSERT_EQ(relock::test::run(std::string(RELOCK_APP) + " run " + kSource +
                                  "/config/corridor_bench_run.ini -q --set 'trackers.enabled=odometry' --out " + out,
                              log),
            0)
      << log;
  EXPECT_TRUE(run_folder_complete(out));
  EXPECT_FALSE(fs::exists(out + ".tmp")) << "the next run removes what the killed one left";
}

TEST(Interrupt, SimulateStoppedLeavesNoRawlog) {
  const std::string d = relock::test::temp_dir("interrupt_sim");
  for (int sig : {SIGINT, SIGTERM, SIGKILL}) {
    SCOPED_TRACE(sig);
    const std::string out = d + "/sim" + std::to_string(sig);
    const std::string rawlog = out + "/corridor_bench.rawlog", staging = out + "/corridor_bench.tmp";
    const Outcome o = interrupt({"simulate", kSource + "/config/corridor_bench.ini", "--out", out, "-q"},
                                [&](pid_t) { return fs::exists(staging); }, sig, d + "/log");
    EXPECT_TRUE(o.marker_seen) << o.log;
    const auto complete = [&] { return fs::exists(rawlog) && fs::exists(out + "/corridor_bench.gt.tum"); };
    if (sig == SIGKILL) {
      EXPECT_TRUE(!fs::exists(rawlog) || complete());
    } else {
      expect_clean_stop(o, sig, rawlog, staging, complete);
      EXPECT_FALSE(fs::exists(out + "/corridor_bench.gt.tum")) << "no companion without its rawlog";
    }
  }
}

TEST(Interrupt, MapStoppedLeavesNoGrid) {
  const std::string d = relock::test::temp_dir("interrupt_map");
  for (int sig : {SIGINT, SIGKILL}) {
    SCOPED_TRACE(sig);
    const std::string grid = d + "/m" + std::to_string(sig) + ".gridmap.gz", staging = d + "/m" + std::to_string(sig) + ".tmp";
    const Outcome o = interrupt({"map", kSource + "/rawlogs/lab_desks.rawlog", "--out", grid},
                                [&](pid_t) { return fs::exists(staging); }, sig, d + "/log");
    EXPECT_TRUE(o.marker_seen) << o.log;
    const auto complete = [&] { return fs::exists(grid) && fs::exists(d + "/m" + std::to_string(sig) + ".yaml"); };
    if (sig == SIGKILL)
      EXPECT_TRUE(!fs::exists(grid) || complete());
    else
      expect_clean_stop(o, sig, grid, staging, complete);
  }
}

TEST(Interrupt, ImportAndTagsStoppedLeaveNoFile) {
  const std::string d = relock::test::temp_dir("interrupt_csv");
  std::string log;
  ASSERT_EQ(relock::test::run(std::string(RELOCK_APP) + " export " + kSource + "/rawlogs/lab_desks.rawlog --out " + d, log), 0)
      << log;
  for (int sig : {SIGINT, SIGKILL}) {
    SCOPED_TRACE(sig);
    const std::string rawlog = d + "/back" + std::to_string(sig) + ".rawlog";
    // The rawlog being written is `<target>.tmp`.
    const Outcome o = interrupt({"import", "--odometry", d + "/odo.csv", "--reads", d + "/reads.csv", "--scans",
                                 d + "/scans.csv", "--out", rawlog},
                                [&](pid_t) { return fs::exists(rawlog + ".tmp"); }, sig, d + "/log");
    EXPECT_TRUE(o.marker_seen) << o.log;
    if (sig == SIGKILL) {
      EXPECT_FALSE(fs::exists(rawlog)) << o.log;
    } else {
      expect_clean_stop(o, sig, rawlog, rawlog + ".tmp", [&] { return relock::test::run(std::string(RELOCK_APP) + " info " + rawlog, log) == 0; });
    }
  }
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig);
    const std::string est = d + "/est" + std::to_string(sig) + ".csv";
    // At work once it has the reads file open.
    const Outcome o = interrupt({"tags", "--reads", d + "/reads.csv", "--trajectory", kSource + "/rawlogs/lab_desks.gt.tum",
                                 "--tags", kSource + "/rawlogs/lab_desks.tags.csv", "--antennas",
                                 kSource + "/rawlogs/lab_desks.antennas.ini", "--out", est},
                                [&](pid_t pid) { return has_open(pid, d + "/reads.csv"); }, sig, d + "/log");
    expect_clean_stop(o, sig, est, est + ".tmp", [&] { return read_text(est).find("epc") != std::string::npos; });
  }
}
#endif

}  // namespace
