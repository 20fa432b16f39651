#include "dcmpc/pattern/footstep_plan.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dcmpc {

namespace {

constexpr double kPi = 3.141592653589793;

bool finite_position(const Vec2& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::abs(p.x()) <= 1e6 && std::abs(p.y()) <= 1e6;
}

/// p expressed in the frame of a foot at `origin` with heading `yaw`.
Vec2 in_foot_frame(const Vec2& p, const Vec2& origin, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Vec2 d = p - origin;
  return Vec2(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
}

const char* foot_name(Foot f) { return f == Foot::kLeft ? "left" : "right"; }

bool valid_double_support(double d) {
  return d == 0.0 || (std::isfinite(d) && d >= kMinDoubleSupport && d <= kMaxPhaseDuration);
}

}  // namespace

double mean_yaw(double a, double b) {
  if (a == b) return a;
  return std::atan2(std::sin(a) + std::sin(b), std::cos(a) + std::cos(b));
}

double yaw_difference(double a, double b) {
  double d = std::remainder(a - b, 2.0 * kPi);
  if (d <= -kPi) d += 2.0 * kPi;
  return d;
}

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
  } else if (!finite_position(g.origin)) {
    s << "gait.origin: must be finite with |x|, |y| <= 1e6 m";
  }
  return s.str();
}

Vec2 FootstepPlanData::resolved_origin() const {
  if (std::isfinite(origin.x()) && std::isfinite(origin.y())) return origin;
  return 0.5 * (left_foot + right_foot);
}

FootstepPlanData straight_walk(const GaitParameters& gait, double pelvis_width) {
  // The released code's table: lateral sign of phase j s_j = sigma (-1)^j with sigma = +1 when the
  // left foot swings first (a sign that starts at L_or_R and flips after every table entry).
  const int n = gait.number_of_steps;
  const double sigma = gait.first_swing_left ? 1.0 : -1.0;
  auto sign = [&](int j) { return (j % 2 == 0) ? sigma : -sigma; };
  const double L = gait.step_length, W = gait.step_width, Wp = pelvis_width;
  std::vector<Vec2> f(static_cast<size_t>(n + 2));
  f[0] = gait.origin;
  f[1] = f[0] + Vec2(0.0, sign(1) * Wp / 2.0);
  f[2] = f[1] + Vec2(L / 2.0, sign(2) * W);
  for (int j = 3; j <= n; ++j) f[static_cast<size_t>(j)] = f[static_cast<size_t>(j - 1)] + Vec2(L, sign(j) * W);
  f[static_cast<size_t>(n + 1)] = f[static_cast<size_t>(n)] + Vec2(L / 2.0, sign(n + 1) * W);
  FootstepPlanData p;
  p.origin = gait.origin;
  p.left_foot = gait.origin + Vec2(0.0, Wp / 2.0);
  p.right_foot = gait.origin - Vec2(0.0, Wp / 2.0);
  p.initial_double_support = gait.step_duration;
  p.final_double_support = gait.step_duration;
  p.steps.reserve(static_cast<size_t>(n + 1));
  // step k lands where phase k+2 stands (k = 0 .. n-1); the last one beside the last support foot
  for (int k = 0; k <= n; ++k) {
    Footstep s;
    s.foot = sign(k + 2) > 0 ? Foot::kLeft : Foot::kRight;
    s.position = k < n ? f[static_cast<size_t>(k + 2)]
                       : f[static_cast<size_t>(n + 1)] + Vec2(0.0, (sign(n + 1) > 0 ? -1.0 : 1.0) * Wp);
    s.duration = gait.step_duration;
    p.steps.push_back(s);
  }
  return p;
}

