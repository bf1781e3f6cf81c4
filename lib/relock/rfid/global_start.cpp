#include "relock/rfid/global_start.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "relock/core/error.h"

namespace relock::rfid {

void GlobalStartOptions::bind(core::IniSection& s) {
  s.add("initial_travel_m", initial_travel_m, "travel before the first attempt")
      .add("retry_m", retry_m, "further travel before the next attempt when the margin was too low")
      .add("max_travel_m", max_travel_m, "an attempt uses at most this much of the latest path")
      .add("grid_m", grid_m, "spacing of the start hypotheses over the plausible area")
      .add("headings", headings, "headings per hypothesis; 0: 2 (opposite) with two antennas reading, 8 with one")
      .add("read_range_m", read_range_m, "boresight read range of the detection model")
      .add("range_softness_m", range_softness_m, "width of the read probability's fall at that range")
      .add("p_detect", p_detect, "probability that a tag in beam and range is read in a bin")
      .add("p_false", p_false, "probability that a tag out of reach is read in a bin")
      .add("bin_m", bin_m, "path travel per detection bin")
      .add("min_margin", min_margin, "log-likelihood of the best fix over the runner-up; below: travel on")
      .add("coarse_evaluations", coarse_evaluations, "NLopt evaluations of each hypothesis' first, short fit")
      .add("max_fits", max_fits, "the most likely hypotheses then fitted to convergence")
      .add("fit_spacing_m", fit_spacing_m, "hypothesis fits use one read per this much travel of each piece")
      .add("relocal_radius_m", relocal_radius_m, "once lost: hypotheses within this of the dead-reckoned pose")
      .add_degrees("relocal_yaw_deg", relocal_yaw, "and headings within this of its heading")
      .add("relocal_sigma", relocal_sigma,
           "> 0: once lost (or [segment] search_std_m), the search also covers this many std of the dead-reckoned "
           "pose's covariance, position and heading; 0: relocal_radius_m and relocal_yaw_deg alone")
      .add("relocal_max_radius_m", relocal_max_radius_m, "relocal_sigma: the farthest the search goes from that pose")
      .add("distinct_m", distinct_m, "solutions closer than this are one")
      .add_degrees("distinct_yaw_deg", distinct_yaw, "and closer in heading than this");
}

void GlobalStartOptions::validate(const std::string& source) const {
  const auto positive = [&](const char* key, double v) { core::require_positive(source, "global_start", key, v); };
  positive("initial_travel_m", initial_travel_m);
  positive("retry_m", retry_m);
  positive("grid_m", grid_m);
  positive("read_range_m", read_range_m);
  positive("range_softness_m", range_softness_m);
  positive("bin_m", bin_m);
  positive("distinct_m", distinct_m);
  positive("relocal_radius_m", relocal_radius_m);
  positive("relocal_yaw_deg", relocal_yaw);
  if (!(relocal_sigma >= 0)) throw Error(source + ": [global_start] relocal_sigma must be >= 0");
  if (!(relocal_max_radius_m >= relocal_radius_m))
    throw Error(source + ": [global_start] relocal_max_radius_m must be >= relocal_radius_m");
  positive("distinct_yaw_deg", distinct_yaw);
  if (max_travel_m < initial_travel_m)
    throw Error(source + ": [global_start] max_travel_m must be >= initial_travel_m");
  if (!(p_false > 0 && p_false < p_detect && p_detect < 1))
    throw Error(source + ": [global_start] need 0 < p_false < p_detect < 1");
  if (min_margin < 0) throw Error(source + ": [global_start] min_margin must be >= 0");
  if (headings > 72) throw Error(source + ": [global_start] headings must be <= 72");
  if (max_fits < 2) throw Error(source + ": [global_start] max_fits must be >= 2");
  if (coarse_evaluations < 5) throw Error(source + ": [global_start] coarse_evaluations must be >= 5");
  if (fit_spacing_m < 0) throw Error(source + ": [global_start] fit_spacing_m must be >= 0");
}

bool GlobalStartOptions::relocal_covers(const Eigen::Matrix3d* cov, double dx, double dy, double margin) const {
  const double r = std::hypot(dx, dy);
  if (r <= relocal_radius_m + margin) return true;
  if (!(relocal_sigma > 0) || !cov || r > relocal_max_radius_m + margin) return false;
  // The ellipse grown by the margin: its covariance plus margin^2 / k^2
  // on each axis keeps a point `margin` off a thin ellipse's side inside.
  const Eigen::Vector2d d(dx, dy);
  const double g = margin / relocal_sigma;
  const Eigen::Matrix2d P = cov->topLeftCorner<2, 2>() + (g * g + 1e-12) * Eigen::Matrix2d::Identity();
  return d.dot(P.ldlt().solve(d)) <= relocal_sigma * relocal_sigma;
}

double GlobalStartOptions::relocal_radius(const Eigen::Matrix3d* cov) const {
  if (!(relocal_sigma > 0) || !cov) return relocal_radius_m;
  const double worst = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov->topLeftCorner<2, 2>()).eigenvalues().maxCoeff();
  return std::clamp(relocal_sigma * std::sqrt(std::max(worst, 0.0)), relocal_radius_m, relocal_max_radius_m);
}

