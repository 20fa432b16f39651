#pragma once
// Robot parameters of the LIPFM (linear inverted pendulum with flywheel) and the robot's limits.
//
// Defaults are those of the authors' released code (PARA.m) and Table I "flat foot" of the paper.
//
// | parameter             | unit     | default | allowed range   | meaning                                  |
// |-----------------------|----------|---------|-----------------|------------------------------------------|
// | mass                  | kg       | 44.04   | [0.1, 1000]     | total mass m                             |
// | com_height            | m        | 0.74    | (0.05, 5]       | constant COM height z_c                  |
// | gravity               | m/s^2    | 9.81    | [0.1, 100]      | g                                        |
// | inertia_roll          | kg m^2   | 2.0     | [0, 1000]       | J_x, body inertia about x (moves CMP in y)|
// | inertia_pitch         | kg m^2   | 2.0     | [0, 1000]       | J_y, body inertia about y (moves CMP in x)|
// | foot_length           | m        | 0.18    | [0, 1]          | l_F,x (0 = point foot)                   |
// | foot_width            | m        | 0.13    | [0, 1]          | l_F,y (0 = point foot)                   |
// | pelvis_width          | m        | 0.22    | (0, 2]          | lateral distance between the feet at rest|
// | min_foot_distance     | m        | 0       | [0, 2]          | least lateral distance (stance foot's y  |
// |                       |          |         |                 | axis) of the landing foothold from the   |
// |                       |          |         |                 | stance foothold on the swing side; 0: no |
// |                       |          |         |                 | limit (the LIPFM's feet do not collide)  |
// | step_change_hold_time | s        | 0       | [0, 1]          | in the last step_change_hold_time of a   |
// |                       |          |         |                 | single support (of its adapted duration) |
// |                       |          |         |                 | the Walker keeps the foothold change     |
// |                       |          |         |                 | delta u it applied when that window      |
// |                       |          |         |                 | began; 0: none (the LIPFM's point foot   |
// |                       |          |         |                 | can take a moved foothold at any tick)   |
//
// min_foot_distance: the Walker bounds delta u in y (ControllerInput::step_position_change_min/max)
// so that the NMPC (and the baseline) cannot cross the legs: with the stance foothold s and the
// nominal next foothold n in the stance foot's axes, a left stance foot (right foot swinging to
// -y) gets delta u_y <= max(0, (s_y - d) - n_y), a right one delta u_y >= min(0, (s_y + d) - n_y).
// A nominal step narrower than d is left as planned (delta u = 0 always allowed), only not narrowed.
// step_change_hold_time: a body's swing foot is on its way down at the end of a swing (a foot that lands
// at rest is within millimetres of the floor before the touchdown time) and cannot follow a foothold
// that still moves; the controller's delta u is replaced by the held one (delta T stays free), and the
// controller is given it as the previous step change, as always.
// | torso.*               | see TorsoLimits in torso.hpp                                               |
#include "dcmpc/model/torso.hpp"

#include <string>

namespace dcmpc {

struct RobotParameters {
  double mass = 44.04;
  double com_height = 0.74;
  double gravity = 9.81;
  double inertia_roll = 2.0;
  double inertia_pitch = 2.0;
  double foot_length = 0.18;
  double foot_width = 0.13;
  double pelvis_width = 0.22;
  double min_foot_distance = 0.0;
  double step_change_hold_time = 0.0;  ///< [s] see the table above
  TorsoLimits torso{};

  /// Natural frequency omega = sqrt(g / z_c) [1/s].
  double omega() const;
  /// CMP shift per unit body angular acceleration, J/(m g) [m per rad/s^2], x (pitch) and y (roll).
  double cmp_per_pitch_accel() const { return inertia_pitch / (mass * gravity); }
  double cmp_per_roll_accel() const { return inertia_roll / (mass * gravity); }
};

/// Returns an empty string when valid, else a one-line message naming the field and its range.
std::string validate(const RobotParameters& p);

}  // namespace dcmpc
