#include "relock/eval/trajectory_metrics.h"

#include "relock/eval/statistics.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace relock::eval {

double travel_between(const core::TimedPose2D& a, const core::TimedPose2D& b) {
  return core::is_relocation(a, b) ? 0.0 : std::hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y);
}

std::vector<std::pair<double, double>> error_along_path(const core::Trajectory& est, const core::Trajectory& truth,
                                                        double max_gap_s) {
  std::vector<std::pair<double, double>> out;
  double travelled = 0;
  bool interrupted = false;
  const core::TimedPose2D* prev = nullptr;
  for (const auto& g : truth.poses()) {
    if (prev) travelled += travel_between(*prev, g);
    prev = &g;
    const auto p = est.interpolate(g.t, max_gap_s);
    if (!p) {
      interrupted = !out.empty();
      continue;
    }
    if (interrupted) out.emplace_back(NAN, NAN), interrupted = false;
    out.emplace_back(travelled, std::hypot(p->x - g.pose.x, p->y - g.pose.y));
  }
  return out;
}

std::optional<TrajectoryErrors> trajectory_errors(const core::Trajectory& est, const core::Trajectory& truth,
                                                  double max_gap_s) {
  if (est.empty() || truth.size() < 2) return std::nullopt;
  std::vector<double> e, e_after;
  double yaw2 = 0, yaw2_after = 0, travelled = 0, covered = 0, final_error = 0;
  const core::TimedPose2D* prev = nullptr;
  bool prev_covered = false;
  for (const auto& g : truth.poses()) {
    if (prev) travelled += travel_between(*prev, g);
    const auto p = est.interpolate(g.t, max_gap_s);
    if (p) {
      const double d = std::hypot(p->x - g.pose.x, p->y - g.pose.y);
      e.push_back(d);
      const double dy = core::wrap_to_pi(p->yaw - g.pose.yaw);
      yaw2 += dy * dy;
      if (travelled >= 1.0) e_after.push_back(d), yaw2_after += dy * dy;
      final_error = d;
      if (prev && prev_covered) covered += g.t - prev->t;
    }
    prev_covered = p.has_value();
    prev = &g;
  }
  if (e.empty()) return std::nullopt;
  TrajectoryErrors out;
  out.samples = e.size();
  double sum = 0, sum2 = 0;
  for (double d : e) sum += d, sum2 += d * d;
  out.ate_mean = sum / e.size();
  out.ate_rmse = std::sqrt(sum2 / e.size());
  out.yaw_rmse_deg = std::sqrt(yaw2 / e.size()) * 180.0 / M_PI;
  out.final_error = final_error;
  out.ate_median = percentile(e, 0.5);
  out.ate_p95 = percentile(e, 0.95);
  out.ate_max = *std::max_element(e.begin(), e.end());
  if (!e_after.empty()) {
    double s = 0;
    for (double d : e_after) s += d;
    out.ate_mean_after_1m = s / e_after.size();
    out.yaw_rmse_after_1m_deg = std::sqrt(yaw2_after / e_after.size()) * 180.0 / M_PI;
  }
  out.coverage = covered / (truth.end_time() - truth.start_time());
  return out;
}

double time_to_recover(const core::Trajectory& estimate, const core::Trajectory& truth, double t_event, double t_end,
                       double limit, double max_gap_s) {
  double since = NAN;  // the ground-truth time from which the error has stayed below the limit
  for (const auto& p : truth.poses()) {
    if (p.t < t_event || p.t > t_end) continue;
    const auto e = estimate.interpolate(p.t, max_gap_s);
    if (!(e && std::hypot(e->x - p.pose.x, e->y - p.pose.y) < limit)) since = NAN;
    else if (std::isnan(since)) since = p.t;
  }
  return std::isnan(since) ? INFINITY : since - t_event;
}

}  // namespace relock::eval