double GlobalStartOptions::relocal_half_yaw(const Eigen::Matrix3d* cov) const {
  if (!(relocal_sigma > 0) || !cov) return relocal_yaw;
  return std::clamp(relocal_sigma * std::sqrt(std::max((*cov)(2, 2), 0.0)), relocal_yaw, std::max(relocal_yaw, 0.5 * M_PI));
}

double detection_log_likelihood(const GlobalStartProblem& pb, const core::Pose2D& anchor, const GlobalStartOptions& o) {
  const double lp_hit_in = std::log(o.p_detect), lp_miss_in = std::log1p(-o.p_detect);
  double ll = 0.0;
  for (const auto& bin : pb.bins) {
    const core::Pose2D robot = core::compose(anchor, bin.robot);
    for (std::size_t a = 0; a < pb.mounts.size(); ++a) {
      const auto& m = pb.mounts[a];
      const core::Pose2D ant = core::compose(robot, {m.x, m.y, m.yaw});
      const double half = std::max(m.beam_width / 2, 1e-3);
      for (std::size_t r = 0; r < pb.references.size(); ++r) {
        const Eigen::Vector3d& t = pb.references[r];
        const double dx = t.x() - ant.x, dy = t.y() - ant.y, dz = t.z() - m.z;
        const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double off = core::wrap_to_pi(std::atan2(dy, dx) - ant.yaw) / half;
        const double reach = o.read_range_m * std::pow(10.0, -0.6 * off * off);
        const double v = 1.0 / (1.0 + std::exp((d - reach) / o.range_softness_m));
        const double p = o.p_false + (o.p_detect - o.p_false) * v;
        const bool hit = bin.read[a][r] != 0;
        // log p, written to stay exact at the extremes
        ll += hit ? (v > 0.999 ? lp_hit_in : std::log(p)) : (v > 0.999 ? lp_miss_in : std::log1p(-p));
      }
    }
  }
  return ll;
}

