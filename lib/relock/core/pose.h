#pragma once

#include <cmath>

namespace relock::core {

/// A planar pose: position in metres, heading in radians (counter-clockwise
/// from the x axis). Kept as a plain struct so that headers stay free of MRPT.
struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
};

/// A pose at a time (seconds).
struct TimedPose2D {
  double t = 0.0;
  Pose2D pose;
};

/// True when going from a to b is faster than any ground robot drives
/// (10 m/s): the robot was lifted and put down elsewhere, or a pose source
/// re-acquired it. Such a step is no travel, and no line is drawn for it.
inline bool is_relocation(const TimedPose2D& a, const TimedPose2D& b) {
  constexpr double kMaxDrivingSpeed = 10.0;  // m/s
  return std::hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y) > kMaxDrivingSpeed * (b.t - a.t);
}

/// The angle wrapped to (-pi, pi].
inline double wrap_to_pi(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

/// `a (+) b`: b, given in a's frame, composed onto a (a mount on a robot,
/// an odometry increment onto a pose).
inline Pose2D compose(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap_to_pi(a.yaw + b.yaw)};
}

/// `a (-) b`: the pose of a in b's frame, so that compose(b, a (-) b) == a.
inline Pose2D relative(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw), dx = a.x - b.x, dy = a.y - b.y;
  return {c * dx + s * dy, -s * dx + c * dy, wrap_to_pi(a.yaw - b.yaw)};
}

}  // namespace relock::core
