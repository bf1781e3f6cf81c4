#include "relock/core/antenna.h"

#include <algorithm>

#include "relock/core/error.h"

namespace relock::core {

const AntennaMount* find_antenna(const AntennaMounts& mounts, int port) {
  const auto it = std::find_if(mounts.begin(), mounts.end(),
                               [&](const AntennaMount& a) { return a.port == port; });
  return it == mounts.end() ? nullptr : &*it;
}

void require_known_ports(const std::vector<RfidRead>& reads, const AntennaMounts& mounts,
                         const std::string& reads_source, const std::string& mounts_source) {
  for (const auto& r : reads)
    if (!find_antenna(mounts, r.antenna))
      throw Error(reads_source + ": antenna port " + std::to_string(r.antenna) + " is not in " + mounts_source);
}

}  // namespace relock::core
