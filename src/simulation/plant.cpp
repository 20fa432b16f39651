#include "dcmpc/simulation/plant.hpp"

namespace dcmpc {

LipfmPlant::LipfmPlant(const RobotParameters& robot) : robot_(robot), omega_(robot.omega()) {}

void LipfmPlant::apply_push_increment(const Vec2& force, double dt) {
  const Vec2 a = force / robot_.mass;
  state_.com_velocity += a * dt;
  state_.com += 1.5 * a * dt * dt;
}

void LipfmPlant::step_com(const Vec2& cmp, double dt) {
  for (int a = 0; a < 2; ++a) {
    const AxisState next = propagate_lipm({state_.com[a], state_.com_velocity[a]}, cmp[a], omega_, dt);
    state_.com[a] = next.position;
    state_.com_velocity[a] = next.velocity;
  }
}

void LipfmPlant::step_torso(const Vec2& accel, double dt) {
  const Vec2 v_old = state_.torso_velocity;
  state_.torso_velocity += accel * dt;
  state_.torso_angle += v_old * dt;
}

}  // namespace dcmpc