std::string validate_steps(const Footstep* steps, int count, int first_index, const Vec2& left0, double left_yaw0,
                           const Vec2& right0, double right_yaw0, Foot previous_swing, bool has_previous) {
  std::ostringstream s;
  Vec2 pos[3] = {Vec2::Zero(), left0, right0};
  double yaw[3] = {0.0, left_yaw0, right_yaw0};
  Foot prev = previous_swing;
  bool has_prev = has_previous;
  for (int i = 0; i < count; ++i) {
    const Footstep& st = steps[i];
    const int k = first_index + i;
    // the name is built on error only (no allocation on the online path)
    auto name = [k]() { return "gait.steps[" + std::to_string(k) + "]"; };
    if (st.foot != Foot::kLeft && st.foot != Foot::kRight) {
      s << name() << ".foot: must be left or right";
      return s.str();
    }
    if (has_prev && st.foot == prev) {
      s << name() << ".foot: feet must alternate, got " << foot_name(st.foot) << " after " << foot_name(prev);
      return s.str();
    }
    if (!finite_position(st.position)) {
      s << name() << ".position: must be finite with |x|, |y| <= 1e6 m";
      return s.str();
    }
    if (!std::isfinite(st.yaw) || std::abs(st.yaw) > 1e3) {
      s << name() << ".yaw: must be finite with |yaw| <= 1000 rad, got " << st.yaw;
      return s.str();
    }
    if (!std::isfinite(st.duration) || st.duration < kMinPhaseDuration || st.duration > kMaxPhaseDuration) {
      s << name() << ".duration: must be in [" << kMinPhaseDuration << ", " << kMaxPhaseDuration << "] s, got "
        << st.duration;
      return s.str();
    }
    if (!std::isnan(st.double_support) && !valid_double_support(st.double_support)) {
      s << name() << ".double_support: must be 0 (none) or in [" << kMinDoubleSupport << ", " << kMaxPhaseDuration
        << "] s (unset: the plan's double_support), got " << st.double_support;
      return s.str();
    }
    if (k == 0 && !std::isnan(st.double_support) && st.double_support != 0.0) {
      s << name() << ".double_support: the first step follows the initial double support "
        << "(gait.initial_double_support); must be unset or 0, got " << st.double_support;
      return s.str();
    }
    const int sw = static_cast<int>(st.foot), su = 3 - sw;
    const Vec2 local = in_foot_frame(st.position, pos[su], yaw[su]);
    const double side = st.foot == Foot::kLeft ? 1.0 : -1.0;  // the swing foot's own side
    if (std::abs(local.x()) > kMaxStepLength) {
      s << name() << ".position: step length " << local.x() << " m from the " << foot_name(static_cast<Foot>(su))
        << " foot (in its frame) must be in [-" << kMaxStepLength << ", " << kMaxStepLength << "] m";
      return s.str();
    }
    if (!(side * local.y() > kMinStepWidth) || side * local.y() > kMaxStepWidth) {
      s << name() << ".position: step width " << side * local.y() << " m from the " << foot_name(static_cast<Foot>(su))
        << " foot (in its frame, towards the " << foot_name(st.foot) << ") must be in (" << kMinStepWidth << ", "
        << kMaxStepWidth << "] m";
      return s.str();
    }
    const double turn = yaw_difference(st.yaw, yaw[su]);
    if (std::abs(turn) > kMaxStepYaw) {
      s << name() << ".yaw: turn " << turn << " rad from the " << foot_name(static_cast<Foot>(su))
        << " foot must be in [-" << kMaxStepYaw << ", " << kMaxStepYaw << "] rad";
      return s.str();
    }
    pos[sw] = st.position;
    yaw[sw] = st.yaw;
    prev = st.foot;
    has_prev = true;
  }
  return s.str();
}

std::string validate(const FootstepPlanData& p) {
  std::ostringstream s;
  if (!finite_position(p.left_foot)) return "gait.left_foot: must be finite with |x|, |y| <= 1e6 m";
  if (!finite_position(p.right_foot)) return "gait.right_foot: must be finite with |x|, |y| <= 1e6 m";
  if (!std::isfinite(p.left_yaw) || std::abs(p.left_yaw) > 1e3) return "gait.left_yaw: must be finite, |yaw| <= 1000 rad";
  if (!std::isfinite(p.right_yaw) || std::abs(p.right_yaw) > 1e3)
    return "gait.right_yaw: must be finite, |yaw| <= 1000 rad";
  const double gap = in_foot_frame(p.left_foot, p.right_foot, p.right_yaw).y();
  if (!(gap > kMinStepWidth) || gap > kMaxStepWidth) {
    s << "gait.left_foot: must be left of the right foot by (" << kMinStepWidth << ", " << kMaxStepWidth
      << "] m in the right foot's frame, got " << gap << " m";
    return s.str();
  }
  if (std::abs(yaw_difference(p.left_yaw, p.right_yaw)) > kMaxStepYaw) return "gait.left_yaw: the feet's headings differ by more than pi/2 rad";
  if (!std::isfinite(p.initial_double_support) || p.initial_double_support < kMinPhaseDuration ||
      p.initial_double_support > kMaxPhaseDuration) {
    s << "gait.initial_double_support: must be in [0.2, 5] s, got " << p.initial_double_support;
    return s.str();
  }
  if (!std::isfinite(p.final_double_support) || p.final_double_support < kMinPhaseDuration ||
      p.final_double_support > kMaxPhaseDuration) {
    s << "gait.final_double_support: must be in [0.2, 5] s, got " << p.final_double_support;
    return s.str();
  }
  if (!valid_double_support(p.double_support)) {
    s << "gait.double_support: must be 0 (none) or in [" << kMinDoubleSupport << ", " << kMaxPhaseDuration
      << "] s, got " << p.double_support;
    return s.str();
  }
  const bool explicit_origin = std::isfinite(p.origin.x()) || std::isfinite(p.origin.y());
  if (explicit_origin && !finite_position(p.origin)) return "gait.origin: must be finite with |x|, |y| <= 1e6 m";
  if (p.steps.empty() || p.steps.size() > static_cast<size_t>(kMaxPlanSteps)) {
    s << "gait.steps: must hold 1 to " << kMaxPlanSteps << " footsteps, got " << p.steps.size();
    return s.str();
  }
  return validate_steps(p.steps.data(), static_cast<int>(p.steps.size()), 0, p.left_foot, p.left_yaw, p.right_foot,
                        p.right_yaw, Foot::kLeft, false);
}

