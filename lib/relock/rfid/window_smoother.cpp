#include "relock/rfid/window_smoother.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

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
// derivative over its anchor's pose.
void phase_terms(const WindowProblem& pb, const std::vector<core::Pose2D>& x, std::vector<double>& e,
                 std::vector<Eigen::Vector3d>* jac) {
  const std::size_t n = pb.reads.size();
  e.resize(n);
  if (jac) jac->resize(n);
  std::vector<AnchorFrame> frames;
  frames.reserve(x.size());
  for (const auto& p : x) frames.emplace_back(p);
  for (std::size_t i = 0; i < n; ++i) e[i] = phase_residual(pb.reads[i], frames[pb.segment[i]], jac ? &(*jac)[i] : nullptr);
  remove_piece_offsets(pb.reads, pb.n_pieces, e);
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

double window_cost(const WindowProblem& pb, const std::vector<core::Pose2D>& x) {
  std::vector<double> e;
  phase_terms(pb, x, e, nullptr);
  double f = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) f += pb.piece_weight[pb.reads[i].piece] * e[i] * e[i];
  for (std::size_t j = 1; j < x.size(); ++j) {
    const Eigen::Vector3d r = odometry_link_residual(x[j - 1], x[j], pb.odometry[j]);
    f += huber_cost(r.dot(pb.odometry_information[j] * r), pb.odometry_huber);
  }
  const Eigen::Vector3d r0 = prior_residual(x[0], pb.prior);
  return f + r0.dot(pb.prior_information * r0);
}

Eigen::Matrix3d odometry_increment_covariance(const std::vector<core::Pose2D>& path, const std::vector<double>& travel,
                                              const OdometryNoise& noise) {
  // First-order propagation of the pose error e = (dx, dy, dyaw) in
  // path[0]'s frame: e_k = F e_{k-1} + G n_k, n_k the step's own error in
  // the frame of the pose it starts from.
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  if (path.empty()) return P;
  core::Pose2D prev{0.0, 0.0, 0.0};
  for (std::size_t k = 1; k < path.size(); ++k) {
    const core::Pose2D cur = core::relative(path[k], path[0]);
    const core::Pose2D step = core::relative(cur, prev);
    const double d = std::max(k < travel.size() ? travel[k] : 0.0, 0.0);
    // The step is taken along its mid heading (core::integrate_wheels), so
    // its heading error also turns it sideways by half its length.
    const double half = 0.5 * std::hypot(step.x, step.y);
    const double qs = noise.along * noise.along * d, qy = noise.yaw * noise.yaw * d, ql = noise.lateral * noise.lateral * d;
    Eigen::Matrix3d Q;
    Q << qs, 0, 0, 0, half * half * qy + ql, half * qy, 0, half * qy, qy;
    const double c = std::cos(prev.yaw), s = std::sin(prev.yaw);
    Eigen::Matrix3d F, G;
    F << 1, 0, -(cur.y - prev.y), 0, 1, cur.x - prev.x, 0, 0, 1;
    G << c, -s, 0, s, c, 0, 0, 0, 1;
    P = F * P * F.transpose() + G * Q * G.transpose();
    prev = cur;
  }
  return P;
}

WindowSolution smooth_window(const WindowProblem& pb, int max_iterations) {
  const std::size_t M = pb.poses.size(), D = 3 * M;
  std::vector<core::Pose2D> x = pb.poses;
  double cost = window_cost(pb, x), lambda = 1e-3;
  Eigen::MatrixXd H(D, D);
  Eigen::VectorXd g(D);
  std::vector<double> e;
  std::vector<Eigen::Vector3d> jac;
  const auto linearize = [&]() {
    H.setZero();
    g.setZero();
    phase_terms(pb, x, e, &jac);
    // Per piece: sum (J_i - m)(J_i - m)^T = sum J_i J_i^T - n m m^T, m the
    // mean row (dense over the anchors the piece touches).
    std::vector<Eigen::VectorXd> mean(pb.n_pieces, Eigen::VectorXd::Zero(D));
    std::vector<std::size_t> count(pb.n_pieces, 0);
    for (std::size_t i = 0; i < e.size(); ++i) {
      const int p = pb.reads[i].piece;
      const double w = pb.piece_weight[p];
      const int k = 3 * pb.segment[i];
      H.block<3, 3>(k, k) += w * jac[i] * jac[i].transpose();
      g.segment<3>(k) += w * jac[i] * e[i];
      mean[p].segment<3>(k) += jac[i];
      count[p]++;
    }
    for (std::size_t p = 0; p < pb.n_pieces; ++p)
      if (count[p]) H -= pb.piece_weight[p] / static_cast<double>(count[p]) * mean[p] * mean[p].transpose();
    for (std::size_t j = 1; j < M; ++j) {
      Eigen::Matrix3d Ja, Jb;
      const Eigen::Vector3d r = odometry_link_residual(x[j - 1], x[j], pb.odometry[j], &Ja, &Jb);
      const Eigen::Matrix3d W = huber_weight(r.dot(pb.odometry_information[j] * r), pb.odometry_huber) * pb.odometry_information[j];
      const int ka = 3 * static_cast<int>(j - 1), kb = 3 * static_cast<int>(j);
      H.block<3, 3>(ka, ka) += Ja.transpose() * W * Ja;
      H.block<3, 3>(kb, kb) += Jb.transpose() * W * Jb;
      H.block<3, 3>(ka, kb) += Ja.transpose() * W * Jb;
      H.block<3, 3>(kb, ka) += Jb.transpose() * W * Ja;
      g.segment<3>(ka) += Ja.transpose() * W * r;
      g.segment<3>(kb) += Jb.transpose() * W * r;
    }
    H.block<3, 3>(0, 0) += pb.prior_information;
    g.segment<3>(0) += pb.prior_information * prior_residual(x[0], pb.prior);
  };
  int it = 0;
  for (; it < max_iterations; ++it) {
    linearize();
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd dx = A.ldlt().solve(-g);
      std::vector<core::Pose2D> trial = x;
      for (std::size_t j = 0; j < M; ++j)
        trial[j] = {x[j].x + dx[3 * j], x[j].y + dx[3 * j + 1], core::wrap_to_pi(x[j].yaw + dx[3 * j + 2])};
      const double c = window_cost(pb, trial);
      if (c < cost) {
        improved = true;
        const double gain = cost - c;
        x = trial, cost = c, lambda = std::max(lambda / 3, 1e-9);
        if (gain < 1e-10 * (1 + cost) || dx.lpNorm<Eigen::Infinity>() < 1e-7) it = max_iterations;
      } else {
        lambda *= 5;
      }
    }
    if (!improved) break;
  }
  linearize();
  WindowSolution out;
  out.poses = x;
  out.iterations = it;
  out.covariance = H.ldlt().solve(Eigen::MatrixXd::Identity(D, D));
  double ss = 0.0;
  for (double v : e) ss += v * v;
  out.rms = e.empty() ? 0.0 : std::sqrt(ss / static_cast<double>(e.size()));
  return out;
}

}  // namespace relock::rfid
