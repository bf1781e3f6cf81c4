#pragma once
// Internal: includes MRPT's actions. For the .cpp files that hand relock's
// odometry noise to MRPT (the rawlog writer, the particle filter, the RBPF
// map builder), so that the units are converted in one place.

#include <mrpt/obs/CActionRobotMovement2D.h>

namespace relock::io {

/// MRPT's Gaussian odometry model from relock's documented units: a1 m of xy
/// std per m travelled, a2 m per deg turned, a3 deg of yaw std per m, a4 deg
/// per deg, min_std_xy m, min_std_yaw rad. MRPT's header says a2 m/deg and a3
/// deg/m, but its code multiplies them by radians: they are m/rad and rad/m.
mrpt::obs::CActionRobotMovement2D::TMotionModelOptions::TOptions_GaussianModel mrpt_gaussian_motion(
    double a1, double a2_m_per_deg, double a3_deg_per_m, double a4, double min_std_xy, double min_std_yaw);

}  // namespace relock::io
