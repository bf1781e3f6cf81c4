#include "relock/correction/trajectory_refinement.h"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <iomanip>
#include <sstream>
#include <cmath>
#include <map>

#include "relock/core/error.h"
#include "relock/correction/drift_correction.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/pose_fit.h"
#include "relock/rfid/reference_tags.h"
#include "relock/rfid/tag_reads.h"
#include "relock/rfid/unwrap.h"
#include "relock/rfid/window_smoother.h"

namespace relock::correction {

void RefinementOptions::bind(core::IniSection& s) {
  s.add("refine_knot_spacing_m", knot_spacing_m, "trajectory: travel between two knots of the path's correction, m")
      .add("refine_knot_max_interval_s", knot_max_interval_s, "trajectory: and at most this time between two knots, s")
      .add("refine_phase_std", phase_std, "trajectory: std of one reference read's phase (noise and multipath), rad")
      .add("refine_read_correlation_m", read_correlation_m,
           "trajectory: reads closer than this along a phase piece share their error (one counts per this travel)")
      .add("refine_prior_std_xy", prior_std_xy,
           "trajectory: the prior toward the input trajectory, per knot, is the input's RMS error at the references "
           "(in the plane), at most this, m")
      .add("refine_prior_min_std_xy", prior_min_std_xy, "trajectory: and at least this, m")
      .add_degrees("refine_prior_std_yaw_deg", prior_std_yaw, "trajectory: its heading std, deg")
      .add("refine_max_input_error_m", max_input_error_m,
           "trajectory: an input further from the references (RMS error at them) is not refined (beyond the phases' "
           "reach), nor one closer than refine_prior_min_std_xy (nothing to refine); the local correction instead, m")
      .add("refine_link_gate_chi2", link_gate_chi2,
           "trajectory: a knot interval where the input and the odometry disagree beyond this Mahalanobis^2 (the "
           "odometry's noise) keeps no odometry link (a kidnap, a slip)")
      .add("refine_min_references", min_references,
           "trajectory: fewer references with phase pieces: no refinement (the local correction instead)")
      .add("refine_max_tag_rms", max_tag_rms,
           "trajectory: a reference whose phases the refined path fits worse (RMS, rad) is left out and the path refitted")
      .add("refine_max_rejected_share", max_rejected_share,
           "trajectory: more references than this share left out by refine_max_tag_rms: not refined (the local "
           "correction instead)")
      .add("refine_folds", folds, "trajectory: folds of the held-out score (references refitted without)");
}

void RefinementOptions::validate(const std::string& source) const {
  core::require_positive(source, "correction", "refine_knot_spacing_m", knot_spacing_m);
  core::require_positive(source, "correction", "refine_knot_max_interval_s", knot_max_interval_s);
  core::require_positive(source, "correction", "refine_phase_std", phase_std);
  core::require_positive(source, "correction", "refine_read_correlation_m", read_correlation_m);
  core::require_positive(source, "correction", "refine_prior_std_xy", prior_std_xy);
  core::require_positive(source, "correction", "refine_prior_min_std_xy", prior_min_std_xy);
  if (prior_min_std_xy > prior_std_xy)
    throw Error(source + ": [correction] refine_prior_min_std_xy must not exceed refine_prior_std_xy");
  core::require_positive(source, "correction", "refine_prior_std_yaw_deg", prior_std_yaw);
  core::require_positive(source, "correction", "refine_max_tag_rms", max_tag_rms);
  core::require_positive(source, "correction", "refine_max_input_error_m", max_input_error_m);
  core::require_positive(source, "correction", "refine_link_gate_chi2", link_gate_chi2);
  if (!(max_rejected_share >= 0 && max_rejected_share <= 1))
    throw Error(source + ": [correction] refine_max_rejected_share must be within [0, 1]");
  if (min_references < 1) throw Error(source + ": [correction] refine_min_references must be >= 1");
  if (folds < 2) throw Error(source + ": [correction] refine_folds must be >= 2");
}

namespace {

using core::Pose2D;

// One reference read: its phase-fit data (antenna in the robot's frame),
// the knot interval it falls in, and the robot's pose at it in the frames
// of the two knots by the shape's increments.
struct KnotRead {
  int knot = 0;      // the knot before it; the one after is knot + 1
  double f = 0.0;    // time fraction towards knot + 1
  Pose2D from_a, from_b;
  int tag = 0;       // index into Problem::tags
};

struct Problem {
  std::vector<double> t;         // knot times
  std::vector<Pose2D> input;     // the input trajectory at the knots (the weak prior, the start)
  std::vector<Pose2D> shape;     // the shape's poses at the knots
  std::vector<Pose2D> increment;  // [j]: shape's knot j in knot j-1's frame ([0] unused)
  std::vector<Eigen::Matrix3d> increment_information;
  Eigen::Matrix3d prior_information = Eigen::Matrix3d::Identity();
  std::vector<rfid::PoseFitRead> fit;  // per read (antenna in the robot's frame, moves)
  std::vector<KnotRead> at;            // per read
  std::vector<double> piece_weight;
  std::size_t n_pieces = 0;
  std::vector<std::string> tags;  // references with reads in the problem
  std::size_t links_cut = 0;
};

// An angle difference of a few radians at most, wrapped to (-pi, pi]
// without std::remainder (it was a fifth of the refinement's time).
double wrap_small(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

// The robot at a read: hung from both neighbouring knots by the shape's
// increments and blended by the time fraction (heading along the shorter
// arc), so that the refined path is continuous; `da`, `db` its derivative
// over each knot's pose.
Pose2D robot_at(const KnotRead& r, const rfid::AnchorFrame& a, const rfid::AnchorFrame& b, Eigen::Matrix3d* da = nullptr,
                Eigen::Matrix3d* db = nullptr) {
  const double ax = a.cos_yaw * r.from_a.x - a.sin_yaw * r.from_a.y, ay = a.sin_yaw * r.from_a.x + a.cos_yaw * r.from_a.y;
  const double bx = b.cos_yaw * r.from_b.x - b.sin_yaw * r.from_b.y, by = b.sin_yaw * r.from_b.x + b.cos_yaw * r.from_b.y;
  const double ayaw = a.pose.yaw + r.from_a.yaw, byaw = b.pose.yaw + r.from_b.yaw;
  const double f = r.f;
  if (da) *da << 1 - f, 0, -(1 - f) * ay, 0, 1 - f, (1 - f) * ax, 0, 0, 1 - f;
  if (db) *db << f, 0, -f * by, 0, f, f * bx, 0, 0, f;
  return {(1 - f) * (a.pose.x + ax) + f * (b.pose.x + bx), (1 - f) * (a.pose.y + ay) + f * (b.pose.y + by),
          wrap_small(ayaw + f * wrap_small(byaw - ayaw))};
}

// The robot at time t placed on the knot interval that holds it (the last
// one for t at the end): its fraction along it and its pose in both knots'
// frames by the shape's increments.
KnotRead place_on_knots(const std::vector<double>& knot_t, const std::vector<Pose2D>& shape_at_knots,
                        const core::Trajectory& shape, double t) {
  KnotRead r;
  const auto up = std::upper_bound(knot_t.begin(), knot_t.end(), t);
  r.knot = static_cast<int>(std::clamp<std::ptrdiff_t>(up - knot_t.begin() - 1, 0, static_cast<std::ptrdiff_t>(knot_t.size()) - 2));
  const double ta = knot_t[r.knot], tb = knot_t[r.knot + 1];
  r.f = std::clamp((t - ta) / (tb - ta), 0.0, 1.0);
  const Pose2D robot = *shape.interpolate(std::clamp(t, ta, tb));
  r.from_a = core::relative(robot, shape_at_knots[r.knot]);
  r.from_b = core::relative(robot, shape_at_knots[r.knot + 1]);
  return r;
}

Eigen::Vector3d pose_difference(const Pose2D& x, const Pose2D& mu) {
  return {x.x - mu.x, x.y - mu.y, core::wrap_to_pi(x.yaw - mu.yaw)};
}

// Phase residuals with each piece's best offset, and each read's derivative
// over (knot, knot + 1).
void phase_terms(const Problem& pb, const std::vector<Pose2D>& x, std::vector<double>& e,
                 std::vector<Eigen::Matrix<double, 6, 1>>* jac) {
  const std::size_t n = pb.fit.size();
  e.resize(n);
  if (jac) jac->resize(n);
  std::vector<rfid::AnchorFrame> knots;
  knots.reserve(x.size());
  for (const auto& p : x) knots.emplace_back(p);
  for (std::size_t i = 0; i < n; ++i) {
    const KnotRead& r = pb.at[i];
    Eigen::Matrix3d da, db;
    Eigen::Vector3d d;
    const Pose2D p = robot_at(r, knots[r.knot], knots[r.knot + 1], jac ? &da : nullptr, jac ? &db : nullptr);
    e[i] = rfid::phase_residual(pb.fit[i], p, jac ? &d : nullptr);
    if (jac) (*jac)[i] << da.transpose() * d, db.transpose() * d;
  }
  rfid::remove_piece_offsets(pb.fit, pb.n_pieces, e);
}

double cost(const Problem& pb, const std::vector<Pose2D>& x) {
  std::vector<double> e;
  phase_terms(pb, x, e, nullptr);
  double f = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) f += pb.piece_weight[pb.fit[i].piece] * e[i] * e[i];
  for (std::size_t j = 1; j < x.size(); ++j) {
    const Eigen::Vector3d r = rfid::odometry_link_residual(x[j - 1], x[j], pb.increment[j]);
    f += r.dot(pb.increment_information[j] * r);
  }
  for (std::size_t j = 0; j < x.size(); ++j) {
    const Eigen::Vector3d r = pose_difference(x[j], pb.input[j]);
    f += r.dot(pb.prior_information * r);
  }
  return f;
}

double phase_rms(const Problem& pb, const std::vector<Pose2D>& x) {
  std::vector<double> e;
  phase_terms(pb, x, e, nullptr);
  double ss = 0;
  for (double v : e) ss += v * v;
  return e.empty() ? 0.0 : std::sqrt(ss / static_cast<double>(e.size()));
}

// Levenberg-Marquardt on the sparse normal equations; the offsets
// eliminated per piece (its Jacobian rows centred on their mean: the Schur
// complement, dense over the knots the piece spans).
int solve(const Problem& pb, std::vector<Pose2D>& x, int max_iterations = 30) {
  const int M = static_cast<int>(x.size()), D = 3 * M;
  std::vector<double> e;
  std::vector<Eigen::Matrix<double, 6, 1>> jac;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd g(D);
  Eigen::SparseMatrix<double> H(D, D);
  const auto linearize = [&]() {
    triplets.clear();
    g.setZero();
    phase_terms(pb, x, e, &jac);
    const auto add = [&](int r, int c, const auto& block) {
      for (int i = 0; i < block.rows(); ++i)
        for (int k = 0; k < block.cols(); ++k) triplets.emplace_back(r + i, c + k, block(i, k));
    };
    // Per piece: its reads are contiguous (built piece by piece).
    for (std::size_t b = 0; b < e.size();) {
      const int piece = pb.fit[b].piece;
      std::size_t end = b;
      int first = pb.at[b].knot, last = pb.at[b].knot + 1;
      while (end < e.size() && pb.fit[end].piece == piece)
        first = std::min(first, pb.at[end].knot), last = std::max(last, pb.at[end].knot + 1), ++end;
      const double w = pb.piece_weight[piece];
      const int span = 3 * (last - first + 1);
      Eigen::MatrixXd block = Eigen::MatrixXd::Zero(span, span);
      Eigen::VectorXd mean = Eigen::VectorXd::Zero(span);
      for (std::size_t i = b; i < end; ++i) {
        const int k = 3 * (pb.at[i].knot - first);
        block.block<6, 6>(k, k) += w * jac[i] * jac[i].transpose();
        mean.segment<6>(k) += jac[i];
        g.segment<6>(3 * pb.at[i].knot) += w * jac[i] * e[i];
      }
      block -= w / static_cast<double>(end - b) * mean * mean.transpose();
      add(3 * first, 3 * first, block);
      b = end;
    }
    for (int j = 1; j < M; ++j) {
      Eigen::Matrix3d Ja, Jb;
      const Eigen::Vector3d r = rfid::odometry_link_residual(x[j - 1], x[j], pb.increment[j], &Ja, &Jb);
      const Eigen::Matrix3d& W = pb.increment_information[j];
      const int ka = 3 * (j - 1), kb = 3 * j;
      add(ka, ka, Eigen::Matrix3d(Ja.transpose() * W * Ja));
      add(kb, kb, Eigen::Matrix3d(Jb.transpose() * W * Jb));
      add(ka, kb, Eigen::Matrix3d(Ja.transpose() * W * Jb));
      add(kb, ka, Eigen::Matrix3d(Jb.transpose() * W * Ja));
      g.segment<3>(ka) += Ja.transpose() * W * r;
      g.segment<3>(kb) += Jb.transpose() * W * r;
    }
    for (int j = 0; j < M; ++j) {
      add(3 * j, 3 * j, pb.prior_information);
      g.segment<3>(3 * j) += pb.prior_information * pose_difference(x[j], pb.input[j]);
    }
    H.setFromTriplets(triplets.begin(), triplets.end());
  };
  double current = cost(pb, x), lambda = 1e-4;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  bool analyzed = false;
  int it = 0;
  for (; it < max_iterations; ++it) {
    linearize();
    if (!analyzed) ldlt.analyzePattern(H), analyzed = true;
    const Eigen::VectorXd diagonal = H.diagonal();
    bool improved = false, converged = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::SparseMatrix<double> A = H;
      for (int k = 0; k < D; ++k) A.coeffRef(k, k) += lambda * (diagonal[k] + 1e-9);
      ldlt.factorize(A);
      if (ldlt.info() != Eigen::Success) {
        lambda *= 10;
        continue;
      }
      const Eigen::VectorXd dx = ldlt.solve(-g);
      std::vector<Pose2D> trial = x;
      for (int j = 0; j < M; ++j)
        trial[j] = {x[j].x + dx[3 * j], x[j].y + dx[3 * j + 1], core::wrap_to_pi(x[j].yaw + dx[3 * j + 2])};
      const double c = cost(pb, trial);
      if (c < current) {
        improved = true;
        converged = current - c < 1e-9 * (1 + current) || dx.lpNorm<Eigen::Infinity>() < 1e-6;
        x = trial, current = c, lambda = std::max(lambda / 3, 1e-9);
      } else {
        lambda *= 5;
      }
    }
    if (!improved || converged) break;
  }
  return it + 1;
}

// Knots along the input: its first pose, then every knot_spacing_m of
// travel or knot_max_interval_s, and its last pose; within the span the
// shape covers.
std::vector<double> knot_times(const core::Trajectory& input, const core::Trajectory& shape, const RefinementOptions& o) {
  std::vector<double> t;
  const double t0 = std::max(input.start_time(), shape.start_time()), t1 = std::min(input.end_time(), shape.end_time());
  if (!(t1 > t0)) return t;
  const auto& p = input.poses();
  double travel = 0.0;
  t.push_back(t0);
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (!core::is_relocation(p[i - 1], p[i])) travel += std::hypot(p[i].pose.x - p[i - 1].pose.x, p[i].pose.y - p[i - 1].pose.y);
    if (p[i].t <= t.back() || p[i].t >= t1) continue;
    if (travel >= o.knot_spacing_m || p[i].t - t.back() >= o.knot_max_interval_s) t.push_back(p[i].t), travel = 0.0;
  }
  if (t1 - t.back() < 1e-6) t.back() = t1;
  else t.push_back(t1);
  return t;
}

