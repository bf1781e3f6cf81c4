#pragma once

#include "relock/rfid/tag_estimate.h"
#include "relock/rfid/tag_reads.h"

namespace relock::rfid {

/// The area a grid search covers, at a fixed tag height.
struct SearchRegion {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

struct HolographicOptions {
  double spacing = 0.01;    // m between cells
  bool refine = false;      // search at `coarse` spacing first, then at `spacing` around the best cell
  double coarse = 0.05;
  double range = 2.0;       // default region: this far from the antenna positions along their beams
  std::size_t min_reads = 20;
  double min_aperture = 0.05;  // m; antenna positions spanning less: not located
  unsigned threads = 0;        // the grid's rows on this many threads (0: every core)
};

/// The region a tag can be in: the antenna positions that read it, extended
/// `range` metres along their boresights (the beam side only).
SearchRegion default_region(const TagReads& reads, double range);

/// Holographic (SAR) localization: the cell maximizing
/// sum_links |sum_i exp(j (theta_i - 4 pi / lambda_i |a_i - x|))|, each
/// link (antenna port, channel) with its own phase reference, as the
/// multi-antenna variant does. Each read (or compressed sample) counts with
/// its weight. The rows of cells on `threads` threads.
class Holographic {
 public:
  explicit Holographic(HolographicOptions options = {}) : o_(options) {}
  TagEstimate locate(const TagReads& reads, double height, const SearchRegion& region) const;
  TagEstimate locate(const TagReads& reads, double height) const {
    return locate(reads, height, default_region(reads, o_.range));
  }
  /// The score of one position (normalized: 1 for a perfect phase match).
  double score(const TagReads& reads, const Eigen::Vector3d& x) const;

  /// The local maximum of the score whose basin holds `start`, in x and y
  /// (and z when `fit_height`): a damped Newton ascent (analytic Hessian),
  /// every step at most `window` metres long, only improving steps taken;
  /// the final coherent refinement of a Phase ReLock solution. Returns the
  /// position and its score.
  std::pair<Eigen::Vector3d, double> refine(const TagReads& reads, const Eigen::Vector3d& start, double window,
                                            bool fit_height) const;

 private:
  HolographicOptions o_;
};

}  // namespace relock::rfid
