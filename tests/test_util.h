#pragma once

#include <string>

namespace relock::test {

/// A fresh, empty directory for one test, removed at exit of the process.
std::string temp_dir(const std::string& name);

/// Writes text to a file (creating folders), returns the path.
std::string write_text(const std::string& path, const std::string& text);

/// Runs a shell command; returns its exit status and fills `output` with
/// stdout and stderr together.
int run(const std::string& command, std::string& output);

/// The command that starts MRPT's rawlog-edit. In a sanitized build
/// (RELOCK_SANITIZE) it preloads the sanitizer runtimes: rawlog-edit is not
/// instrumented, and the instrumented plugin it loads with `-p` needs them
/// to come first.
std::string rawlog_edit();

/// Whether the file exists.
bool exists(const std::string& path);

}  // namespace relock::test