FootstepPlan::FootstepPlan(const GaitParameters& gait, double pelvis_width)
    : FootstepPlan(straight_walk(gait, pelvis_width)) {}

FootstepPlan::FootstepPlan(const FootstepPlanData& data, int step_capacity) {
  const std::string err = validate(data);
  if (!err.empty()) throw std::invalid_argument(err);
  if (step_capacity < 0 || step_capacity > kMaxPlanSteps)
    throw std::invalid_argument("plan.step_capacity: must be in [0, " + std::to_string(kMaxPlanSteps) + "]");
  const int n = static_cast<int>(data.steps.size());
  const int steps = std::max(n, step_capacity);
  // room for a double support before every step but the first
  const size_t phases = static_cast<size_t>(2 * steps + 1);
  step_phase_.assign(static_cast<size_t>(steps), 0);
  foothold_.assign(phases, Vec2::Zero());
  duration_.assign(phases, 0.0);
  support_.assign(phases, Support::kDouble);
  yaw_.assign(phases, 0.0);
  landing_yaw_.assign(phases, 0.0);
  landing_.assign(phases, Vec2::Zero());
  default_double_support_ = data.double_support;
  initial_left_ = data.left_foot;
  initial_right_ = data.right_foot;
  initial_left_yaw_ = data.left_yaw;
  initial_right_yaw_ = data.right_yaw;
  origin_ = data.resolved_origin();
  final_double_support_ = data.final_double_support;
  foothold_[0] = origin_;
  duration_[0] = data.initial_double_support;
  support_[0] = Support::kDouble;
  yaw_[0] = mean_yaw(data.left_yaw, data.right_yaw);
  write_steps(0, data.steps.data(), n, data.left_foot, data.left_yaw, data.right_foot, data.right_yaw);
}

void FootstepPlan::write_steps(int first_step, const Footstep* steps, int count, Vec2 left, double left_yaw,
                               Vec2 right, double right_yaw) {
  Vec2 pos[3] = {Vec2::Zero(), left, right};
  double yaw[3] = {0.0, left_yaw, right_yaw};
  size_t j = static_cast<size_t>(first_phase_of_step(first_step));
  // a double-support phase: both feet stand, the centre between them, their mean heading
  auto write_double_support = [&](size_t phase, double duration) {
    foothold_[phase] = 0.5 * (pos[1] + pos[2]);
    duration_[phase] = duration;
    support_[phase] = Support::kDouble;
    yaw_[phase] = mean_yaw(yaw[1], yaw[2]);
    landing_yaw_[phase] = 0.0;
    landing_[phase] = foothold_[phase];
  };
  for (int i = 0; i < count; ++i) {
    const Footstep& st = steps[i];
    const int k = first_step + i;
    const double ds = k == 0 ? 0.0 : (std::isnan(st.double_support) ? default_double_support_ : st.double_support);
    if (ds > 0.0) write_double_support(j++, ds);  // an intermediate double support before the step
    const int sw = static_cast<int>(st.foot), su = 3 - sw;
    foothold_[j] = pos[su];  // the step's single-support phase
    duration_[j] = st.duration;
    support_[j] = static_cast<Support>(su);
    yaw_[j] = yaw[su];
    landing_yaw_[j] = st.yaw;
    landing_[j] = st.position;
    step_phase_[static_cast<size_t>(k)] = static_cast<int>(j);
    ++j;
    pos[sw] = st.position;
    yaw[sw] = st.yaw;
  }
  step_count_ = first_step + count;
  phase_count_ = static_cast<int>(j) + 1;
  write_double_support(j, final_double_support_);  // the final double support
}

int FootstepPlan::phase_of_step(int step) const {
  if (step_count_ == 0) return 1;
  return step_phase_[static_cast<size_t>(std::clamp(step, 0, step_count_ - 1))];
}

