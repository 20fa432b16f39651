#include "dcmpc/simulation/walking_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dcmpc {

namespace {

const std::vector<std::string>& channel_names() {
  static const std::vector<std::string> names = {
      "t", "phase", "step", "time_in_phase", "step_duration",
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
      "unsaturated_zmp_offset_x", "unsaturated_zmp_offset_y", "planned_step_duration", "step_time_factor",
      "frame_yaw", "left_foot_yaw", "right_foot_yaw"};
  return names;
}

const std::string& checked(const std::string& msg) {
  if (!msg.empty()) throw std::invalid_argument(msg);
  return msg;
}

bool validate_all(const RobotParameters& robot, const GaitParameters& gait, const LoopSettings& settings,
                  const std::vector<PushParameters>& pushes) {
  checked(validate(robot));
  checked(validate(gait));
  checked(validate(settings));
  for (const auto& p : pushes) checked(validate(p, gait.number_of_steps, gait.step_duration));
  return true;
}

bool validate_all(const RobotParameters& robot, const FootstepPlanData& plan, const LoopSettings& settings,
                  const std::vector<PushParameters>& pushes) {
  checked(validate(robot));
  checked(validate(plan));
  checked(validate(settings));
  const int last_step = static_cast<int>(plan.steps.size()) - 1;
  for (const auto& p : pushes) {  // the time bound is the duration of the push's own step
    const int k = std::clamp(p.step, 0, last_step);
    checked(validate(p, last_step, plan.steps[static_cast<size_t>(k)].duration));
  }
  return true;
}

}  // namespace

WalkingSimulation::WalkingSimulation(const RobotParameters& robot, const GaitParameters& gait,
                                     std::vector<PushParameters> pushes, const LoopSettings& settings,
                                     Controller& controller)
    : validated_(validate_all(robot, gait, settings, pushes)),
      walker_(robot, gait, settings, controller),
      disturbance_(std::move(pushes), settings.tick),
      plant_(robot),
      log_(channel_names(), walker_.max_ticks()),
      fall_dcm_error_(settings.fall_dcm_error) {
  summary_.phase_start_times.reserve(static_cast<size_t>(walker_.initial_plan().phase_count()) + 1);
}

WalkingSimulation::WalkingSimulation(const RobotParameters& robot, const FootstepPlanData& plan,
                                     std::vector<PushParameters> pushes, const LoopSettings& settings,
                                     Controller& controller)
    : validated_(validate_all(robot, plan, settings, pushes)),
      walker_(robot, plan, settings, controller),
      disturbance_(std::move(pushes), settings.tick),
      plant_(robot),
      log_(channel_names(), walker_.max_ticks()),
      fall_dcm_error_(settings.fall_dcm_error) {
  summary_.phase_start_times.reserve(static_cast<size_t>(walker_.initial_plan().phase_count()) + 1);
}

void WalkingSimulation::reset() {
  walker_.reset();
  disturbance_.reset();
  plant_.state() = PlantState{};
  plant_.state().com = walker_.initial_plan().origin();
  log_.clear();
  auto starts = std::move(summary_.phase_start_times);  // keep the reserved capacity
  summary_ = SimulationSummary{};
  summary_.phase_start_times = std::move(starts);
  summary_.phase_start_times.clear();
}

