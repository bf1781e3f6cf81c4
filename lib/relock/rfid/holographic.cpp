#include "relock/rfid/holographic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <Eigen/Dense>

#include "relock/core/concurrency.h"
#include "relock/rfid/phase_model.h"

namespace relock::rfid {

SearchRegion default_region(const TagReads& reads, double range) {
  SearchRegion r{1e300, 1e300, -1e300, -1e300};
  for (const auto& s : reads.samples) {
    for (double f : {0.0, 1.0}) {
      const double x = s.antenna.x() + f * range * std::cos(s.boresight);
      const double y = s.antenna.y() + f * range * std::sin(s.boresight);
      r.x0 = std::min(r.x0, x), r.x1 = std::max(r.x1, x);
      r.y0 = std::min(r.y0, y), r.y1 = std::max(r.y1, y);
    }
  }
  return r;
}

namespace {

struct Prepared {
  std::vector<double> ax, ay, az, k, theta, w;
  std::vector<int> link;
  std::size_t n_links = 0;
  double total_weight = 0.0;
};

Prepared prepare(const TagReads& reads) {
  Prepared p;
  p.n_links = reads.links.size();
  const std::size_t n = reads.samples.size();
  p.ax.reserve(n), p.ay.reserve(n), p.az.reserve(n), p.k.reserve(n), p.theta.reserve(n), p.w.reserve(n), p.link.reserve(n);
  for (const auto& s : reads.samples) {
    p.ax.push_back(s.antenna.x());
    p.ay.push_back(s.antenna.y());
    p.az.push_back(s.antenna.z());
    p.k.push_back(round_trip_wavenumber(s.freq));
    p.theta.push_back(s.theta);
    p.link.push_back(s.link);
    p.w.push_back(s.weight);
    p.total_weight += s.weight;
  }
  return p;
}

double score_at(const Prepared& p, double x, double y, double z, std::vector<double>& re, std::vector<double>& im) {
  re.assign(p.n_links, 0.0);
  im.assign(p.n_links, 0.0);
  for (std::size_t i = 0; i < p.k.size(); ++i) {
    const double dx = x - p.ax[i], dy = y - p.ay[i], dz = z - p.az[i];
    const double a = p.theta[i] - p.k[i] * std::sqrt(dx * dx + dy * dy + dz * dz);
    re[p.link[i]] += p.w[i] * std::cos(a);
    im[p.link[i]] += p.w[i] * std::sin(a);
  }
  double s = 0.0;
  for (std::size_t l = 0; l < p.n_links; ++l) s += std::hypot(re[l], im[l]);
  return s / p.total_weight;
}

// The score, its gradient and its Hessian in one pass over the reads, for
// the damped Newton ascent of refine(). Per link, with S = X + jY = sum_i
// w_i exp(j a_i), a_i = theta_i - k_i d_i(p) and R = |S|:
//   dR = (X dX + Y dY) / R,
//   d2R = (dX dX' + dY dY' + X d2X + Y d2Y) / R - dR dR' / R,
// dX = -sum w sin(a) g, dY = sum w cos(a) g, d2X = -sum w (cos(a) g g' +
// sin(a) H), d2Y = sum w (cos(a) H - sin(a) g g'), with g = da/dp =
// -k n and H = d2a/dp2 = -k (I - n n') / d, n = (p - a_i) / d.
struct Local {
  double score = 0.0;
  Eigen::Vector3d grad = Eigen::Vector3d::Zero();
  Eigen::Matrix3d hess = Eigen::Matrix3d::Zero();
};

// Per link the sums the score and its derivatives need, over the
// coordinates that are fitted (D = 2: x, y at a known height; D = 3: x, y, z).
template <int D>
struct LinkTerms {
  static constexpr int kPairs = D * (D + 1) / 2;  // entries of a symmetric D x D matrix
  double X = 0, Y = 0, bx = 0, by = 0;
  double dX[D] = {}, dY[D] = {};
  double ax[kPairs] = {}, ay[kPairs] = {};  // sum alpha n n': xx, xy, (xz,) yy, (yz, zz)
  void add(const LinkTerms& o) {
    X += o.X, Y += o.Y, bx += o.bx, by += o.by;
    for (int j = 0; j < D; ++j) dX[j] += o.dX[j], dY[j] += o.dY[j];
    for (int j = 0; j < kPairs; ++j) ax[j] += o.ax[j], ay[j] += o.ay[j];
  }
};

template <int D>
Local local_score(const Prepared& p, const Eigen::Vector3d& q) {
  // With g g' = k^2 n n' and H = -(k / d) (I - n n'), the second
  // derivatives are d2X = sum (alpha_x n n' + beta_x I) and d2Y = sum
  // (alpha_y n n' + beta_y I): per read a few scalar products into the
  // entries of a symmetric matrix, no 3 x 3 products. The reads of a link
  // come in runs: a run's sums stay in locals (registers) until the link
  // changes.
  std::vector<LinkTerms<D>> links(p.n_links);
  LinkTerms<D> run;
  int current = -1;
  for (std::size_t i = 0; i < p.k.size(); ++i) {
    if (p.link[i] != current) {
      if (current >= 0) links[static_cast<std::size_t>(current)].add(run);
      run = LinkTerms<D>();
      current = p.link[i];
    }
    const double dx = q.x() - p.ax[i], dy = q.y() - p.ay[i], dz = q.z() - p.az[i];
    const double d = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), 1e-9), inv_d = 1.0 / d;
    const double n[3] = {dx * inv_d, dy * inv_d, dz * inv_d};
    const double k = p.k[i], a = p.theta[i] - k * d;
    const double wc = p.w[i] * std::cos(a), ws = p.w[i] * std::sin(a);
    const double kk = k * k, kd = k * inv_d;
    const double alpha_x = -wc * kk - ws * kd, alpha_y = -ws * kk + wc * kd;
    run.X += wc, run.Y += ws;
    run.bx += ws * kd, run.by -= wc * kd;
    // g = -k n: dX = -sum ws g = sum ws k n, dY = sum wc g = -sum wc k n.
    const double wsk = ws * k, wck = wc * k;
    for (int j = 0; j < D; ++j) run.dX[j] += wsk * n[j], run.dY[j] -= wck * n[j];
    int pair = 0;
    for (int r = 0; r < D; ++r)
      for (int c = r; c < D; ++c, ++pair) {
        const double nn = n[r] * n[c];
        run.ax[pair] += alpha_x * nn, run.ay[pair] += alpha_y * nn;
      }
  }
  if (current >= 0) links[static_cast<std::size_t>(current)].add(run);
  const auto symmetric = [](const double* m, double diagonal) {
    Eigen::Matrix3d out = Eigen::Matrix3d::Zero();
    int pair = 0;
    for (int r = 0; r < D; ++r)
      for (int c = r; c < D; ++c, ++pair) out(r, c) = out(c, r) = m[pair];
    for (int r = 0; r < D; ++r) out(r, r) += diagonal;
    return out;
  };
  Local out;
  for (const auto& l : links) {
    const double R = std::hypot(l.X, l.Y);
    out.score += R;
    if (R < 1e-300) continue;
    Eigen::Vector3d dXv = Eigen::Vector3d::Zero(), dYv = Eigen::Vector3d::Zero();
    for (int j = 0; j < D; ++j) dXv[j] = l.dX[j], dYv[j] = l.dY[j];
    const Eigen::Vector3d dR = (l.X * dXv + l.Y * dYv) / R;
    out.grad += dR;
    out.hess += (dXv * dXv.transpose() + dYv * dYv.transpose() + l.X * symmetric(l.ax, l.bx) +
                 l.Y * symmetric(l.ay, l.by)) / R -
                dR * dR.transpose() / R;
  }
  out.score /= p.total_weight;
  out.grad /= p.total_weight;
  out.hess /= p.total_weight;
  return out;
}

