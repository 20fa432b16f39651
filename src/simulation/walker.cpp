#include "dcmpc/simulation/walker.hpp"

#include "dcmpc/model/torso.hpp"
#include "dcmpc/pattern/swing_foot.hpp"
#include "dcmpc/pattern/zmp_window.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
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

}  // namespace

Walker::Walker(const RobotParameters& robot, const GaitParameters& gait, const LoopSettings& settings,
               Controller& controller)
    : robot_((checked(validate(robot)), robot)),
      gait_((checked(validate(gait)), gait)),
      settings_((checked(validate(settings)), settings)),
      controller_(controller),
      initial_plan_(gait, robot.pelvis_width),
      plan_(gait, robot.pelvis_width),
      gains_tick_(gains_for(settings, settings.tick, robot.omega())),
      reference_window_(gains_for(settings, settings.horizon_stage_time, robot.omega()), robot.omega(), settings.tick,
                        settings.integrator_scale < 0.0 ? settings.tick / settings.horizon_stage_time
                                                        : settings.integrator_scale),
      zmp_window_(gains_tick_.preview_length() + 1, 2) {
  require(controller.horizon_length() >= 0 && controller.horizon_length() <= kMaxHorizon,
          "controller.horizon: must be in [0, 64] (0: no horizon needed)");
  const double max_time =
      initial_plan_.nominal_total_time() + 1.0 * initial_plan_.phase_count() + 1.0 + settings.standing_time_max;
  max_ticks_ = static_cast<long>(std::ceil(max_time / settings.tick)) + 2;
  control_every_ = std::max(1, static_cast<int>(std::lround(settings.control_period / settings.tick)));
  stats_.phase_start_times.reserve(static_cast<size_t>(initial_plan_.phase_count()) + 1);
  reset();
}

