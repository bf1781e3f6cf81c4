// The tag figures of the report on a known tag: a noiseless straight pass.
#include "relock/report/tag_figures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "relock/report/heat_map.h"
#include "test_util.h"

namespace relock::report {
namespace {

constexpr double kFreq = 866.9e6;

// Antenna along x from 0 to 2 m at 1 mm, the tag at (1.0, 0.7, 0).
rfid::TagReads straight_pass() {
  std::vector<rfid::PhaseSample> s;
  const double lambda = 299792458.0 / kFreq;
  for (int i = 0; i <= 2000; ++i) {
    rfid::PhaseSample p;
    p.t = 0.01 * i;
    p.antenna = {0.001 * i, 0, 0};
    p.boresight = M_PI / 2;
    p.freq = kFreq;
    p.theta = std::fmod(4 * M_PI * std::hypot(p.antenna.x() - 1.0, 0.7) / lambda, 2 * M_PI);
    s.push_back(p);
  }
  return rfid::make_tag_reads("T", s);
}

int pixels_near(const cv::Mat& img, cv::Vec3b bgr, int tolerance) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto p = img.at<cv::Vec3b>(y, x);
      n += std::abs(p[0] - bgr[0]) <= tolerance && std::abs(p[1] - bgr[1]) <= tolerance &&
           std::abs(p[2] - bgr[2]) <= tolerance;
    }
  return n;
}

TEST(TagFigures, PhaseCurvesAndHolographicMapAreDrawn) {
  const std::string d = test::temp_dir("tag_figures");
  const auto reads = straight_pass();
  write_phase_curves(d + "/phase.png", "tag T", reads, {1.0, 0.7, 0.0});
  const cv::Mat phase = cv::imread(d + "/phase.png");
  ASSERT_FALSE(phase.empty());
  EXPECT_GE(phase.cols, 800);
  rfid::HolographicOptions o;
  write_holographic_map(d + "/holo.png", "tag T", reads, {1.0, 0.7, 0.0}, Eigen::Vector3d(1.0, 0.7, 0.0), o);
  const cv::Mat holo = cv::imread(d + "/holo.png");
  ASSERT_FALSE(holo.empty());
  EXPECT_GE(holo.cols, 600);
  // The score's peak is drawn: viridis' top colour (yellow, BGR ~ 37 231 253).
  EXPECT_GT(pixels_near(holo, {37, 231, 253}, 40), 20);
}

TEST(HeatMap, TheColourScaleSpansTheValuesAndMarkersAreDrawn) {
  const std::string d = test::temp_dir("heat_map");
  ScalarGrid g;
  g.x0 = 0, g.y0 = 0, g.cell = 0.01, g.nx = 100, g.ny = 50;
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix) g.values.push_back(-std::hypot(ix - 70.0, iy - 25.0));  // peak at (0.705, 0.255)
  write_heat_map(d + "/h.png", "title", "score", g, {{0.0, 0.0}, {1.0, 0.0}}, {{"peak", 0.705, 0.255, {255, 0, 0}}});
  const cv::Mat img = cv::imread(d + "/h.png");
  ASSERT_FALSE(img.empty());
  EXPECT_GT(pixels_near(img, {37, 231, 253}, 40), 20);  // the top of the scale (yellow)
  EXPECT_GT(pixels_near(img, {84, 1, 68}, 30), 20);     // its bottom (dark purple, BGR ~ 84 1 68)
  EXPECT_GT(pixels_near(img, {0, 0, 255}, 10), 10);     // the red marker
  // Written completely or not at all.
  EXPECT_THROW(write_heat_map(d + "/h.png/x.png", "t", "v", g, {}, {}), std::exception);
  EXPECT_FALSE(std::filesystem::exists(d + "/h.png/x.png"));
}

}  // namespace
}  // namespace relock::report
