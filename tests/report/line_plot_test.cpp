#include "relock/report/line_plot.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "relock/eval/trajectory_metrics.h"
#include "test_util.h"

namespace relock::report {
namespace {

TEST(LinePlot, TickStepsAreRound) {
  EXPECT_DOUBLE_EQ(tick_step(10.0), 2.0);
  EXPECT_DOUBLE_EQ(tick_step(0.07), 0.02);
  EXPECT_DOUBLE_EQ(tick_step(1.0), 0.2);
  EXPECT_DOUBLE_EQ(tick_step(0.0), 1.0);
}

int pixels_of(const cv::Mat& img, cv::Vec3b bgr) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) n += img.at<cv::Vec3b>(y, x) == bgr;
  return n;
}

TEST(LinePlot, DrawsEverySeriesInItsColourAndClipsAtYMax) {
  const std::string d = test::temp_dir("line_plot");
  Series a{"a", {255, 0, 0}, {{0, 0.01}, {5, 0.02}, {10, 0.015}}};
  Series b{"b", {0, 0, 255}, {{0, 0.0}, {10, 5.0}}};  // gone astray: clipped
  write_line_plot(d + "/p.png", "title", "x (m)", "y (m)", {a, b}, 0.05);
  const cv::Mat img = cv::imread(d + "/p.png");
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_GT(pixels_of(img, {0, 0, 255}), 500);  // series a (red) drawn, not flattened to the axis
  EXPECT_GT(pixels_of(img, {255, 0, 0}), 300);  // series b (blue) there too, along the top edge
  EXPECT_THROW(write_line_plot(d + "/p.png/under_a_file.png", "t", "x", "y", {a}), std::exception);

  // A clip between ticks: the axis ends at the next tick (0.05), the clipped
  // line lies at the clip (0.047), where a title saying so puts it. The plot
  // area spans rows 80 (0.05) to 610 (0): 0.047 is row 610 - 0.94 * 530 = 112.
  write_line_plot(d + "/q.png", "title", "x (m)", "y (m)", {a, b}, 0.047);
  const cv::Mat clipped = cv::imread(d + "/q.png");
  ASSERT_FALSE(clipped.empty());
  int top_row = -1;
  for (int y = 0; y < clipped.rows && top_row < 0; ++y)
    for (int x = 0; x < clipped.cols; ++x)
      if (clipped.at<cv::Vec3b>(y, x) == cv::Vec3b(255, 0, 0)) {
        top_row = y;
        break;
      }
  EXPECT_NEAR(top_row, 112, 2);  // the 2 px line's upper edge; the axis' end (row 80) would be 32 px off
  EXPECT_EQ(clipped.at<cv::Vec3b>(80, 600), cv::Vec3b(0, 0, 0));  // the frame still ends at the tick, 0.05
}

TEST(ErrorAlongPath, TravelAndErrorAtEveryCoveredTruthPose) {
  core::Trajectory truth, est;
  for (int i = 0; i <= 10; ++i) truth.push_back({double(i), {double(i), 0, 0}});
  for (int i = 2; i <= 8; ++i) est.push_back({double(i), {double(i), 0.1 * i, 0}});
  const auto e = eval::error_along_path(est, truth);
  ASSERT_EQ(e.size(), 7u);
  EXPECT_DOUBLE_EQ(e.front().first, 2.0);
  EXPECT_NEAR(e.front().second, 0.2, 1e-12);
  EXPECT_NEAR(e.back().second, 0.8, 1e-12);
}

}  // namespace
}  // namespace relock::report
