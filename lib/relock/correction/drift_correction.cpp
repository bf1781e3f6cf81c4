#include "relock/correction/drift_correction.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "relock/core/error.h"

namespace relock::correction {

void CorrectionOptions::bind(core::IniSection& s) {
  s.add("method", method,
        "mean | local | trajectory: which correction error_corrected_m reports (trajectory: the path refined on the "
        "reference phases, the targets localized from it; none: no correction)")
      .add("radius_m", radius_m, "local: weight by the distance between target and reference estimates")
      .add("path_scale_m", path_scale_m, "local: and by their distance along the path")
      .add("prior_weight", prior_weight, "local: weight of the mean error, where no reference is near")
      .add("outlier_m", outlier_m,
           "a reference whose error differs this much, and 10x the lower quartile of such differences, from the local "
           "correction of the others at it is left out (moved after its survey)");
  refine.bind(s);
}

void CorrectionOptions::validate(const std::string& source) const {
  if (method != "mean" && method != "local" && method != "trajectory" && method != "none")
    throw Error(source + ": [correction] method: '" + method + "' is not mean, local, trajectory or none");
  core::require_positive(source, "correction", "radius_m", radius_m);
  core::require_positive(source, "correction", "path_scale_m", path_scale_m);
  core::require_positive(source, "correction", "prior_weight", prior_weight);
  core::require_positive(source, "correction", "outlier_m", outlier_m);
  refine.validate(source);
}

std::optional<ReferenceError> reference_error(const rfid::TagResult& r) {
  if (r.tag.role != core::TagRole::kReference || r.estimate.status != rfid::TagStatus::kLocated) return std::nullopt;
  ReferenceError e;
  e.epc = r.tag.epc;
  e.surveyed = {*r.tag.x, *r.tag.y, r.tag.z.value_or(r.estimate.position.z())};
  e.estimated = r.estimate.position;
  // A height the fit assumed is no error of the trajectory's.
  if (!r.estimate.height_estimated) e.estimated.z() = e.surveyed.z();
  return e;
}

double path_position(const core::Trajectory& trajectory, const Eigen::Vector2d& p) {
  const auto& poses = trajectory.poses();
  double s = 0.0, best = std::numeric_limits<double>::infinity(), best_s = 0.0;
  for (std::size_t i = 0; i + 1 < poses.size(); ++i) {
    const Eigen::Vector2d a(poses[i].pose.x, poses[i].pose.y), b(poses[i + 1].pose.x, poses[i + 1].pose.y);
    const Eigen::Vector2d ab = b - a;
    const double len = ab.norm();
    const double f = len > 1e-12 ? std::clamp((p - a).dot(ab) / (len * len), 0.0, 1.0) : 0.0;
    const double d = (a + f * ab - p).norm();
    if (d < best) best = d, best_s = s + f * len;
    s += len;
  }
  return best_s;
}

namespace {

// The local correction at an estimate from the references (`skip`: one left
// out): the drift field fitted around `at` by weighted least squares, the
// mean error as a prior of weight prior_weight. With no rotation prior
// (infinite) the field is a constant there, a weighted mean of the errors.
// Otherwise it is a translation plus a small rotation about `at`:
// e(x) = t + θ · perp(x − at), θ with a ridge prior of weight
// rotation_prior (m²); the correction at `at` is t. A trajectory whose
// heading has drifted moves its tags by a rotation, so references on either
// side of a target err in opposite directions across the path, which a
// weighted mean averages away and a rotation about the target does not.
Eigen::Vector3d local_correction(const std::vector<ReferenceError>& refs, const Eigen::Vector3d& mean,
                                 const Eigen::Vector3d& at, double path_s, const CorrectionOptions& o, int skip,
                                 double rotation_prior) {
  const bool rotation = std::isfinite(rotation_prior);
  // Unknowns: t (x, y, z) and θ; the normal equations, the prior included.
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  A.topLeftCorner<3, 3>() = o.prior_weight * Eigen::Matrix3d::Identity();
  b.head<3>() = o.prior_weight * mean;
  A(3, 3) = rotation ? rotation_prior : 1.0;
  for (std::size_t k = 0; k < refs.size(); ++k) {
    if (static_cast<int>(k) == skip) continue;
    const Eigen::Vector2d r = (refs[k].estimated - at).head<2>();
    const double d2 = r.squaredNorm(), ds = refs[k].path_s - path_s;
    const double w = std::exp(-0.5 * (d2 / (o.radius_m * o.radius_m) + ds * ds / (o.path_scale_m * o.path_scale_m)));
    Eigen::Matrix<double, 3, 4> J = Eigen::Matrix<double, 3, 4>::Zero();
    J.leftCols<3>().setIdentity();
    if (rotation) J(0, 3) = -r.y(), J(1, 3) = r.x();
    A += w * J.transpose() * J;
    b += w * J.transpose() * refs[k].error();
  }
  return A.ldlt().solve(b).head<3>();
}

Eigen::Vector3d mean_error(const std::vector<ReferenceError>& refs, int skip) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t k = 0; k < refs.size(); ++k)
    if (static_cast<int>(k) != skip) m += refs[k].error(), ++n;
  return n ? Eigen::Vector3d(m / static_cast<double>(n)) : m;
}

// What the other references predict for each one's error, without it: the
// mean of theirs, and their local correction at it. The outlier test and the
// leave-one-out score both ask this.
struct HeldOutPrediction {
  Eigen::Vector3d mean, local;
};