// The shape's increment from t_a to t_b and its covariance, propagated along
// the shape's samples between them with the noise's time and travel walks.
Eigen::Matrix3d increment_covariance(const core::Trajectory& shape, double ta, double tb, const OdometryNoiseModel& noise) {
  std::vector<Pose2D> path{*shape.interpolate(ta)};
  std::vector<double> dt{0.0}, ds{0.0};
  const auto& p = shape.poses();
  auto it = std::upper_bound(p.begin(), p.end(), ta, [](double t, const core::TimedPose2D& q) { return t < q.t; });
  double last_t = ta;
  const auto step = [&](double t, const Pose2D& q) {
    dt.push_back(t - last_t);
    ds.push_back(std::hypot(q.x - path.back().x, q.y - path.back().y));
    path.push_back(q);
    last_t = t;
  };
  for (; it != p.end() && it->t < tb; ++it) step(it->t, it->pose);
  step(tb, *shape.interpolate(tb));
  Eigen::Matrix3d c = rfid::odometry_increment_covariance(path, dt, {noise.time_xy, noise.time_yaw, noise.time_xy}) +
                      rfid::odometry_increment_covariance(path, ds, {noise.travel_xy, noise.travel_yaw, noise.travel_xy});
  // A floor: a robot standing still with no time walk would pin its knots rigidly.
  c += Eigen::Vector3d(1e-6, 1e-6, 1e-6).asDiagonal();
  return c;
}