int FootstepPlan::first_phase_of_step(int step) const {
  if (step <= 0) return 1;
  if (step > step_count_) step = step_count_;
  return step_phase_[static_cast<size_t>(step - 1)] + 1;
}

int FootstepPlan::push_phase(int phase) const {
  if (phase <= 0) return 0;
  if (phase >= phase_count_ - 1) return step_count_ + 1;
  if (support_[static_cast<size_t>(phase)] == Support::kDouble) return -1;
  // the step whose single support this is: binary search of the increasing step_phase_
  const auto begin = step_phase_.begin(), end = begin + step_count_;
  return static_cast<int>(std::lower_bound(begin, end, phase) - begin) + 1;
}

double FootstepPlan::double_support_before(int step) const {
  if (step <= 0) return duration_[0];
  const int ss = phase_of_step(step);
  return support_[static_cast<size_t>(ss - 1)] == Support::kDouble && ss - 1 > 0 ? duration_[static_cast<size_t>(ss - 1)]
                                                                                  : 0.0;
}

int FootstepPlan::clamp_phase(int phase) const { return std::clamp(phase, 0, phase_count_ - 1); }

Vec2 FootstepPlan::swing_target(int phase) const {
  return landing_[static_cast<size_t>(std::clamp(phase, 1, phase_count_ - 2))];
}

double FootstepPlan::nominal_start_time(int phase) const {
  double t = 0.0;
  for (int j = 0; j < std::min(phase, phase_count_); ++j) t += duration_[static_cast<size_t>(j)];
  return t;
}

void FootstepPlan::shift_from(int first_phase, const Vec2& delta) {
  for (int j = std::max(first_phase, 0); j < phase_count_; ++j) foothold_[static_cast<size_t>(j)] += delta;
  // the landings: of these phases, and the one that ends at first_phase (it lands on the shift)
  for (int j = std::max(first_phase - 1, 1); j < phase_count_; ++j) landing_[static_cast<size_t>(j)] += delta;
}

void FootstepPlan::set_double_support_centre(int phase, const Vec2& centre) {
  const size_t j = static_cast<size_t>(clamp_phase(phase));
  if (support_[j] != Support::kDouble) return;
  foothold_[j] = centre;
  landing_[j] = centre;
}

void FootstepPlan::feet_before(int first_step, Vec2& left, double& left_yaw, Vec2& right, double& right_yaw) const {
  left = initial_left_;
  right = initial_right_;
  left_yaw = initial_left_yaw_;
  right_yaw = initial_right_yaw_;
  if (first_step <= 0) return;
  // after step first_step-1 (its single-support phase p): its support foot stands on
  // foothold(p), its swing foot on swing_target(p)
  const int p = phase_of_step(std::min(first_step, step_count_) - 1);
  const Support su = support_[static_cast<size_t>(p)];
  const Vec2 stand = foothold_[static_cast<size_t>(p)];
  const Vec2 landed = swing_target(p);
  const double stand_yaw = yaw_[static_cast<size_t>(p)], landed_yaw = landing_yaw_[static_cast<size_t>(p)];
  if (su == Support::kLeft) {
    left = stand, left_yaw = stand_yaw, right = landed, right_yaw = landed_yaw;
  } else {
    right = stand, right_yaw = stand_yaw, left = landed, left_yaw = landed_yaw;
  }
}

std::string FootstepPlan::replace_steps(int first_step, const Footstep* steps, int count) {
  if (first_step < 0 || first_step > step_count())
    return "plan: the first replaced step must be in [0, " + std::to_string(step_count()) + "], got " +
           std::to_string(first_step);
  if (count < 1 || steps == nullptr) return "plan: at least one footstep is needed";
  if (first_step + count > step_capacity())
    return "plan: " + std::to_string(first_step + count) + " steps exceed the plan's capacity of " +
           std::to_string(step_capacity()) + " (set at construction)";
  Vec2 left, right;
  double left_yaw, right_yaw;
  feet_before(first_step, left, left_yaw, right, right_yaw);
  const Foot prev = first_step > 0 ? (support_[static_cast<size_t>(phase_of_step(first_step - 1))] == Support::kLeft
                                        ? Foot::kRight
                                        : Foot::kLeft)
                                   : Foot::kLeft;
  const std::string err = validate_steps(steps, count, first_step, left, left_yaw, right, right_yaw, prev, first_step > 0);
  if (!err.empty()) return err;
  write_steps(first_step, steps, count, left, left_yaw, right, right_yaw);
  return std::string();
}

}  // namespace dcmpc
