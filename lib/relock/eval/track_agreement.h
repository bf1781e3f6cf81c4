#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "relock/core/trajectory.h"

namespace relock::eval {

/// What the differences between a track and the reference poses look like
/// along the path, the evidence of who is wrong:
/// * kFrame: one rigid motion from the first pose to the last, the map in
///   another frame than the tag survey (a map shifted, or rotated: then the
///   headings differ by the rotation too);
/// * kStep: agreeing at first, then from `onset_t` on at one offset: the
///   track moved off once (a slip or a jump it could not see, along a
///   corridor whose scans look alike) and was never corrected;
/// * kWandering: neither: a track lost and astray, or reference poses that
///   are (see TrackAgreement::references_astray).
enum class AgreementShape { kAgrees, kFrame, kStep, kWandering };
const char* to_string(AgreementShape s);

/// How a map-based track (lidar, fused) agrees with the frame of the
/// reference-tag survey, seen through poses fixed by the reference tags
/// alone (the RFID tracker's accepted segment poses). It needs no ground
/// truth.
struct TrackAgreement {
  std::size_t n = 0;                 // reference poses the track covers
  double offset_x = 0, offset_y = 0;  // m: median of track - reference, map frame
  double yaw_offset = 0;             // rad: median heading difference
  double median_distance = 0;        // m: median |track - reference|
  double spread = 0;                 // m: median distance of the differences from the median offset
  /// The median distance exceeds the threshold given to compare_with_references().
  bool disagrees = false;
  /// Disagreeing by an offset (or a rotation) the whole path shares, from
  /// its first pose (shape kFrame): a frame problem (map against survey),
  /// not a lost track. Kept beside `shape` for the summary's readers.
  bool constant_offset = false;
  /// For a track off from its first pose: the rigid motion (rotation about
  /// the reference poses' centroid, least squares over the positions, the
  /// worst tenth left out) that best takes the reference poses onto the
  /// track, and the median distance left after it. A rotated map is kFrame
  /// when that residual is within half the threshold and the headings
  /// differ by the same rotation. NAN where not fitted.
  double frame_rotation = NAN;  // rad
  double frame_residual = NAN;  // m
  /// kFrame by the rotation, no single offset explaining the differences.
  bool rotated_frame = false;
  AgreementShape shape = AgreementShape::kAgrees;
  /// The best split of the path into a first part that agrees (within half
  /// the threshold) and a second that does not: the time of the first
  /// reference pose of the second part (NAN when the first part is under a
  /// tenth of the poses: off from the start), the share of the poses that
  /// split explains (1: every pose), and the second part's median offset
  /// and spread (as offset_x/y and spread over the whole path).
  double onset_t = NAN;
  double explained = 0;
  double late_offset_x = 0, late_offset_y = 0, late_spread = 0;
  /// Set by diagnose_agreement(): every map-based track disagrees with the
  /// references, wandering, while the tracks agree with each other. The
  /// reference poses are then the odd ones out (an RFID tracker astray),
  /// not this track.
  bool references_astray = false;
};

/// The track interpolated at each reference pose's time, never across a
/// span of the track without a pose longer than `max_gap_s` (a lost track's
/// gap is no pose, as in the scores); nullopt when it covers fewer than
/// `min_poses` of them.
std::optional<TrackAgreement> compare_with_references(const core::Trajectory& track,
                                                      const core::Trajectory& reference, double disagree_m,
                                                      std::size_t min_poses = 10, double max_gap_s = INFINITY);

/// compare_with_references() for each named track, and then the tracks
/// against each other at the reference poses' times: which one disagrees
/// with the others (a lost lidar beside a fused track that agrees with the
/// references; or the references themselves, when the map-based tracks
/// agree with each other and all wander off them). nullopt for a track
/// covering too few reference poses; the result in the order given.
std::vector<std::pair<std::string, std::optional<TrackAgreement>>> diagnose_agreement(
    const std::vector<std::pair<std::string, const core::Trajectory*>>& tracks, const core::Trajectory& reference,
    double disagree_m, std::size_t min_poses = 10, double max_gap_s = INFINITY);

}  // namespace relock::eval