// The problem of every reference on the input's knots.
Problem build(const core::Trajectory& input, const core::Trajectory& shape, const std::vector<core::RfidRead>& reads,
              const core::AntennaMounts& mounts, const core::TagMap& tags, const OdometryNoiseModel& noise,
              const RefinementOptions& o) {
  Problem pb;
  if (input.size() < 2 || shape.size() < 2) return pb;  // no knots: refine_built says why
  pb.t = knot_times(input, shape, o);
  if (pb.t.size() < 2) return pb;
  for (double t : pb.t) pb.input.push_back(*input.interpolate(t)), pb.shape.push_back(*shape.interpolate(t));
  pb.increment.resize(pb.t.size());
  pb.increment_information.resize(pb.t.size());
  for (std::size_t j = 1; j < pb.t.size(); ++j) {
    pb.increment[j] = core::relative(pb.shape[j], pb.shape[j - 1]);
    pb.increment_information[j] = increment_covariance(shape, pb.t[j - 1], pb.t[j], noise).inverse();
    const Eigen::Vector3d r = rfid::odometry_link_residual(pb.input[j - 1], pb.input[j], pb.increment[j]);
    if (r.dot(pb.increment_information[j] * r) > o.link_gate_chi2) pb.increment_information[j].setZero(), ++pb.links_cut;
  }
  pb.prior_information = Eigen::Vector3d(1 / (o.prior_std_xy * o.prior_std_xy), 1 / (o.prior_std_xy * o.prior_std_xy),
                                         1 / (o.prior_std_yaw * o.prior_std_yaw))
                             .asDiagonal();

  const rfid::ReferenceTags refs(tags);
  std::vector<core::RfidRead> kept;
  for (const auto& r : reads)
    if (r.t >= pb.t.front() && r.t <= pb.t.back() && refs.index(r.epc) >= 0) kept.push_back(r);
  // Pieces as the segment estimator cuts them: gap-free stretches of one
  // link, unwrapped (placed on the input for the gaps in travel).
  rfid::SegmentationOptions seg;
  seg.min_reads = 5;
  // Reads compressed as the tag fits take them (rfid::compress_reads: one
  // sample per lambda / 32 of a link's travel): a slow robot's thousands of
  // reads of one spot are one sample, and the cost grows with the aperture.
  for (const auto& [epc, tr] : rfid::assemble_compressed_tag_reads(kept, input, mounts)) {
    const Eigen::Vector3d& survey = refs.position(static_cast<std::size_t>(refs.index(epc)));
    bool used = false;
    for (const auto& piece : rfid::segment_phase(tr, seg)) {
      const auto& first = tr.samples[piece.index.front()];
      const auto& link = tr.links[static_cast<std::size_t>(first.link)];
      const core::AntennaMount* mount = core::find_antenna(mounts, link.port);
      if (!mount) continue;
      const int id = static_cast<int>(pb.n_pieces++);
      const double n = static_cast<double>(piece.index.size());
      const double travel = std::abs(tr.samples[piece.index.back()].travel - first.travel);
      const double independent = std::clamp(travel / o.read_correlation_m, 1.0, n);
      pb.piece_weight.push_back(independent / (n * o.phase_std * o.phase_std));
      for (std::size_t k = 0; k < piece.index.size(); ++k) {
        const rfid::PhaseSample& s = tr.samples[piece.index[k]];
        const double t = s.t + 0.5 * s.span;  // the bin's mean position
        rfid::PoseFitRead f;
        f.antenna = {mount->x, mount->y};
        f.antenna_z = mount->z;
        f.tag = survey;
        f.wavenumber = rfid::round_trip_wavenumber(link.freq);
        f.phase = piece.phase[k];
        f.piece = id;
        f.moves = true;
        KnotRead at = place_on_knots(pb.t, pb.shape, shape, t);
        at.tag = static_cast<int>(pb.tags.size());
        pb.fit.push_back(f);
        pb.at.push_back(at);
      }
      used = true;
    }
    if (used) pb.tags.push_back(epc);
  }
  return pb;
}

