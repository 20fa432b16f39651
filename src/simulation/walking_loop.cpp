#include "dcmpc/simulation/walking_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dcmpc {

namespace {

/// The log's "step" of a phase: the step it belongs to (an intermediate double support: the step
/// it precedes; the initial double support -1).
int step_of_phase(const FootstepPlan& plan, int phase) {
  const int p = plan.push_phase(phase);
  return (p < 0 ? plan.push_phase(phase + 1) : p) - 1;
}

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

double lookahead_for(const LoopSettings& s, const Controller& c, double step_duration) {
  return s.preview_time + c.horizon_length() * s.horizon_stage_time + step_duration;
}

int continuous_capacity(const ContinuousWalk& w, double lookahead, double step_duration) {
  return static_cast<int>(std::ceil((w.stop_time + lookahead) / step_duration)) + 4;
}

/// The intermediate double support of the walk, 0 when invalid (validate_continuous reports it).
double continuous_double_support(const ContinuousWalk& w) {
  const double d = w.double_support;
  return (d == 0.0 || (d >= kMinDoubleSupport && d <= kMaxPhaseDuration)) ? d : 0.0;
}

bool validate_continuous(const RobotParameters& robot, const GaitParameters& gait, const ContinuousWalk& walk,
                         const LoopSettings& settings, const std::vector<PushParameters>& pushes, int capacity) {
  checked(validate(robot));
  checked(validate(gait));
  checked(validate(settings));
  checked(validate(walk.command, gait.step_duration));
  if (!(walk.stop_time >= 0.0 && walk.stop_time <= 600.0))
    throw std::invalid_argument("walk.duration: must be in [0, 600] s, got " + std::to_string(walk.stop_time));
  const double ds = walk.double_support;
  if (!(ds == 0.0 || (ds >= kMinDoubleSupport && ds <= kMaxPhaseDuration)))
    throw std::invalid_argument("gait.double_support: must be 0 (none) or in [0.05, 5] s for continuous walking, got " +
                                std::to_string(ds));
  for (const auto& p : pushes) checked(validate(p, capacity - 1, gait.step_duration));
  return true;
}

/// The initial stance of the gait and the first steps of the command, enough for the lookahead.
FootstepPlanData continuous_start(const RobotParameters& robot, const GaitParameters& g, const ContinuousWalk& w,
                                  double lookahead) {
  checked(validate(robot));
  checked(validate(g));
  FootstepPlanData d;
  d.origin = g.origin;
  d.left_foot = g.origin + Vec2(0.0, robot.pelvis_width / 2.0);
  d.right_foot = g.origin - Vec2(0.0, robot.pelvis_width / 2.0);
  d.initial_double_support = d.final_double_support = g.step_duration;
  d.double_support = continuous_double_support(w);  // before every step but the first (the plan's default)
  const int n = static_cast<int>(std::ceil(lookahead / g.step_duration)) + 1;
  d.steps.resize(static_cast<size_t>(n));
  const VelocityFootstepGenerator gen(g.step_duration, g.step_width);
  gen.fill(g.first_swing_left ? Foot::kLeft : Foot::kRight, d.left_foot, d.right_foot, 0.0, w.command,
           d.steps.data(), n);
  return d;
}

}  // namespace

WalkingSimulation::WalkingSimulation(const RobotParameters& robot, const GaitParameters& gait,
                                     const ContinuousWalk& walk, std::vector<PushParameters> pushes,
                                     const LoopSettings& settings, Controller& controller)
    : validated_(validate_continuous(
          robot, gait, walk, settings, pushes,
          continuous_capacity(walk, lookahead_for(settings, controller, gait.step_duration), gait.step_duration))),
      walker_(robot,
              continuous_start(robot, gait, walk, lookahead_for(settings, controller, gait.step_duration)), settings,
              controller,
              continuous_capacity(walk, lookahead_for(settings, controller, gait.step_duration), gait.step_duration)),
      disturbance_(std::move(pushes), settings.tick),
      plant_(robot),
      // the longest walk: every step of the capacity (with its double support), both double supports,
      // the standing time, 1 s margin
      log_(channel_names(),
           static_cast<long>(std::ceil(((gait.step_duration + continuous_double_support(walk)) *
                                            (walker_.plan().step_capacity() + 2) +
                                        settings.standing_time_max + 1.0) /
                                       settings.tick)) + 2),
      fall_dcm_error_(settings.fall_dcm_error),
      continuous_(true),
      walk_(walk),
      lookahead_(lookahead_for(settings, controller, gait.step_duration)),
      generator_(std::make_unique<VelocityFootstepGenerator>(gait.step_duration, gait.step_width)) {
  summary_.phase_start_times.reserve(static_cast<size_t>(walker_.plan().step_capacity()) + 3);
}

double WalkingSimulation::plan_ahead() const {
  const FootstepPlan& plan = walker_.plan();
  const int last = plan.phase_count() - 1;
  if (walker_.phase() >= last) return 0.0;
  double t = walker_.step_duration() - walker_.time_in_phase();
  for (int j = walker_.phase() + 1; j < last; ++j) t += plan.duration(j);
  return t;
}

void WalkingSimulation::extend_plan() {
  if (stopped_) return;
  const FootstepPlan& plan = walker_.plan();
  Vec2 l, r;
  double ly, ry;
  if (walker_.time() >= walk_.stop_time - 1e-9) {  // stop: the swing foot of the next step lands beside
    stopped_ = true;
    // the first step not begun (its first phase -- its double support, if any -- is still ahead)
    int first = 0;
    while (first < plan.step_count() && plan.first_phase_of_step(first) <= walker_.phase()) ++first;
    if (first > plan.step_count() - 1) return;  // the last step has begun already
    plan.feet_after(first, l, ly, r, ry);
    // the foot of step `first`: the one not supporting its single support
    const Foot swing = plan.support(plan.phase_of_step(first)) == Support::kLeft ? Foot::kRight : Foot::kLeft;
    const bool left = swing == Foot::kLeft;
    const Footstep s = generator_->stop(swing, left ? r : l, left ? ry : ly);
    walker_.replace_steps(first, &s, 1);
    return;
  }
  double ahead = plan_ahead();
  while (ahead < lookahead_ && plan.step_count() < plan.step_capacity() - 1) {
    plan.feet_after(plan.step_count(), l, ly, r, ry);
    const Foot swing = plan.last_swing_foot() == Foot::kLeft ? Foot::kRight : Foot::kLeft;
    const bool left = swing == Foot::kLeft;
    const Footstep s = generator_->next(swing, left ? r : l, left ? ry : ly, walk_.command);
    if (!walker_.replace_steps(plan.step_count(), &s, 1).empty()) break;
    ahead += s.duration + plan.double_support_before(plan.step_count() - 1);
  }
  if (min_ahead_ < 0.0 || ahead < min_ahead_) min_ahead_ = ahead;
}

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
  stopped_ = false;
  min_ahead_ = -1.0;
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
  const long max_ticks = continuous_ ? log_.capacity() : walker_.max_ticks();
  Vec2 xi_err_prev = Vec2::Zero();
  for (long k = 0; k < max_ticks; ++k) {
    // 1. phase end (a push still acting keeps the final double support going)
    if (continuous_) extend_plan();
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
    const Vec2 push = disturbance_.force(walker_.plan().push_phase(walker_.phase()), walker_.time_in_phase());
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
  put(w.time); put(w.phase); put(step_of_phase(walker_.plan(), w.phase)); put(w.time_in_phase); put(w.step_duration);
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
