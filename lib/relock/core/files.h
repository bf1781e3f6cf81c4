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

/// Files built in a staging folder beside their targets (`<dir>/<name>.tmp/`)
/// and moved into `dir` only by commit(): the old `primary` (the file a user
/// or a later command takes as the result, e.g. the rawlog) is removed first
/// and the new one moved in last, so that a primary is never found beside
/// companions of another run, nor without its own. Gone, unless committed,
/// when the object is destroyed; a staging folder left by a killed process
/// is removed by the next one with the same target.
class StagedFiles {
 public:
  StagedFiles(std::string dir, std::string name, std::string primary);
  ~StagedFiles();
  StagedFiles(const StagedFiles&) = delete;
  StagedFiles& operator=(const StagedFiles&) = delete;

  /// Where to write `file` (a bare file name) until commit().
  std::string path(const std::string& file) const;
  /// Where `file` will be once committed.
  std::string target(const std::string& file) const;
  /// Moves every staged file into place, the primary last.
  void commit();

 private:
  std::string dir_, staging_, primary_;
  bool committed_ = false;
};

/// Throws relock::Error "path: cannot read (reason)" unless path is a readable
/// regular file: a FIFO, device or socket is refused before it is opened.
void require_readable_file(const std::string& path);

/// `path` without the endings in `suffixes`, removed in turn from the back
/// where present: ("a.rawlog.gz", {".gz", ".rawlog"}) gives "a".
std::string strip_suffixes(std::string path, std::initializer_list<const char*> suffixes);

/// `path` relative to `base_dir` unless it is empty or absolute (the paths
/// of an .ini file are relative to the file's folder).
std::string resolve_path(const std::string& path, const std::string& base_dir);

}  // namespace relock