const SimulationSummary& WalkingSimulation::run() {
  reset();
  const double tick = walker_.settings().tick;
  const long max_ticks = walker_.max_ticks();
  Vec2 xi_err_prev = Vec2::Zero();
  for (long k = 0; k < max_ticks; ++k) {
    // 1. phase end (a push still acting keeps the final double support going)
    walker_.hold_standing(disturbance_.acting());
    if (!walker_.begin_tick()) break;
    const double t = walker_.time();
    // 2. termination on the previous tick's error
    if (xi_err_prev.norm() > fall_dcm_error_ || !std::isfinite(xi_err_prev.x()) || !std::isfinite(xi_err_prev.y())) {
      summary_.fell = true;
      summary_.fall_time = t;
      break;
    }
    // 3. disturbance (before the measurement)
    disturbance_.set_time(t);
    const Vec2 push = disturbance_.force(walker_.phase(), walker_.time_in_phase());
    if (push.x() != 0.0 || push.y() != 0.0) plant_.apply_push_increment(push, tick);

    // 4.-8. references, controller, stepping, torso, CMP, swing foot
    const PlantState& s = plant_.state();
    const WalkerTargets& w = walker_.update(plant_.dcm(), s.torso_angle, s.torso_velocity);

    // 9. log (every channel at the instant t, after the push, before the plant step)
    summary_.max_dcm_error = std::max(summary_.max_dcm_error, w.dcm_error.norm());
    if (w.zmp_outside) ++summary_.zmp_outside_ticks;
    if (w.cmp_outside) {
      ++summary_.cmp_outside_ticks;
      if (summary_.first_cmp_outside_time < 0.0) summary_.first_cmp_outside_time = t;
    }
    write_log_row(w, push);

    // 10. plant
    plant_.step_com(w.cmp, tick);
    plant_.step_torso(w.hip_accel, tick);
    xi_err_prev = w.dcm_error;
    summary_.end_time = t;
  }
  const WalkerStats& st = walker_.stats();
  summary_.finished = st.finished;
  summary_.came_to_rest = st.came_to_rest;
  summary_.standing_time = st.standing_time;
  summary_.final_dcm_error = st.final_dcm_error;
  summary_.push_complete = disturbance_.complete();
  summary_.planned_impulse = disturbance_.planned_impulse();
  summary_.controller_calls = st.controller_calls;
  for (int i = 0; i < kStatusCount; ++i) summary_.status_counts[i] = st.status_counts[i];
  summary_.max_solve_time_us = st.max_solve_time_us;
  summary_.phase_start_times.assign(st.phase_start_times.begin(), st.phase_start_times.end());
  summary_.ticks = log_.rows();
  summary_.applied_impulse = disturbance_.applied_impulse();
  summary_.push_start_time = std::isnan(disturbance_.first_start_time()) ? -1.0 : disturbance_.first_start_time();
  return summary_;
}

void WalkingSimulation::write_log_row(const WalkerTargets& w, const Vec2& push) {
  double* r = log_.new_row();
  const PlantState& s = plant_.state();
  const ControllerOutput& c = w.command;
  int i = 0;
  auto put = [&](double v) { r[i++] = v; };
  auto put2 = [&](const Vec2& v) { r[i++] = v.x(); r[i++] = v.y(); };
  put(w.time); put(w.phase); put(w.phase - 1); put(w.time_in_phase); put(w.step_duration);
  put2(push);
  put2(w.dcm_error); put2(w.dcm); put2(w.dcm_ref);
  put2(s.com); put2(s.com_velocity); put2(w.com_ref);
  put2(w.support_foothold);
  put2(c.zmp_offset);
  put2(c.step_position_change);
  put2(c.dcm_offset_change);
  put(c.step_time_change);
  put2(w.hip_accel_cmd);
  put2(w.hip_accel);
  put2(s.torso_angle); put2(s.torso_velocity);
  put2(w.cmp); put2(w.zmp);
  put2(w.next_foothold);
  put(w.left_foot.x()); put(w.left_foot.y()); put(w.left_foot.z());
  put(w.right_foot.x()); put(w.right_foot.y()); put(w.right_foot.z());
  put(static_cast<double>(w.support));
  put(static_cast<double>(c.status)); put(c.sqp_iterations); put(c.qp_iterations); put(w.solve_time_us);
  put(w.zmp_outside ? 1.0 : 0.0); put(w.cmp_outside ? 1.0 : 0.0);
  put2(c.unsaturated_zmp_offset); put(c.planned_step_duration); put(c.step_time_factor);
  put(w.frame_yaw); put(w.left_foot_yaw); put(w.right_foot_yaw);
}

}  // namespace dcmpc
