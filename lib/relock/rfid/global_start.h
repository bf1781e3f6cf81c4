#pragma once

#include <Eigen/Core>
#include <optional>
#include <cstddef>
#include <string>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/ini_section.h"
#include "relock/core/pose.h"
#include "relock/rfid/pose_fit.h"

namespace relock::rfid {

/// [global_start]: finding the robot from RFID alone, with no prior pose.
struct GlobalStartOptions {
  double initial_travel_m = 0.5;  // travel before the first attempt
  double retry_m = 0.25;          // further travel before the next attempt (doubled after each failure, up to max_travel_m)
  double max_travel_m = 2.0;      // an attempt uses at most this much of the latest path
  double grid_m = 1.0;            // spacing of the start hypotheses
  unsigned headings = 0;          // per grid point; 0: 2 (opposite) with two or more antennas reading, 8 with one
  double read_range_m = 3.0;      // boresight read range of the detection model
  // The farthest a tag that was read can be: the range is soft (the
  // detection model's, a reader's gain), so half as far again.
  double farthest_read_m() const { return 1.5 * read_range_m; }
  double range_softness_m = 0.15; // how sharply the read probability falls at that range
  double p_detect = 0.6;          // a tag in beam and range is read in a bin
  double p_false = 0.02;          // a tag the model calls out of reach is read anyway
  double bin_m = 0.05;            // travel per detection bin
  double min_margin = 5.0;        // log-likelihood of the best fix over the runner-up; below: not yet
  int coarse_evaluations = 100;   // NLopt evaluations of each hypothesis' first, short fit
  unsigned max_fits = 8;          // the most likely then fitted to convergence
  double fit_spacing_m = 0.0;     // > 0: hypothesis fits use one read per this much travel of each piece (large sites)
  double relocal_radius_m = 1.5;  // once lost: hypotheses within this of the dead-reckoned pose
  double relocal_yaw = 30.0 * M_PI / 180;  // and headings within this of its heading
  // > 0: the relocal search covers the dead-reckoned pose's k-sigma
  // ellipse, k this (its covariance: [segment] prediction_covariance), as
  // well as relocal_radius_m around it, within relocal_max_radius_m; its
  // headings k sigma_yaw (at least relocal_yaw, at most 90 deg). Why: after
  // 17 m without a reference the dead reckoning is 4 m off, out of reach
  // of a fixed 1.5 m. 0: relocal_radius_m and relocal_yaw alone.
  double relocal_sigma = 0.0;
  double relocal_max_radius_m = 5.0;
  /// The search's extent around the prior: its position (x, y offsets
  /// from the prior: in reach, `margin` m more, of the region) and its
  /// heading's half-width.
  bool relocal_covers(const Eigen::Matrix3d* covariance, double dx, double dy, double margin) const;
  double relocal_radius(const Eigen::Matrix3d* covariance) const;
  double relocal_half_yaw(const Eigen::Matrix3d* covariance) const;
  double distinct_m = 0.3;        // solutions closer than this (and distinct_yaw) are one
  double distinct_yaw = 30.0 * M_PI / 180;

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
};

/// Which reference tags each antenna read over one bin of the path.
struct DetectionBin {
  core::Pose2D robot;                 // robot pose in the anchor's frame
  std::vector<std::vector<char>> read;  // [antenna index][reference index]
};

/// The data of one global-start attempt: the phase reads of a stretch of
/// path in the anchor's frame (all `moves`), and the detections along it.
struct GlobalStartProblem {
  std::vector<PoseFitRead> reads;
  std::size_t n_pieces = 0;
  std::vector<double> piece_travel;
  std::vector<double> piece_weight;         // 1 / (phase variance x reads per independent read)
  std::vector<DetectionBin> bins;
  std::vector<Eigen::Vector3d> references;  // every reference tag of the site
  std::vector<std::size_t> read_references; // indices of those read in this stretch
  core::AntennaMounts mounts;               // bins' antenna index = index here
  std::vector<std::size_t> reads_per_antenna;
  // Once lost, the dead-reckoned anchor pose: the search stays around it
  // (relocal_radius_m, relocal_yaw), where symmetric sites are not ambiguous.
  std::optional<core::Pose2D> prior;
  // The prior's covariance (relocal_sigma > 0): the search covers its ellipse.
  std::optional<Eigen::Matrix3d> prior_covariance;
};

struct GlobalStartResult {
  bool found = false;          // a fix with a margin of at least min_margin
  PoseFit fix;                 // the best solution (valid when solutions > 0)
  double score = 0.0;          // its log-likelihood: detections plus phase
  double margin = 0.0;         // over the runner-up (infinite when none)
  std::size_t hypotheses = 0, solutions = 0;
  std::string reason;          // why not found
};

/// The published multi-start: hypotheses on a grid over the area that the
/// read reference tags make plausible, a few headings each, each solved by
/// the phase fit; solutions with a residual above `max_residual` are
/// dropped; the rest are scored by how well the detections they predict
/// (beam pattern and range) match those measured, as published, plus the
/// phase fit's own log-likelihood (-0.5 sum w e^2), which tells apart
/// solutions that the coarse detections cannot.
GlobalStartResult solve_global_start(const GlobalStartProblem& problem, const GlobalStartOptions& options,
                                     const PoseFitOptions& fit, double max_residual);

/// Log-likelihood of the measured detections with the anchor at `anchor`:
/// a tag is read in a bin with p_false + (p_detect - p_false) v, v the
/// soft indicator of distance < read_range_m 10^(-0.6 (angle / half-beam)^2),
/// the range a two-way link keeps under a parabolic beam of -3 dB at the
/// half-power angle (free-space 40 log d path loss).
double detection_log_likelihood(const GlobalStartProblem& problem, const core::Pose2D& anchor,
                                const GlobalStartOptions& options);

}  // namespace relock::rfid
