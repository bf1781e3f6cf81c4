#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "relock/rfid/holographic.h"
#include "relock/rfid/tag_reads.h"

namespace relock::report {

/// The phase of one tag's best-read link (antenna port and channel) against
/// the antenna's travel along its path: the reported (wrapped) phase, each
/// gap-free piece unwrapped, and the phase the estimate predicts, 4 pi d /
/// lambda plus the piece's offset. What a reader checks when a tag lands
/// wrong: a slipped 2 pi, multipath ripple, a one-sided aperture.
void write_phase_curves(const std::string& path, const std::string& title, const rfid::TagReads& reads,
                        const Eigen::Vector3d& estimate);

/// The holographic score of one tag over a square around `centre`, at the
/// estimate's height, with the antenna path of its best-read port, the
/// estimate and (when known) the true position on it. Its 100 x 100 scores
/// are computed on `options.threads` threads (0: every core): the same picture.
void write_holographic_map(const std::string& path, const std::string& title, const rfid::TagReads& reads,
                           const Eigen::Vector3d& estimate, const std::optional<Eigen::Vector3d>& truth,
                           const rfid::HolographicOptions& options);

}  // namespace relock::report
