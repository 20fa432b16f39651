#pragma once
// LIPFM plant: COM per axis integrated exactly over a tick with the CMP held constant
// (model/lipfm.hpp), torso angle/velocity per (roll, pitch) integrated as the released code
// does (theta' += theta'' dt, theta += theta'_old dt).
#include "dcmpc/model/lipfm.hpp"
#include "dcmpc/model/robot.hpp"

namespace dcmpc {

struct PlantState {
  Vec2 com = Vec2::Zero();             ///< [m, world]
  Vec2 com_velocity = Vec2::Zero();    ///< [m/s]
  Vec2 torso_angle = Vec2::Zero();     ///< (roll, pitch) [rad]
  Vec2 torso_velocity = Vec2::Zero();  ///< (roll, pitch) [rad/s]
};

class LipfmPlant {
 public:
  explicit LipfmPlant(const RobotParameters& robot);
  const PlantState& state() const { return state_; }
  PlantState& state() { return state_; }
  Vec2 dcm() const { return state_.com + state_.com_velocity / omega_; }
  double omega() const { return omega_; }

  /// Push applied as in the released code (section 8.5): before the measurement, with a = F/m,
  /// v += a dt and x += 1.5 a dt^2.
  void apply_push_increment(const Vec2& force, double dt);
  /// Advance the COM by dt under a constant CMP [m, world] (exact).
  void step_com(const Vec2& cmp, double dt);
  /// Advance the torso by dt with the applied (already clamped) acceleration (roll, pitch).
  void step_torso(const Vec2& accel, double dt);

 private:
  RobotParameters robot_;
  double omega_;
  PlantState state_;
};

}  // namespace dcmpc
