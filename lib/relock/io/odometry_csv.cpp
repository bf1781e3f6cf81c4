#include "relock/io/odometry_csv.h"

#include <iomanip>

#include "relock/core/error.h"
#include "relock/io/csv.h"

namespace relock::io {

std::vector<core::OdometrySample> read_odometry_csv(const std::string& path, double wheel_base) {
  CsvReader csv(path);
  const bool wheels = csv.has_column("d_left") || csv.has_column("d_right");
  if (wheels && !(wheel_base > 0.0))
    throw Error(path + ": wheel increments need a positive wheel base (got " +
                std::to_string(wheel_base) + ")");
  const auto c_t = csv.column("t");
  std::size_t c_a, c_b, c_c = 0;
  if (wheels) {
    c_a = csv.column("d_left");
    c_b = csv.column("d_right");
  } else {
    c_a = csv.column("x");
    c_b = csv.column("y");
    c_c = csv.column("theta");
  }
  std::vector<core::OdometrySample> odo;
  while (csv.next_row()) {
    core::OdometrySample s;
    s.t = csv.number(c_t);
    if (!odo.empty() && !(s.t > odo.back().t))
      csv.fail("time does not increase (t=" + csv.field(c_t) + ")");
    if (wheels) {
      s.has_wheels = true;
      s.d_left = csv.number(c_a);
      s.d_right = csv.number(c_b);
      const core::Pose2D prev = odo.empty() ? core::Pose2D{} : odo.back().pose;
      s.pose = core::integrate_wheels(prev, s.d_left, s.d_right, wheel_base);
    } else {
      s.pose = {csv.number(c_a), csv.number(c_b), csv.number(c_c)};
    }
    odo.push_back(s);
  }
  return odo;
}

void write_odometry_csv(const std::string& path, const std::vector<core::OdometrySample>& odo,
                        OdometryCsvKind kind) {
  if (kind == OdometryCsvKind::kWheelIncrements)
    for (const auto& s : odo)
      if (!s.has_wheels) throw Error(path + ": odometry has no wheel increments to write");
  write_file_atomically(path, [&](std::ostream& out) {
    if (kind == OdometryCsvKind::kPoses) {
      out << "t,x,y,theta\n";
      for (const auto& s : odo)
        out << exact_decimal(s.t) << ',' << exact_decimal(s.pose.x) << ',' << exact_decimal(s.pose.y) << ','
            << exact_decimal(s.pose.yaw) << '\n';
    } else {
      out << "t,d_left,d_right\n";
      for (const auto& s : odo)
        out << exact_decimal(s.t) << ',' << exact_decimal(s.d_left) << ',' << exact_decimal(s.d_right) << '\n';
    }
  });
}

}  // namespace relock::io