struct Best {
  double score = -1.0, x = 0, y = 0;
};

Best search(const Prepared& p, double z, double x0, double y0, double x1, double y1, double step, unsigned threads) {
  const int nx = std::max(1, static_cast<int>(std::floor((x1 - x0) / step)) + 1);
  const int ny = std::max(1, static_cast<int>(std::floor((y1 - y0) / step)) + 1);
  // Blocks of rows, a few per thread, so that uneven rows still share out.
  const unsigned workers = core::resolve_threads(threads);
  const int block = std::max(1, ny / static_cast<int>(4 * workers));
  const std::size_t blocks = static_cast<std::size_t>((ny + block - 1) / block);
  std::vector<Best> best_of(blocks);
  core::run_tasks(blocks, workers, [&](std::size_t b) {
    Best local;
    std::vector<double> re, im;
    const int j1 = std::min(ny, static_cast<int>(b + 1) * block);
    for (int j = static_cast<int>(b) * block; j < j1; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x = x0 + i * step, y = y0 + j * step;
        const double s = score_at(p, x, y, z, re, im);
        if (s > local.score) local = {s, x, y};
      }
    best_of[b] = local;
  });
  // Blocks in row order, each one's best the first of its highest score, so
  // ties go to the lower row, then column, whatever the threads.
  Best best;
  for (const auto& b : best_of)
    if (b.score > best.score) best = b;
  return best;
}

}  // namespace