void Walker::reset() {
  plan_ = initial_plan_;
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
  hold_ = false;
  at_rest_ = false;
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

bool Walker::begin_tick() {
  if (stats_.finished) return false;
  const double tick = settings_.tick;
  const bool last = phase_ == plan_.phase_count() - 1;
  const double over = time_in_phase_ + 0.5 * tick - step_duration_;  // > 0: past the phase's end
  if (last && over > 0.0 && (!at_rest_ || hold_) && over <= settings_.standing_time_max) {
    stats_.standing_time = time_in_phase_ + tick - step_duration_;  // standing on: one more tick
  } else if (over > 0.0) {
    if (last) stats_.came_to_rest = at_rest_ && !hold_;
    const Vec2 delta = applied_step_change_;
    const Support s = plan_.support(phase_);
    if (s != Support::kDouble) {  // the swing foot lands on the adapted foothold
      Eigen::Vector3d land(swing_target_.x(), swing_target_.y(), 0.0);
      (s == Support::kLeft ? right_foot_ : left_foot_) = land;
    }
    plan_.shift_from(phase_ + 1, delta);
    reference_.s.row(0) += delta.transpose();
    ++phase_;
    time_in_phase_ = 0.0;
    if (phase_ > plan_.phase_count() - 1) {
      stats_.finished = true;
      return false;
    }
    stats_.phase_start_times.push_back(time());
    step_duration_ = plan_.duration(phase_);
    if (!settings_.carry_step_change_over_touchdown) previous_step_change_.setZero();
    applied_step_change_ = settings_.carry_step_change_over_touchdown ? previous_step_change_ : Vec2::Zero();
    previous_step_time_change_ = 0.0;
    command_.step_position_change = applied_step_change_;
    command_.step_time_change = 0.0;
    // at the start of a single-support phase: remember where the swing foot lifts off
    const Support ns = plan_.support(phase_);
    if (ns != Support::kDouble) swing_start_ = (ns == Support::kLeft) ? right_foot_ : left_foot_;
  }
  return true;
}

const WalkerTargets& Walker::update(const Vec2& xi, const Vec2& torso_angle, const Vec2& torso_velocity) {
  const double tick = settings_.tick;
  const double omega = robot_.omega();
  const Vec2 origin = gait_.origin;
  const int horizon = controller_.horizon_length();
  const int last_phase = plan_.phase_count() - 1;
  const double t = time();
  WalkerTargets& out = targets_;

  // 4. references
  const CartTableState ref_now = reference_;
  const Vec2 com_ref = origin + ref_now.s.row(0).transpose();
  const Vec2 xi_ref = com_ref + ref_now.s.row(1).transpose() / omega;
  fill_zmp_window(plan_, phase_, time_in_phase_, tick, tick, origin, zmp_window_);
  preview_step(gains_tick_, zmp_window_, reference_);
  const Vec2 xi_err = xi - xi_ref;
  const bool adjustable = phase_ >= 1 && phase_ < last_phase;
  if (phase_ == last_phase) {  // at rest: settled, and capturable (the ZMP can be put on the DCM)
    Vec2 lo, hi;
    support_region(lo, hi);
    const Vec2 rel = xi - plan_.foothold(phase_);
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
    in.double_support = plan_.support(phase_) == Support::kDouble;
    in.step_adjustable = adjustable;
    in.time_in_phase = time_in_phase_;
    in.step_duration_ref = plan_.duration(phase_);
    in.dcm_error = xi_err;
    in.dcm = xi;
    in.dcm_ref = xi_ref;
    in.support_foot = plan_.foothold(phase_);
    in.next_foothold = plan_.foothold(phase_ + 1);
    support_region(in.zmp_offset_min, in.zmp_offset_max);
    in.torso_angle = torso_angle;
    in.torso_velocity = torso_velocity;
    // hip command interval this tick: the torso clamp minus the return PD the loop adds
    for (int a = 0; a < 2; ++a) {
      const AccelInterval iv = torso_accel_interval(in.torso_angle[a], in.torso_velocity[a], robot_.torso.angle_min[a],
                                                    robot_.torso.angle_max[a], robot_.torso.velocity_max[a],
                                                    robot_.torso.accel_max[a], tick);
      const double pd = settings_.torso_return_pd
                            ? -robot_.torso.return_kp * in.torso_angle[a] - robot_.torso.return_kd * in.torso_velocity[a]
                            : 0.0;
      in.hip_accel_min[a] = iv.lo - pd;
      in.hip_accel_max[a] = iv.hi - pd;
    }
    in.previous_step_position_change = previous_step_change_;
    in.previous_step_time_change = previous_step_time_change_;
    const auto t0 = std::chrono::steady_clock::now();
    controller_.compute(in, last_output_);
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
  if (support != Support::kDouble)
    swing_target_ = (phase_ + 1 == last_phase ? plan_.final_swing_target() : plan_.foothold(phase_ + 1)) +
                    applied_step_change_;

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
  const Vec2 cmp = zmp + Vec2(robot_.cmp_per_pitch_accel() * hip_applied[1], robot_.cmp_per_roll_accel() * hip_applied[0]);
  Vec2 lo, hi;
  support_region(lo, hi);
  const Vec2 ref = plan_.foothold(phase_);
  const double tol = 1e-9;
  out.zmp_outside = ((zmp - ref).array() < lo.array() - tol).any() || ((zmp - ref).array() > hi.array() + tol).any();
  out.cmp_outside = ((cmp - ref).array() < lo.array() - tol).any() || ((cmp - ref).array() > hi.array() + tol).any();

  // Swing foot (kinematics only)
  if (support != Support::kDouble) {
    const Eigen::Vector3d p = swing_foot_position(swing_start_.head<2>(), swing_target_, time_in_phase_, step_duration_, tick);
    (support == Support::kLeft ? right_foot_ : left_foot_) = p;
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
  out.next_foothold = plan_.foothold(phase_ + 1) + applied_step_change_;
  out.swing_target = swing_target_;
  out.left_foot = left_foot_;
  out.right_foot = right_foot_;
  out.applied_step_change = applied_step_change_;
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
