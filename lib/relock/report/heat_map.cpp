#include "relock/report/heat_map.h"

#include <algorithm>
#include <functional>
#include <cmath>
#include <iomanip>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "relock/core/error.h"
#include "relock/io/png_file.h"
#include "relock/report/line_plot.h"

namespace relock::report {

namespace {

std::string fixed(double v, int decimals) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(decimals) << v;
  return os.str();
}

int decimals_for(double step) { return std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9))); }

}  // namespace

void write_heat_map(const std::string& path, const std::string& title, const std::string& value_label,
                    const ScalarGrid& g, const std::vector<std::pair<double, double>>& polyline,
                    const std::vector<HeatMarker>& markers) {
  if (g.nx <= 0 || g.ny <= 0 || g.values.size() != static_cast<std::size_t>(g.nx) * g.ny || !(g.cell > 0))
    throw Error(path + ": a heat map needs a non-empty grid");
  const double w = g.nx * g.cell, h = g.ny * g.cell;
  const double scale = 700.0 / std::max(w, h);  // px per m
  const int pw = static_cast<int>(std::lround(w * scale)), ph = static_cast<int>(std::lround(h * scale));
  const int left = 90, top = 70, bar = 24, right = 140, bottom = 90 + 22 * static_cast<int>(markers.size() > 3);
  int title_base = 0;
  const int title_w = cv::getTextSize(title, cv::FONT_HERSHEY_SIMPLEX, 0.65, 1, &title_base).width;
  const int W = std::max(left + pw + right, title_w + 20), H = top + ph + bottom;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));

  const auto [lo_it, hi_it] = std::minmax_element(g.values.begin(), g.values.end());
  const double lo = *lo_it, hi = *hi_it > *lo_it ? *hi_it : *lo_it + 1.0;
  cv::Mat grey(g.ny, g.nx, CV_8UC1);
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix) {
      const double v = (g.values[static_cast<std::size_t>(iy) * g.nx + ix] - lo) / (hi - lo);
      grey.at<uint8_t>(g.ny - 1 - iy, ix) = static_cast<uint8_t>(std::lround(255.0 * std::clamp(v, 0.0, 1.0)));
    }
  cv::Mat coloured, scaled;
  cv::applyColorMap(grey, coloured, cv::COLORMAP_VIRIDIS);
  cv::resize(coloured, scaled, cv::Size(pw, ph), 0, 0, cv::INTER_NEAREST);
  scaled.copyTo(img(cv::Rect(left, top, pw, ph)));

  const auto px = [&](double x, double y) {
    return cv::Point(left + static_cast<int>(std::lround((x - g.x0) * scale)),
                     top + ph - static_cast<int>(std::lround((y - g.y0) * scale)));
  };
  const cv::Scalar black(0, 0, 0);
  const auto text = [&](const std::string& t, cv::Point at, double s = 0.5) {
    cv::putText(img, t, at, cv::FONT_HERSHEY_SIMPLEX, s, black, 1, cv::LINE_AA);
  };
  // Metric ticks on both axes.
  const double step = tick_step(std::max(w, h), 6);
  for (double x = std::ceil(g.x0 / step) * step; x <= g.x0 + w + 1e-9; x += step) {
    cv::line(img, px(x, g.y0), px(x, g.y0) + cv::Point(0, 6), black, 1);
    text(fixed(x, decimals_for(step)), px(x, g.y0) + cv::Point(-18, 24));
  }
  for (double y = std::ceil(g.y0 / step) * step; y <= g.y0 + h + 1e-9; y += step) {
    cv::line(img, px(g.x0, y), px(g.x0, y) - cv::Point(6, 0), black, 1);
    text(fixed(y, decimals_for(step)), px(g.x0, y) + cv::Point(-70, 5));
  }
  cv::rectangle(img, cv::Rect(left, top, pw, ph), black, 1);
  text(title, {10, 30}, 0.65);
  text("x (m)", {left + pw / 2 - 20, top + ph + 48});
  text("y (m)", {10, top - 10});

  // The antenna path and the markers, clipped to the map.
  cv::Mat area = img(cv::Rect(left, top, pw, ph));
  const cv::Point origin(left, top);
  std::vector<cv::Point> pts;
  for (const auto& [x, y] : polyline) pts.push_back(px(x, y) - origin);
  // White with a dark edge: visible on the colour scale and, in the legend, on white.
  const auto path_line = [](cv::Mat& m, const std::vector<cv::Point>& p) {
    cv::polylines(m, p, false, cv::Scalar(60, 60, 60), 4, cv::LINE_AA);
    cv::polylines(m, p, false, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  };
  if (pts.size() > 1) path_line(area, pts);
  const auto bgr = [](Color c) { return cv::Scalar(c.b, c.g, c.r); };
  for (const auto& m : markers) {
    const cv::Point q = px(m.x, m.y) - origin;
    if (m.cross) {
      cv::drawMarker(area, q, cv::Scalar(255, 255, 255), cv::MARKER_CROSS, 22, 5);
      cv::drawMarker(area, q, bgr(m.color), cv::MARKER_CROSS, 20, 2);
    } else {
      cv::circle(area, q, 10, cv::Scalar(255, 255, 255), 4, cv::LINE_AA);
      cv::circle(area, q, 10, bgr(m.color), 2, cv::LINE_AA);
    }
  }

  // The colour bar, from the smallest to the largest value.
  const int bx = left + pw + 30;
  cv::Mat ramp(ph, 1, CV_8UC1), ramp_coloured;
  for (int r = 0; r < ph; ++r)
    ramp.at<uint8_t>(r, 0) = static_cast<uint8_t>(std::lround(255.0 * (ph - 1 - r) / std::max(1, ph - 1)));
  cv::applyColorMap(ramp, ramp_coloured, cv::COLORMAP_VIRIDIS);
  cv::Mat bar_area = img(cv::Rect(bx, top, bar, ph));
  cv::resize(ramp_coloured, bar_area, bar_area.size(), 0, 0, cv::INTER_NEAREST);
  cv::rectangle(img, cv::Rect(bx, top, bar, ph), black, 1);
  text(fixed(hi, 2), {bx + bar + 6, top + 10});
  text(fixed(lo, 2), {bx + bar + 6, top + ph});
  text(value_label, {bx - 20, top - 10});

  // The legend: the path and each marker.
  int lx = left, ly = top + ph + 75;
  const auto entry = [&](const std::string& name, const std::function<void(cv::Point)>& draw) {
    int base = 0;
    const int tw = cv::getTextSize(name, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &base).width;
    if (lx + 30 + tw > W - 10 && lx > left) lx = left, ly += 22;
    draw({lx + 10, ly - 5});
    text(name, {lx + 26, ly});
    lx += 46 + tw;
  };
  const cv::Rect inside(0, 0, pw, ph);
  if (std::any_of(pts.begin(), pts.end(), [&](const cv::Point& q) { return inside.contains(q); }))
    entry("antenna path", [&](cv::Point c) { path_line(img, {c - cv::Point(10, 0), c + cv::Point(10, 0)}); });
  for (const auto& m : markers)
    entry(m.name, [&](cv::Point c) {
      if (m.cross) cv::drawMarker(img, c, bgr(m.color), cv::MARKER_CROSS, 16, 2);
      else cv::circle(img, c, 7, bgr(m.color), 2, cv::LINE_AA);
    });
  io::write_png(path, img);
}

}  // namespace relock::report
