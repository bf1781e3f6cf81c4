#pragma once

#include <memory>
#include <string>

namespace mrpt::config {
class CConfigFileBase;
}

namespace relock::core {

/// Parses the `.ini` file at `path` (MRPT's syntax, with its `${var}`,
/// `$env{...}` and `$eval{...}` expansions); throws relock::Error naming the
/// file when it cannot be read or parsed.
std::unique_ptr<mrpt::config::CConfigFileBase> read_ini_file(const std::string& path);

}  // namespace relock::core