std::vector<double> tag_rms(const Problem& pb, const std::vector<Pose2D>& x) {
  std::vector<double> e;
  phase_terms(pb, x, e, nullptr);
  std::vector<double> ss(pb.tags.size(), 0.0), n(pb.tags.size(), 0.0);
  for (std::size_t i = 0; i < e.size(); ++i) ss[pb.at[i].tag] += e[i] * e[i], n[pb.at[i].tag] += 1;
  for (std::size_t k = 0; k < ss.size(); ++k) ss[k] = n[k] > 0 ? std::sqrt(ss[k] / n[k]) : 0.0;
  return ss;
}


// The problem without the references marked in `drop` (by index into
// all.tags), its pieces renumbered.
Problem subset(const Problem& all, const std::vector<char>& drop) {
  Problem pb;
  pb.t = all.t, pb.input = all.input, pb.shape = all.shape, pb.increment = all.increment;
  pb.increment_information = all.increment_information, pb.prior_information = all.prior_information;
  pb.links_cut = all.links_cut;
  std::vector<int> piece(all.n_pieces, -1), tag(all.tags.size(), -1);
  for (std::size_t k = 0; k < all.tags.size(); ++k)
    if (!drop[k]) tag[k] = static_cast<int>(pb.tags.size()), pb.tags.push_back(all.tags[k]);
  for (std::size_t i = 0; i < all.fit.size(); ++i) {
    if (drop[all.at[i].tag]) continue;
    int& p = piece[all.fit[i].piece];
    if (p < 0) p = static_cast<int>(pb.n_pieces++), pb.piece_weight.push_back(all.piece_weight[all.fit[i].piece]);
    pb.fit.push_back(all.fit[i]);
    pb.fit.back().piece = p;
    pb.at.push_back(all.at[i]);
    pb.at.back().tag = tag[all.at[i].tag];
  }
  return pb;
}

