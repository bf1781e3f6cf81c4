#include "relock/io/mrpt_motion_noise.h"

#include <cmath>

namespace relock::io {

mrpt::obs::CActionRobotMovement2D::TMotionModelOptions::TOptions_GaussianModel mrpt_gaussian_motion(
    double a1, double a2_m_per_deg, double a3_deg_per_m, double a4, double min_std_xy, double min_std_yaw) {
  const double per_deg = 180.0 / M_PI, deg = M_PI / 180.0;
  return {a1, a2_m_per_deg * per_deg, a3_deg_per_m * deg, a4, min_std_xy, min_std_yaw};
}

}  // namespace relock::io
