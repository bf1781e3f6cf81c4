#include "relock/core/files.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <utility>

#include "relock/core/error.h"

namespace relock {

void require_readable_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw Error(path + ": is a directory, not a file");
  // Opening a FIFO without a writer would block for ever; a device may never end.
  if (!std::filesystem::is_regular_file(path, ec))
    throw Error(path + ": not a regular file (a FIFO, a device or a socket)");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open (" + std::strerror(errno) + ")");
}

namespace {

// A fresh, empty staging folder at `path` (a leftover of a killed run removed).
void make_fresh_staging(const std::string& path, const std::string& failure) {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
  std::filesystem::create_directories(path, ec);
  if (ec) throw Error(failure + " (" + ec.message() + ")");
}

// An output replaces an older file of the same name, never a device, FIFO or
// socket (as root, renaming over /dev/full would replace the device).
void require_replaceable(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::symlink_status(path, ec);
  if (ec || st.type() == std::filesystem::file_type::not_found) return;
  if (st.type() != std::filesystem::file_type::regular)
    throw Error(path + ": exists and is not a regular file; outputs replace only regular files");
}

}  // namespace

StagedFolder::StagedFolder(std::string target, std::string marker) : target_(std::move(target)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (target_.empty()) throw Error("the output folder is not given");
  while (target_.size() > 1 && target_.back() == '/') target_.pop_back();
  if (fs::exists(target_, ec)) {
    if (!fs::is_directory(target_, ec)) throw Error(target_ + ": exists and is not a folder");
    if (!fs::is_empty(target_, ec) && !fs::exists(fs::path(target_) / marker, ec))
      throw Error(target_ + ": a folder that is not an output of relock (no " + marker +
                  "): it would be replaced; choose another output folder");
  }
  staging_ = target_ + ".tmp";
  make_fresh_staging(staging_, target_ + ": cannot write the output folder");
}

StagedFolder::~StagedFolder() {
  std::error_code ec;
  if (!committed_) std::filesystem::remove_all(staging_, ec);
}

void StagedFolder::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::remove_all(target_, ec);
  if (ec) throw Error(target_ + ": cannot replace (" + ec.message() + ")");
  fs::rename(staging_, target_, ec);
  if (ec) throw Error(target_ + ": cannot move the finished output into place (" + ec.message() + ")");
  committed_ = true;
}

StagedFiles::StagedFiles(std::string dir, std::string name, std::string primary)
    : dir_(dir.empty() ? "." : std::move(dir)), primary_(std::move(primary)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) throw Error(dir_ + ": exists and is not a folder");
  require_replaceable(target(primary_));
  staging_ = (fs::path(dir_) / (name + ".tmp")).string();
  make_fresh_staging(staging_, target(primary_) + ": cannot write");
}

StagedFiles::~StagedFiles() {
  std::error_code ec;
  if (!committed_) std::filesystem::remove_all(staging_, ec);
}

std::string StagedFiles::path(const std::string& file) const { return (std::filesystem::path(staging_) / file).string(); }
std::string StagedFiles::target(const std::string& file) const { return (std::filesystem::path(dir_) / file).string(); }

void StagedFiles::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto move_in = [&](const std::string& file) {
    require_replaceable(target(file));
    fs::rename(path(file), target(file), ec);
    if (ec) throw Error(target(file) + ": cannot move the finished output into place (" + ec.message() + ")");
  };
  require_replaceable(target(primary_));
  fs::remove(target(primary_), ec);
  if (ec) throw Error(target(primary_) + ": cannot replace (" + ec.message() + ")");
  for (const auto& entry : fs::directory_iterator(staging_)) {
    const std::string file = entry.path().filename().string();
    if (file != primary_) move_in(file);
  }
  if (fs::exists(path(primary_))) move_in(primary_);
  committed_ = true;
  fs::remove_all(staging_, ec);
}

void write_file_atomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  require_replaceable(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const fs::path tmp = target.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path + ": cannot write (" + std::strerror(errno) + ")");
    out.precision(9);
    try {
      write(out);
    } catch (...) {
      out.close();
      fs::remove(tmp);
      throw;
    }
    out.flush();
    if (!out) {
      out.close();
      fs::remove(tmp);
      throw Error(path + ": write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp);
    throw Error(path + ": cannot replace (" + ec.message() + ")");
  }
}

std::string strip_suffixes(std::string path, std::initializer_list<const char*> suffixes) {
  for (const char* ext : suffixes) {
    const std::size_t n = std::strlen(ext);
    if (path.size() > n && path.compare(path.size() - n, std::string::npos, ext) == 0) path.erase(path.size() - n);
  }
  return path;
}

std::string resolve_path(const std::string& path, const std::string& base_dir) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(base_dir) / path).lexically_normal().string();
}

}  // namespace relock
