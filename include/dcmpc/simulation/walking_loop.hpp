#pragma once
// The control loop of a pattern-based walker on the LIPFM plant (the order of operations of the
// released code's main.m). One tick:
//  1. phase end: if t_s + tick/2 > T_step, the step ends: the footholds of all later phases and
//     the COM reference shift by the delta u applied on the previous tick (so xi_err drops by
//     delta u), the swing foot lands, the next phase starts (t_s = 0, T_step = nominal);
//  2. termination: fall if |xi_err| of the previous tick > fall_dcm_error, finish after the
//     last phase (a standing phase: extended until the walk is at rest, walker.hpp);
//  3. disturbance, applied before the measurement;
//  4. references: COM/DCM reference from the 1 kHz preview controller, DCM reference over the
//     horizon, xi_err = xi - xi_ref;
//  5. controller (every control_period);
//  6. apply: next foothold = nominal + delta u (live), T_step = T_ref + delta T;
//  7. torso: theta'' = hip command (+ return PD), clamped to the angle/velocity/accel limits;
//  8. CMP = support foothold + p_c + J theta''/(m g) with the applied theta'';
//  9. log (all channels at the tick's instant t); 10. exact LIPM step of the plant.
//
// WalkingSimulation = Walker (walker.hpp: steps 1, 4-8) + LipfmPlant + disturbance + log.
// Settings: LoopSettings (loop_settings.hpp); fall_dcm_error is used here.
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/velocity_footsteps.hpp"
#include "dcmpc/simulation/disturbance.hpp"
#include "dcmpc/simulation/plant.hpp"
#include "dcmpc/simulation/signal_log.hpp"
#include "dcmpc/simulation/walker.hpp"

#include <memory>
#include <string>
#include <vector>

namespace dcmpc {

// Verdict (the one definition of "recovered", used by every tool of the project):
//   recovered = finished && !fell && push_complete && came_to_rest
// i.e. the whole push was applied, the DCM error never exceeded fall_dcm_error, and the walk came
// to rest in its final double support (settled and capturable, within standing_time_max of
// standing; walker.hpp). Where the walk ended (it may have stepped elsewhere to recover) is not
// part of it.
struct SimulationSummary {
  bool finished = false;            ///< the last phase was completed
  bool fell = false;                ///< |xi_err| exceeded fall_dcm_error
  bool push_complete = true;        ///< every push was applied in full before the walk ended
  bool came_to_rest = false;        ///< the walk ended at rest (see walker.hpp)
  bool recovered() const { return finished && !fell && push_complete && came_to_rest; }
  double standing_time = 0.0;       ///< extension of the final double support [s]
  Vec2 final_dcm_error = Vec2::Zero();  ///< xi_err on the last tick [m]
  Vec2 planned_impulse = Vec2::Zero();  ///< impulse of the whole push as the loop applies it [N s]
  double fall_time = -1.0;          ///< [s], -1 if no fall
  double end_time = 0.0;            ///< time of the last simulated tick [s]
  double max_dcm_error = 0.0;       ///< max |xi_err| [m]
  long ticks = 0;
  long controller_calls = 0;
  long zmp_outside_ticks = 0;       ///< ticks with the ZMP outside the support region
  long cmp_outside_ticks = 0;       ///< ticks with the CMP outside the support region
  double first_cmp_outside_time = -1.0;
  long status_counts[kStatusCount] = {};  ///< per Status value
  Vec2 applied_impulse = Vec2::Zero();   ///< [N s]
  double push_start_time = -1.0;    ///< [s], -1 if no push started
  double max_solve_time_us = 0.0;
  std::vector<double> phase_start_times;  ///< actual start of every phase reached [s]
};

/// Continuous walking from a velocity command (velocity_footsteps.hpp): the walk starts from the
/// stance of GaitParameters (origin, robot pelvis width), steps of gait.step_duration and
/// gait.step_width, and keeps the footstep plan at least `lookahead` ahead of the walk (the
/// preview-control window, plus the controller's horizon, plus one step: the preview window never
/// reaches the end of the plan while walking) by appending steps online. At stop_time the steps
/// not begun are replaced by one step that puts the swing foot beside the support foot and the
/// walk comes to rest in its final double support. With double_support > 0 every step but the
/// first (the stop step too) follows an intermediate double support of that duration
/// (FootstepPlanData::double_support), and the lookahead counts it.
// | field          | unit | default | allowed range | meaning                                      |
// |----------------|------|---------|---------------|----------------------------------------------|
// | command        | -    | zero    | velocity_footsteps.hpp | vx [m/s], vy [m/s], yaw_rate [rad/s] |
// | stop_time      | s    | 10      | [0, 600]      | walk time of the stop command                |
// | double_support | s    | 0       | 0 or [0.05, 5] | double support before every step but the first (0: none) |
struct ContinuousWalk {
  VelocityCommand command;
  double stop_time = 10.0;
  double double_support = 0.0;
};

class WalkingSimulation {
 public:
  /// Throws std::invalid_argument with a message naming the field on invalid parameters.
  WalkingSimulation(const RobotParameters& robot, const GaitParameters& gait, std::vector<PushParameters> pushes,
                    const LoopSettings& settings, Controller& controller);
  /// A footstep plan given as data (footstep_plan.hpp); push steps index its steps.
  WalkingSimulation(const RobotParameters& robot, const FootstepPlanData& plan, std::vector<PushParameters> pushes,
                    const LoopSettings& settings, Controller& controller);

  /// Continuous walking (see ContinuousWalk); step-relative pushes index the generated steps.
  WalkingSimulation(const RobotParameters& robot, const GaitParameters& gait, const ContinuousWalk& walk,
                    std::vector<PushParameters> pushes, const LoopSettings& settings, Controller& controller);

  /// Runs the whole walk (resets first). Returns the summary.
  const SimulationSummary& run();

  const SignalLog& log() const { return log_; }
  const SimulationSummary& summary() const { return summary_; }
  const FootstepPlan& plan() const { return walker_.plan(); }
  const WalkerStats& walker_stats() const { return walker_.stats(); }
  const FootstepPlan& initial_plan() const { return walker_.initial_plan(); }
  const PreviewGains& preview_gains() const { return walker_.preview_gains(); }
  const PreviewGains& horizon_preview_gains() const { return walker_.horizon_preview_gains(); }
  /// Continuous walking: the smallest planned time ahead of the walk before the stop command [s]
  /// (of the last run; >= lookahead() means the preview window never ran empty). Else -1.
  double min_plan_ahead() const { return min_ahead_; }
  double lookahead() const { return lookahead_; }

 private:
  void reset();
  void write_log_row(const WalkerTargets& w, const Vec2& push);
  /// Continuous walking: the plan time ahead of the walk [s].
  double plan_ahead() const;
  /// Continuous walking: append steps to keep lookahead_, or stop at stop_time (once per tick).
  void extend_plan();

  bool validated_;  // first member: robot, gait, settings and pushes are checked in this order
  Walker walker_;
  Disturbance disturbance_;
  LipfmPlant plant_;
  SignalLog log_;
  SimulationSummary summary_;
  double fall_dcm_error_;
  bool continuous_ = false;
  ContinuousWalk walk_;
  double lookahead_ = 0.0;
  double min_ahead_ = -1.0;
  bool stopped_ = false;
  std::unique_ptr<VelocityFootstepGenerator> generator_;
};

}  // namespace dcmpc
