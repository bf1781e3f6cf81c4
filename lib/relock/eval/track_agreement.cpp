#include "relock/eval/track_agreement.h"

#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "relock/eval/statistics.h"

namespace relock::eval {

namespace {

struct Offsets {
  double x = 0, y = 0, spread = 0;
};

// Medians: a few wrong segment poses, or the filter's moments astray, do
// not make an offset.
Offsets median_offset(const std::vector<double>& dx, const std::vector<double>& dy, std::size_t from) {
  Offsets o;
  if (from >= dx.size()) return o;
  std::vector<double> x(dx.begin() + from, dx.end()), y(dy.begin() + from, dy.end());
  o.x = percentile(x, 0.5);
  o.y = percentile(y, 0.5);
  std::vector<double> d(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) d[i] = std::hypot(x[i] - o.x, y[i] - o.y);
  o.spread = percentile(d, 0.5);
  return o;
}

// The reference path's share that agrees at first: under it, a track off
// from (nearly) its first pose, as a map in another frame is.
constexpr double kFromStartShare = 0.1;
// The two-part split (agreeing, then not) fits a step when it explains this
// share of the poses: three in four, room for a few wrong segment poses.
constexpr double kStepExplained = 0.75;
// A rotated frame turns the headings by its rotation: the median heading
// difference must match it within this (the segment poses' heading error is
// a few degrees each, their median's far less).
constexpr double kFrameYawTolerance = 5.0 * M_PI / 180.0;

struct RigidFit {
  double rotation = 0, residual = 0;
};

// Least squares rotation and translation taking the points a onto b (2-D
// Procrustes about the centroids), refitted once without the tenth of the
// pairs farthest apart after the first fit (a few wrong segment poses must
// not turn the frame); the residual is the median distance after the fit.
RigidFit fit_rigid(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  std::vector<char> use(a.size(), 1);
  RigidFit fit;
  std::vector<double> residuals(a.size());
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector2d ca = Eigen::Vector2d::Zero(), cb = Eigen::Vector2d::Zero();
    double n = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (use[i]) ca += a[i], cb += b[i], n += 1;
    ca /= n;
    cb /= n;
    double dot = 0, cross = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!use[i]) continue;
      const Eigen::Vector2d p = a[i] - ca, q = b[i] - cb;
      dot += p.dot(q);
      cross += p.x() * q.y() - p.y() * q.x();
    }
    fit.rotation = std::atan2(cross, dot);
    const Eigen::Rotation2Dd r(fit.rotation);
    for (std::size_t i = 0; i < a.size(); ++i) residuals[i] = (r * (a[i] - ca) + cb - b[i]).norm();
    const double cut = percentile(residuals, 0.9);
    for (std::size_t i = 0; i < a.size(); ++i) use[i] = residuals[i] <= cut;
  }
  fit.residual = percentile(residuals, 0.5);
  return fit;
}

}  // namespace

const char* to_string(AgreementShape s) {
  switch (s) {
    case AgreementShape::kAgrees: return "agrees";
    case AgreementShape::kFrame: return "frame";
    case AgreementShape::kStep: return "step";
    case AgreementShape::kWandering: return "wandering";
  }
  return "?";
}

