#include "relock/core/read_log.h"

namespace relock::core {

void ReadLog::append(const std::vector<RfidRead>& reads) {
  for (const auto& r : reads) {
    auto [it, added] = index_.try_emplace(r.epc, static_cast<std::uint32_t>(epcs_.size()));
    if (added) epcs_.push_back(r.epc);
    reads_.push_back({r.t, r.phase, r.freq, static_cast<float>(r.rssi), it->second, r.antenna});
  }
}

std::vector<RfidRead> ReadLog::expand() const {
  std::vector<RfidRead> out;
  out.reserve(reads_.size());
  for (const auto& p : reads_) out.push_back({p.t, epcs_[p.epc], p.antenna, p.phase, p.rssi, p.freq});
  return out;
}

}  // namespace relock::core
