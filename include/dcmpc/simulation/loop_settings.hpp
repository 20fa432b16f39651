#pragma once
// Settings of the 1 kHz walking loop (Walker and WalkingSimulation).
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
// | fall_dcm_error                   | m    | 1.0     | (0, 100]       | fall when |xi_err| exceeds it (WalkingSimulation) |
// | standing_time_max                | s    | 2.0     | [0, 10]        | the final double support is extended by up to this until the walk is at rest |
// | rest_dcm_error                   | m    | 0.005   | [1e-4, 0.1]    | at rest: |xi_err| <= it and xi within it of the final support region |
// | final_stance_over_feet           | -    | true    | bool           | the final double support's reference ZMP at the centre between the feet as placed (false: the plan's centre shifted by the last step's delta u) |
//
// The walk ends at the end of its final double support once it is at rest (the DCM settled and
// capturable: the ZMP can be put on it), else when the standing time is used up; a push still
// acting extends it too (walker.hpp). final_stance_over_feet: at the touchdown that begins the final
// double support the walker puts its reference ZMP (the foothold the preview COM and the DCM reference
// end over) at the centre between the feet where they landed. Without it that reference is the
// planned final centre shifted by every applied delta u, the last step's included, which puts it
// delta u / 2 of the last step away from the centre of the feet (after a large last step
// correction: near or beyond the last-landed foot, where a legged body may not reach). The COM
// reference moves with that foothold as a whole (it is all that is left of the plan). The NMPC's horizon
// still predicts the full delta u shift during the last step: the final double support then begins with
// delta u / 2 of the last step more DCM error than predicted.
#include <string>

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
  double standing_time_max = 2.0;
  double rest_dcm_error = 0.005;
  bool final_stance_over_feet = true;
};

/// Empty if valid, else a message naming the field and its allowed range.
std::string validate(const LoopSettings& s);

}  // namespace dcmpc
