#include "relock/rfid/phase_filter.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace relock::rfid {

void PhaseFilter::reset(const core::Pose2D& pose, const Eigen::Matrix3d& covariance) {
  pose_ = pose;
  P_ = 0.5 * (covariance + covariance.transpose());
  pieces_.clear();
}

void PhaseFilter::predict(const core::Pose2D& step, double var_along, double var_yaw, double var_lateral) {
  // The step in the world frame; the Jacobian of core::compose over the
  // heading is exact, reversing included (a step's direction is then
  // opposite to the heading).
  const double c0 = std::cos(pose_.yaw), s0 = std::sin(pose_.yaw);
  const Eigen::Vector2d w(c0 * step.x - s0 * step.y, s0 * step.x + c0 * step.y);
  const double ds = w.norm(), mid = pose_.yaw + 0.5 * step.yaw;
  const Eigen::Vector2d u = ds > 0.0 ? Eigen::Vector2d(w / ds) : Eigen::Vector2d(std::cos(mid), std::sin(mid));
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 2) = -w.y();
  F(1, 2) = w.x();
  // Noise on the travel (along the step), the turn (which also turns the
  // step by half of itself) and sideways.
  Eigen::Matrix3d G;
  G << u.x(), -0.5 * w.y(), -u.y(), u.y(), 0.5 * w.x(), u.x(), 0, 1, 0;
  const Eigen::Matrix3d Q = Eigen::Vector3d(var_along, var_yaw, var_lateral).asDiagonal();
  const Eigen::Index n = P_.rows();
  P_.topLeftCorner<3, 3>() = (F * P_.topLeftCorner<3, 3>() * F.transpose() + G * Q * G.transpose()).eval();
  if (n > 3) {
    P_.topRightCorner(3, n - 3) = (F * P_.topRightCorner(3, n - 3)).eval();
    P_.bottomLeftCorner(n - 3, 3) = P_.topRightCorner(3, n - 3).transpose();
  }
  pose_ = core::compose(pose_, step);
}

void PhaseFilter::remove(std::map<Key, Piece>::iterator it) {
  const Eigen::Index slot = it->second.slot, n = P_.rows(), tail = n - 1 - slot;
  if (tail > 0) {
    P_.block(slot, 0, tail, n) = P_.block(slot + 1, 0, tail, n).eval();
    P_.block(0, slot, n, tail) = P_.block(0, slot + 1, n, tail).eval();
  }
  P_.conservativeResize(n - 1, n - 1);
  pieces_.erase(it);
  for (auto& [key, p] : pieces_)
    if (p.slot > slot) --p.slot;
}

void PhaseFilter::drop_stale(double t) {
  for (auto it = pieces_.begin(); it != pieces_.end();) {
    auto here = it++;
    if (t - here->second.t > max_gap_s_) remove(here);
  }
}

