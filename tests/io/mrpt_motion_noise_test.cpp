#include "relock/io/mrpt_motion_noise.h"

#include <gtest/gtest.h>

#include <cmath>

namespace relock::io {
namespace {

// MRPT multiplies a2 by the turn and a3 by the travel in radians per metre:
// a 90-degree turn with a2 = 0.001 m/deg must add 9 cm of xy std, 1 m of
// travel with a3 = 2 deg/m 2 degrees of yaw std. (The particle filter once
// passed a2 unconverted, 57x too small.)
TEST(MrptMotionNoise, TheModelGivesTheStdsTheOptionsDocument) {
  const auto g = mrpt_gaussian_motion(0.05, 0.001, 2.0, 0.05, 0.005, 0.1 * M_PI / 180);
  EXPECT_DOUBLE_EQ(g.a1, 0.05);
  EXPECT_NEAR(g.a2 * (M_PI / 2), 0.001 * 90, 1e-12);
  EXPECT_NEAR(g.a3 * 1.0, 2.0 * M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(g.a4, 0.05);
  EXPECT_DOUBLE_EQ(g.minStdXY, 0.005);
  EXPECT_DOUBLE_EQ(g.minStdPHI, 0.1 * M_PI / 180);
}

}  // namespace
}  // namespace relock::io
