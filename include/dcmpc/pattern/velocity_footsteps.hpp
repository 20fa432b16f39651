#pragma once
// Continuous walking: footsteps from a velocity command (forward, lateral, yaw rate in the walk's
// heading). Per step of duration T the centre line between the feet advances by (vx T, vy T) in
// the axes of the mid heading and turns by wz T; the swing foot lands step_width / 2 beside the
// new centre line, across its new heading. Lateral motion is taken only on the steps whose swing
// foot moves outward (the foot on the side of vy) with 2 vy T, so that the feet never cross. The
// step that stops puts the swing foot beside the support foot (step_width apart, same heading).
//
// | parameter      | unit  | default | allowed range   | meaning                                  |
// |----------------|-------|---------|-----------------|------------------------------------------|
// | vx             | m/s   | 0       | [-1, 1]         | forward velocity of the centre line      |
// | vy             | m/s   | 0       | [-0.5, 0.5]     | lateral velocity                          |
// | yaw_rate       | rad/s | 0       | [-1, 1]         | turning rate                              |
// | step_duration  | s     | gait    | [0.2, 5]        | T, single-support duration of every step  |
// | step_width     | m     | gait    | (0, 1]          | lateral distance between the feet         |
// Each generated step also satisfies the plan's reachability limits (footstep_plan.hpp): |vx T| and
// 2 |vy T| <= 1 m, |wz T| <= pi/2 (validate() checks these products).
#include "dcmpc/pattern/footstep_plan.hpp"

#include <string>

namespace dcmpc {

struct VelocityCommand {
  double vx = 0.0;        ///< [m/s]
  double vy = 0.0;        ///< [m/s]
  double yaw_rate = 0.0;  ///< [rad/s]
};

/// Empty when valid for steps of duration T, else a message naming the field.
std::string validate(const VelocityCommand& c, double step_duration);

class VelocityFootstepGenerator {
 public:
  /// Throws std::invalid_argument on an invalid step duration or width.
  VelocityFootstepGenerator(double step_duration, double step_width);

  /// The next footstep of `swing` from the feet (support foot: the other one) for the command.
  Footstep next(Foot swing, const Vec2& support, double support_yaw, const VelocityCommand& c) const noexcept;
  /// The step that stops: `swing` lands beside the support foot.
  Footstep stop(Foot swing, const Vec2& support, double support_yaw) const noexcept;
  /// `count` steps from a stance (left, right feet with a common heading), the first swing `first`.
  /// Writes into out[0..count-1] (no allocation).
  void fill(Foot first, Vec2 left, Vec2 right, double yaw, const VelocityCommand& c, Footstep* out, int count) const noexcept;

  double step_duration() const { return step_duration_; }
  double step_width() const { return step_width_; }

 private:
  double step_duration_;
  double step_width_;
};

}  // namespace dcmpc
