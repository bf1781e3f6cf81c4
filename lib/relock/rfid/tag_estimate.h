#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>

namespace relock::rfid {

enum class TagStatus { kLocated, kUnreliable, kNotLocated };

/// "located", "unreliable" or "not_located:<reason>", as docs/FORMATS.md writes it.
std::string status_text(TagStatus status, const std::string& reason);

/// What a tag localizer says about one tag.
struct TagEstimate {
  std::string epc;
  TagStatus status = TagStatus::kNotLocated;
  std::string reason;  // why not located or unreliable; notes such as an assumed height
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // zero rows/cols for fixed coordinates
  bool height_estimated = false;
  double residual_rms = 0.0;  // rad
  std::size_t n_reads = 0, n_links = 0, n_segments = 0;
  bool one_sided = false;     // read on one side of its closest approach only (seen from the estimate)
  double cost = 0.0;          // sum of squared residuals (relock) or -score (holographic)
  // Phase ReLock's diagnostics, which its reliability tests use:
  double position_std = 0.0;  // m, the largest horizontal standard deviation of the covariance
  double join_margin = 0.0;   // the smallest 2 pi join margin (infinite without a join)
  double refine_shift = 0.0;  // m the coherent refinement moved the fit
};

struct TagReads;

/// Starts the estimate of a tag: its EPC and counts (reads, not samples)
/// filled in. False, with the estimate not located and the reason, when the
/// tag has fewer than `min_reads` reads, or was read from antenna positions
/// spanning less than `min_aperture` metres (one position: any point at the
/// right distance would fit).
bool start_estimate(const TagReads& reads, std::size_t min_reads, double min_aperture, TagEstimate& est);

}  // namespace relock::rfid
