#include "dcmpc/simulation/walking_loop.hpp"

#include "dcmpc/model/torso.hpp"
#include "dcmpc/pattern/swing_foot.hpp"
#include "dcmpc/pattern/zmp_window.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dcmpc {

namespace {

const std::vector<std::string>& channel_names() {
  static const std::vector<std::string> names = {
      "t", "phase", "step", "time_in_step", "step_duration",
      "push_force_x", "push_force_y",
      "dcm_error_x", "dcm_error_y", "dcm_x", "dcm_y", "dcm_ref_x", "dcm_ref_y",
      "com_x", "com_y", "com_velocity_x", "com_velocity_y", "com_ref_x", "com_ref_y",
      "zmp_ref_x", "zmp_ref_y",
      "zmp_offset_x", "zmp_offset_y",
      "step_position_change_x", "step_position_change_y",
      "dcm_offset_change_x", "dcm_offset_change_y",
      "step_time_change",
      "hip_accel_cmd_roll", "hip_accel_cmd_pitch",
      "hip_accel_roll", "hip_accel_pitch",
      "torso_roll", "torso_pitch", "torso_rate_roll", "torso_rate_pitch",
      "cmp_x", "cmp_y", "zmp_x", "zmp_y",
      "next_foothold_x", "next_foothold_y",
      "left_foot_x", "left_foot_y", "left_foot_z", "right_foot_x", "right_foot_y", "right_foot_z",
      "support",
      "status", "sqp_iterations", "qp_iterations", "solve_time_us",
      "zmp_outside_support", "cmp_outside_support",
      "aux0_x", "aux0_y", "aux1_x", "aux1_y"};
  return names;
}

void require(bool ok, const std::string& msg) {
  if (!ok) throw std::invalid_argument(msg);
}

bool finite2(const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

}  // namespace

std::string validate(const LoopSettings& s) {
  std::ostringstream m;
  if (!(s.tick >= 1e-4 && s.tick <= 0.01)) m << "simulation.tick: must be in [0.0001, 0.01] s, got " << s.tick;
  else if (!(s.control_period >= s.tick - 1e-12 && s.control_period <= 0.05))
    m << "simulation.control_period: must be in [tick, 0.05] s, got " << s.control_period;
  else if (std::abs(s.control_period / s.tick - std::round(s.control_period / s.tick)) > 1e-6)
    m << "simulation.control_period: must be a whole multiple of tick (" << s.tick << " s), got " << s.control_period;
  else if (!(s.horizon_stage_time >= 1e-3 && s.horizon_stage_time <= 0.2))
    m << "simulation.horizon_stage_time: must be in [0.001, 0.2] s, got " << s.horizon_stage_time;
  else if (!(s.horizon_stage_time <= 0.1))
    m << "simulation.horizon_stage_time: must be in [0.001, 0.1] s, got " << s.horizon_stage_time;
  else if (!(s.preview_time >= std::max(s.tick, s.horizon_stage_time) && s.preview_time <= 10.0))
    m << "simulation.preview_time: must be in [max(tick, horizon_stage_time), 10] s, got " << s.preview_time;
  else if (!(s.preview_error_weight > 0.0 && s.preview_error_weight <= 1e6))
    m << "simulation.preview_error_weight: must be in (0, 1e6], got " << s.preview_error_weight;
  else if (!(s.preview_jerk_weight > 0.0 && s.preview_jerk_weight <= 1e6))
    m << "simulation.preview_jerk_weight: must be in (0, 1e6], got " << s.preview_jerk_weight;
  else if (!(s.integrator_scale == -1.0 || (s.integrator_scale >= 0.0 && s.integrator_scale <= 1.0)))
    m << "simulation.integrator_scale: must be -1 (automatic) or in [0, 1], got " << s.integrator_scale;
  else if (!(s.fall_dcm_error > 0.0 && s.fall_dcm_error <= 100.0))
    m << "simulation.fall_dcm_error: must be in (0, 100] m, got " << s.fall_dcm_error;
  return m.str();
}

namespace {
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

WalkingSimulation::WalkingSimulation(const RobotParameters& robot, const GaitParameters& gait,
                                     std::vector<PushParameters> pushes, const LoopSettings& settings,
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
      disturbance_((
                       [&] {
                         for (const auto& p : pushes) checked(validate(p, gait.number_of_steps, gait.step_duration));
                       }(),
                       pushes),
                   settings.tick),
      plant_(robot),
      log_(channel_names(), 0),
      zmp_window_(gains_tick_.preview_length() + 1, 2) {
  require(controller.horizon_length() >= 0 && controller.horizon_length() <= kMaxHorizon,
          "controller.horizon: must be in [0, 64] (0: no horizon needed)");
  // Capacity: every phase may be lengthened by at most 1 s by a controller; beyond that the
  // run is cut (and reported as not finished).
  const double max_time = initial_plan_.nominal_total_time() + 1.0 * initial_plan_.phase_count() + 1.0;
  max_ticks_ = static_cast<long>(std::ceil(max_time / settings.tick)) + 2;
  log_ = SignalLog(channel_names(), max_ticks_);
  control_every_ = std::max(1, static_cast<int>(std::lround(settings.control_period / settings.tick)));
  summary_.phase_start_times.reserve(static_cast<size_t>(initial_plan_.phase_count()) + 1);
}

void WalkingSimulation::reset() {
  plan_ = initial_plan_;
  disturbance_.reset();
  plant_.state() = PlantState{};
  plant_.state().com = gait_.origin;
  reference_ = CartTableState{};
  phase_ = 0;
  time_in_step_ = 0.0;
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
  log_.clear();
  auto starts = std::move(summary_.phase_start_times);  // keep the reserved capacity
  summary_ = SimulationSummary{};
  summary_.phase_start_times = std::move(starts);
  summary_.phase_start_times.clear();
  summary_.phase_start_times.push_back(0.0);
  controller_.reset();
  last_solve_us_ = 0.0;
}

void WalkingSimulation::support_region(Vec2& lo, Vec2& hi) const {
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

const SimulationSummary& WalkingSimulation::run() {
  reset();
  const double tick = settings_.tick;
  const double omega = robot_.omega();
  const Vec2 origin = gait_.origin;
  const int horizon = controller_.horizon_length();
  const int last_phase = plan_.phase_count() - 1;
  Vec2 xi_err_prev = Vec2::Zero();
  double t = 0.0;
  long k = 0;
  ControllerInput in;
  in.tick = static_cast<double>(control_every_) * tick;
  in.phase_count = plan_.phase_count();
  in.horizon = horizon > 0 ? &horizon_ : nullptr;
  auto set_swing = [&]() {  // at the start of a single-support phase: remember where the swing foot lifts off
    const Support s = plan_.support(phase_);
    if (s == Support::kDouble) return;
    swing_start_ = (s == Support::kLeft) ? right_foot_ : left_foot_;
  };

  for (; k < max_ticks_; ++k, t = static_cast<double>(k) * tick) {
    // 1. phase end
    if (time_in_step_ + 0.5 * tick > step_duration_) {
      const Vec2 delta = applied_step_change_;
      const Support s = plan_.support(phase_);
      if (s != Support::kDouble) {  // the swing foot lands on the adapted foothold
        Eigen::Vector3d land(swing_target_.x(), swing_target_.y(), 0.0);
        (s == Support::kLeft ? right_foot_ : left_foot_) = land;
      }
      plan_.shift_from(phase_ + 1, delta);
      reference_.s.row(0) += delta.transpose();
      ++phase_;
      time_in_step_ = 0.0;
      if (phase_ > last_phase) {
        summary_.finished = true;
        break;
      }
      summary_.phase_start_times.push_back(t);
      step_duration_ = plan_.duration(phase_);
      if (!settings_.carry_step_change_over_touchdown) previous_step_change_.setZero();
      applied_step_change_ = settings_.carry_step_change_over_touchdown ? previous_step_change_ : Vec2::Zero();
      previous_step_time_change_ = 0.0;
      command_.step_position_change = applied_step_change_;
      command_.step_time_change = 0.0;
      set_swing();
    }
    // 2. termination on the previous tick's error
    if (xi_err_prev.norm() > settings_.fall_dcm_error || !finite2(xi_err_prev)) {
      summary_.fell = true;
      summary_.fall_time = t;
      break;
    }
    // 3. disturbance (before the measurement)
    disturbance_.set_time(t);
    const Vec2 push = disturbance_.force(phase_, time_in_step_);
    if (push.x() != 0.0 || push.y() != 0.0) plant_.apply_push_increment(push, tick);

    // 4. references
    const CartTableState ref_now = reference_;
    const Vec2 com_ref = origin + ref_now.s.row(0).transpose();
    const Vec2 xi_ref = com_ref + ref_now.s.row(1).transpose() / omega;
    fill_zmp_window(plan_, phase_, time_in_step_, tick, tick, origin, zmp_window_);
    preview_step(gains_tick_, zmp_window_, reference_);
    const Vec2 xi = plant_.dcm();
    const Vec2 xi_err = xi - xi_ref;
    const bool adjustable = phase_ >= 1 && phase_ < last_phase;

    // 5. controller
    double solve_us = 0.0;
    if (k % control_every_ == 0) {
      if (horizon > 0)
        reference_window_.compute(plan_, phase_, time_in_step_, ref_now, origin, horizon, horizon_);
      in.time = t;
      in.phase = phase_;
      in.double_support = plan_.support(phase_) == Support::kDouble;
      in.step_adjustable = adjustable;
      in.time_in_step = time_in_step_;
      in.step_duration_ref = plan_.duration(phase_);
      in.dcm_error = xi_err;
      in.dcm = xi;
      in.dcm_ref = xi_ref;
      in.support_foot = plan_.foothold(phase_);
      in.next_foothold = plan_.foothold(phase_ + 1);
      support_region(in.zmp_offset_min, in.zmp_offset_max);
      in.torso_angle = plant_.state().torso_angle;
      in.torso_velocity = plant_.state().torso_velocity;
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
      last_solve_us_ = solve_us;
      ++summary_.controller_calls;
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
      if (st >= 0 && st < 4) ++summary_.status_counts[st];
      summary_.max_solve_time_us = std::max(summary_.max_solve_time_us, solve_us);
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
      hip_cmd += -robot_.torso.return_kp * plant_.state().torso_angle - robot_.torso.return_kd * plant_.state().torso_velocity;
    Vec2 hip_applied;
    for (int a = 0; a < 2; ++a) {
      const AccelInterval iv = torso_accel_interval(plant_.state().torso_angle[a], plant_.state().torso_velocity[a],
                                                    robot_.torso.angle_min[a], robot_.torso.angle_max[a],
                                                    robot_.torso.velocity_max[a], robot_.torso.accel_max[a], tick);
      hip_applied[a] = std::clamp(hip_cmd[a], iv.lo, iv.hi);
    }

    // 8. CMP with the applied hip acceleration: x gets pitch (index 1), y gets roll (index 0)
    const Vec2 zmp = plan_.foothold(phase_) + command_.zmp_offset;
    const Vec2 cmp = zmp + Vec2(robot_.cmp_per_pitch_accel() * hip_applied[1], robot_.cmp_per_roll_accel() * hip_applied[0]);
    Vec2 lo, hi;
    support_region(lo, hi);
    const Vec2 ref = plan_.foothold(phase_);
    const double tol = 1e-9;
    const bool zmp_out = ((zmp - ref).array() < lo.array() - tol).any() || ((zmp - ref).array() > hi.array() + tol).any();
    const bool cmp_out = ((cmp - ref).array() < lo.array() - tol).any() || ((cmp - ref).array() > hi.array() + tol).any();

    // Swing foot (kinematics only; no effect on the LIPFM dynamics)
    if (support != Support::kDouble) {
      const Eigen::Vector3d p = swing_foot_position(swing_start_.head<2>(), swing_target_, time_in_step_, step_duration_, tick);
      (support == Support::kLeft ? right_foot_ : left_foot_) = p;
    }

    // 9. log (every channel at the instant t, after the push, before the plant step)
    summary_.max_dcm_error = std::max(summary_.max_dcm_error, xi_err.norm());
    if (zmp_out) ++summary_.zmp_outside_ticks;
    if (cmp_out) {
      ++summary_.cmp_outside_ticks;
      if (summary_.first_cmp_outside_time < 0.0) summary_.first_cmp_outside_time = t;
    }
    write_log_row(t, push, xi_err, xi, xi_ref, com_ref, hip_cmd, hip_applied, cmp, zmp, zmp_out, cmp_out, solve_us);

    // 10. plant
    plant_.step_com(cmp, tick);
    plant_.step_torso(hip_applied, tick);
    previous_step_change_ = applied_step_change_;
    previous_step_time_change_ = command_.step_time_change;
    xi_err_prev = xi_err;
    time_in_step_ += tick;
    summary_.end_time = t;
  }
  summary_.ticks = log_.rows();
  summary_.applied_impulse = disturbance_.applied_impulse();
  summary_.push_start_time = std::isnan(disturbance_.first_start_time()) ? -1.0 : disturbance_.first_start_time();
  return summary_;
}

void WalkingSimulation::write_log_row(double t, const Vec2& push, const Vec2& xi_err, const Vec2& xi, const Vec2& xi_ref,
                                      const Vec2& com_ref, const Vec2& hip_cmd, const Vec2& hip_applied, const Vec2& cmp,
                                      const Vec2& zmp, bool zmp_out, bool cmp_out, double solve_us) {
  double* r = log_.new_row();
  const PlantState& s = plant_.state();
  const ControllerOutput& c = command_;
  const Vec2 next = plan_.foothold(phase_ + 1) + applied_step_change_;
  int i = 0;
  auto put = [&](double v) { r[i++] = v; };
  auto put2 = [&](const Vec2& v) { r[i++] = v.x(); r[i++] = v.y(); };
  put(t); put(phase_); put(phase_ - 1); put(time_in_step_); put(step_duration_);
  put2(push);
  put2(xi_err); put2(xi); put2(xi_ref);
  put2(s.com); put2(s.com_velocity); put2(com_ref);
  put2(plan_.foothold(phase_));
  put2(c.zmp_offset);
  put2(c.step_position_change);
  put2(c.dcm_offset_change);
  put(c.step_time_change);
  put2(hip_cmd);
  put2(hip_applied);
  put2(s.torso_angle); put2(s.torso_velocity);
  put2(cmp); put2(zmp);
  put2(next);
  put(left_foot_.x()); put(left_foot_.y()); put(left_foot_.z());
  put(right_foot_.x()); put(right_foot_.y()); put(right_foot_.z());
  put(static_cast<double>(plan_.support(phase_)));
  put(static_cast<double>(c.status)); put(c.sqp_iterations); put(c.qp_iterations); put(solve_us);
  put(zmp_out ? 1.0 : 0.0); put(cmp_out ? 1.0 : 0.0);
  put2(c.aux0); put2(c.aux1);
}

}  // namespace dcmpc