std::vector<char> drop_flags(const Problem& all, const std::set<std::string>& excluded) {
  std::vector<char> drop(all.tags.size(), 0);
  for (std::size_t k = 0; k < all.tags.size(); ++k) drop[k] = excluded.count(all.tags[k]) > 0;
  return drop;
}

// The refinement of `all` without the references `drop` marks; with
// `reject`, a reference that the path refined without it cannot fit (moved
// after its survey, a wrong survey) is left out too, the worst first.
RefinedTrajectory refine(const Problem& all, std::vector<char> drop, const core::Trajectory& input,
                         const core::Trajectory& shape, const RefinementOptions& o, bool reject = true) {
  RefinedTrajectory out;
  out.trajectory = input;
  if (all.t.size() < 2) {
    out.reason = "the trajectory and its odometry share no time span";
    return out;
  }
  std::vector<Pose2D> x;
  Problem pb;
  for (;;) {
    pb = subset(all, drop);
    if (pb.tags.size() < o.min_references) {
      out.reason = std::to_string(pb.tags.size()) + " reference tag(s) with phase pieces, fewer than refine_min_references (" +
                   std::to_string(o.min_references) + ")";
      return out;
    }
    if (x.empty()) {
      x = pb.input;
      out.rms_before = phase_rms(pb, x);
    }
    out.iterations += solve(pb, x);
    if (!reject || pb.tags.size() <= o.min_references) break;
    // The reference the path fits worst, tested against the path refined
    // without it: the others' prediction of its phases. A moved tag bends
    // the path towards it and spoils its neighbours' fits too, so its own
    // misfit on the path it helped make is no clean test.
    const std::vector<double> rms = tag_rms(pb, x);
    const std::size_t w = static_cast<std::size_t>(std::max_element(rms.begin(), rms.end()) - rms.begin());
    // Fitted to its noise: nothing to test (and no refit to pay for).
    if (rms[w] <= 1.5 * o.phase_std) break;
    // Too many misfits already on the joint path: no moved tag, an input
    // wrong over a stretch (lab_kidnap); testing them one by one would cost
    // a refit each to say the same.
    const auto misfits = static_cast<double>(std::count_if(rms.begin(), rms.end(), [&](double v) { return v > o.max_tag_rms; }));
    if (misfits + static_cast<double>(out.rejected.size()) > o.max_rejected_share * static_cast<double>(all.tags.size())) {
      out.reason = std::to_string(static_cast<std::size_t>(misfits) + out.rejected.size()) + " of " +
                   std::to_string(all.tags.size()) +
                   " references fitted worse than refine_max_tag_rms, more than refine_max_rejected_share: the input "
                   "is wrong over a stretch";
      return out;
    }
    const std::size_t k = static_cast<std::size_t>(std::find(all.tags.begin(), all.tags.end(), pb.tags[w]) - all.tags.begin());
    std::vector<char> without = drop;
    without[k] = 1;
    std::vector<Pose2D> x_without = x;
    out.iterations += solve(subset(all, without), x_without);
    const double predicted = tag_rms(pb, x_without)[w];
    if (predicted <= o.max_tag_rms) break;
    out.rejected.push_back({pb.tags[w], predicted});
    if (static_cast<double>(out.rejected.size()) > o.max_rejected_share * static_cast<double>(all.tags.size())) {
      out.reason = "the path refined without them fits " + std::to_string(out.rejected.size()) + " of " +
                   std::to_string(all.tags.size()) +
                   " references worse than refine_max_tag_rms, more than refine_max_rejected_share: the input is "
                   "wrong over a stretch";
      return out;
    }
    drop = without, x = x_without;
  }
  out.refined = true;
  out.references = pb.tags;
  out.n_knots = pb.t.size();
  out.n_reads = pb.fit.size();
  out.n_pieces = pb.n_pieces;
  out.n_links_cut = pb.links_cut;
  out.rms_after = phase_rms(pb, x);
  // The refined path at the input's times: hung from the knots as the reads
  // were; outside the knots' span, the nearest knot's correction moved along.
  std::vector<core::TimedPose2D> poses;
  for (const auto& p : input.poses()) {
    if (p.t < pb.t.front() || p.t > pb.t.back()) {
      const std::size_t j = p.t < pb.t.front() ? 0 : pb.t.size() - 1;
      poses.push_back({p.t, core::compose(x[j], core::relative(p.pose, pb.input[j]))});
      continue;
    }
    const KnotRead r = place_on_knots(pb.t, pb.shape, shape, p.t);
    poses.push_back({p.t, robot_at(r, rfid::AnchorFrame(x[r.knot]), rfid::AnchorFrame(x[r.knot + 1]))});
  }
  out.trajectory = core::Trajectory(std::move(poses));
  return out;
}

