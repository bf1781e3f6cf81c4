#include "relock/report/tag_figures.h"

#include "relock/core/concurrency.h"

#include <algorithm>
#include <cmath>

#include "relock/core/error.h"
#include "relock/report/heat_map.h"
#include "relock/report/line_plot.h"
#include "relock/rfid/phase_model.h"
#include "relock/rfid/unwrap.h"

namespace relock::report {

namespace {

int best_read_link(const rfid::TagReads& reads) {
  std::vector<std::size_t> count(reads.links.size(), 0);
  for (const auto& s : reads.samples) ++count.at(static_cast<std::size_t>(s.link));
  return static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
}

// A point that breaks a line in two (write_plot skips it).
constexpr std::pair<double, double> kBreak{0.0, NAN};

}  // namespace

void write_phase_curves(const std::string& path, const std::string& title, const rfid::TagReads& reads,
                        const Eigen::Vector3d& estimate) {
  if (reads.samples.empty() || reads.links.empty()) throw Error(path + ": no reads to plot");
  const int link = best_read_link(reads);
  Series wrapped{"reported phase (wrapped)", {150, 150, 150}, {}, LineStyle::kDots};
  Series unwrapped{"unwrapped, per gap-free piece", {20, 90, 220}, {}, LineStyle::kSolid};
  Series fitted{"predicted from the estimate", {0, 0, 0}, {}, LineStyle::kDashed};
  for (const auto& s : reads.samples)
    if (s.link == link) wrapped.points.push_back({s.travel, s.theta});
  for (const auto& piece : rfid::segment_phase(reads, rfid::SegmentationOptions{})) {
    if (piece.link != link) continue;
    // The piece's offset in closed form: the mean of measured minus model.
    double offset = 0;
    std::vector<double> model;
    for (std::size_t k = 0; k < piece.index.size(); ++k) {
      const auto& s = reads.samples[piece.index[k]];
      model.push_back(rfid::round_trip_phase((s.antenna - estimate).norm(), s.freq));
      offset += piece.phase[k] - model.back();
    }
    offset /= static_cast<double>(piece.index.size());
    for (std::size_t k = 0; k < piece.index.size(); ++k) {
      const double x = reads.samples[piece.index[k]].travel;
      unwrapped.points.push_back({x, piece.phase[k]});
      fitted.points.push_back({x, model[k] + offset});
    }
    unwrapped.points.push_back(kBreak);
    fitted.points.push_back(kBreak);
  }
  const auto& l = reads.links[static_cast<std::size_t>(link)];
  PlotAxes axes;
  axes.title = title + " (antenna " + std::to_string(l.port) + ", " + std::to_string(l.freq / 1e6).substr(0, 5) + " MHz)";
  axes.x_label = "antenna travel along its path (m)";
  axes.y_label = "phase (rad)";
  axes.x_from_zero = false;
  axes.y_from_zero = false;
  write_plot(path, axes, {wrapped, unwrapped, fitted});
}

void write_holographic_map(const std::string& path, const std::string& title, const rfid::TagReads& reads,
                           const Eigen::Vector3d& estimate, const std::optional<Eigen::Vector3d>& truth,
                           const rfid::HolographicOptions& options) {
  if (reads.samples.empty()) throw Error(path + ": no reads to map");
  // The square around the estimate, the truth and the antenna's closest
  // approach: the lobes in between show how the aperture pins the tag.
  Eigen::Vector2d lo = estimate.head<2>(), hi = lo;
  if (truth) lo = lo.cwiseMin(truth->head<2>()), hi = hi.cwiseMax(truth->head<2>());
  const auto closest = std::min_element(reads.samples.begin(), reads.samples.end(), [&](const auto& a, const auto& b) {
    return (a.antenna.template head<2>() - estimate.head<2>()).squaredNorm() <
           (b.antenna.template head<2>() - estimate.head<2>()).squaredNorm();
  });
  const Eigen::Vector2d near = closest->antenna.head<2>();
  if ((near - estimate.head<2>()).norm() < 2.5) lo = lo.cwiseMin(near), hi = hi.cwiseMax(near);
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double half = std::clamp(0.5 * (hi - lo).maxCoeff() + 0.25, 0.4, 1.5);
  ScalarGrid g;
  g.nx = g.ny = 100;
  g.cell = 2.0 * half / g.nx;
  g.x0 = centre.x() - half;
  g.y0 = centre.y() - half;
  g.values.resize(static_cast<std::size_t>(g.nx) * g.ny);
  const rfid::Holographic holo(options);
  // Rows at once: each score is a pass over all the tag's reads (10^4 of
  // them made this the report's longest figure).
  core::run_tasks(static_cast<std::size_t>(g.ny), options.threads, [&](std::size_t row) {
    const int iy = static_cast<int>(row);
    for (int ix = 0; ix < g.nx; ++ix)
      g.values[static_cast<std::size_t>(iy) * g.nx + ix] = holo.score(
          reads, {g.x0 + (ix + 0.5) * g.cell, g.y0 + (iy + 0.5) * g.cell, estimate.z()});
  });
  const int port = reads.links[static_cast<std::size_t>(best_read_link(reads))].port;
  std::vector<std::pair<double, double>> antenna;
  for (const auto& s : reads.samples)
    if (s.port == port) antenna.push_back({s.antenna.x(), s.antenna.y()});
  std::vector<HeatMarker> markers{{"Phase ReLock estimate", estimate.x(), estimate.y(), {230, 30, 30}, true}};
  if (truth) markers.push_back({"true position", truth->x(), truth->y(), {40, 200, 70}, false});
  write_heat_map(path, title, "score", g, antenna, markers);
}

}  // namespace relock::report
