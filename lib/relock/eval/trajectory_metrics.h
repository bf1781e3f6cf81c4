#pragma once

#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "relock/core/trajectory.h"

namespace relock::eval {

/// Absolute trajectory error of an estimate against the ground truth, both
/// in the map frame (no alignment: a tracker must find the map frame itself).
/// The estimate is interpolated at every ground-truth time it covers. It does
/// not cover a span longer than `max_gap_s` between two of its poses: a
/// tracker lost there gave no pose, and the straight line across is none.
struct TrajectoryErrors {
  double ate_rmse = 0, ate_mean = 0, ate_median = 0, ate_p95 = 0, ate_max = 0;
  std::optional<double> ate_mean_after_1m;  // once the robot has travelled 1 m (as error_along_path counts it)
  double final_error = 0;
  double yaw_rmse_deg = 0;
  std::optional<double> yaw_rmse_after_1m_deg;  // over the same poses as ate_mean_after_1m
  double coverage = 0;  // share of the ground truth's duration with an estimate
  std::size_t samples = 0;
};

/// The travel from truth pose `a` to the next, `b`, as the 1 m and the
/// error-against-distance plots count it: a relocation step
/// (core::is_relocation: a lift) is none.
double travel_between(const core::TimedPose2D& a, const core::TimedPose2D& b);

/// Position error at every ground-truth pose the estimate covers (as
/// trajectory_errors counts it), against the distance travelled along the
/// truth until then: (travel m, error m). A relocation step of the truth
/// (core::is_relocation: a lift) adds no travel. Where a span the estimate
/// does not cover interrupts the series, one (NaN, NaN) point marks the break
/// (report::write_line_plot draws the pieces apart); with the default
/// `max_gap_s` there is none.
std::vector<std::pair<double, double>> error_along_path(const core::Trajectory& estimate, const core::Trajectory& truth,
                                                        double max_gap_s = INFINITY);

/// Seconds from `t_event` until the estimate's position error stays below
/// `limit` at every ground-truth pose up to `t_end` (a kidnap's recovery);
/// +infinity when it never does, or the estimate ends early. A pose inside a
/// span the estimate does not cover (`max_gap_s`, as trajectory_errors) is
/// not below the limit: the line across a lost span is no recovery.
double time_to_recover(const core::Trajectory& estimate, const core::Trajectory& truth, double t_event, double t_end,
                       double limit, double max_gap_s = INFINITY);

/// nullopt when the estimate covers no ground-truth time.
std::optional<TrajectoryErrors> trajectory_errors(const core::Trajectory& estimate, const core::Trajectory& truth,
                                                  double max_gap_s = INFINITY);

}  // namespace relock::eval
