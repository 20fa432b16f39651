#include "dcmpc/simulation/walker.hpp"

#include "dcmpc/controllers/stance_frame.hpp"
#include "dcmpc/model/torso.hpp"
#include "dcmpc/pattern/swing_foot.hpp"
#include "dcmpc/pattern/zmp_window.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace dcmpc {

namespace {

void require(bool ok, const std::string& msg) {
  if (!ok) throw std::invalid_argument(msg);
}

bool finite2(const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

PreviewGains gains_for(const LoopSettings& s, double h, double omega) {
  PreviewSettings p;
  p.sample_time = h;
  p.preview_time = s.preview_time;
  p.error_weight = s.preview_error_weight;
  p.jerk_weight = s.preview_jerk_weight;
  return compute_preview_gains(p, omega);
}

const std::string& checked(const std::string& msg) {
  if (!msg.empty()) throw std::invalid_argument(msg);
  return msg;
}

FootstepPlanData checked_straight_walk(const RobotParameters& robot, const GaitParameters& gait) {
  checked(validate(robot));
  checked(validate(gait));
  return straight_walk(gait, robot.pelvis_width);
}

/// Smoothstep 3 s^2 - 2 s^3 of the swing's phase s in [0, 1] (zero turning rate at both ends).
double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

}  // namespace

Walker::Walker(const RobotParameters& robot, const GaitParameters& gait, const LoopSettings& settings,
               Controller& controller)
    : Walker(robot, checked_straight_walk(robot, gait), settings, controller, 0) {}

Walker::Walker(const RobotParameters& robot, const FootstepPlanData& plan, const LoopSettings& settings,
               Controller& controller, int step_capacity)
    : robot_((checked(validate(robot)), robot)),
      settings_((checked(validate(settings)), settings)),
      controller_(controller),
      initial_plan_(plan, step_capacity),
      plan_(initial_plan_),
      gains_tick_(gains_for(settings, settings.tick, robot.omega())),
      reference_window_(gains_for(settings, settings.horizon_stage_time, robot.omega()), robot.omega(), settings.tick,
                        settings.integrator_scale < 0.0 ? settings.tick / settings.horizon_stage_time
                                                        : settings.integrator_scale),
      zmp_window_(gains_tick_.preview_length() + 1, 2) {
  require(controller.horizon_length() >= 0 && controller.horizon_length() <= kMaxHorizon,
          "controller.horizon: must be in [0, 64] (0: no horizon needed)");
  control_every_ = std::max(1, static_cast<int>(std::lround(settings.control_period / settings.tick)));
  stats_.phase_start_times.reserve(static_cast<size_t>(initial_plan_.step_capacity()) + 3);
  reset();
}

void Walker::restart_continuation() {
  continuation_ = reference_;
  continuation_tau_ = time_in_phase_;
  continuation_steps_ = phase_steps_;
  continuation_done_ = false;
}

void Walker::advance_continuation(long steps) {
  // update()'s own preview steps over the phase's nominal duration (begin_tick's half-tick end test),
  // so that the continuation is bit for bit what the reference would be with delta T = 0
  const double tick = settings_.tick;
  for (long i = 0; i < steps && !continuation_done_; ++i) {
    if (continuation_tau_ + 0.5 * tick - plan_.duration(phase_) > 0.0) {
      continuation_done_ = true;
      break;
    }
    fill_zmp_window(plan_, phase_, continuation_tau_, tick, tick, plan_.origin(), zmp_window_);
    preview_step(gains_tick_, zmp_window_, continuation_);
    continuation_tau_ += tick;
    ++continuation_steps_;
  }
}

void Walker::update_max_ticks() {
  const double max_time = plan_.nominal_total_time() + 1.0 * plan_.phase_count() + 1.0 + settings_.standing_time_max;
  max_ticks_ = static_cast<long>(std::ceil(max_time / settings_.tick)) + 2;
}

std::string Walker::replace_steps(int first_step, const Footstep* steps, int count) {
  if (stats_.finished || phase_ >= plan_.phase_count() - 1)
    return "plan: the walk is in its final double support (or finished); steps can no longer be changed";
  if (first_step >= 0 && first_step <= plan_.step_count() && plan_.first_phase_of_step(first_step) <= phase_)
    return "plan: step " + std::to_string(first_step) + " has begun (its first phase is " +
           std::to_string(plan_.first_phase_of_step(first_step)) + ", the walk is in phase " + std::to_string(phase_) +
           "); replace only steps not begun yet";
  const std::string err = plan_.replace_steps(first_step, steps, count);
  if (err.empty()) update_max_ticks();
  if (err.empty() && settings_.retimed_reference && first_step < plan_.step_count()) {
    // the continuation's windows reach preview_time past its last sample (this phase's nominal end):
    // restart it from the reference when the new steps begin within that reach
    double begins = plan_.duration(phase_);  // the first changed phase's start, from this phase's start
    for (int q = phase_ + 1; q < plan_.first_phase_of_step(first_step); ++q) begins += plan_.duration(q);
    if (begins - settings_.preview_time - settings_.tick < plan_.duration(phase_)) restart_continuation();
  }
  return err;
}

void Walker::reset() {
  plan_ = initial_plan_;
  update_max_ticks();
  reference_ = CartTableState{};
  k_ = 0;
  phase_ = 0;
  time_in_phase_ = 0.0;
  step_duration_ = plan_.duration(0);
  command_ = ControllerOutput{};
  last_output_ = ControllerOutput{};
  applied_step_change_.setZero();
  previous_step_change_.setZero();
  previous_step_time_change_ = 0.0;
  const Vec2 l = plan_.initial_left_foot(), r = plan_.initial_right_foot();
  left_foot_ = Eigen::Vector3d(l.x(), l.y(), 0.0);
  right_foot_ = Eigen::Vector3d(r.x(), r.y(), 0.0);
  swing_start_ = left_foot_;
  swing_target_ = l;
  left_yaw_ = plan_.initial_left_yaw();
  right_yaw_ = plan_.initial_right_yaw();
  swing_start_yaw_ = left_yaw_;
  hold_ = false;
  at_rest_ = false;
  phase_steps_ = 0;
  extended_ = false;
  restart_continuation();
  landed_set_ = false;
  landed_.setZero();
  touchdown_requested_ = false;
  auto starts = std::move(stats_.phase_start_times);  // keep the reserved capacity
  stats_ = WalkerStats{};
  stats_.phase_start_times = std::move(starts);
  stats_.phase_start_times.clear();
  stats_.phase_start_times.push_back(0.0);
  targets_ = WalkerTargets{};
  in_ = ControllerInput{};
  in_.control_period = static_cast<double>(control_every_) * settings_.tick;
  in_.phase_count = plan_.phase_count();
  in_.horizon = controller_.horizon_length() > 0 ? &horizon_ : nullptr;
  controller_.reset();
}

void Walker::step_change_interval(double yaw, Vec2& lo, Vec2& hi) const {
  lo = Vec2::Constant(-input_range::kMaxStepChange);
  hi = Vec2::Constant(input_range::kMaxStepChange);
  const double d = robot_.min_foot_distance;
  const Support support = plan_.support(phase_);
  if (d <= 0.0 || support == Support::kDouble || phase_ + 1 >= plan_.phase_count()) return;
  // the stance foothold and the nominal next one in the stance foot's axes (robot.hpp)
  const Vec2 rel = to_yawed_axes(plan_.foothold(phase_ + 1) - plan_.foothold(phase_), yaw);
  if (support == Support::kLeft)  // the right foot lands on the stance foot's -y side
    hi.y() = std::clamp(-d - rel.y(), 0.0, input_range::kMaxStepChange);
  else
    lo.y() = std::clamp(d - rel.y(), -input_range::kMaxStepChange, 0.0);
}

void Walker::support_region(double yaw, Vec2& lo, Vec2& hi) const {
  if (yaw == 0.0 && left_yaw_ == 0.0 && right_yaw_ == 0.0) return support_region(lo, hi);
  const Vec2 half(0.5 * robot_.foot_length, 0.5 * robot_.foot_width);
  if (plan_.support(phase_) != Support::kDouble) {  // the sole, in its own axes (yaw = its heading)
    lo = -half;
    hi = half;
    return;
  }
  // double support: the box around both soles' corners in the axes rotated by yaw
  const Vec2 ref = plan_.foothold(phase_);
  lo = Vec2::Constant(1e300);
  hi = Vec2::Constant(-1e300);
  const Vec2 feet[2] = {left_foot_.head<2>(), right_foot_.head<2>()};
  const double yaws[2] = {left_yaw_, right_yaw_};
  for (int f = 0; f < 2; ++f)
    for (int c = 0; c < 4; ++c) {
      const Vec2 corner(c % 2 == 0 ? -half.x() : half.x(), c < 2 ? -half.y() : half.y());
      const Vec2 p = to_yawed_axes(feet[f] + from_yawed_axes(corner, yaws[f]) - ref, yaw);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
}

void Walker::support_region(Vec2& lo, Vec2& hi) const {
  const Vec2 half(0.5 * robot_.foot_length, 0.5 * robot_.foot_width);
  const Vec2 ref = plan_.foothold(phase_);
  if (plan_.support(phase_) == Support::kDouble) {
    const Vec2 l = left_foot_.head<2>(), r = right_foot_.head<2>();
    lo = l.cwiseMin(r) - half - ref;
    hi = l.cwiseMax(r) + half - ref;
  } else {
    lo = -half;
    hi = half;
  }
}

Status Walker::set_landed_foothold(const Vec2& foothold) noexcept {
  if (stats_.finished || !finite2(foothold) || plan_.support(phase_) == Support::kDouble ||
      phase_ >= plan_.phase_count() - 1)
    return Status::kInvalidInput;
  if ((foothold - swing_target_).norm() > kMaxLandingCorrection) return Status::kInvalidInput;
  landed_ = foothold;
  landed_set_ = true;
  return Status::kOk;
}

Status Walker::touch_down(double min_share) noexcept {
  if (!(min_share >= 0.0 && min_share <= 1.0)) return Status::kInvalidInput;  // NaN too
  if (stats_.finished || plan_.support(phase_) == Support::kDouble || phase_ >= plan_.phase_count() - 1)
    return Status::kInvalidInput;
  if (time_in_phase_ + 1e-9 < min_share * step_duration_) return Status::kInvalidInput;
  touchdown_requested_ = true;
  return Status::kOk;
}

bool Walker::begin_tick() {
  if (stats_.finished) return false;
  const double tick = settings_.tick;
  const bool last = phase_ == plan_.phase_count() - 1;
  const double over = time_in_phase_ + 0.5 * tick - step_duration_;  // > 0: past the phase's end
  if (last && over > 0.0 && (!at_rest_ || hold_) && over <= settings_.standing_time_max) {
    stats_.standing_time = time_in_phase_ + tick - step_duration_;  // standing on: one more tick
  } else if (over > 0.0 || touchdown_requested_) {  // the phase's end, or the swing foot touched down
    if (last) stats_.came_to_rest = at_rest_ && !hold_;
    // retimed_reference: a touchdown away from the phase's nominal end tick (delta T) re-anchors the
    // reference to the phase's nominal continuation at its nominal end (loop_settings.hpp); the rest
    // of that continuation, if any, with the plan as it was during the phase
    const bool retimed = settings_.retimed_reference && !last &&
                         (extended_ || time_in_phase_ + 0.5 * tick - plan_.duration(phase_) <= 0.0);
    if (retimed) advance_continuation(std::numeric_limits<long>::max());
    Vec2 delta = applied_step_change_;
    const Support s = plan_.support(phase_);
    if (s != Support::kDouble) {  // the swing foot lands on the adapted foothold, or where it was measured
      Vec2 at = swing_target_;
      if (landed_set_) {  // the later footholds move with the landed foot, as with a delta u
        delta += landed_ - swing_target_;
        at = landed_;
      }
      Eigen::Vector3d land(at.x(), at.y(), 0.0);
      (s == Support::kLeft ? right_foot_ : left_foot_) = land;
    }
    landed_set_ = false;
    touchdown_requested_ = false;
    if (s != Support::kDouble) (s == Support::kLeft ? right_yaw_ : left_yaw_) = plan_.swing_target_yaw(phase_);
    plan_.shift_from(phase_ + 1, delta);
    Vec2 shift = delta;
    // the final double support ends over the feet as placed (LoopSettings::final_stance_over_feet);
    // it is all that is left of the plan, so the COM reference moves with its foothold as a whole
    // (as every later foothold moves with delta u at any other touchdown)
    if (settings_.final_stance_over_feet && phase_ + 1 == plan_.phase_count() - 1 && s != Support::kDouble) {
      const Vec2 centre = 0.5 * (left_foot_.head<2>() + right_foot_.head<2>());
      shift += centre - plan_.foothold(phase_ + 1);
      plan_.set_double_support_centre(phase_ + 1, centre);
    }
    if (retimed) reference_ = continuation_;
    reference_.s.row(0) += shift.transpose();
    ++phase_;
    time_in_phase_ = 0.0;
    phase_steps_ = 0;
    extended_ = false;
    if (phase_ > plan_.phase_count() - 1) {
      stats_.finished = true;
      return false;
    }
    restart_continuation();
    if (stats_.phase_start_times.size() < stats_.phase_start_times.capacity())  // capacity: no allocation
      stats_.phase_start_times.push_back(time());
    step_duration_ = plan_.duration(phase_);
    if (!settings_.carry_step_change_over_touchdown) previous_step_change_.setZero();
    applied_step_change_ = settings_.carry_step_change_over_touchdown ? previous_step_change_ : Vec2::Zero();
    previous_step_time_change_ = 0.0;
    command_.step_position_change = applied_step_change_;
    command_.step_time_change = 0.0;
    // at the start of a single-support phase: remember where the swing foot lifts off
    const Support ns = plan_.support(phase_);
    if (ns != Support::kDouble) {
      swing_start_ = (ns == Support::kLeft) ? right_foot_ : left_foot_;
      swing_start_yaw_ = (ns == Support::kLeft) ? right_yaw_ : left_yaw_;
    }
  }
  return true;
}

const WalkerTargets& Walker::update(const Vec2& xi, const Vec2& torso_angle, const Vec2& torso_velocity) {
  const double tick = settings_.tick;
  const double omega = robot_.omega();
  const Vec2 origin = plan_.origin();
  const double yaw = plan_.yaw(phase_);  // heading of the controller's (stance foot's) axes
  const int horizon = controller_.horizon_length();
  const int last_phase = plan_.phase_count() - 1;
  const double t = time();
  WalkerTargets& out = targets_;

  // 4. references
  const CartTableState ref_now = reference_;
  const Vec2 com_ref = origin + ref_now.s.row(0).transpose();
  const Vec2 xi_ref = com_ref + ref_now.s.row(1).transpose() / omega;
  if (settings_.retimed_reference && phase_ < last_phase && time_in_phase_ + 0.5 * tick > plan_.duration(phase_)) {
    // past the nominal end (delta T > 0): the reference CMP stays on the foothold (LIP, integrator held)
    extended_ = true;
    const Vec2 u = plan_.foothold(phase_) - origin;
    const double ch = std::cosh(omega * tick), sh = std::sinh(omega * tick);
    for (int a = 0; a < 2; ++a) {
      const double x = reference_.s(0, a) - u[a], v = reference_.s(1, a);
      const double x1 = x * ch + v / omega * sh;
      reference_.s(0, a) = u[a] + x1;
      reference_.s(1, a) = x * omega * sh + v * ch;
      reference_.s(2, a) = omega * omega * x1;
    }
  } else {
    fill_zmp_window(plan_, phase_, time_in_phase_, tick, tick, origin, zmp_window_);
    preview_step(gains_tick_, zmp_window_, reference_);
    ++phase_steps_;
  }
  if (settings_.retimed_reference && phase_ < last_phase && !continuation_done_) {
    // the continuation runs one preview step per tick ahead of the reference (from it while it is not ahead)
    if (continuation_steps_ <= phase_steps_) {
      continuation_ = reference_;
      continuation_tau_ = time_in_phase_ + tick;
      continuation_steps_ = phase_steps_;
    }
    advance_continuation(1);
  }
  const Vec2 xi_err = xi - xi_ref;
  const bool adjustable = plan_.support(phase_) != Support::kDouble && phase_ < last_phase;
  // the next foothold: where this step lands (past an intermediate double support, the next support)
  const int next_phase = phase_ + 1 < last_phase && plan_.support(phase_ + 1) == Support::kDouble ? phase_ + 2 : phase_ + 1;
  if (phase_ == last_phase) {  // at rest: settled, and capturable (the ZMP can be put on the DCM)
    Vec2 lo, hi;
    support_region(yaw, lo, hi);
    const Vec2 rel = yaw == 0.0 ? Vec2(xi - plan_.foothold(phase_)) : to_yawed_axes(xi - plan_.foothold(phase_), yaw);
    const double r = settings_.rest_dcm_error;
    at_rest_ = xi_err.norm() <= r && (rel.array() >= lo.array() - r).all() && (rel.array() <= hi.array() + r).all();
  }
  stats_.final_dcm_error = xi_err;

  // 5. controller
  double solve_us = 0.0;
  out.controller_called = false;
  if (k_ % control_every_ == 0) {
    if (horizon > 0) reference_window_.compute(plan_, phase_, time_in_phase_, ref_now, origin, horizon, horizon_);
    ControllerInput& in = in_;
    in.time = t;
    in.phase = phase_;
    in.phase_count = plan_.phase_count();  // grows with appended steps
    in.double_support = plan_.support(phase_) == Support::kDouble;
    in.step_adjustable = adjustable;
    in.time_in_phase = time_in_phase_;
    in.step_duration_ref = plan_.duration(phase_);
    in.dcm_error = xi_err;
    in.dcm = xi;
    in.dcm_ref = xi_ref;
    in.support_foot = plan_.foothold(phase_);
    in.next_foothold = plan_.foothold(next_phase);
    support_region(yaw, in.zmp_offset_min, in.zmp_offset_max);
    in.torso_angle = torso_angle;
    in.torso_velocity = torso_velocity;
    // the robot's torso interval this tick (the controller subtracts the return PD itself)
    for (int a = 0; a < 2; ++a) {
      const AccelInterval iv = torso_accel_interval(in.torso_angle[a], in.torso_velocity[a], robot_.torso.angle_min[a],
                                                    robot_.torso.angle_max[a], robot_.torso.velocity_max[a],
                                                    robot_.torso.accel_max[a], tick);
      in.torso_accel_min[a] = iv.lo;
      in.torso_accel_max[a] = iv.hi;
    }
    in.previous_step_position_change = previous_step_change_;
    in.previous_step_time_change = previous_step_time_change_;
    // the landing heading of the swing foot (world; input_in_yawed_axes makes it relative to yaw)
    in.swing_yaw = plan_.support(phase_) == Support::kDouble ? yaw : plan_.swing_target_yaw(phase_);
    step_change_interval(yaw, in.step_position_change_min, in.step_position_change_max);
    const auto t0 = std::chrono::steady_clock::now();
    if (yaw == 0.0) {
      controller_.compute(in, last_output_);
    } else {  // in the stance foot's axes, the commands rotated back
      input_in_yawed_axes(in, yaw, in_local_, horizon_local_);
      controller_.compute(in_local_, last_output_);
      output_from_yawed_axes(yaw, last_output_);
    }
    const auto t1 = std::chrono::steady_clock::now();
    solve_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    ++stats_.controller_calls;
    ControllerOutput c = last_output_;
    // Defensive: the loop never applies a non-finite command.
    if (!finite2(c.zmp_offset) || !finite2(c.hip_acceleration) || !finite2(c.step_position_change) ||
        !std::isfinite(c.step_time_change) || !finite2(c.dcm_offset_change)) {
      c = ControllerOutput{};
      c.status = Status::kInvalidInput;
    }
    if (!adjustable) c.step_position_change.setZero();
    // the loop's interval for any controller (the minimum lateral foot distance), in its axes
    if (adjustable && robot_.min_foot_distance > 0.0) {
      const Vec2& lo = in.step_position_change_min;
      const Vec2& hi = in.step_position_change_max;
      const Vec2 local = yaw == 0.0 ? c.step_position_change : to_yawed_axes(c.step_position_change, yaw);
      const Vec2 kept = local.cwiseMax(lo).cwiseMin(hi);
      if (kept != local) {
        c.step_position_change = yaw == 0.0 ? kept : from_yawed_axes(kept, yaw);
        stats_.max_step_interval_correction =
            std::max(stats_.max_step_interval_correction, (kept - local).cwiseAbs().maxCoeff());
      }
    }
    // the landing swing foot cannot take a moved foothold any more (RobotParameters::step_change_hold_time):
    // keep the delta u applied when the window began (step_duration_: the last applied adapted duration)
    if (adjustable && robot_.step_change_hold_time > 0.0 &&
        step_duration_ - time_in_phase_ <= robot_.step_change_hold_time + 0.5 * tick)
      c.step_position_change = previous_step_change_;
    command_ = c;
    const int st = static_cast<int>(c.status);
    if (st >= 0 && st < kStatusCount) ++stats_.status_counts[st];
    stats_.max_solve_time_us = std::max(stats_.max_solve_time_us, solve_us);
    out.controller_called = true;
  }

  // 6. apply stepping
  applied_step_change_ = command_.step_position_change;
  step_duration_ = plan_.duration(phase_) + command_.step_time_change;
  const Support support = plan_.support(phase_);
  if (support != Support::kDouble) swing_target_ = plan_.swing_target(phase_) + applied_step_change_;

  // 7. torso
  Vec2 hip_cmd = command_.hip_acceleration;
  if (settings_.torso_return_pd)
    hip_cmd += -robot_.torso.return_kp * torso_angle - robot_.torso.return_kd * torso_velocity;
  Vec2 hip_applied;
  for (int a = 0; a < 2; ++a) {
    const AccelInterval iv = torso_accel_interval(torso_angle[a], torso_velocity[a], robot_.torso.angle_min[a],
                                                  robot_.torso.angle_max[a], robot_.torso.velocity_max[a],
                                                  robot_.torso.accel_max[a], tick);
    hip_applied[a] = std::clamp(hip_cmd[a], iv.lo, iv.hi);
  }

  // 8. CMP with the applied hip acceleration: x gets pitch (index 1), y gets roll (index 0)
  const Vec2 zmp = plan_.foothold(phase_) + command_.zmp_offset;
  // (in the body's axes, which turn with the stance foot)
  const Vec2 hip_shift(robot_.cmp_per_pitch_accel() * hip_applied[1], robot_.cmp_per_roll_accel() * hip_applied[0]);
  const Vec2 cmp = zmp + (yaw == 0.0 ? hip_shift : from_yawed_axes(hip_shift, yaw));
  Vec2 lo, hi;
  support_region(yaw, lo, hi);
  const Vec2 ref = plan_.foothold(phase_);
  const double tol = 1e-9;
  const Vec2 zmp_rel = yaw == 0.0 ? Vec2(zmp - ref) : to_yawed_axes(zmp - ref, yaw);
  const Vec2 cmp_rel = yaw == 0.0 ? Vec2(cmp - ref) : to_yawed_axes(cmp - ref, yaw);
  out.zmp_outside = (zmp_rel.array() < lo.array() - tol).any() || (zmp_rel.array() > hi.array() + tol).any();
  out.cmp_outside = (cmp_rel.array() < lo.array() - tol).any() || (cmp_rel.array() > hi.array() + tol).any();

  // Swing foot (kinematics only)
  if (support != Support::kDouble) {
    const Eigen::Vector3d p = swing_foot_position(swing_start_.head<2>(), swing_target_, time_in_phase_, step_duration_, tick);
    (support == Support::kLeft ? right_foot_ : left_foot_) = p;
    const double target_yaw = plan_.swing_target_yaw(phase_);
    if (target_yaw != swing_start_yaw_) {
      const double span = std::max(step_duration_ - tick, tick);
      (support == Support::kLeft ? right_yaw_ : left_yaw_) =
          swing_start_yaw_ + smoothstep(time_in_phase_ / span) * yaw_difference(target_yaw, swing_start_yaw_);
    }
  }

  out.time = t;
  out.phase = phase_;
  out.support = support;
  out.time_in_phase = time_in_phase_;
  out.step_duration = step_duration_;
  out.dcm = xi;
  out.dcm_error = xi_err;
  out.dcm_ref = xi_ref;
  out.com_ref = com_ref;
  out.com_ref_velocity = ref_now.s.row(1).transpose();
  out.com_ref_acceleration = ref_now.s.row(2).transpose();
  out.support_foothold = ref;
  out.zmp = zmp;
  out.cmp = cmp;
  out.hip_accel_cmd = hip_cmd;
  out.hip_accel = hip_applied;
  out.next_foothold = plan_.foothold(next_phase) + applied_step_change_;
  out.swing_target = swing_target_;
  out.left_foot = left_foot_;
  out.right_foot = right_foot_;
  out.applied_step_change = applied_step_change_;
  out.frame_yaw = yaw;
  out.left_foot_yaw = left_yaw_;
  out.right_foot_yaw = right_yaw_;
  out.solve_time_us = solve_us;
  out.command = command_;

  // end of the tick
  previous_step_change_ = applied_step_change_;
  previous_step_time_change_ = command_.step_time_change;
  time_in_phase_ += tick;
  ++k_;
  return out;
}

}  // namespace dcmpc
