#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"
#include "relock/core/trajectory.h"
#include "relock/io/tag_results_csv.h"
#include "relock/rfid/fingerprint.h"
#include "relock/rfid/holographic.h"
#include "relock/rfid/phase_relock.h"

namespace relock::rfid {

enum class TagMethod { kReLock, kHolographic, kFingerprint };

/// "relock" | "holographic" | "fingerprint"; throws relock::Error otherwise.
TagMethod parse_tag_method(const std::string& name);

struct TagLocalizationOptions {
  TagMethod method = TagMethod::kReLock;
  bool compress = true;  // every method fits compressed reads (compress_reads), not the raw ones
  ReadCompressionOptions compression;
  PhaseReLockOptions relock;
  HolographicOptions holographic;
  FingerprintOptions fingerprint;
};

struct TagResult {
  core::Tag tag;          // as in tags.csv (ground truth for targets when known)
  TagEstimate estimate;
  double seconds = 0.0;   // time spent on this tag
};

/// Localizes every tag of `tags` (and every EPC that was read but is not in
/// `tags`, as a target of unknown position) from the reads and an antenna
/// trajectory. Tags that were never read are "not located: no reads".
/// Each tag's reads are compressed first (options.compress), the same for
/// every method; a tag's `seconds` include its share of placing and
/// compressing (by its raw reads).
/// `progress` (may be empty) gets (done, total).
std::vector<TagResult> locate_tags(const std::vector<core::RfidRead>& reads, const core::Trajectory& trajectory,
                                   const core::AntennaMounts& mounts, const core::TagMap& tags,
                                   const TagLocalizationOptions& options,
                                   const std::function<void(std::size_t, std::size_t)>& progress = {});

/// The distance from `estimate` to the tag's true position, in 3D when its
/// height is known, else in the plane; nullopt without a true x, y.
std::optional<double> position_error(const core::Tag& tag, const Eigen::Vector3d& estimate);

/// The rows of docs/FORMATS.md's tag table, with errors where the truth is known.
std::vector<io::TagResultRow> result_rows(const std::vector<TagResult>& results);

}  // namespace relock::rfid
