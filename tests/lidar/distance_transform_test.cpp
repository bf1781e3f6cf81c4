#include "relock/lidar/distance_transform.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

namespace relock::lidar {
namespace {

std::vector<float> transform(const std::vector<std::uint8_t>& marks, int sx, int sy) {
  std::vector<float> out(marks.size(), -1.0f);
  squared_distance_transform(
      sx, sy, [&](int y, std::uint8_t* row) { std::copy_n(&marks[static_cast<std::size_t>(y) * sx], sx, row); },
      [&](int y, const float* d) { std::copy_n(d, sx, &out[static_cast<std::size_t>(y) * sx]); });
  return out;
}

// The nearest marked cell by looking at every one.
std::vector<double> brute_force(const std::vector<std::uint8_t>& marks, int sx, int sy) {
  std::vector<double> out(marks.size(), std::numeric_limits<double>::infinity());
  for (int y = 0; y < sy; ++y)
    for (int x = 0; x < sx; ++x)
      for (int v = 0; v < sy; ++v)
        for (int u = 0; u < sx; ++u)
          if (marks[static_cast<std::size_t>(v) * sx + u])
            out[static_cast<std::size_t>(y) * sx + x] =
                std::min(out[static_cast<std::size_t>(y) * sx + x], double(x - u) * (x - u) + double(y - v) * (y - v));
  return out;
}

TEST(DistanceTransform, EqualsTheNearestMarkedCellOfEveryCellOnRandomMasks) {
  std::mt19937 rng(7);
  for (const auto& [sx, sy, density] : std::vector<std::tuple<int, int, double>>{
           {1, 1, 1.0}, {1, 17, 0.2}, {23, 1, 0.2}, {31, 29, 0.01}, {40, 33, 0.1}, {37, 41, 0.5}, {50, 20, 0.002}}) {
    std::bernoulli_distribution mark(density);
    std::vector<std::uint8_t> marks(static_cast<std::size_t>(sx) * sy);
    for (auto& m : marks) m = mark(rng);
    marks[rng() % marks.size()] = 1;  // at least one
    const auto got = transform(marks, sx, sy);
    const auto want = brute_force(marks, sx, sy);
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(double(got[i]), want[i]) << sx << "x" << sy << " cell " << i;
  }
}

TEST(DistanceTransform, FarAndEmptyAreLowerBoundsOfAtLeastTheExactLimit) {
  // One mark at the bottom of a 3 x 600 strip: exact below 255 cells, at
  // least 255² (and never more than the truth) beyond.
  const int sx = 3, sy = 600;
  std::vector<std::uint8_t> marks(static_cast<std::size_t>(sx) * sy, 0);
  marks[1] = 1;
  const auto got = transform(marks, sx, sy);
  for (int y = 0; y < sy; ++y)
    for (int x = 0; x < sx; ++x) {
      const double truth = double(x - 1) * (x - 1) + double(y) * y;
      const double d = got[static_cast<std::size_t>(y) * sx + x];
      if (truth < kExactDistanceSquaredCells)
        ASSERT_EQ(d, truth) << x << "," << y;
      else
        ASSERT_TRUE(d >= kExactDistanceSquaredCells && d <= truth) << x << "," << y << ": " << d;
    }
  // Nothing marked: every cell at least the limit.
  const auto none = transform(std::vector<std::uint8_t>(20 * 10, 0), 20, 10);
  for (float d : none) EXPECT_GE(d, kExactDistanceSquaredCells);
}

}  // namespace
}  // namespace relock::lidar
