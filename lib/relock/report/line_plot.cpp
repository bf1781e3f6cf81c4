#include "relock/report/line_plot.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "relock/io/png_file.h"

namespace relock::report {

double tick_step(double range, int n) {
  if (!(range > 0)) return 1.0;
  const double raw = range / n, base = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (base * m >= raw) return base * m;
  return base * 10.0;
}

namespace {

std::string label(double v, double step) {
  std::ostringstream os;
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  os << std::fixed << std::setprecision(decimals) << v;
  return os.str();
}

}  // namespace

void write_line_plot(const std::string& path, const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series, double y_max) {
  const int W = 1200, H = 720, left = 90, right = 30, top = 80, bottom = 110;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double x1 = 0, y1 = 0;
  for (const auto& s : series)
    for (const auto& [x, y] : s.points) x1 = std::max(x1, x), y1 = std::max(y1, y);
  if (y_max > 0) y1 = std::min(y1, y_max);
  if (!(x1 > 0)) x1 = 1;
  if (!(y1 > 0)) y1 = 1;
  const double xs = tick_step(x1), ys = tick_step(y1);
  x1 = std::ceil(x1 / xs) * xs, y1 = std::ceil(y1 / ys - 1e-9) * ys;
  const int pw = W - left - right, ph = H - top - bottom;
  const auto px = [&](double x, double y) {
    return cv::Point(left + static_cast<int>(std::lround(x / x1 * pw)),
                     top + ph - static_cast<int>(std::lround(std::min(y, y1) / y1 * ph)));
  };
  const cv::Scalar black(0, 0, 0), grid(225, 225, 225);
  const auto text = [&](const std::string& t, cv::Point at, double scale = 0.5) {
    cv::putText(img, t, at, cv::FONT_HERSHEY_SIMPLEX, scale, black, 1, cv::LINE_AA);
  };
  for (double x = 0; x <= x1 + 1e-9; x += xs) {
    cv::line(img, px(x, 0), px(x, y1), grid, 1);
    const std::string l = label(x, xs);
    text(l, px(x, 0) + cv::Point(-4 * static_cast<int>(l.size()), 20));
  }
  for (double y = 0; y <= y1 + 1e-9; y += ys) {
    cv::line(img, px(0, y), px(x1, y), grid, 1);
    const std::string l = label(y, ys);
    text(l, px(0, y) + cv::Point(-10 - 9 * static_cast<int>(l.size()), 5));
  }
  cv::rectangle(img, px(0, y1), px(x1, 0), black, 1);
  text(title, {10, 30}, 0.7);
  text(x_label, {left + pw / 2 - 60, top + ph + 45});
  text(y_label, {10, top - 14});
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (const auto& [x, y] : s.points) {
      const cv::Point q = px(x, y);
      if (pts.empty() || q != pts.back()) pts.push_back(q);
    }
    if (pts.size() > 1) cv::polylines(img, pts, false, cv::Scalar(s.color.b, s.color.g, s.color.r), 2, cv::LINE_AA);
  }
  int lx = left;
  for (const auto& s : series) {
    cv::rectangle(img, cv::Point(lx, H - 40), cv::Point(lx + 14, H - 28), cv::Scalar(s.color.b, s.color.g, s.color.r),
                  cv::FILLED);
    text(s.name, {lx + 20, H - 29});
    int base = 0;
    lx += 40 + cv::getTextSize(s.name, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &base).width;
  }
  io::write_png(path, img);
}

}  // namespace relock::report
