#pragma once

#include <Eigen/Core>
#include <complex>
#include <deque>
#include <cstddef>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "relock/core/antenna.h"
#include "relock/core/ini_section.h"
#include "relock/core/pose.h"
#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"
#include "relock/core/trajectory.h"
#include "relock/rfid/reference_tags.h"

namespace relock::rfid {

/// [isar]: the ISAR-SAR tracker (the second published RFID-only method).
struct IsarOptions {
  double step_m = 0.1;  // antenna travel per ISAR step (the odometry's samples close it)
  // The ISAR-SAR loop: every pair (length range, heading range) gives one
  // trajectory; each range is the half-width of [l_min, l_max] and
  // [theta_min, theta_max] around the step's centre.
  std::vector<std::string> length_ranges_m{"0.01", "0.02", "0.04"};
  std::vector<std::string> heading_ranges_deg{"4", "8", "16"};
  unsigned length_cells = 11;   // hypotheses across [l_min, l_max] (odd: the centre is one)
  unsigned heading_cells = 11;  // and across [theta_min, theta_max]
  // "odometry" (relock): the step's centre is the odometry's step, its
  // shape the odometry's, and a Gaussian prior from the odometry noise
  // ([segment] odometry_std_xy / odometry_std_yaw_deg) weighs each move;
  // "constant_velocity" (as published): the centre is the previous
  // estimated move, the antenna moves straight, no prior.
  std::string prior = "odometry";
  // The phase reference of each link (tag, antenna port, channel):
  // "first" (as published): the phase at its first read; "running"
  // (relock): the circular mean of all its reads so far, placed on the
  // estimated trajectory.
  std::string reference = "running";
  double phase_std = 0.15;     // rad: the weight of a read against the odometry prior
  unsigned min_reads = 5;      // scored reads in a step; fewer: the step follows its centre
  double min_match = 0.7;      // mean cos of the best move's residuals; below: the step follows its centre
  double sar_radius_m = 0.3;   // the SAR search around each reference tag's survey
  double sar_spacing_m = 0.01; // the SAR grid (a coarse pass at 3x first)
  unsigned sar_min_reads = 20; // reads of a reference tag for its SAR position
  double heading_baseline_m = 0.5; // odometry prior: the heading from the track's chord over this travel
  // Passes of the ISAR-SAR loop (relock): each later pass replays the
  // recording with every link's phase reference fixed to the circular mean
  // of all its reads placed on the previous pass's chosen trajectory, so
  // that the steps match absolute ranges instead of the causal history's.
  unsigned passes = 1;
  // Iterations (at most; it stops once no boundary moves 0.01 mm) of the
  // joint refinement of the chosen trajectory (relock; 0: off; with the
  // odometry prior only): all step boundaries and every link's phase
  // reference move together (Gauss-Newton; the heading held) to where the
  // matching function over every read, less every step's odometry prior, is highest. Each
  // step's length and turn are then set by the reads on both sides of its
  // boundaries and references by the whole run, not by the past alone.
  unsigned refine_iterations = 30;
  // Then the robot's heading from the refined track's chord centred on each
  // pose (over heading_baseline_m), and the refinement once more with it.
  bool refine_heading = true;
  // A step whose chord is under half its travel (a turn in place, a
  // reversal) moves rigidly with its end free about its odometry, so that
  // the chain of boundaries runs through it; off: it scales if its chord is
  // over 0.1 mm and pins both its boundaries if not (the earlier rule).
  bool refine_rigid_steps = false;
  // The refinement weighs a link's reads within this much travel as one:
  // multipath errs alike over it ([segment] read_correlation_m's value).
  double read_correlation_m = 0.05;
  double max_read_delay_s = 0.5; // a step is solved once the odometry is this far past its end (reads come late)

  void bind(core::IniSection& s);
  void validate(const std::string& source) const;
  /// The lists as numbers (radians for headings); validate() guarantees they parse.
  std::vector<double> length_ranges() const;
  std::vector<double> heading_ranges() const;
};

/// The odometry noise that sets the prior on each step (a random walk over
/// the travel, std per sqrt(m)).
struct OdometryNoise {
  double std_xy = 0.02;
  double std_yaw = 6.0 * M_PI / 180;
};

/// What the steps of one trajectory did.
struct IsarStepCounts {
  std::size_t steps = 0, matched = 0;
  std::map<std::string, std::size_t> followed;  // reason -> steps that followed their centre
};

/// One trajectory of the ISAR-SAR loop and how well it localizes the
/// reference tags by SAR.
struct IsarCandidate {
  double length_range = 0.0, heading_range = 0.0;  // m, rad
  IsarStepCounts steps;
  std::size_t references_located = 0;
  double sar_error_m = 0.0;  // mean distance of the SAR-localized references to their surveys (unlocated: sar_radius_m)
  bool chosen = false;
};

/// One run of the chosen trajectory's joint refinement (finish()).
struct IsarRefinement {
  unsigned iterations = 0;      // Gauss-Newton steps taken
  std::string stopped_by;       // converged | no_gain | singular | iteration_limit | nothing_to_refine
  double objective_gain = 0.0;  // the matching function less the priors: after minus before
  std::size_t reads = 0, links = 0, free_boundaries = 0;
};

/// Reads the tracker saw and what became of them.
struct IsarReadCounts {
  std::size_t used = 0;           // reference reads placed in a step
  std::size_t unknown_epc = 0;    // EPCs in no tag list
  std::size_t target = 0;         // target tags' reads (not used for the robot)
  std::size_t unplaced = 0;       // from a port without a mount
  std::size_t before_start = 0;   // before the start pose was known
  std::size_t late = 0;           // reported after their step was solved (used by the SAR only)
};

/// ISAR-SAR RFID-only tracking (Liu et al., IEEE JRFID 2021). From a known
/// start pose, the path is cut into steps of `step_m` of travel. In each
/// step the hypothetical moves (length in [l_min, l_max], heading in
/// [theta_min, theta_max], on a grid) are scored by the matching function
/// over the reference tags' relative phases, sum_i w cos(phi_i - 4 pi /
/// lambda |a_i - r_i| - c_link), c_link the link's phase reference, minus
/// the odometry prior; the best move is kept. The ISAR-SAR loop runs one
/// such trajectory for every pair of ranges; finish() SAR-localizes the
/// reference tags from each (rfid::Holographic around their surveys) and
/// keeps the trajectory whose references land nearest their surveyed
/// positions. Several antennas and channels: every link has its own
/// reference and every read counts. No I/O.
class IsarSar {
 public:
  IsarSar(const core::TagMap& tags, core::AntennaMounts mounts, IsarOptions options, OdometryNoise noise);