std::optional<TrackAgreement> compare_with_references(const core::Trajectory& track,
                                                      const core::Trajectory& reference, double disagree_m,
                                                      std::size_t min_poses, double max_gap_s) {
  std::vector<double> t, dx, dy, dyaw, distance;
  std::vector<Eigen::Vector2d> at_reference, at_track;
  for (const auto& r : reference.poses()) {
    const auto p = track.interpolate(r.t, max_gap_s);  // a track's lost span is no pose
    if (!p) continue;
    t.push_back(r.t);
    at_reference.emplace_back(r.pose.x, r.pose.y);
    at_track.emplace_back(p->x, p->y);
    dx.push_back(p->x - r.pose.x);
    dy.push_back(p->y - r.pose.y);
    dyaw.push_back(core::wrap_to_pi(p->yaw - r.pose.yaw));
    distance.push_back(std::hypot(dx.back(), dy.back()));
  }
  if (dx.size() < min_poses || dx.empty()) return std::nullopt;
  TrackAgreement a;
  a.n = dx.size();
  const Offsets whole = median_offset(dx, dy, 0);
  a.offset_x = whole.x;
  a.offset_y = whole.y;
  a.spread = whole.spread;
  a.yaw_offset = percentile(dyaw, 0.5);
  a.median_distance = percentile(distance, 0.5);
  a.disagrees = a.median_distance > disagree_m;
  if (!a.disagrees) return a;

  // Where the track leaves the references: the split k (poses before it
  // within half the threshold, from it on beyond) that explains the most
  // poses; the first such k, so that a track off from its first pose has
  // k = 0.
  const double tol = 0.5 * disagree_m;
  const std::size_t n = distance.size();
  std::size_t off_after = 0;
  for (double d : distance) off_after += d >= tol;
  std::size_t best_k = 0, best = off_after, agreeing_before = 0, best_agreeing = 0;
  for (std::size_t k = 1; k <= n; ++k) {
    const bool agrees = distance[k - 1] < tol;
    agreeing_before += agrees;
    off_after -= !agrees;
    if (agreeing_before + off_after > best) best = agreeing_before + off_after, best_k = k, best_agreeing = agreeing_before;
  }
  a.explained = static_cast<double>(best) / n;
  const bool from_start = best_agreeing < kFromStartShare * n;
  const Offsets late = median_offset(dx, dy, from_start ? 0 : best_k);
  a.late_offset_x = late.x;
  a.late_offset_y = late.y;
  a.late_spread = late.spread;
  const bool constant = late.spread < 0.5 * std::hypot(late.x, late.y);
  if (!from_start && best_k < n) a.onset_t = t[best_k];
  bool rotated = false;
  if (from_start) {
    const RigidFit rigid = fit_rigid(at_reference, at_track);
    a.frame_rotation = rigid.rotation;
    a.frame_residual = rigid.residual;
    rotated = rigid.residual < tol && std::abs(core::wrap_to_pi(a.yaw_offset - rigid.rotation)) <= kFrameYawTolerance;
  }
  if (from_start && (constant || rotated)) a.shape = AgreementShape::kFrame;
  else if (!from_start && constant && a.explained >= kStepExplained) a.shape = AgreementShape::kStep;
  else a.shape = AgreementShape::kWandering;
  a.constant_offset = a.shape == AgreementShape::kFrame;
  a.rotated_frame = from_start && !constant && rotated;
  return a;
}

std::vector<std::pair<std::string, std::optional<TrackAgreement>>> diagnose_agreement(
    const std::vector<std::pair<std::string, const core::Trajectory*>>& tracks, const core::Trajectory& reference,
    double disagree_m, std::size_t min_poses, double max_gap_s) {
  std::vector<std::pair<std::string, std::optional<TrackAgreement>>> out;
  bool all_wander = true;
  std::size_t compared = 0;
  for (const auto& [name, track] : tracks) {
    out.emplace_back(name, compare_with_references(*track, reference, disagree_m, min_poses, max_gap_s));
    if (!out.back().second) continue;
    ++compared;
    all_wander = all_wander && out.back().second->shape == AgreementShape::kWandering;
  }
  if (compared < 2 || !all_wander) return out;
  // Every track wanders off the references: do they agree with each other
  // there? Each pair, at the reference poses' times (the same poses the
  // verdicts above were taken at).
  for (std::size_t i = 0; i < tracks.size(); ++i)
    for (std::size_t j = i + 1; j < tracks.size(); ++j) {
      if (!out[i].second || !out[j].second) continue;
      core::Trajectory at_references;
      for (const auto& r : reference.poses())
        if (const auto p = tracks[j].second->interpolate(r.t, max_gap_s)) at_references.push_back({r.t, *p});
      const auto pair =
          compare_with_references(*tracks[i].second, at_references, disagree_m, min_poses, max_gap_s);
      if (!pair || pair->disagrees) return out;
    }
  for (auto& [name, a] : out)
    if (a) a->references_astray = true;
  return out;
}

}  // namespace relock::eval
