#include "test_util.h"

#include <sys/wait.h>

#include <unistd.h>

#include <array>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace relock::test {
namespace fs = std::filesystem;

const fs::path& temp_root() {
  static const fs::path root = [] {
    const fs::path r = fs::temp_directory_path() / ("relock_test_" + std::to_string(::getpid()));
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("relock_test_" + std::to_string(::getpid())), ec);
    });
    return r;
  }();
  return root;
}

std::string temp_dir(const std::string& name) {
  const fs::path dir = temp_root() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string write_text(const std::string& path, const std::string& text) {
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

int run(const std::string& command, std::string& output) {
  output.clear();
  FILE* p = ::popen((command + " 2>&1 </dev/null").c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) output.append(buf.data(), n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string rawlog_edit() {
#ifdef RELOCK_SANITIZER_PRELOAD
  return "env LD_PRELOAD='" RELOCK_SANITIZER_PRELOAD "' rawlog-edit";
#else
  return "rawlog-edit";
#endif
}

bool exists(const std::string& path) { return fs::exists(path); }

}  // namespace relock::test
