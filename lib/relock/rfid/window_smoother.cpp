#include "relock/rfid/window_smoother.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace relock::rfid {
namespace {

// Huber on a Mahalanobis^2 m2 (k <= 0: quadratic): its cost, and the
// weight of the term's information in the Gauss-Newton step (IRLS).
double huber_cost(double m2, double k) { return k <= 0 || m2 <= k * k ? m2 : 2 * k * std::sqrt(m2) - k * k; }
double huber_weight(double m2, double k) { return k <= 0 || m2 <= k * k ? 1.0 : k / std::sqrt(m2); }

Eigen::Vector3d prior_residual(const core::Pose2D& x, const core::Pose2D& mu) {
  return {x.x - mu.x, x.y - mu.y, core::wrap_to_pi(x.yaw - mu.yaw)};
}

// Phase residuals (offsets at their optimum) and, when asked, each read's
// derivative over its anchor's pose and over the travel scale (the read's
// offset from its anchor stretches with it).
void phase_terms(const WindowProblem& pb, const std::vector<core::Pose2D>& x, double scale, std::vector<double>& e,
                 std::vector<Eigen::Vector3d>* jac, std::vector<double>* jac_scale = nullptr) {
  const std::size_t n = pb.reads.size();
  const bool scaled = jac_scale || scale != 1.0;  // else the reads as they are (no copies)
  e.resize(n);
  if (jac) jac->resize(n);
  if (jac_scale) jac_scale->assign(n, 0.0);
  std::vector<AnchorFrame> frames;
  frames.reserve(x.size());
  for (const auto& p : x) frames.emplace_back(p);
  for (std::size_t i = 0; i < n; ++i) {
    const AnchorFrame& f = frames[pb.segment[i]];
    if (!scaled) {
      e[i] = phase_residual(pb.reads[i], f, jac ? &(*jac)[i] : nullptr);
      continue;
    }
    PoseFitRead r = pb.reads[i];
    const Eigen::Vector2d& t = pb.read_travel[i];
    r.antenna += (scale - 1.0) * t;
    Eigen::Vector3d d;
    e[i] = phase_residual(r, f, jac || jac_scale ? &d : nullptr);
    if (jac) (*jac)[i] = d;
    // d a_world / d s is the travel turned into the world: the position
    // gradient (d.x, d.y) along it.
    if (jac_scale) (*jac_scale)[i] = d.x() * (f.cos_yaw * t.x() - f.sin_yaw * t.y()) + d.y() * (f.sin_yaw * t.x() + f.cos_yaw * t.y());
  }
  remove_piece_offsets(pb.reads, pb.n_pieces, e);
}

double scale_prior_cost(const WindowProblem& pb, double scale) {
  if (!(pb.travel_scale_std > 0)) return 0.0;
  const double z = (scale - 1.0) / pb.travel_scale_std;
  return z * z;
}

}  // namespace

Eigen::Vector3d odometry_link_residual(const core::Pose2D& a, const core::Pose2D& b, const core::Pose2D& z,
                                       Eigen::Matrix3d* ja, Eigen::Matrix3d* jb) {
  const core::Pose2D r = core::relative(b, a);
  if (ja || jb) {
    const double c = std::cos(a.yaw), s = std::sin(a.yaw), dx = b.x - a.x, dy = b.y - a.y;
    if (ja) *ja << -c, -s, -s * dx + c * dy, s, -c, -c * dx - s * dy, 0, 0, -1;
    if (jb) *jb << c, s, 0, -s, c, 0, 0, 0, 1;
  }
  return {r.x - z.x, r.y - z.y, core::wrap_to_pi(r.yaw - z.yaw)};
}

double window_cost(const WindowProblem& pb, const std::vector<core::Pose2D>& x, double scale) {
  if (scale != 1.0 && pb.read_travel.size() != pb.reads.size())
    throw std::invalid_argument("window_cost: a travel scale needs every read's travel from its anchor (read_travel)");
  std::vector<double> e;
  phase_terms(pb, x, scale, e, nullptr);
  double f = scale_prior_cost(pb, scale);
  for (std::size_t i = 0; i < e.size(); ++i) f += pb.piece_weight[pb.reads[i].piece] * e[i] * e[i];
  for (std::size_t j = 1; j < x.size(); ++j) {
    const Eigen::Vector3d r = odometry_link_residual(x[j - 1], x[j], scale_travel(pb.odometry[j], scale));
    f += huber_cost(r.dot(pb.odometry_information[j] * r), pb.odometry_huber);
  }
  const Eigen::Vector3d r0 = prior_residual(x[0], pb.prior);
  return f + r0.dot(pb.prior_information * r0);
}

