#pragma once
// The control loop of a pattern-based walker on the LIPFM plant (released code main.m,
// section 8.3 of the reference notes). One tick:
//  1. phase end: if t_s + tick/2 > T_step, the step ends: the footholds of all later phases and
//     the COM reference shift by the delta u applied on the previous tick (so xi_err drops by
//     delta u), the swing foot lands, the next phase starts (t_s = 0, T_step = nominal);
//  2. termination: fall if |xi_err| of the previous tick > fall_dcm_error, finish after the
//     last phase;
//  3. disturbance, applied before the measurement;
//  4. references: COM/DCM reference from the 1 kHz preview controller, DCM reference over the
//     horizon, xi_err = xi - xi_ref;
//  5. controller (every control_period);
//  6. apply: next foothold = nominal + delta u (live), T_step = T_ref + delta T;
//  7. torso: theta'' = hip command (+ return PD), clamped to the angle/velocity/accel limits;
//  8. CMP = support foothold + p_c + J theta''/(m g) with the applied theta'';
//  9. log (all channels at the tick's instant t); 10. exact LIPM step of the plant.
//
// | setting                          | unit | default | allowed range  | meaning                         |
// |----------------------------------|------|---------|----------------|---------------------------------|
// | tick                             | s    | 0.001   | [1e-4, 0.01]   | plant step and reference rate   |
// | control_period                   | s    | 0.001   | [tick, 0.05]   | controller rate (multiple of tick)|
// | horizon_stage_time               | s    | 0.025   | [1e-3, 0.1]    | Delta of the DCM-reference window|
// | preview_time                     | s    | 1.6     | [max(tick, stage), 10] | preview length (both predictors)|
// | preview_error_weight             | -    | 10      | (0, 1e6]       | Q_e                             |
// | preview_jerk_weight              | -    | 0.01    | (0, 1e6]       | R                               |
// | integrator_scale                 | -    | -1      | -1 or [0, 1]   | -1: tick/Delta (consistent); 1: released code |
// | carry_step_change_over_touchdown | -    | false   | bool           | true: delta u_prev not reset at touchdown (released code) |
// | torso_return_pd                  | -    | true    | bool           | add -kp theta - kd theta' to the hip command |
// | fall_dcm_error                   | m    | 1.0     | (0, 100]       | fall when |xi_err| exceeds it   |
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/dcm_reference.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/simulation/disturbance.hpp"
#include "dcmpc/simulation/plant.hpp"
#include "dcmpc/simulation/signal_log.hpp"

#include <memory>
#include <string>
#include <vector>

namespace dcmpc {

struct LoopSettings {
  double tick = 0.001;
  double control_period = 0.001;
  double horizon_stage_time = 0.025;
  double preview_time = 1.6;
  double preview_error_weight = 10.0;
  double preview_jerk_weight = 0.01;
  double integrator_scale = -1.0;
  bool carry_step_change_over_touchdown = false;
  bool torso_return_pd = true;
  double fall_dcm_error = 1.0;
};

std::string validate(const LoopSettings& s);

struct SimulationSummary {
  bool finished = false;            ///< the last phase was completed
  bool fell = false;                ///< |xi_err| exceeded fall_dcm_error
  bool recovered() const { return finished && !fell; }
  double fall_time = -1.0;          ///< [s], -1 if no fall
  double end_time = 0.0;            ///< time of the last simulated tick [s]
  double max_dcm_error = 0.0;       ///< max |xi_err| [m]
  long ticks = 0;
  long controller_calls = 0;
  long zmp_outside_ticks = 0;       ///< ticks with the ZMP outside the support region
  long cmp_outside_ticks = 0;       ///< ticks with the CMP outside the support region
  double first_cmp_outside_time = -1.0;
  long status_counts[4] = {0, 0, 0, 0};  ///< per Status value
  Vec2 applied_impulse = Vec2::Zero();   ///< [N s]
  double push_start_time = -1.0;    ///< [s], -1 if no push started
  double max_solve_time_us = 0.0;
  std::vector<double> phase_start_times;  ///< actual start of every phase reached [s]
};

class WalkingSimulation {
 public:
  /// Throws std::invalid_argument with a message naming the field on invalid parameters.
  WalkingSimulation(const RobotParameters& robot, const GaitParameters& gait, std::vector<PushParameters> pushes,
                    const LoopSettings& settings, Controller& controller);

  /// Runs the whole walk (resets first). Returns the summary.
  const SimulationSummary& run();

  const SignalLog& log() const { return log_; }
  const SimulationSummary& summary() const { return summary_; }
  const FootstepPlan& plan() const { return plan_; }
  const FootstepPlan& initial_plan() const { return initial_plan_; }
  const PreviewGains& preview_gains() const { return gains_tick_; }
  const PreviewGains& horizon_preview_gains() const { return reference_window_.gains(); }

 private:
  void reset();
  void write_log_row(double t, const Vec2& push, const Vec2& xi_err, const Vec2& xi, const Vec2& xi_ref,
                     const Vec2& com_ref, const Vec2& hip_cmd, const Vec2& hip_applied, const Vec2& cmp,
                     const Vec2& zmp, bool zmp_out, bool cmp_out, double solve_us);
  void support_region(Vec2& lo, Vec2& hi) const;

  RobotParameters robot_;
  GaitParameters gait_;
  LoopSettings settings_;
  Controller& controller_;
  FootstepPlan initial_plan_;
  FootstepPlan plan_;
  PreviewGains gains_tick_;
  DcmReferenceWindow reference_window_;
  Disturbance disturbance_;
  LipfmPlant plant_;
  SignalLog log_;
  SimulationSummary summary_;
  long max_ticks_;
  int control_every_;
  Eigen::Matrix<double, Eigen::Dynamic, 2> zmp_window_;
  HorizonReference horizon_;

  // Loop state
  CartTableState reference_;
  int phase_ = 0;
  double time_in_step_ = 0.0;
  double step_duration_ = 0.0;
  ControllerOutput command_;
  Vec2 applied_step_change_ = Vec2::Zero();
  Vec2 previous_step_change_ = Vec2::Zero();
  double previous_step_time_change_ = 0.0;
  Eigen::Vector3d left_foot_, right_foot_;
  Eigen::Vector3d swing_start_;
  Vec2 swing_target_ = Vec2::Zero();
  ControllerOutput last_output_;
  double last_solve_us_ = 0.0;
};

}  // namespace dcmpc
