#include "dcmpc/model/robot.hpp"

#include <cmath>
#include <sstream>

namespace dcmpc {

double RobotParameters::omega() const { return std::sqrt(gravity / com_height); }

namespace {
bool in_range(double v, double lo, double hi, bool lo_open) {
  if (!std::isfinite(v)) return false;
  return (lo_open ? v > lo : v >= lo) && v <= hi;
}
std::string range_msg(const char* name, double v, double lo, double hi, bool lo_open, const char* unit) {
  std::ostringstream s;
  s << name << ": must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] " << unit << ", got " << v;
  return s.str();
}
}  // namespace

std::string validate(const RobotParameters& p) {
  struct Check {
    const char* name;
    double v, lo, hi;
    bool lo_open;
    const char* unit;
  };
  const Check checks[] = {
      {"robot.mass", p.mass, 0.1, 1000, false, "kg"},
      {"robot.com_height", p.com_height, 0.05, 5, true, "m"},
      {"robot.gravity", p.gravity, 0.1, 100, false, "m/s^2"},
      {"robot.inertia_roll", p.inertia_roll, 0, 1000, false, "kg m^2"},
      {"robot.inertia_pitch", p.inertia_pitch, 0, 1000, false, "kg m^2"},
      {"robot.foot_length", p.foot_length, 0, 1, false, "m"},
      {"robot.foot_width", p.foot_width, 0, 1, false, "m"},
      {"robot.pelvis_width", p.pelvis_width, 0, 2, true, "m"},
      {"robot.min_foot_distance", p.min_foot_distance, 0, 2, false, "m"},
      {"robot.step_change_hold_time", p.step_change_hold_time, 0, 1, false, "s"},
      {"robot.torso.return_kp", p.torso.return_kp, 0, 1e4, false, "1/s^2"},
      {"robot.torso.return_kd", p.torso.return_kd, 0, 1e3, false, "1/s"},
  };
  for (const auto& c : checks)
    if (!in_range(c.v, c.lo, c.hi, c.lo_open)) return range_msg(c.name, c.v, c.lo, c.hi, c.lo_open, c.unit);
  for (int a = 0; a < 2; ++a) {
    if (!in_range(p.torso.angle_min[a], -1.5707963267948966, 0, false))
      return range_msg("robot.torso.angle_min", p.torso.angle_min[a], -1.5707963267948966, 0, false, "rad");
    if (!in_range(p.torso.angle_max[a], 0, 1.5707963267948966, false))
      return range_msg("robot.torso.angle_max", p.torso.angle_max[a], 0, 1.5707963267948966, false, "rad");
    if (!in_range(p.torso.velocity_max[a], 0, 100, true))
      return range_msg("robot.torso.velocity_max", p.torso.velocity_max[a], 0, 100, true, "rad/s");
    if (!in_range(p.torso.accel_max[a], 0, 1000, false))
      return range_msg("robot.torso.accel_max", p.torso.accel_max[a], 0, 1000, false, "rad/s^2");
  }
  return {};
}

}  // namespace dcmpc