void propagate_odometry_step(Eigen::Matrix3d& P, const core::Pose2D& from, const core::Pose2D& to, double travel,
                             const OdometryNoise& noise) {
  // First-order propagation of the pose error e = (dx, dy, dyaw) in the
  // frame `from` and `to` are given in: e' = F e + G n, n the step's own
  // error in the frame of the pose it starts from.
  const core::Pose2D step = core::relative(to, from);
  const double d = std::max(travel, 0.0);
  // The step is taken along its mid heading (core::integrate_wheels), so
  // its heading error also turns it sideways by half its length, to the
  // other side when it reverses.
  const double half = 0.5 * std::copysign(std::hypot(step.x, step.y), step.x);
  const double qs = noise.along * noise.along * d, qy = noise.yaw * noise.yaw * d, ql = noise.lateral * noise.lateral * d;
  Eigen::Matrix3d Q;
  Q << qs, 0, 0, 0, half * half * qy + ql, half * qy, 0, half * qy, qy;
  const double c = std::cos(from.yaw), s = std::sin(from.yaw);
  Eigen::Matrix3d F, G;
  F << 1, 0, -(to.y - from.y), 0, 1, to.x - from.x, 0, 0, 1;
  G << c, -s, 0, s, c, 0, 0, 0, 1;
  P = F * P * F.transpose() + G * Q * G.transpose();
}

Eigen::Matrix3d odometry_increment_covariance(const std::vector<core::Pose2D>& path, const std::vector<double>& travel,
                                              const OdometryNoise& noise) {
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  if (path.empty()) return P;
  core::Pose2D prev{0.0, 0.0, 0.0};
  for (std::size_t k = 1; k < path.size(); ++k) {
    const core::Pose2D cur = core::relative(path[k], path[0]);
    propagate_odometry_step(P, prev, cur, k < travel.size() ? travel[k] : 0.0, noise);
    prev = cur;
  }
  return P;
}

