#pragma once
// Internal to the lidar module's map builders (includes MRPT's actions).

#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>

#include "relock/core/pose.h"

namespace relock::lidar {

/// MRPT's odometry action for a motion, its noise from `noise`.
mrpt::obs::CActionCollection odometry_action(const core::Pose2D& motion,
                                             const mrpt::obs::CActionRobotMovement2D::TMotionModelOptions& noise,
                                             mrpt::Clock::time_point stamp);

}  // namespace relock::lidar
