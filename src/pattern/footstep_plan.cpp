#include "dcmpc/pattern/footstep_plan.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace dcmpc {

std::string validate(const GaitParameters& g) {
  std::ostringstream s;
  if (g.number_of_steps < 2 || g.number_of_steps > 200) {
    s << "gait.number_of_steps: must be in [2, 200], got " << g.number_of_steps;
  } else if (!std::isfinite(g.step_length) || std::abs(g.step_length) > 1.0) {
    s << "gait.step_length: must be in [-1, 1] m, got " << g.step_length;
  } else if (!std::isfinite(g.step_width) || g.step_width <= 0.0 || g.step_width > 1.0) {
    s << "gait.step_width: must be in (0, 1] m, got " << g.step_width;
  } else if (!std::isfinite(g.step_duration) || g.step_duration < 0.2 || g.step_duration > 5.0) {
    s << "gait.step_duration: must be in [0.2, 5] s, got " << g.step_duration;
  } else if (!std::isfinite(g.origin.x()) || !std::isfinite(g.origin.y()) ||
             std::abs(g.origin.x()) > 1e6 || std::abs(g.origin.y()) > 1e6) {
    s << "gait.origin: must be finite with |x|, |y| <= 1e6 m";
  }
  return s.str();
}

FootstepPlan::FootstepPlan(const GaitParameters& gait, double pelvis_width)
    : gait_(gait), pelvis_width_(pelvis_width) {
  const int n = gait.number_of_steps;
  const int phases = n + 3;
  footholds_.resize(static_cast<size_t>(phases));
  durations_.assign(static_cast<size_t>(phases), gait.step_duration);
  support_.resize(static_cast<size_t>(phases));
  // Lateral sign of phase j: s_j = sigma (-1)^j with sigma = +1 when the left foot swings first
  // (released code: a sign that starts at L_or_R and flips after every table entry).
  const double sigma = gait.first_swing_left ? 1.0 : -1.0;
  auto sign = [&](int j) { return (j % 2 == 0) ? sigma : -sigma; };
  const double L = gait.step_length, W = gait.step_width, Wp = pelvis_width;
  footholds_[0] = gait.origin;
  footholds_[1] = footholds_[0] + Vec2(0.0, sign(1) * Wp / 2.0);
  footholds_[2] = footholds_[1] + Vec2(L / 2.0, sign(2) * W);
  for (int j = 3; j <= n; ++j) footholds_[static_cast<size_t>(j)] = footholds_[static_cast<size_t>(j - 1)] + Vec2(L, sign(j) * W);
  footholds_[static_cast<size_t>(n + 1)] = footholds_[static_cast<size_t>(n)] + Vec2(L / 2.0, sign(n + 1) * W);
  footholds_[static_cast<size_t>(n + 2)] = footholds_[static_cast<size_t>(n + 1)] + Vec2(0.0, sign(n + 2) * Wp / 2.0);
  support_[0] = Support::kDouble;
  support_[static_cast<size_t>(n + 2)] = Support::kDouble;
  for (int j = 1; j <= n + 1; ++j) support_[static_cast<size_t>(j)] = sign(j) > 0 ? Support::kLeft : Support::kRight;
  initial_left_ = gait.origin + Vec2(0.0, Wp / 2.0);
  initial_right_ = gait.origin - Vec2(0.0, Wp / 2.0);
}

int FootstepPlan::clamp_phase(int phase) const { return std::clamp(phase, 0, phase_count() - 1); }

Support FootstepPlan::support(int phase) const { return support_[static_cast<size_t>(clamp_phase(phase))]; }

double FootstepPlan::nominal_start_time(int phase) const {
  double t = 0.0;
  for (int j = 0; j < std::min(phase, phase_count()); ++j) t += durations_[static_cast<size_t>(j)];
  return t;
}

void FootstepPlan::shift_from(int first_phase, const Vec2& delta) {
  for (int j = std::max(first_phase, 0); j < phase_count(); ++j) footholds_[static_cast<size_t>(j)] += delta;
}

Vec2 FootstepPlan::final_swing_target() const {
  const int last_single = phase_count() - 2;
  const Vec2& support = footholds_[static_cast<size_t>(last_single)];
  const double side = support_[static_cast<size_t>(last_single)] == Support::kLeft ? -1.0 : 1.0;
  return support + Vec2(0.0, side * pelvis_width_);
}

}  // namespace dcmpc