namespace {

// The cost's Gauss-Newton normal equations at (x, scale): H and g over the
// poses, 3 per anchor, and the travel scale last when `scaled`.
struct Linearization {
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  std::vector<double> e;  // the phase residuals
  // With `groups`: the odometry links' and the priors' (anchor, scale)
  // parts of H, and the odometry's chi^2 at the IRLS weights (the phases'
  // part of H is the rest).
  bool groups = false;
  Eigen::MatrixXd H_odometry, H_prior;
  double odometry_chi2 = 0.0;
};

void linearize(const WindowProblem& pb, bool scaled, const std::vector<core::Pose2D>& x, double scale, Linearization& L) {
  const std::size_t M = x.size(), D = 3 * M + (scaled ? 1 : 0), ks = 3 * M;  // ks: the scale's index
  auto& H = L.H;
  auto& g = L.g;
  auto& e = L.e;
  H.setZero(D, D);
  g.setZero(D);
  if (L.groups) {
    L.H_odometry.setZero(D, D);
    L.H_prior.setZero(D, D);
    L.odometry_chi2 = 0.0;
  }
  thread_local std::vector<Eigen::Vector3d> jac;
  thread_local std::vector<double> e_scale;
  phase_terms(pb, x, scale, e, &jac, scaled ? &e_scale : nullptr);
  // Per piece: sum (J_i - m)(J_i - m)^T = sum J_i J_i^T - n m m^T, m the
  // mean row (dense over the anchors the piece touches, and the scale).
  std::vector<Eigen::VectorXd> mean(pb.n_pieces, Eigen::VectorXd::Zero(D));
  std::vector<std::size_t> count(pb.n_pieces, 0);
  for (std::size_t i = 0; i < e.size(); ++i) {
    const int p = pb.reads[i].piece;
    const double w = pb.piece_weight[p];
    const int k = 3 * pb.segment[i];
    H.block<3, 3>(k, k) += w * jac[i] * jac[i].transpose();
    g.segment<3>(k) += w * jac[i] * e[i];
    mean[p].segment<3>(k) += jac[i];
    if (scaled) {
      const double js = e_scale[i];
      H.block<3, 1>(k, ks) += w * jac[i] * js;
      H.block<1, 3>(ks, k) += w * js * jac[i].transpose();
      H(ks, ks) += w * js * js;
      g(ks) += w * js * e[i];
      mean[p](ks) += js;
    }
    count[p]++;
  }
  for (std::size_t p = 0; p < pb.n_pieces; ++p)
    if (count[p]) H -= pb.piece_weight[p] / static_cast<double>(count[p]) * mean[p] * mean[p].transpose();
  const Eigen::MatrixXd H_phase = L.groups ? H : Eigen::MatrixXd();
  for (std::size_t j = 1; j < M; ++j) {
    Eigen::Matrix3d Ja, Jb;
    const Eigen::Vector3d r = odometry_link_residual(x[j - 1], x[j], scale_travel(pb.odometry[j], scale), &Ja, &Jb);
    const Eigen::Matrix3d W = huber_weight(r.dot(pb.odometry_information[j] * r), pb.odometry_huber) * pb.odometry_information[j];
    if (L.groups) L.odometry_chi2 += r.dot(W * r);
    const int ka = 3 * static_cast<int>(j - 1), kb = 3 * static_cast<int>(j);
    H.block<3, 3>(ka, ka) += Ja.transpose() * W * Ja;
    H.block<3, 3>(kb, kb) += Jb.transpose() * W * Jb;
    H.block<3, 3>(ka, kb) += Ja.transpose() * W * Jb;
    H.block<3, 3>(kb, ka) += Jb.transpose() * W * Ja;
    g.segment<3>(ka) += Ja.transpose() * W * r;
    g.segment<3>(kb) += Jb.transpose() * W * r;
    if (scaled) {
      // The residual's derivative over the scale: minus the odometry's translation.
      const Eigen::Vector3d WJs = W * Eigen::Vector3d(-pb.odometry[j].x, -pb.odometry[j].y, 0.0);
      const Eigen::Vector3d ha = Ja.transpose() * WJs, hb = Jb.transpose() * WJs;
      H.block<3, 1>(ka, ks) += ha;
      H.block<3, 1>(kb, ks) += hb;
      H.block<1, 3>(ks, ka) += ha.transpose();
      H.block<1, 3>(ks, kb) += hb.transpose();
      H(ks, ks) += Eigen::Vector3d(-pb.odometry[j].x, -pb.odometry[j].y, 0.0).dot(WJs);
      g(ks) += WJs.dot(r);
    }
  }
  if (L.groups) L.H_odometry = H - H_phase;
  H.block<3, 3>(0, 0) += pb.prior_information;
  g.segment<3>(0) += pb.prior_information * prior_residual(x[0], pb.prior);
  if (L.groups) L.H_prior.block<3, 3>(0, 0) = pb.prior_information;
  if (scaled) {
    const double q = 1.0 / (pb.travel_scale_std * pb.travel_scale_std);
    H(ks, ks) += q;
    g(ks) += q * (scale - 1.0);
    if (L.groups) L.H_prior(ks, ks) = q;
  }
}

// Levenberg-Marquardt from (x, scale), the scale moving only when
// `scaled`; leaves L linearized at the solution. Returns the iterations.
int levenberg_marquardt(const WindowProblem& pb, bool scaled, std::vector<core::Pose2D>& x, double& scale, int max_iterations,
                        Linearization& L) {
  const std::size_t M = x.size(), ks = 3 * M;
  double cost = window_cost(pb, x, scale), lambda = 1e-3;
  int it = 0;
  for (; it < max_iterations; ++it) {
    linearize(pb, scaled, x, scale, L);
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd A = L.H;
      A.diagonal() += lambda * (L.H.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd dx = A.ldlt().solve(-L.g);
      std::vector<core::Pose2D> trial = x;
      for (std::size_t j = 0; j < M; ++j)
        trial[j] = {x[j].x + dx[3 * j], x[j].y + dx[3 * j + 1], core::wrap_to_pi(x[j].yaw + dx[3 * j + 2])};
      const double trial_scale = scaled ? scale + dx[ks] : scale;
      const double c = window_cost(pb, trial, trial_scale);
      if (c < cost) {
        improved = true;
        const double gain = cost - c;
        x = trial, scale = trial_scale, cost = c, lambda = std::max(lambda / 3, 1e-9);
        if (gain < 1e-10 * (1 + cost) || dx.lpNorm<Eigen::Infinity>() < 1e-7) it = max_iterations;
      } else {
        lambda *= 5;
      }
    }
    if (!improved) break;
  }
  L.groups = pb.variance_components;  // the solution's statistics (smooth_window)
  linearize(pb, scaled, x, scale, L);
  L.groups = false;
  return it;
}

}  // namespace