GlobalStartResult solve_global_start(const GlobalStartProblem& pb, const GlobalStartOptions& o,
                                     const PoseFitOptions& fit_options, double max_residual) {
  GlobalStartResult out;
  if (pb.read_references.empty() || pb.reads.empty()) {
    out.reason = "no reference tag read";
    return out;
  }
  // The plausible area: within read range of a reference tag that was read.
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (std::size_t r : pb.read_references) {
    x0 = std::min(x0, pb.references[r].x()), x1 = std::max(x1, pb.references[r].x());
    y0 = std::min(y0, pb.references[r].y()), y1 = std::max(y1, pb.references[r].y());
  }
  x0 -= o.read_range_m, y0 -= o.read_range_m, x1 += o.read_range_m, y1 += o.read_range_m;

  // Headings: the antenna that read most pointed at the centroid of its
  // tags, then turned by 2 pi / H (two antennas: H = 2, the opposite
  // heading that points the other one at them).
  std::size_t main = 0, reading = 0;
  for (std::size_t a = 0; a < pb.reads_per_antenna.size(); ++a) {
    reading += pb.reads_per_antenna[a] > 0;
    if (pb.reads_per_antenna[a] > pb.reads_per_antenna[main]) main = a;
  }
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  std::size_t n_main = 0;
  for (const auto& bin : pb.bins)
    for (std::size_t r = 0; r < pb.references.size(); ++r)
      if (bin.read[main][r]) centroid += pb.references[r].head<2>(), ++n_main;
  if (n_main) centroid /= static_cast<double>(n_main);
  const unsigned H = o.headings ? o.headings : (reading >= 2 ? 2u : 8u);

  // Every hypothesis gets a short phase fit on reads thinned to one per
  // fit_spacing_m of each piece's travel and is scored; the most likely
  // max_fits are fitted to convergence and scored again; the winner is
  // refined on all reads. (Detections alone rank poorly where tags repeat.)
  std::vector<PoseFitRead> thin;
  {
    std::vector<char> started(pb.n_pieces, 0);
    std::vector<Eigen::Vector2d> at(pb.n_pieces);
    for (const auto& r : pb.reads) {
      if (started[r.piece] && (r.antenna - at[r.piece]).norm() < o.fit_spacing_m) continue;
      started[r.piece] = 1, at[r.piece] = r.antenna;
      thin.push_back(r);
    }
  }
  const double weight_scale = static_cast<double>(pb.reads.size()) / static_cast<double>(std::max<std::size_t>(thin.size(), 1));
  struct Solution {
    PoseFit fit;
    double score;
  };
  const auto solve = [&](const core::Pose2D& start, int evaluations) -> std::optional<Solution> {
    PoseFitOptions fo = fit_options;
    fo.max_evaluations = evaluations;
    PoseFit f = fit_pose(thin, pb.n_pieces, start, fo, pb.piece_travel);
    if (!(f.rms <= max_residual)) return std::nullopt;
    double phase_ll = 0.0;
    const std::vector<double> e = pose_residuals(thin, pb.n_pieces, f.pose);
    for (std::size_t i = 0; i < e.size(); ++i)
      phase_ll -= 0.5 * weight_scale * (pb.piece_weight.empty() ? 1.0 : pb.piece_weight[thin[i].piece]) * e[i] * e[i];
    const double score = detection_log_likelihood(pb, f.pose, o) + phase_ll;
    if (!std::isfinite(score)) return std::nullopt;
    return Solution{f, score};
  };
  // Each read tag bounds where the anchor can be: within read range of
  // the tag at the read (generously: the range is soft), plus the path
  // from that read to the anchor, plus a grid step (a hypothesis need only
  // lie near enough for its fit to converge).
  std::vector<double> reach(pb.references.size(), std::numeric_limits<double>::infinity());
  for (const auto& r : pb.reads) {
    for (std::size_t k = 0; k < pb.references.size(); ++k)
      if (pb.references[k] == r.tag) reach[k] = std::min(reach[k], o.farthest_read_m() + r.antenna.norm() + o.grid_m);
  }
  const auto plausible = [&](double x, double y) {
    for (std::size_t k : pb.read_references)
      if (std::hypot(x - pb.references[k].x(), y - pb.references[k].y()) > reach[k]) return false;
    return true;
  };
  const double mount_yaw = pb.mounts.empty() ? 0.0 : pb.mounts[main].yaw;
  std::vector<Solution> coarse;
  const Eigen::Matrix3d* prior_cov = pb.prior_covariance ? &*pb.prior_covariance : nullptr;
  const double half_yaw = o.relocal_half_yaw(prior_cov);
  const auto in_window = [&](const core::Pose2D& p) {
    return !pb.prior || (o.relocal_covers(prior_cov, p.x - pb.prior->x, p.y - pb.prior->y, o.grid_m) &&
                         std::abs(core::wrap_to_pi(p.yaw - pb.prior->yaw)) <= 2 * half_yaw);
  };
  if (pb.prior) {
    // Relocalizing: a finer grid around the dead-reckoned pose (and over
    // its covariance's ellipse), headings near its own.
    const double step = 0.5 * o.grid_m, R = o.relocal_radius(prior_cov);
    const int K = static_cast<int>(std::ceil(half_yaw / o.relocal_yaw - 1e-9));
    for (double dy = -R; dy <= R + 1e-9; dy += step)
      for (double dx = -R; dx <= R + 1e-9; dx += step) {
        if (std::hypot(dx, dy) > R + 1e-9 || !o.relocal_covers(prior_cov, dx, dy, 1e-9)) continue;
        for (int k = -K; k <= K; ++k) {
          ++out.hypotheses;
          const core::Pose2D start{pb.prior->x + dx, pb.prior->y + dy, core::wrap_to_pi(pb.prior->yaw + k * o.relocal_yaw)};
          if (auto s = solve(start, o.coarse_evaluations)) coarse.push_back(*s);
        }
      }
    // Solutions that slid out of the window are not relocalizations.
    coarse.erase(std::remove_if(coarse.begin(), coarse.end(), [&](const Solution& s) { return !in_window(s.fit.pose); }),
                 coarse.end());
  } else {
    for (double y = y0 + 0.5 * o.grid_m; y < y1; y += o.grid_m)
      for (double x = x0 + 0.5 * o.grid_m; x < x1; x += o.grid_m) {
        if (!plausible(x, y)) continue;
        const double yaw0 = std::atan2(centroid.y() - y, centroid.x() - x) - mount_yaw;
        for (unsigned h = 0; h < H; ++h) {
          ++out.hypotheses;
          if (auto s = solve({x, y, core::wrap_to_pi(yaw0 + 2.0 * M_PI * h / H)}, o.coarse_evaluations)) coarse.push_back(*s);
        }
      }
  }
  const auto by_score = [](const Solution& a, const Solution& b) { return a.score > b.score; };
  const auto same = [&](const core::Pose2D& a, const core::Pose2D& b) {
    return std::hypot(a.x - b.x, a.y - b.y) < o.distinct_m && std::abs(core::wrap_to_pi(a.yaw - b.yaw)) < o.distinct_yaw;
  };
  // Many hypotheses converge to one basin: the fine fits go to the best of
  // each distinct solution, so that the runner-up is a real alternative.
  std::sort(coarse.begin(), coarse.end(), by_score);
  std::vector<Solution> candidates;
  for (const auto& c : coarse) {
    if (candidates.size() >= o.max_fits) break;
    if (std::none_of(candidates.begin(), candidates.end(), [&](const Solution& k) { return same(k.fit.pose, c.fit.pose); }))
      candidates.push_back(c);
  }
  std::vector<Solution> sols;
  for (const auto& c : candidates)
    if (auto s = solve(c.fit.pose, fit_options.max_evaluations); s && in_window(s->fit.pose)) sols.push_back(*s);
  out.solutions = sols.size();
  if (sols.empty()) {
    out.reason = "no hypothesis fits the phases";
    return out;
  }
  std::sort(sols.begin(), sols.end(), by_score);
  const auto& best = sols.front();
  out.fix = fit_pose(pb.reads, pb.n_pieces, best.fit.pose, fit_options, pb.piece_travel);
  out.score = best.score;
  out.margin = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < sols.size(); ++i)
    if (!same(sols[i].fit.pose, best.fit.pose)) {
      out.margin = best.score - sols[i].score;
      break;
    }
  out.found = out.margin >= o.min_margin && out.fix.rms <= max_residual;
  if (!out.found) out.reason = "margin over the runner-up too low";
  return out;
}

}  // namespace relock::rfid
