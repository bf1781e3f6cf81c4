#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <unordered_map>
#include <vector>

#include "relock/core/rfid_read.h"

namespace relock::core {

/// The RFID reads of a whole recording, kept while the trackers run: packed
/// (an EPC is stored once, a read is 40 bytes without a heap allocation of
/// its own) and in fixed-size blocks. Hundreds of thousands of small
/// long-lived EPC strings among the filters' short-lived allocations let the
/// heap fragment without bound (measured: 30 MB in use, 530 MB of heap
/// after an hour of recording); packed, they cannot.
class ReadLog {
 public:
  void append(const std::vector<RfidRead>& reads);
  std::size_t size() const { return reads_.size(); }
  bool empty() const { return reads_.empty(); }
  /// The reads as they were appended.
  std::vector<RfidRead> expand() const;

 private:
  struct Packed {
    double t, phase, freq;
    float rssi;
    std::uint32_t epc;
    std::int32_t antenna;
  };
  std::deque<Packed> reads_;
  std::vector<std::string> epcs_;
  std::unordered_map<std::string, std::uint32_t> index_;
};

}  // namespace relock::core
