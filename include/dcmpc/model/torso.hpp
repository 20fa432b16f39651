#pragma once
// Torso (flywheel) limits and the acceleration clamp of the released code (ddthetaMaxMin.m).
//
// Axis naming follows the code: index 0 = roll (about x, moves the CMP in y),
// index 1 = pitch (about y, moves the CMP in x).
//
// | parameter        | unit      | default            | allowed range  |
// |------------------|-----------|--------------------|----------------|
// | angle_min        | rad       | (-40 deg, -30 deg) | [-pi/2, 0]     |
// | angle_max        | rad       | (+40 deg, +15 deg) | [0, pi/2]      |
// | velocity_max     | rad/s     | 200 deg/s (both)   | (0, 100]       |
// | accel_max        | rad/s^2   | 1000 deg/s^2 (both)| [0, 1000]      |
// | return_kp        | 1/s^2     | 6                  | [0, 1e4]       |
// | return_kd        | 1/s       | 4                  | [0, 1e3]       |
#include "dcmpc/model/vec2.hpp"

#include <Eigen/Core>

namespace dcmpc {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

struct TorsoLimits {
  Vec2 angle_min{-40.0 * kDegToRad, -30.0 * kDegToRad};
  Vec2 angle_max{40.0 * kDegToRad, 15.0 * kDegToRad};
  Vec2 velocity_max{200.0 * kDegToRad, 200.0 * kDegToRad};
  Vec2 accel_max{1000.0 * kDegToRad, 1000.0 * kDegToRad};
  double return_kp = 6.0;  ///< return-to-upright PD (not known to the NMPC), 1/s^2
  double return_kd = 4.0;  ///< 1/s
};

/// Interval of body angular accelerations that keeps angle, velocity and acceleration within the
/// limits for one tick of length dt (released code, ddthetaMaxMin.m):
///   hi = min(a_max, (v_max - v)/dt, (sqrt(2 a_max max(q_max - q, 0)) - v)/dt)
///   lo = max(-a_max, (-v_max - v)/dt, (-sqrt(2 a_max max(q - q_min, 0)) - v)/dt)
/// If the limits contradict each other (lo > hi) the interval collapses to the braking value.
struct AccelInterval {
  double lo;
  double hi;
};
AccelInterval torso_accel_interval(double angle, double velocity, double angle_min, double angle_max,
                                   double velocity_max, double accel_max, double dt);

}  // namespace dcmpc