  void set_mounts(const core::AntennaMounts& mounts) { mounts_ = mounts; }
  bool has_mounts() const { return !mounts_.empty(); }
  /// Buffers the reference tags' reads until the odometry covers them.
  void add_reads(const std::vector<core::RfidRead>& reads);
  /// The start: the robot was at `pose` at the odometry sample (t, odometry).
  void start(double t, const core::Pose2D& odometry, const core::Pose2D& pose);
  bool started() const { return started_; }
  /// One odometry sample (the accumulated odometry pose); closes a step
  /// every `step_m` of travel. Samples before start() are ignored.
  void add_odometry(double t, const core::Pose2D& odometry);
  /// The end of the recording: closes the last step, runs the loop's SAR
  /// selection and refines the chosen trajectory jointly (refine_iterations).
  void finish();

  /// The chosen trajectory (before finish(): the loop's first candidate).
  const core::Trajectory& trajectory() const { return trajectories_[chosen_]; }
  const std::vector<IsarCandidate>& candidates() const { return candidates_; }
  std::size_t chosen() const { return chosen_; }
  const IsarReadCounts& read_counts() const { return reads_count_; }
  /// The refinement's runs, in order (none when it is off).
  const std::vector<IsarRefinement>& refinements() const { return refinements_; }

 private:
  struct Sample {
    double t;
    core::Pose2D odometry;
    double travel;
  };
  struct StepRead {
    int link, reference, antenna;
    double wavenumber, phase, t;
  };
  struct Track {
    std::vector<std::complex<double>> reference;  // per link: sum of exp(j(phi - k d)); 0: none yet
    double last_speed = -1.0, last_heading = 0.0;  // the previous move (constant_velocity)
  };
  using LinkKey = std::tuple<int, int, double>;  // reference tag, antenna, frequency
  /// Every link's phase reference from all its reads placed on `trajectory`.
  std::map<LinkKey, std::complex<double>> references_on(const core::Trajectory& trajectory) const;
  /// Replays the recording with the links' references fixed (a later pass).
  void replay(const std::map<LinkKey, std::complex<double>>& references);
  /// The joint refinement (refine_iterations) of trajectories_[chosen_].
  void refine();
  /// The chosen trajectory's headings from its chord centred on each pose.
  void centre_headings();
  void find_step_end();
  void correct_heading(std::size_t track);
  void close_step(std::size_t end);
  void solve_step(std::size_t track, const std::vector<StepRead>& reads, const std::vector<core::Pose2D>& rel_samples,
                  const std::vector<core::Pose2D>& rel_reads, const core::Pose2D& odometry_step, double travel);

  ReferenceTags refs_;
  core::AntennaMounts mounts_;
  IsarOptions o_;
  OdometryNoise noise_;
  std::vector<double> length_ranges_, heading_ranges_;

  // The open steps' samples: the first is the last sample of the previous
  // step; step_end_ indexes the sample that closes the oldest open step.
  std::deque<Sample> samples_;
  long step_end_ = -1;
  bool started_ = false;
  double start_t_ = 0.0;
  std::vector<core::RfidRead> pending_;
  std::vector<Sample> history_;  // every sample since the start: trajectories_[k].poses()[i] is at history_[i]
  std::vector<std::size_t> step_ends_;  // history_ index of each closed step's last sample
  core::TagMap tags_;
  std::map<LinkKey, int> link_index_;
  std::map<LinkKey, std::complex<double>> fixed_references_;  // a later pass's references
  std::vector<char> link_fixed_;                              // per link: its reference is fixed
  std::vector<IsarRefinement> refinements_;
  std::vector<core::RfidRead> sar_reads_;  // every placed reference read, for the loop's SAR

  std::vector<Track> tracks_;
  std::vector<core::Trajectory> trajectories_;
  std::vector<IsarCandidate> candidates_;
  std::size_t chosen_ = 0;
  IsarReadCounts reads_count_;
  bool finished_ = false;
};

}  // namespace relock::rfid