// `all` refined without the references in `excluded`.
RefinedTrajectory refine_built(const Problem& all, const core::Trajectory& input, const core::Trajectory& shape,
                               const RefinementOptions& o, const std::set<std::string>& excluded) {
  if (input.size() < 2 || shape.size() < 2) {
    RefinedTrajectory out;
    out.trajectory = input;
    out.reason = "a trajectory of fewer than 2 poses";
    return out;
  }
  RefinedTrajectory out = refine(all, drop_flags(all, excluded), input, shape, o);
  out.prior_std_xy = o.prior_std_xy;
  return out;
}

// The refinement's honest score: its references split into folds, each
// fold's references localized from a refinement of `all` (the problem
// `refinement` was solved on) without them, compared with their surveys.
// `input_results`: the input trajectory's tag results (the raw column).
// nullopt with fewer than 2 references.
std::optional<HeldOutScore> held_out_score(const Problem& all, const RefinedTrajectory& refinement,
                                           const std::vector<rfid::TagResult>& input_results,
                                           const core::Trajectory& input, const core::Trajectory& shape,
                                           const std::vector<core::RfidRead>& reads, const core::AntennaMounts& mounts,
                                           const core::TagMap& tags, const RefinementOptions& o,
                                           const std::set<std::string>& excluded,
                                           const rfid::TagLocalizationOptions& localization) {
  const auto& refs = refinement.references;
  if (!refinement.refined || refs.size() < 2) return std::nullopt;
  std::map<std::string, Eigen::Vector3d> raw_error;
  for (const auto& r : input_results)
    if (const auto e = reference_error(r)) raw_error[r.tag.epc] = e->error();
  HeldOutScore score;
  score.folds = std::min<std::size_t>(o.folds, refs.size());
  std::set<std::string> rejected = excluded;
  for (const auto& [epc, rms] : refinement.rejected) rejected.insert(epc);
  for (std::size_t fold = 0; fold < score.folds; ++fold) {
    // Every folds-th reference in EPC order goes to one fold.
    std::set<std::string> held = rejected, epcs;
    core::TagMap held_tags;
    for (std::size_t k = fold; k < refs.size(); k += score.folds)
      held.insert(refs[k]), epcs.insert(refs[k]), held_tags.add(*tags.find(refs[k]));
    // The full refinement's rejections stand (in `held`); no new ones. Each
    // fold starts from the input, not from the full solution: that one was
    // fitted to the held-out references' phases too, and a local solver
    // started there could stay in the basin they chose.
    const RefinedTrajectory without = refine(all, drop_flags(all, held), input, shape, o, false);
    if (!without.refined) continue;
    std::vector<core::RfidRead> held_reads;
    for (const auto& r : reads)
      if (epcs.count(r.epc)) held_reads.push_back(r);
    for (const auto& r : rfid::locate_tags(held_reads, without.trajectory, mounts, held_tags, localization)) {
      const auto e = reference_error(r);
      const auto raw = raw_error.find(r.tag.epc);
      if (!e || raw == raw_error.end()) continue;
      score.raw_m += raw->second.norm();
      score.refined_m += e->error().norm();
      score.refined_by_epc[r.tag.epc] = e->error().norm();
      ++score.n;
    }
  }
  if (score.n == 0) return std::nullopt;
  score.raw_m /= static_cast<double>(score.n);
  score.refined_m /= static_cast<double>(score.n);
  return score;
}

}  // namespace

