#pragma once

#include <optional>

#include "relock/core/trajectory.h"

namespace relock::eval {

/// How a map-based track (lidar, fused) agrees with the frame of the
/// reference-tag survey, seen through poses fixed by the reference tags
/// alone (the RFID tracker's accepted segment poses). It needs no ground
/// truth: a map shifted or turned against the survey shows as an offset
/// that stays the same along the path; a lost track as one that does not.
struct TrackAgreement {
  std::size_t n = 0;                 // reference poses the track covers
  double offset_x = 0, offset_y = 0;  // m: median of track - reference, map frame
  double yaw_offset = 0;             // rad: median heading difference
  double median_distance = 0;        // m: median |track - reference|
  double spread = 0;                 // m: median distance of the differences from the median offset
  /// The median distance exceeds the threshold given to compare_with_references().
  bool disagrees = false;
  /// Disagreeing by an offset that the whole path shares (spread under half
  /// the offset's length): a frame problem (map against survey), not a lost track.
  bool constant_offset = false;
};

/// The track interpolated at each reference pose's time; nullopt when it
/// covers fewer than `min_poses` of them.
std::optional<TrackAgreement> compare_with_references(const core::Trajectory& track,
                                                      const core::Trajectory& reference, double disagree_m,
                                                      std::size_t min_poses = 10);

}  // namespace relock::eval
