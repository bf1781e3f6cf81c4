#include "relock/report/map_canvas.h"

#include <gtest/gtest.h>

#include <mrpt/maps/COccupancyGridMap2D.h>

#include <opencv2/imgcodecs.hpp>

#include "test_util.h"

namespace relock::report {
namespace {

// A robot drives 2 m along y = 1, is lifted to y = 3 between two poses 0.1 s
// apart, and drives 2 m back: the picture has both lanes and nothing between.
TEST(MapCanvas, APathIsBrokenWhereTheRobotWasLifted) {
  mrpt::maps::COccupancyGridMap2D grid(0, 4, 0, 4, 0.05f);
  grid.fill(1.0f);
  core::Trajectory t;
  for (int k = 0; k <= 40; ++k) t.push_back({0.1 * k, {0.5 + 0.05 * k, 1.0, 0.0}});
  for (int k = 0; k <= 40; ++k) t.push_back({4.1 + 0.1 * k, {2.5 - 0.05 * k, 3.0, M_PI}});
  MapCanvas canvas(grid, 100);
  canvas.path(t, {200, 0, 0}, 3);
  const std::string png = test::temp_dir("map_canvas") + "/lift.png";
  canvas.save_png(png);
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  const auto colour_at = [&](double x, double y) {
    const auto [c, r] = canvas.pixel(x, y);
    return img.at<cv::Vec3b>(r, c);
  };
  const cv::Vec3b red{0, 0, 200};
  EXPECT_EQ(colour_at(1.5, 1.0), red);
  EXPECT_EQ(colour_at(1.5, 3.0), red);
  for (double y = 1.2; y < 2.9; y += 0.1) EXPECT_NE(colour_at(2.5, y), red) << "a line drawn for the lift, y " << y;
}

}  // namespace
}  // namespace relock::report
