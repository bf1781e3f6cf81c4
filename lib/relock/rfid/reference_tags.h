#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"

namespace relock::rfid {

/// The reference tags of a tag map, numbered in the map's order, for the
/// RFID trackers that fit poses to them; and the sorting of incoming reads
/// by the role of their EPC.
class ReferenceTags {
 public:
  explicit ReferenceTags(const core::TagMap& tags);

  std::size_t size() const { return positions_.size(); }
  const std::vector<Eigen::Vector3d>& positions() const { return positions_; }
  const Eigen::Vector3d& position(std::size_t i) const { return positions_[i]; }
  const std::string& epc(std::size_t i) const { return epcs_[i]; }
  /// The number of a reference tag's EPC; -1 for any other EPC.
  int index(const std::string& epc) const;

  /// Appends the reads of reference tags to `out` and counts the others:
  /// EPCs in no tag list, and target tags.
  void keep_reference_reads(const std::vector<core::RfidRead>& reads, std::vector<core::RfidRead>& out,
                            std::size_t& unknown_epc, std::size_t& target) const;

 private:
  std::vector<Eigen::Vector3d> positions_;
  std::vector<std::string> epcs_;
  std::map<std::string, int> index_;
  std::map<std::string, core::TagRole> roles_;
};

}  // namespace relock::rfid