WindowSolution smooth_window(const WindowProblem& pb, int max_iterations) {
  if (pb.travel_scale_std > 0 && pb.read_travel.size() != pb.reads.size())
    throw std::invalid_argument("smooth_window: the travel scale needs every read's travel from its anchor (read_travel)");
  const std::size_t M = pb.poses.size(), P = 3 * M;
  std::vector<core::Pose2D> x = pb.poses;
  double scale = 1.0;
  Linearization L;
  WindowSolution out;
  out.iterations = levenberg_marquardt(pb, false, x, scale, max_iterations, L);
  bool scaled = false;
  if (pb.travel_scale_std > 0) {
    // The score test of the travel scale at the solution without it: the
    // cost the scale's Newton step would save with the poses following,
    // g_s'^2 / S (S the scale's information with the poses marginalized,
    // its prior included), a likelihood ratio (chi^2, 1 dof). Only a
    // window whose phases ask for it that strongly (a slip) gets the
    // unknown; any other keeps its solution without it.
    Linearization F;
    linearize(pb, true, x, 1.0, F);
    const Eigen::LDLT<Eigen::MatrixXd> Hxx(F.H.topLeftCorner(P, P));
    const Eigen::VectorXd hxs = F.H.topRightCorner(P, 1);
    const double S = F.H(P, P) - hxs.dot(Hxx.solve(hxs));
    const double score = F.g(P) - hxs.dot(Hxx.solve(F.g.head(P)));
    out.travel_scale_chi2 = S > 0 ? score * score / S : 0.0;
    if (out.travel_scale_chi2 >= pb.travel_scale_min_chi2) {
      out.iterations += levenberg_marquardt(pb, true, x, scale, max_iterations, L);
      scaled = true;
    }
  }
  out.poses = x;
  // The poses' covariance is their marginal: the scale's uncertainty included.
  const std::size_t D = P + (scaled ? 1 : 0);
  const Eigen::MatrixXd full = L.H.ldlt().solve(Eigen::MatrixXd::Identity(D, D));
  out.covariance = full.topLeftCorner(P, P);
  if (scaled) {
    out.travel_scale = scale;
    out.travel_scale_std = std::sqrt(std::max(0.0, full(P, P)));
  }
  double ss = 0.0;
  for (double v : L.e) ss += v * v;
  out.rms = L.e.empty() ? 0.0 : std::sqrt(ss / static_cast<double>(L.e.size()));
  if (!pb.variance_components) return out;
  // The groups' chi^2 and redundancy (Helmert): Q H_g's trace is what the
  // solution took from group g; the phases' part of H is the Schur
  // complement of their offsets, whose elimination takes one more each.
  for (std::size_t i = 0; i < L.e.size(); ++i) out.phase_chi2 += pb.piece_weight[pb.reads[i].piece] * L.e[i] * L.e[i];
  const Eigen::MatrixXd QHo = full * L.H_odometry, QHp = full * (L.H - L.H_odometry - L.H_prior);
  out.odometry_chi2 = L.odometry_chi2;
  out.odometry_redundancy = 3.0 * static_cast<double>(M > 0 ? M - 1 : 0) - QHo.trace();
  std::vector<char> used(pb.n_pieces, 0);
  for (const auto& r : pb.reads) used[r.piece] = 1;
  const double offsets = static_cast<double>(std::count(used.begin(), used.end(), 1));
  out.phase_redundancy = static_cast<double>(L.e.size()) - offsets - QHp.trace();
  out.odometry_phase_coupling = (QHo * QHp).trace();
  return out;
}

double phase_variance_factor(const WindowSolution& s) {
  if (!(s.odometry_phase_coupling > 0)) return 1.0;
  return 1.0 + (s.odometry_chi2 - s.odometry_redundancy) / s.odometry_phase_coupling;
}

}  // namespace relock::rfid
