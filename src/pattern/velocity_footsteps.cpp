#include "dcmpc/pattern/velocity_footsteps.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dcmpc {

namespace {
Vec2 rotated(const Vec2& v, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Vec2(c * v.x() - s * v.y(), s * v.x() + c * v.y());
}
}  // namespace

std::string validate(const VelocityCommand& c, double T) {
  std::ostringstream s;
  if (!std::isfinite(c.vx) || std::abs(c.vx) > 1.0 || std::abs(c.vx * T) > kMaxStepLength) {
    s << "walk.velocity.vx: must be in [-1, 1] m/s with |vx T| <= 1 m, got " << c.vx;
  } else if (!std::isfinite(c.vy) || std::abs(c.vy) > 0.5 || 2.0 * std::abs(c.vy * T) > kMaxStepLength) {
    s << "walk.velocity.vy: must be in [-0.5, 0.5] m/s with 2 |vy T| <= 1 m, got " << c.vy;
  } else if (!std::isfinite(c.yaw_rate) || std::abs(c.yaw_rate) > 1.0 || std::abs(c.yaw_rate * T) > 0.5 * kMaxStepYaw) {
    s << "walk.velocity.yaw_rate: must be in [-1, 1] rad/s with |yaw_rate T| <= pi/4 rad, got " << c.yaw_rate;
  }
  return s.str();
}

VelocityFootstepGenerator::VelocityFootstepGenerator(double step_duration, double step_width)
    : step_duration_(step_duration), step_width_(step_width) {
  if (!(step_duration >= kMinPhaseDuration && step_duration <= kMaxPhaseDuration))
    throw std::invalid_argument("gait.step_duration: must be in [0.2, 5] s");
  if (!(step_width > 0.0 && step_width <= 1.0)) throw std::invalid_argument("gait.step_width: must be in (0, 1] m");
}

Footstep VelocityFootstepGenerator::next(Foot swing, const Vec2& support, double support_yaw,
                                         const VelocityCommand& c) const noexcept {
  const double T = step_duration_, side = swing == Foot::kLeft ? 1.0 : -1.0;
  const double dpsi = c.yaw_rate * T;
  const double dy = side * c.vy > 0.0 ? 2.0 * c.vy * T : 0.0;  // lateral only on outward steps
  // centre line now (beside the support foot), advanced in the mid heading, the foot beside it
  const Vec2 centre = support + rotated(Vec2(0.0, side * 0.5 * step_width_), support_yaw);
  const Vec2 centre_next = centre + rotated(Vec2(c.vx * T, dy), support_yaw + 0.5 * dpsi);
  Footstep s;
  s.foot = swing;
  s.yaw = support_yaw + dpsi;
  s.position = centre_next + rotated(Vec2(0.0, side * 0.5 * step_width_), s.yaw);
  s.duration = T;
  return s;
}

Footstep VelocityFootstepGenerator::stop(Foot swing, const Vec2& support, double support_yaw) const noexcept {
  Footstep s;
  s.foot = swing;
  s.yaw = support_yaw;
  s.position = support + rotated(Vec2(0.0, (swing == Foot::kLeft ? 1.0 : -1.0) * step_width_), support_yaw);
  s.duration = step_duration_;
  return s;
}

void VelocityFootstepGenerator::fill(Foot first, Vec2 left, Vec2 right, double yaw, const VelocityCommand& c,
                                     Footstep* out, int count) const noexcept {
  Foot swing = first;
  double left_yaw = yaw, right_yaw = yaw;
  for (int i = 0; i < count; ++i) {
    const bool l = swing == Foot::kLeft;
    out[i] = next(swing, l ? right : left, l ? right_yaw : left_yaw, c);
    (l ? left : right) = out[i].position;
    (l ? left_yaw : right_yaw) = out[i].yaw;
    swing = l ? Foot::kRight : Foot::kLeft;
  }
}

}  // namespace dcmpc
