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
// | retimed_reference                | -    | false   | bool           | true: the reference stays consistent with a changed step time (below; false: the preview pattern as it is) |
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
//
// retimed_reference (Walker, walker.hpp): the reference a controller's step-time change delta T does not
// disturb. The NMPC's end-of-step relation (docs/formulation.md §3) takes the reference DCM of the next
// step to start at the nominal end of the current one, xi_ref(T) + delta u, whenever the foot lands
// (T + delta T), and the reference CMP of every phase to be its foothold. The preview pattern's window
// uses the nominal durations, so after a touchdown at T + delta T != T its next phase starts |delta T|
// early or late for the preview controller, which answers with a transient (reference CMP up to ~1 m
// from the foothold). With the option, at a touchdown that is not at the phase's nominal end tick
//     s(t_touchdown+) = s_cont(T) + delta u,     e(t_touchdown+) = e_cont(T)
// (s = (c, c', c'') per axis, e the preview integrator; s_cont, e_cont: the phase's nominal
// continuation, i.e. the same 1 kHz preview steps the reference takes, continued from the reference to
// the phase's nominal end T with the plan as it is; delta u: the pattern shift every touchdown applies,
// final_stance_over_feet's included). That is the reference the walk would have had with delta T = 0, so
// xi_ref(t+) = xi_ref,nominal(T) + delta u, as the relation assumes. A phase lengthened past its nominal
// end (delta T > 0; the NMPC's default step_time_change_max is 0) keeps its reference CMP on its
// foothold until the touchdown: the cart-table state follows the LIP, c'' = omega^2 (c - u) (closed form
// per tick), the integrator is held. With delta T = 0 at every touchdown the reference is bit for bit
// the one without the option. Cost: the continuation runs one preview step per tick ahead of the
// reference (at most two preview steps per tick, no allocation), so that at an early touchdown it is
// usually at T already; else (a touchdown earlier than twice the time since the phase start or since a
// replace_steps/append_steps whose new steps the phase's windows reach) the rest is computed at the
// touchdown: at most |delta T| / tick preview steps. replace_steps/append_steps cost nothing more.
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
  bool retimed_reference = false;
};

/// Empty if valid, else a message naming the field and its allowed range.
std::string validate(const LoopSettings& s);

}  // namespace dcmpc
