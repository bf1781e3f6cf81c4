#include "relock/rfid/pose_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <nlopt.hpp>
#include <stdexcept>

namespace relock::rfid {

namespace {

Eigen::Vector2d antenna_in_frame(const PoseFitRead& r, const AnchorFrame& f) {
  if (!r.moves) return r.antenna;
  const double c = f.cos_yaw, s = f.sin_yaw;
  return {f.pose.x + c * r.antenna.x() - s * r.antenna.y(), f.pose.y + s * r.antenna.x() + c * r.antenna.y()};
}

}  // namespace

Eigen::Vector2d antenna_in_world(const PoseFitRead& r, const core::Pose2D& pose) {
  return antenna_in_frame(r, AnchorFrame(pose));
}

double phase_residual(const PoseFitRead& r, const AnchorFrame& frame, Eigen::Vector3d* d_pose) {
  const core::Pose2D& pose = frame.pose;
  const Eigen::Vector2d a = antenna_in_frame(r, frame);
  const Eigen::Vector3d diff(a.x() - r.tag.x(), a.y() - r.tag.y(), r.antenna_z - r.tag.z());
  const double d = std::max(diff.norm(), 1e-9);
  if (d_pose) {
    if (r.moves) {
      // d a / d yaw is the antenna's offset from the anchor turned by 90 degrees.
      const double gx = r.wavenumber * diff.x() / d, gy = r.wavenumber * diff.y() / d;
      *d_pose = {gx, gy, -gx * (a.y() - pose.y) + gy * (a.x() - pose.x)};
    } else {
      d_pose->setZero();
    }
  }
  return r.wavenumber * d - r.phase;
}

double phase_residual(const PoseFitRead& r, const core::Pose2D& pose, Eigen::Vector3d* d_pose) {
  return phase_residual(r, AnchorFrame(pose), d_pose);
}

void remove_piece_offsets(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, std::vector<double>& residual) {
  // Scratch kept per thread: this runs at every cost evaluation of every fit.
  thread_local std::vector<double> mean;
  thread_local std::vector<std::size_t> count;
  mean.assign(n_pieces, 0.0);
  count.assign(n_pieces, 0);
  for (std::size_t i = 0; i < reads.size(); ++i) mean[reads[i].piece] += residual[i], count[reads[i].piece]++;
  for (std::size_t p = 0; p < n_pieces; ++p)
    if (count[p]) mean[p] /= static_cast<double>(count[p]);
  for (std::size_t i = 0; i < reads.size(); ++i) residual[i] -= mean[reads[i].piece];
}

namespace {

struct Evaluation {
  std::vector<double> residual;        // with the best offsets
  std::vector<Eigen::Vector3d> ddist;  // d(k d) / d(x, y, yaw); zero for fixed reads
};

void evaluate(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& pose, bool with_jacobian,
              Evaluation& ev) {
  ev.residual.resize(reads.size());
  if (with_jacobian) ev.ddist.resize(reads.size());
  const AnchorFrame frame(pose);
  for (std::size_t i = 0; i < reads.size(); ++i)
    ev.residual[i] = phase_residual(reads[i], frame, with_jacobian ? &ev.ddist[i] : nullptr);
  remove_piece_offsets(reads, n_pieces, ev.residual);
}

struct Problem {
  const std::vector<PoseFitRead>* reads;
  std::size_t n_pieces;
};

double objective(unsigned, const double* x, double* grad, void* data) {
  const auto& pb = *static_cast<const Problem*>(data);
  Eigen::Vector3d g;
  const double f = pose_cost(*pb.reads, pb.n_pieces, {x[0], x[1], x[2]}, grad ? &g : nullptr);
  if (grad)
    for (int k = 0; k < 3; ++k) grad[k] = g[k];
  return f;
}

}  // namespace

double pose_cost(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& pose,
                 Eigen::Vector3d* gradient) {
  // evaluate() and remove_piece_offsets() in two passes over the reads
  // instead of four, with the same sums in the same order (the same cost to
  // the bit): this runs at every evaluation of every fit, thousands a second.
  thread_local std::vector<double> residual, mean;
  thread_local std::vector<std::size_t> count;
  thread_local std::vector<Eigen::Vector3d> ddist;
  const std::size_t n = reads.size();
  residual.resize(n);
  if (gradient) ddist.resize(n);
  mean.assign(n_pieces, 0.0);
  count.assign(n_pieces, 0);
  const AnchorFrame frame(pose);
  for (std::size_t i = 0; i < n; ++i) {
    residual[i] = phase_residual(reads[i], frame, gradient ? &ddist[i] : nullptr);
    mean[reads[i].piece] += residual[i], count[reads[i].piece]++;
  }
  for (std::size_t p = 0; p < n_pieces; ++p)
    if (count[p]) mean[p] /= static_cast<double>(count[p]);
  double f = 0.0;
  if (gradient) gradient->setZero();
  for (std::size_t i = 0; i < n; ++i) {
    const double e = residual[i] - mean[reads[i].piece];
    f += e * e;
    // The offsets are optimal, so their own derivative terms vanish.
    if (gradient) *gradient += 2.0 * e * ddist[i];
  }
  return f;
}

double independent_reads(double travel, double n, double correlation_m) {
  return n < 2 ? 1.0 : std::clamp(travel * n / (n - 1) / correlation_m, 1.0, n);
}

Eigen::Matrix3d moving_information(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& pose,
                                   double phase_std, double correlation_m, const std::vector<double>* offset_variance) {
  const AnchorFrame frame(pose);
  std::vector<Eigen::Vector3d> sum(n_pieces, Eigen::Vector3d::Zero());
  std::vector<Eigen::Matrix3d> outer(n_pieces, Eigen::Matrix3d::Zero());
  std::vector<std::size_t> count(n_pieces, 0);
  std::vector<double> travel(n_pieces, 0.0);
  std::vector<const PoseFitRead*> last(n_pieces, nullptr);
  for (const auto& r : reads) {
    if (!r.moves) continue;
    const std::size_t p = static_cast<std::size_t>(r.piece);
    Eigen::Vector3d g;
    phase_residual(r, frame, &g);
    sum[p] += g;
    outer[p] += g * g.transpose();
    count[p]++;
    // A piece's reads are in time order: its travel is the path through them.
    if (last[p]) travel[p] += (r.antenna - last[p]->antenna).norm();
    last[p] = &r;
  }
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  for (std::size_t p = 0; p < n_pieces; ++p) {
    const double prior = offset_variance ? 1.0 / (*offset_variance)[p] : 0.0;
    // Without a prior a lone read's information all goes to its offset.
    if (count[p] == 0 || (count[p] == 1 && !(prior > 0))) continue;
    const double n = static_cast<double>(count[p]);
    const double w = independent_reads(travel[p], n, correlation_m) / n / (phase_std * phase_std);  // each read's weight
    // The offset eliminated (Schur complement of the pose-offset
    // information): w (sum g g^T) - w^2 (sum g)(sum g)^T / (w n + prior).
    info += w * outer[p] - (w * w / (w * n + prior)) * sum[p] * sum[p].transpose();
  }
  return info;
}

std::vector<double> pose_residuals(const std::vector<PoseFitRead>& reads, std::size_t n_pieces,
                                   const core::Pose2D& pose) {
  Evaluation ev;
  evaluate(reads, n_pieces, pose, false, ev);
  return ev.residual;
}

PoseFit fit_pose(const std::vector<PoseFitRead>& reads, std::size_t n_pieces, const core::Pose2D& start,
                 const PoseFitOptions& o, const std::vector<double>& travel) {
  PoseFit out;
  out.n_reads = reads.size();
  Problem pb{&reads, n_pieces};
  nlopt::opt opt(nlopt::LD_LBFGS, 3);
  opt.set_min_objective(objective, &pb);
  opt.set_xtol_abs(1e-7);
  opt.set_ftol_rel(1e-12);
  opt.set_maxeval(o.max_evaluations);
  std::vector<double> x{start.x, start.y, start.yaw};
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const nlopt::roundoff_limited&) {
    // x is the best point found, as good as the cost's precision allows.
  } catch (const std::runtime_error&) {
    // NLopt's generic failure: the cost below says how good x is.
  }
  out.pose = {x[0], x[1], core::wrap_to_pi(x[2])};

