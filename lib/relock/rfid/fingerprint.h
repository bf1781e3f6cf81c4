#pragma once

#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "relock/core/tag.h"
#include "relock/rfid/tag_estimate.h"
#include "relock/rfid/tag_reads.h"
#include "relock/rfid/unwrap.h"

namespace relock::rfid {

struct FingerprintOptions {
  double g = 0.5;              // s, the time frame a profile averages over
  std::size_t k = 2;           // nearest reference tags
  double v = 1;              // weight exponent: w = 1 / distance^v
  std::size_t min_common = 8;  // frames a reference must share with the target
  std::size_t max_shift = 200; // frames the profiles may be shifted to align
  double max_rms = 0.8;        // rad; a worse-aligned reference has another phase history
  bool bracket = true;         // the nearest references before and after the target first
  std::size_t min_reads = 20;
  double min_aperture = 0.05;  // m; antenna positions spanning less: not located
  SegmentationOptions segmentation;
};

/// A tag's phase fingerprint: per link (antenna port, channel) and time
/// frame, the mean unwrapped phase (weighted by the samples' weights)
/// relative to the link's lowest frame.
struct PhaseProfile {
  std::map<std::pair<std::pair<int, long long>, long>, double> frames;  // ((port, freq), frame) -> rad
  std::size_t reads = 0;
};

/// Phase fingerprinting, the trajectory-free baseline: a target is placed at
/// the weighted mean of the k reference tags whose phase profiles are
/// nearest to its own, weights 1 / distance^v. The distance is the time
/// shift that best aligns the two profiles (see locate()). It uses reads and
/// their times only, never antenna positions.
class Fingerprinting {
 public:
  explicit Fingerprinting(FingerprintOptions options = {}) : o_(options) {}

  /// Segments are joined by continuity in time (the slope at the end of one
  /// segment predicts the start of the next), as no model of the geometry is used.
  PhaseProfile profile(const TagReads& reads) const;

  /// `known_height`, when given, is the estimate's z (else the references' weighted z).
  TagEstimate locate(const TagReads& target, const std::vector<std::pair<core::Tag, PhaseProfile>>& references,
                     std::optional<double> known_height = std::nullopt) const;

 private:
  FingerprintOptions o_;
};

}  // namespace relock::rfid
