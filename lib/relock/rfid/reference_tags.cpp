#include "relock/rfid/reference_tags.h"

namespace relock::rfid {

ReferenceTags::ReferenceTags(const core::TagMap& tags) {
  for (const auto& t : tags.tags()) {
    roles_[t.epc] = t.role;
    if (t.role != core::TagRole::kReference) continue;
    index_[t.epc] = static_cast<int>(positions_.size());
    positions_.emplace_back(*t.x, *t.y, t.z.value_or(0.0));
    epcs_.push_back(t.epc);
  }
}

int ReferenceTags::index(const std::string& epc) const {
  const auto it = index_.find(epc);
  return it == index_.end() ? -1 : it->second;
}

void ReferenceTags::keep_reference_reads(const std::vector<core::RfidRead>& reads, std::vector<core::RfidRead>& out,
                                         std::size_t& unknown_epc, std::size_t& target) const {
  for (const auto& r : reads) {
    const auto role = roles_.find(r.epc);
    if (role == roles_.end())
      ++unknown_epc;
    else if (role->second != core::TagRole::kReference)
      ++target;
    else
      out.push_back(r);
  }
}

}  // namespace relock::rfid