std::vector<HeldOutPrediction> held_out_predictions(const std::vector<ReferenceError>& refs, const CorrectionOptions& o,
                                                    double rotation_prior) {
  std::vector<HeldOutPrediction> out;
  for (std::size_t k = 0; k < refs.size(); ++k) {
    const int skip = static_cast<int>(k);
    const Eigen::Vector3d m = mean_error(refs, skip);
    out.push_back({m, local_correction(refs, m, refs[k].estimated, refs[k].path_s, o, skip, rotation_prior)});
  }
  return out;
}

constexpr double kConstant = std::numeric_limits<double>::infinity();

// The local field's shape, chosen on the references alone, so that it works
// on data without target truth: the rotation's ridge prior from a path of
// candidates, from none (a constant field) to a weak one, each scored by
// its leave-one-out error over the references; the simplest candidate whose
// score is within one standard error of the best one's wins (the
// "one-standard-error rule" of cross-validation). A rotation fitted to a few
// distant references extrapolates the drift wrongly; with too few
// references to tell, the field stays constant. The candidates' scale is
// that of the translation prior: prior_weight at the distance radius_m.
double choose_rotation_prior(const std::vector<ReferenceError>& refs, const CorrectionOptions& o) {
  if (refs.size() < 3) return kConstant;
  const double unit = o.prior_weight * o.radius_m * o.radius_m;
  const std::array<double, 5> candidates{kConstant, 100 * unit, 10 * unit, unit, 0.1 * unit};
  std::array<double, 5> score{}, standard_error{};
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const auto predicted = held_out_predictions(refs, o, candidates[c]);
    std::vector<double> e;
    for (std::size_t k = 0; k < refs.size(); ++k) e.push_back((refs[k].error() - predicted[k].local).norm());
    const double n = static_cast<double>(e.size());
    double mean = 0, var = 0;
    for (double x : e) mean += x / n;
    for (double x : e) var += (x - mean) * (x - mean) / (n - 1);
    score[c] = mean, standard_error[c] = std::sqrt(var / n);
  }
  const std::size_t best = static_cast<std::size_t>(std::min_element(score.begin(), score.end()) - score.begin());
  for (std::size_t c = 0; c < candidates.size(); ++c)
    if (score[c] <= score[best] + standard_error[best]) return candidates[c];
  return kConstant;
}

}  // namespace

std::optional<CorrectionResult> correct_drift(const std::vector<rfid::TagResult>& results,
                                              const core::Trajectory& trajectory, const CorrectionOptions& o) {
  CorrectionResult out;
  for (const auto& r : results) {
    auto e = reference_error(r);
    if (!e) continue;
    e->path_s = path_position(trajectory, e->estimated.head<2>());
    out.references.push_back(*e);
  }
  if (out.references.empty()) return std::nullopt;
  // A reference is left out when its neighbours predict its error far worse
  // than they predict one another's: beyond outlier_m, and beyond 10x the
  // typical residual. On a drifting trajectory (odometry: metres of error
  // that vary along the path) every prediction misses by decimetres, and a
  // fixed bound alone would throw out the very references that correct it.
  while (out.references.size() >= 3) {
    std::size_t worst = 0;
    double worst_residual = -1.0;
    std::vector<double> residuals;
    const auto predicted = held_out_predictions(out.references, o, kConstant);
    for (std::size_t k = 0; k < out.references.size(); ++k) {
      const double residual = (out.references[k].error() - predicted[k].local).head<2>().norm();
      residuals.push_back(residual);
      if (residual > worst_residual) worst_residual = residual, worst = k;
    }
    // The lower quartile: a moved reference also spoils its neighbours'
    // predictions, so the median of a few references is no clean scale.
    std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 4, residuals.end());
    const double typical = residuals[residuals.size() / 4];
    if (!(worst_residual > std::max(o.outlier_m, 10.0 * typical))) break;
    out.rejected.push_back({out.references[worst], worst_residual});
    out.references.erase(out.references.begin() + static_cast<std::ptrdiff_t>(worst));
  }
  out.mean_error = mean_error(out.references, -1);
  out.rotation_prior_m2 = choose_rotation_prior(out.references, o);
  for (const auto& r : results) {
    if (r.estimate.status == rfid::TagStatus::kNotLocated) continue;
    const Eigen::Vector3d p = r.estimate.position;
    const double s = path_position(trajectory, p.head<2>());
    Eigen::Vector3d mean = out.mean_error, local =
        local_correction(out.references, out.mean_error, p, s, o, -1, out.rotation_prior_m2);
    if (!r.estimate.height_estimated) mean.z() = local.z() = 0.0;  // an assumed height stays as assumed
    out.mean_corrected[r.tag.epc] = p - mean;
    out.local_corrected[r.tag.epc] = p - local;
  }
  if (out.references.size() >= 2) {
    LeaveOneOut loo;
    const auto predicted = held_out_predictions(out.references, o, out.rotation_prior_m2);
    for (std::size_t k = 0; k < out.references.size(); ++k) {
      const auto& ref = out.references[k];
      loo.raw_m += ref.error().norm();
      loo.mean_m += (ref.estimated - predicted[k].mean - ref.surveyed).norm();
      const double local = (ref.estimated - predicted[k].local - ref.surveyed).norm();
      loo.local_m += local;
      loo.local_by_epc[ref.epc] = local;
      ++loo.n;
    }
    loo.raw_m /= loo.n, loo.mean_m /= loo.n, loo.local_m /= loo.n;
    out.leave_one_out = loo;
  }
  return out;
}

}  // namespace relock::correction
