#pragma once

#include <functional>
#include <initializer_list>
#include <ostream>
#include <string>

namespace relock {

/// Writes a file completely or not at all: `write` fills a temporary file
/// beside `path`, which replaces `path` only if every write succeeded.
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write);

/// An output folder built beside its target (`<target>.tmp`) and moved into
/// place only by commit(), so that an output folder is either complete or
/// absent. Refuses, before any work, a target it cannot write or that it
/// must not replace: a file, or a non-empty folder without `marker` (the
/// file every output of the command has). Gone, unless committed, when the
/// object is destroyed (an exception unwinding the command).
class StagedFolder {
 public:
  StagedFolder(std::string target, std::string marker);
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  /// The folder to write into.
  const std::string& path() const { return staging_; }
  /// Replaces the target with the staged folder.
  void commit();

 private:
  std::string target_, staging_;
  bool committed_ = false;
};

/// Throws relock::Error "path: cannot read (reason)" unless path is a readable regular file.
void require_readable_file(const std::string& path);

/// `path` without the endings in `suffixes`, removed in turn from the back
/// where present: ("a.rawlog.gz", {".gz", ".rawlog"}) gives "a".
std::string strip_suffixes(std::string path, std::initializer_list<const char*> suffixes);

/// `path` relative to `base_dir` unless it is empty or absolute (the paths
/// of an .ini file are relative to the file's folder).
std::string resolve_path(const std::string& path, const std::string& base_dir);

}  // namespace relock