  // Covariance: sigma^2 (J^T J)^-1 over the pose, the offsets eliminated
  // (each piece's Jacobian rows centred on their mean: the Schur complement).
  Evaluation ev;
  evaluate(reads, n_pieces, out.pose, true, ev);
  std::vector<Eigen::Vector3d> mean_j(n_pieces, Eigen::Vector3d::Zero());
  std::vector<std::size_t> count(n_pieces, 0);
  for (std::size_t i = 0; i < reads.size(); ++i) {
    mean_j[reads[i].piece] += ev.ddist[i];
    count[reads[i].piece]++;
  }
  for (std::size_t p = 0; p < n_pieces; ++p)
    if (count[p]) mean_j[p] /= static_cast<double>(count[p]);
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  double cost = 0.0;
  for (std::size_t i = 0; i < reads.size(); ++i) {
    const Eigen::Vector3d j = ev.ddist[i] - mean_j[reads[i].piece];
    info += j * j.transpose();
    cost += ev.residual[i] * ev.residual[i];
  }
  out.cost = cost;
  out.rms = reads.empty() ? 0.0 : std::sqrt(cost / static_cast<double>(reads.size()));
  std::size_t used = 0;
  for (std::size_t p = 0; p < n_pieces; ++p) used += count[p] > 0;
  out.n_pieces = used;
  const double dof = static_cast<double>(reads.size()) - 3.0 - static_cast<double>(used);
  const double s2 = std::max(dof > 0 ? cost / dof : cost, o.min_phase_std * o.min_phase_std);
  double inflation = 1.0;
  if (!travel.empty()) {
    double independent = 0.0;
    for (std::size_t p = 0; p < n_pieces; ++p)
      if (count[p]) independent += std::min<double>(count[p], std::max(1.0, travel[p] / o.read_correlation_m));
    if (independent > 0) inflation = std::max(1.0, static_cast<double>(reads.size()) / independent);
  }
  // A direction the reads leave free must show as a huge variance, not as
  // whatever a solver returns for a singular matrix.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(info);
  const Eigen::Vector3d ev3 = eig.eigenvalues();
  const double floor = std::max(ev3.maxCoeff() * 1e-12, 1e-12);
  out.covariance = s2 * inflation * eig.eigenvectors() *
                   ev3.unaryExpr([&](double v) { return 1.0 / std::max(v, floor); }).asDiagonal() *
                   eig.eigenvectors().transpose();
  return out;
}

}  // namespace relock::rfid