RefinedTrajectory refine_trajectory(const core::Trajectory& input, const core::Trajectory& shape,
                                    const std::vector<core::RfidRead>& reads, const core::AntennaMounts& mounts,
                                    const core::TagMap& tags, const OdometryNoiseModel& noise,
                                    const RefinementOptions& o, const std::set<std::string>& excluded) {
  return refine_built(build(input, shape, reads, mounts, tags, noise, o), input, shape, o, excluded);
}

TrajectoryCorrection correct_trajectory(const CorrectionResult& drift, const core::Trajectory& trajectory,
                                        const core::Trajectory& shape, const std::vector<core::RfidRead>& reads,
                                        const core::AntennaMounts& mounts, const core::TagMap& tags,
                                        const OdometryNoiseModel& noise, const CorrectionOptions& options,
                                        const rfid::TagLocalizationOptions& localization,
                                        const std::vector<rfid::TagResult>& results) {
  const auto t0 = std::chrono::steady_clock::now();
  TrajectoryCorrection out;
  // The correction's outliers bend no path: a moved tag's phases would pull
  // the knots near it onto its wrong survey.
  std::set<std::string> excluded;
  for (const auto& r : drift.rejected) excluded.insert(r.reference.epc);
  // How far the refinement may leave the input: as far as the input is
  // from the references. A lidar track centimetres from them keeps its
  // shape where no reference is in view; an odometry track metres off may go.
  RefinementOptions ro = options.refine;
  double ss = 0;
  for (const auto& r : drift.references) ss += r.error().head<2>().squaredNorm();
  const double input_error = std::sqrt(ss / static_cast<double>(std::max<std::size_t>(1, drift.references.size())));
  const auto skip = [&](const std::string& why) {
    out.refinement.trajectory = trajectory;
    out.refinement.reason = out.reason = why;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
  };
  std::ostringstream m;
  m << std::setprecision(3) << input_error << " m RMS from the references";
  if (input_error > ro.max_input_error_m) return skip(m.str() + ", beyond refine_max_input_error_m: out of the phases' reach");
  if (input_error < ro.prior_min_std_xy) return skip(m.str() + ", within refine_prior_min_std_xy: nothing to refine");
  ro.prior_std_xy = std::clamp(input_error, ro.prior_min_std_xy, ro.prior_std_xy);
  const auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  // One problem for the refinement and its held-out refits.
  const Problem all = build(trajectory, shape, reads, mounts, tags, noise, ro);
  out.refinement = refine_built(all, trajectory, shape, ro, excluded);
  out.refine_seconds = since(t0);
  if (out.refinement.refined) {
    const auto t1 = std::chrono::steady_clock::now();
    // The targets (and EPCs in no tag list) only: the references' own
    // estimates from a path fitted to them would be in-sample.
    core::TagMap targets;
    for (const auto& t : tags.tags())
      if (t.role != core::TagRole::kReference) targets.add(t);
    std::vector<core::RfidRead> target_reads;
    for (const auto& r : reads) {
      const core::Tag* t = tags.find(r.epc);
      if (!t || t->role != core::TagRole::kReference) target_reads.push_back(r);
    }
    for (const auto& r : rfid::locate_tags(target_reads, out.refinement.trajectory, mounts, targets, localization))
      if (r.estimate.status != rfid::TagStatus::kNotLocated) out.corrected[r.tag.epc] = r.estimate.position;
    out.locate_seconds = since(t1);
    const auto t2 = std::chrono::steady_clock::now();
    out.held_out = held_out_score(all, out.refinement, results, trajectory, shape, reads, mounts, tags, ro, excluded,
                                  localization);
    out.held_out_seconds = since(t2);
    // The refined path against the local correction, each by its honest
    // score on the references: the one that predicts them better.
    std::ostringstream why;
    why << std::setprecision(3);
    // Both over the same references: those the held-out refits located and
    // the local correction's leave-one-out scored.
    double refined = 0.0, local = 0.0;
    std::size_t both = 0;
    if (out.held_out && drift.leave_one_out)
      for (const auto& [epc, e] : out.held_out->refined_by_epc)
        if (const auto it = drift.leave_one_out->local_by_epc.find(epc); it != drift.leave_one_out->local_by_epc.end())
          refined += e, local += it->second, ++both;
    if (both) out.held_out->local_m = local / static_cast<double>(both);
    if (!out.held_out) {
      why << "no held-out score to choose by (no reference located from a refinement without it)";
    } else if (!drift.leave_one_out || both == 0) {
      why << "no reference scored by both the held-out refinement and the local correction's leave-one-out";
    } else if (refined < local) {
      out.used = true;
    } else {
      why << "held out, the refined path's references are " << refined / static_cast<double>(both)
          << " m from their surveys, the local correction's " << local / static_cast<double>(both) << " m (" << both
          << " references scored by both)";
    }
    out.reason = why.str();
  } else {
    out.reason = out.refinement.reason;
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace relock::correction
