#pragma once
// Swing-foot trajectory: cubic Bezier from the lift-off point P0 to the (adapted) foothold P3,
// with both inner control points above the midpoint at height `lift_height` (released code:
// footTrajectory.m; the peak is 0.75 lift_height). s = t_s / (T_step - tick), clamped to [0, 1].
//
// | parameter    | unit | default | allowed range |
// |--------------|------|---------|---------------|
// | lift_height  | m    | 0.12    | [0, 1]        |
#include <Eigen/Core>

namespace dcmpc {

Eigen::Vector3d swing_foot_position(const Eigen::Vector2d& start, const Eigen::Vector2d& target,
                                    double time_in_phase, double step_duration, double tick,
                                    double lift_height = 0.12);

}  // namespace dcmpc