bool PhaseFilter::update(const PhaseObservation& r, bool measured, double gate_chi2) {
  last_nis_ = last_own_nis_ = last_independence_ = 0.0;  // an unmeasured update tests nothing
  const double c = std::cos(pose_.yaw), s = std::sin(pose_.yaw);
  const Eigen::Vector2d ant(pose_.x + c * r.lever.x() - s * r.lever.y(), pose_.y + s * r.lever.x() + c * r.lever.y());
  const Eigen::Vector3d d(ant.x() - r.tag_position.x(), ant.y() - r.tag_position.y(), r.antenna_z - r.tag_position.z());
  const double range = d.norm();
  // The phase's derivative over the pose: the antenna turns with the heading.
  const Eigen::Vector2d dant_dyaw(-s * r.lever.x() - c * r.lever.y(), c * r.lever.x() - s * r.lever.y());
  const Eigen::RowVector3d H(r.wavenumber * d.x() / range, r.wavenumber * d.y() / range,
                             r.wavenumber * d.head<2>().dot(dant_dyaw) / range);
  const Key key{r.tag, r.port, r.freq};
  auto it = pieces_.find(key);
  if (it != pieces_.end() && (r.t - it->second.t > max_gap_s_ || (ant - it->second.where).norm() > max_gap_m_)) {
    remove(it);
    it = pieces_.end();
  }
  Link* link = nullptr;
  if (link_window_m_ > 0) {
    link = &links_.try_emplace(key, Link{LinkResiduals(link_window_m_)}).first->second;
    if (link->seen) link->travel += (ant - link->last).norm();
    link->last = ant;
    link->seen = true;
  }
  const Eigen::Index n = P_.rows();
  if (it == pieces_.end()) {
    // A new piece: its first read fixes its offset (phase - prediction)
    // and says nothing of the pose.
    P_.conservativeResize(n + 1, n + 1);
    const Eigen::RowVectorXd cross = -H * P_.topRows(3).leftCols(n);
    P_.block(n, 0, 1, n) = cross;
    P_.block(0, n, n, 1) = cross.transpose();
    P_(n, n) = (H * P_.topLeftCorner<3, 3>() * H.transpose())(0, 0) + r.variance;
    pieces_[key] = {n, r.t, ant, r.phase - r.wavenumber * range};
    return true;
  }
  Piece& p = it->second;
  const double moved = (ant - p.where).norm();
  // Multipath as the piece's offset wandering with the antenna's travel
  // (then each read's own noise is white), or as reads that share their
  // error over correlation_m.
  double variance = r.variance;
  if (offset_walk_ > 0)
    P_(p.slot, p.slot) += offset_walk_ * moved;
  else if (correlation_m_ > 0)
    variance *= std::max(1.0, correlation_m_ / std::max(moved, 1e-6));
  if (link) {
    // The link's own error variance, from its innovations: their square
    // less what the pose's and the offset's uncertainty explain of it.
    const auto& lr = link->residuals;
    const double m = static_cast<double>(lr.size());
    const double own = (m * lr.error_variance() + link_prior_reads_ * r.variance) / (m + link_prior_reads_);
    // Shared over the link's own correlation length, as phase_std is over
    // correlation_m; never below the configured weight.
    variance = std::max(variance, own * std::max(1.0, lr.correlation_m(link_lag_m_) / std::max(moved, 1e-6)));
  }
  const Eigen::VectorXd PH = P_.leftCols(3) * H.transpose() + P_.col(p.slot);
  const double S = H * PH.head<3>() + PH(p.slot) + variance;
  double innovation = 0.0;
  if (measured) {
    innovation = std::remainder(r.phase - r.wavenumber * range - p.offset, 2 * M_PI);
    last_nis_ = innovation * innovation / S;
    last_own_nis_ = innovation * innovation / (S - variance + r.variance);
    last_independence_ = correlation_m_ > 0 && offset_walk_ <= 0 ? std::min(1.0, moved / correlation_m_) : 1.0;
    if (gate_chi2 > 0 && innovation * innovation > gate_chi2 * S) return false;
    if (link) link->residuals.add(link->travel, innovation, S - variance);
  }
  p.t = r.t;
  p.where = ant;
  if (measured) {
    const Eigen::VectorXd dx = PH * (innovation / S);
    pose_ = {pose_.x + dx(0), pose_.y + dx(1), core::wrap_to_pi(pose_.yaw + dx(2))};
    for (auto& [k, q] : pieces_) q.offset += dx(q.slot);
  }
  P_ -= PH * PH.transpose() / S;
  return true;
}

void FilterHealth::add(double travel, double independence, double own_nis) {
  if (independence > 0) reads_.push_back({travel, independence, independence * own_nis});
}

void FilterHealth::advance(double travel) {
  while (!reads_.empty() && reads_.front().travel < travel - window_m_) reads_.pop_front();
}

double FilterHealth::dof() const {
  double w = 0.0;
  for (const auto& r : reads_) w += r.weight;
  return w;
}

double FilterHealth::statistic() const {
  double w = 0.0, wz = 0.0;
  for (const auto& r : reads_) w += r.weight, wz += r.weighted_nis;
  return w > 0 ? wz / w : 0.0;
}

double FilterHealth::threshold() const {
  // chi^2's 99.9 % quantile by Wilson-Hilferty, for a dof that need not be
  // whole: 3 % above the exact one at 1 dof (11.16 against 10.83), 0.5 %
  // at 10, closer beyond.
  if (!judged()) return 0.0;
  constexpr double kZ = 3.0902;  // the normal's 99.9 % quantile
  const double dof = this->dof(), a = 2.0 / (9.0 * dof), c = 1.0 - a + kZ * std::sqrt(a);
  return c * c * c;
}

}  // namespace relock::rfid