double Holographic::score(const TagReads& reads, const Eigen::Vector3d& x) const {
  std::vector<double> re, im;
  return score_at(prepare(reads), x.x(), x.y(), x.z(), re, im);
}

std::pair<Eigen::Vector3d, double> Holographic::refine(const TagReads& reads, const Eigen::Vector3d& start,
                                                       double window, bool fit_height) const {
  // Damped Newton ascent with the analytic Hessian, each step at most
  // `window` long: started next to the optimum (the NLS solution) it
  // converges in a few passes over the reads, where a quasi-Newton method
  // needs tens. No box: an ascent stopped at a box's edge ends on the
  // slope, neither at the fit nor at the coherent maximum (on AdaRF's
  // single-channel reads the NLS solution is often more than 5 cm from the
  // peak of its basin). Only improving steps are taken, so the ascent ends
  // at the local maximum of the basin it starts in.
  const Prepared p = prepare(reads);
  const int dim = fit_height ? 3 : 2;
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;
  using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;
  Eigen::Vector3d x = start;
  const auto evaluate = [&](const Eigen::Vector3d& at) { return fit_height ? local_score<3>(p, at) : local_score<2>(p, at); };
  Local cur = evaluate(x);
  double damping = 0.0;
  for (int iter = 0; iter < 100; ++iter) {
    const Small H = cur.hess.topLeftCorner(dim, dim);
    const SmallVector g = cur.grad.head(dim);
    // Minimize -score: the Newton step solves (-H + mu I) dx = g. mu starts
    // at what makes -H positive definite, then follows the gain.
    const Eigen::SelfAdjointEigenSolver<Small> eig(-H);
    const double scale = std::max(eig.eigenvalues().cwiseAbs().maxCoeff(), 1e-12);
    const double mu = std::max(damping, -eig.eigenvalues().minCoeff() + 1e-6 * scale);
    const Small A = -H + mu * Small::Identity(dim, dim);
    SmallVector dx = A.ldlt().solve(g);
    if (dx.norm() > window) dx *= window / dx.norm();
    const double moved = dx.norm();
    if (!(moved >= 1e-6)) break;  // 1 um: far below any error a phase fit has
    Eigen::Vector3d trial = x;
    trial.head(dim) += dx;
    if (moved < 1e-5 && eig.eigenvalues().minCoeff() > 0) {
      // Under 10 um from the peak of a concave score the quadratic model is
      // exact far below any error a phase fit has: the step is an ascent
      // (dx' g > 0) and the last one, taken without another pass over the
      // reads; the score returned is the model's.
      const double predicted = cur.score + g.dot(dx) + 0.5 * dx.dot(H * dx);
      x = trial, cur.score = std::max(predicted, cur.score);
      break;
    }
    const Local next = evaluate(trial);
    if (next.score >= cur.score) {
      x = trial, cur = next;
      damping = mu * 0.1;
      if (moved < 1e-5) break;
    } else {
      damping = std::max(4.0 * mu, 1e-3 * scale);
    }
  }
  return {x, cur.score};
}

TagEstimate Holographic::locate(const TagReads& reads, double height, const SearchRegion& r) const {
  TagEstimate est;
  if (!start_estimate(reads, o_.min_reads, o_.min_aperture, est)) return est;
  const Prepared p = prepare(reads);
  Best b;
  if (o_.refine) {
    const Best c = search(p, height, r.x0, r.y0, r.x1, r.y1, o_.coarse, o_.threads);
    b = search(p, height, c.x - 2 * o_.coarse, c.y - 2 * o_.coarse, c.x + 2 * o_.coarse, c.y + 2 * o_.coarse,
               o_.spacing, o_.threads);
  } else {
    b = search(p, height, r.x0, r.y0, r.x1, r.y1, o_.spacing, o_.threads);
  }
  est.position = {b.x, b.y, height};
  est.cost = -b.score;
  est.status = TagStatus::kLocated;
  // The residual of the phase match: 1 - score is the circular variance.
  est.residual_rms = std::sqrt(-2.0 * std::log(std::max(b.score, 1e-12)));
  return est;
}

}  // namespace relock::rfid
