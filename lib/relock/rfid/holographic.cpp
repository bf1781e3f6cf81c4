#include "relock/rfid/holographic.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <mutex>
#include <nlopt.hpp>
#include <opencv2/core/utility.hpp>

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
  for (const auto& s : reads.samples) {
    p.ax.push_back(s.antenna.x());
    p.ay.push_back(s.antenna.y());
    p.az.push_back(s.antenna.z());
    p.k.push_back(4.0 * M_PI / wavelength(s.freq));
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

// The score and its gradient: d|S_l|/dp = sum_i w_i (Im S_l cos a_i -
// Re S_l sin a_i) / |S_l| * da_i/dp, with da_i/dp = -k_i (p - a_i) / d_i.
struct Ascent {
  const Prepared* p = nullptr;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  bool fit_height = false;
  mutable std::vector<double> re, im, c, sn, d;

  // One pass for the per-read terms, kept for the gradient's second pass.
  double operator()(const double* x, double* grad) const {
    const Eigen::Vector3d q(x[0], x[1], fit_height ? x[2] : start.z());
    const std::size_t n = p->k.size();
    re.assign(p->n_links, 0.0);
    im.assign(p->n_links, 0.0);
    c.resize(n), sn.resize(n), d.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = q.x() - p->ax[i], dy = q.y() - p->ay[i], dz = q.z() - p->az[i];
      d[i] = std::max(std::sqrt(dx * dx + dy * dy + dz * dz), 1e-9);
      const double a = p->theta[i] - p->k[i] * d[i];
      c[i] = std::cos(a), sn[i] = std::sin(a);
      re[p->link[i]] += p->w[i] * c[i];
      im[p->link[i]] += p->w[i] * sn[i];
    }
    double s = 0.0;
    for (std::size_t l = 0; l < p->n_links; ++l) s += std::hypot(re[l], im[l]);
    s /= p->total_weight;
    if (grad) {
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < n; ++i) {
        const int l = p->link[i];
        const double mag = std::hypot(re[l], im[l]);
        if (mag < 1e-300) continue;
        const double dscore_da = p->w[i] * (im[l] * c[i] - re[l] * sn[i]) / mag;
        const Eigen::Vector3d diff(q.x() - p->ax[i], q.y() - p->ay[i], q.z() - p->az[i]);
        g -= dscore_da * p->k[i] / d[i] * diff;
      }
      g /= p->total_weight;
      // NLopt minimizes: the negated score.
      for (int k = 0; k < (fit_height ? 3 : 2); ++k) grad[k] = -g[k];
    }
    return -s;
  }
};

double ascent_objective(unsigned, const double* x, double* grad, void* data) {
  return (*static_cast<const Ascent*>(data))(x, grad);
}

struct Best {
  double score = -1.0, x = 0, y = 0;
};

Best search(const Prepared& p, double z, double x0, double y0, double x1, double y1, double step) {
  const int nx = std::max(1, static_cast<int>(std::floor((x1 - x0) / step)) + 1);
  const int ny = std::max(1, static_cast<int>(std::floor((y1 - y0) / step)) + 1);
  Best best;
  std::mutex m;
  cv::parallel_for_(cv::Range(0, ny), [&](const cv::Range& rows) {
    Best local;
    std::vector<double> re, im;
    for (int j = rows.start; j < rows.end; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x = x0 + i * step, y = y0 + j * step;
        const double s = score_at(p, x, y, z, re, im);
        if (s > local.score) local = {s, x, y};
      }
    std::lock_guard<std::mutex> lock(m);
    // Ties go to the lower row, then column, whatever the thread order.
    if (local.score > best.score || (local.score == best.score && (local.y < best.y || (local.y == best.y && local.x < best.x))))
      best = local;
  });
  return best;
}

}  // namespace

double Holographic::score(const TagReads& reads, const Eigen::Vector3d& x) const {
  std::vector<double> re, im;
  return score_at(prepare(reads), x.x(), x.y(), x.z(), re, im);
}

std::pair<Eigen::Vector3d, double> Holographic::refine(const TagReads& reads, const Eigen::Vector3d& start,
                                                       double window, bool fit_height) const {
  const Prepared p = prepare(reads);
  Ascent f;
  f.p = &p;
  f.start = start;
  f.fit_height = fit_height;
  const unsigned dim = fit_height ? 3 : 2;
  nlopt::opt opt(nlopt::LD_LBFGS, dim);
  opt.set_min_objective(ascent_objective, &f);
  std::vector<double> x{start.x(), start.y(), start.z()}, lo(dim), hi(dim);
  x.resize(dim);
  for (unsigned k = 0; k < dim; ++k) lo[k] = x[k] - window, hi[k] = x[k] + window;
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_xtol_abs(1e-5);  // 10 um: far below any error a phase fit has
  opt.set_maxeval(100);
  double value = 0.0;
  try {
    opt.optimize(x, value);
  } catch (const std::runtime_error&) {
    // x holds the best point found (roundoff or NLopt's generic failure).
  }
  const Eigen::Vector3d q(x[0], x[1], fit_height ? x[2] : start.z());
  return {q, -f(x.data(), nullptr)};
}

TagEstimate Holographic::locate(const TagReads& reads, double height, const SearchRegion& r) const {
  TagEstimate est;
  if (!start_estimate(reads, o_.min_reads, o_.min_aperture, est)) return est;
  const Prepared p = prepare(reads);
  Best b;
  if (o_.refine) {
    const Best c = search(p, height, r.x0, r.y0, r.x1, r.y1, o_.coarse);
    b = search(p, height, c.x - 2 * o_.coarse, c.y - 2 * o_.coarse, c.x + 2 * o_.coarse, c.y + 2 * o_.coarse, o_.spacing);
  } else {
    b = search(p, height, r.x0, r.y0, r.x1, r.y1, o_.spacing);
  }
  est.position = {b.x, b.y, height};
  est.cost = -b.score;
  est.status = TagStatus::kLocated;
  // The residual of the phase match: 1 - score is the circular variance.
  est.residual_rms = std::sqrt(-2.0 * std::log(std::max(b.score, 1e-12)));
  return est;
}

}  // namespace relock::rfid
