#pragma once
// The pattern/controller half of the walking loop, one call per tick, for any plant (the LIPFM
// of WalkingSimulation or a multibody robot). Per tick the caller:
//  1. begin_tick(): phase end (if t_s + tick/2 > T_step, or a touch_down() was reported: the
//     footholds of all later phases and the COM reference shift by the delta u applied on the
//     previous tick -- plus the measured landing's difference to the planned point when
//     set_landed_foothold() was given --, the swing foot lands, the next phase starts); returns false after the last phase (walk finished). The last phase
//     (final double support) is a standing phase: it ends at its nominal end only when the walk
//     is at rest (|xi_err| <= rest_dcm_error and xi within rest_dcm_error of the support region
//     spanned by both feet, i.e. capturable) and no push is acting (hold_standing), else it is
//     extended until then, by at most standing_time_max;
//  2. applies its disturbance for (phase(), time_in_phase()) and measures the DCM and the torso
//     (flywheel) angle and rate;
//  3. update(dcm, torso_angle, torso_velocity): COM/DCM reference from the 1 kHz preview
//     controller, DCM reference over the horizon, the controller (every control_period),
//     next foothold = nominal + delta u (delta u kept within ControllerInput::step_position_change_
//     min/max: robot.min_foot_distance), T_step = T_ref + delta T, the hip acceleration
//     (+ return PD, clamped to the torso limits), CMP = support foothold + p_c + J theta''/(m g),
//     swing-foot position; returns the targets of this tick and advances the tick clock.
// Plans: the walker follows a FootstepPlan (footstep_plan.hpp) given as data at construction
// (GaitParameters: the straight walk) with a fixed step capacity; replace_steps()/append_steps()
// change the steps not begun yet during the walk, without allocation.
// Turning: the controller works in the stance foot's axes (controllers/stance_frame.hpp): the
// input is rotated by the phase's heading psi (plan yaw), the support region is the rotated sole
// (double support: the box around both rotated soles in the mean heading's axes) and the
// commands are rotated back; the hip accelerations act in the body's (stance foot's) axes, so the
// CMP shift J theta''/(m g) is rotated by psi too. The swing foot turns from its lift-off heading
// to the landing heading (smoothstep in the swing's phase).
// Settings: LoopSettings (walking_loop.hpp; the fall check is the caller's). With
// LoopSettings::retimed_reference (loop_settings.hpp; default off) a touchdown that is not at the phase's
// nominal end tick re-anchors the reference to the phase's nominal continuation at its nominal end (the
// reference the walk would have had with delta T = 0, shifted by delta u), and a phase past its nominal
// end holds the reference CMP on its foothold.
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/dcm_reference.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/simulation/loop_settings.hpp"

#include <Eigen/Core>
#include <string>
#include <vector>

namespace dcmpc {

/// Everything a plant needs from the pattern and the controller at one tick (all at time t).
struct WalkerTargets {
  double time = 0.0;           ///< t [s]
  int phase = 0;               ///< phase index (0: initial double support)
  Support support = Support::kDouble;
  double time_in_phase = 0.0;   ///< t_s [s]
  double step_duration = 0.0;  ///< T_step of this phase incl. delta T [s]
  Vec2 dcm = Vec2::Zero();            ///< measured DCM (the input) [m]
  Vec2 dcm_error = Vec2::Zero();      ///< xi - xi_ref [m]
  Vec2 dcm_ref = Vec2::Zero();        ///< [m]
  Vec2 com_ref = Vec2::Zero();        ///< preview-control COM [m]
  Vec2 com_ref_velocity = Vec2::Zero();      ///< [m/s]
  Vec2 com_ref_acceleration = Vec2::Zero();  ///< [m/s^2]
  Vec2 support_foothold = Vec2::Zero();  ///< foothold of this phase (ZMP reference) [m]
  Vec2 zmp = Vec2::Zero();               ///< control ZMP = foothold + p_c [m]
  Vec2 cmp = Vec2::Zero();               ///< CMP with the applied hip acceleration [m]
  Vec2 hip_accel_cmd = Vec2::Zero();     ///< (roll, pitch) command + return PD [rad/s^2]
  Vec2 hip_accel = Vec2::Zero();         ///< (roll, pitch) after the torso clamp [rad/s^2]
  Vec2 next_foothold = Vec2::Zero();     ///< foothold of the next phase + applied delta u [m]
  Vec2 swing_target = Vec2::Zero();      ///< where the swing foot lands [m]
  Eigen::Vector3d left_foot = Eigen::Vector3d::Zero();   ///< [m]
  Eigen::Vector3d right_foot = Eigen::Vector3d::Zero();  ///< [m]
  Vec2 applied_step_change = Vec2::Zero();  ///< delta u applied this tick [m]
  double frame_yaw = 0.0;       ///< heading psi of the controller's axes (stance foot) [rad]
  double left_foot_yaw = 0.0;   ///< [rad]
  double right_foot_yaw = 0.0;  ///< [rad]
  bool zmp_outside = false;  ///< ZMP outside the support region
  bool cmp_outside = false;  ///< CMP outside the support region
  bool controller_called = false;
  double solve_time_us = 0.0;  ///< 0 when the controller was not called this tick
  ControllerOutput command;    ///< the controller output in effect
};

/// Counters of the walk so far.
struct WalkerStats {
  bool finished = false;
  bool came_to_rest = false;   ///< the walk ended at rest (not because the standing time ran out)
  double standing_time = 0.0;  ///< how long the final double support was extended [s]
  Vec2 final_dcm_error = Vec2::Zero();  ///< xi_err on the last tick [m]
  long controller_calls = 0;
  long status_counts[kStatusCount] = {};
  double max_solve_time_us = 0.0;
  /// The largest change [m] (max over both axes, in the stance foot's axes) the Walker's clamp of a
  /// controller's delta u to the loop's interval (the minimum foot distance) made. The NMPC's QP holds
  /// the interval exactly on a straight walk; on a turn it holds it on the landing foot's axes, so
  /// this is the error of that approximation (bounded by |sin phi| |delta u'_x| +
  /// (1 - cos phi) |delta u'_y|, phi the landing heading relative to the stance foot).
  double max_step_interval_correction = 0.0;
  std::vector<double> phase_start_times;  ///< actual start of every phase reached [s]
};

class Walker {
 public:
  /// Throws std::invalid_argument naming the field on invalid parameters.
  Walker(const RobotParameters& robot, const GaitParameters& gait, const LoopSettings& settings,
         Controller& controller);
  /// A plan given as data; step_capacity (>= its steps; 0: its steps) bounds replace/append.
  Walker(const RobotParameters& robot, const FootstepPlanData& plan, const LoopSettings& settings,
         Controller& controller, int step_capacity = 0);

  /// Replaces the steps first_step.. of the current plan by `count` new ones (first_step >= the
  /// next step to begin, i.e. >= phase(); the final double support must not have begun). Empty
  /// when done, else the reason naming the step and field; the plan is then unchanged. No
  /// allocation (within the capacity). reset() returns to the plan given at construction.
  std::string replace_steps(int first_step, const Footstep* steps, int count);
  std::string replace_steps(int first_step, const std::vector<Footstep>& steps) {
    return replace_steps(first_step, steps.data(), static_cast<int>(steps.size()));
  }
  /// Appends steps after the last one (see replace_steps).
  std::string append_steps(const Footstep* steps, int count) { return replace_steps(plan_.step_count(), steps, count); }
  std::string append_steps(const std::vector<Footstep>& steps) {
    return append_steps(steps.data(), static_cast<int>(steps.size()));
  }

  /// Back to t = 0, phase 0, the nominal plan; resets the controller.
  void reset();
  /// Step 1 of a tick (phase end). False when the walk is finished (nothing else to do).
  bool begin_tick();
  /// The caller's disturbance is still acting: the standing phase does not end yet (up to its limit).
  void hold_standing(bool acting) { hold_ = acting; }
  /// The walk is at rest on the last updated tick (final double support, see the header comment).
  bool at_rest() const { return at_rest_; }

  /// The landed foothold, measured. `foothold` [m, world]: where the swing foot of this single support
  /// actually is (a body's sole point that the walker's footholds stand for, e.g. from its joint
  /// encoders' kinematics); no default (without a call the foot lands on the planned point, the
  /// adapted swing target); range: finite and within kMaxLandingCorrection of the planned point. At
  /// this phase's end (the planned one or a touch_down()) the swing foot lands there instead of the
  /// planned point, and every later foothold and the COM reference shift by the applied delta u plus
  /// (foothold - planned point), as a delta u does: the next phase's support foothold, the controller's
  /// stance foot and the later footholds' anchor are where the foot landed. The last call before the
  /// phase end counts; every phase end clears it. Returns kOk, or kInvalidInput (not finite, too far
  /// from the planned point, or not in a single support before the final double support): then nothing
  /// changes. No allocation.
  Status set_landed_foothold(const Vec2& foothold) noexcept;
  /// Event-based touchdown: the swing foot's force sensor reports the landing. `min_share` [-]
  /// (default 0.5, range [0, 1]): the share of the adapted step duration T_step that must have passed.
  /// In a single support before the final double support, with time_in_phase >= min_share T_step, the
  /// phase ends at the next begin_tick(), not at the planned time: the step took the time it took
  /// (delta T = what happened), the swing foot lands on the planned point (or the measured one,
  /// set_landed_foothold()). Returns kOk, or kInvalidInput (min_share not in [0, 1] or not finite, not
  /// in such a single support, or too early): then nothing changes. Cleared at every phase end. No
  /// allocation.
  Status touch_down(double min_share = 0.5) noexcept;
  /// A touch_down() is pending (the phase ends at the next begin_tick()).
  bool touchdown_pending() const { return touchdown_requested_; }
  /// The largest |measured - planned| landing correction set_landed_foothold() accepts [m].
  static constexpr double kMaxLandingCorrection = 0.5;
  /// Steps 4-8 of a tick; then the tick clock advances. Call after begin_tick().
  const WalkerTargets& update(const Vec2& dcm, const Vec2& torso_angle, const Vec2& torso_velocity);

  double time() const { return static_cast<double>(k_) * settings_.tick; }
  long tick_index() const { return k_; }
  int phase() const { return phase_; }
  double time_in_phase() const { return time_in_phase_; }
  double step_duration() const { return step_duration_; }
  /// Tick budget of a walk: every phase may be lengthened by at most 1 s, plus 1 s and the
  /// standing time (of the current plan: it grows with appended steps).
  long max_ticks() const { return max_ticks_; }
  const WalkerTargets& targets() const { return targets_; }
  const WalkerStats& stats() const { return stats_; }
  const FootstepPlan& plan() const { return plan_; }
  const FootstepPlan& initial_plan() const { return initial_plan_; }
  const PreviewGains& preview_gains() const { return gains_tick_; }
  const PreviewGains& horizon_preview_gains() const { return reference_window_.gains(); }
  const RobotParameters& robot() const { return robot_; }
  const LoopSettings& settings() const { return settings_; }

 private:
  void support_region(Vec2& lo, Vec2& hi) const;
  /// The support region relative to the reference ZMP, in axes rotated by yaw (yaw 0: world).
  void support_region(double yaw, Vec2& lo, Vec2& hi) const;
  void update_max_ticks();
  /// The delta u interval of this tick in the controller's axes (RobotParameters::min_foot_distance).
  void step_change_interval(double yaw, Vec2& lo, Vec2& hi) const;
  /// retimed_reference: the phase's nominal continuation starts again from the reference as it is now.
  void restart_continuation();
  /// retimed_reference: up to `steps` preview steps of the continuation (none past the nominal end).
  void advance_continuation(long steps);

  RobotParameters robot_;
  LoopSettings settings_;
  Controller& controller_;
  FootstepPlan initial_plan_;
  FootstepPlan plan_;
  PreviewGains gains_tick_;
  DcmReferenceWindow reference_window_;
  long max_ticks_;
  int control_every_;
  Eigen::Matrix<double, Eigen::Dynamic, 2> zmp_window_;
  HorizonReference horizon_;
  HorizonReference horizon_local_;  // the horizon in the stance foot's axes
  ControllerInput in_;
  ControllerInput in_local_;
  WalkerTargets targets_;
  WalkerStats stats_;

  // Loop state
  long k_ = 0;
  CartTableState reference_;
  int phase_ = 0;
  double time_in_phase_ = 0.0;
  double step_duration_ = 0.0;
  ControllerOutput command_;
  Vec2 applied_step_change_ = Vec2::Zero();
  Vec2 previous_step_change_ = Vec2::Zero();
  double previous_step_time_change_ = 0.0;
  Eigen::Vector3d left_foot_, right_foot_;
  Eigen::Vector3d swing_start_;
  double left_yaw_ = 0.0, right_yaw_ = 0.0, swing_start_yaw_ = 0.0;
  Vec2 swing_target_ = Vec2::Zero();
  ControllerOutput last_output_;
  bool hold_ = false;
  bool at_rest_ = false;
  // retimed_reference: the phase's nominal continuation (the reference's own preview steps over the
  // phase's nominal duration), kept one preview step per tick ahead of the reference
  CartTableState continuation_;
  double continuation_tau_ = 0.0;   // [s] its time in the phase
  long continuation_steps_ = 0;     // preview steps of this phase it has taken
  long phase_steps_ = 0;            // preview steps of this phase the reference has taken
  bool continuation_done_ = false;  // continuation_ is the state at the phase's nominal end
  bool extended_ = false;           // this phase ran past its nominal end
  bool landed_set_ = false;          // set_landed_foothold() since the phase began
  Vec2 landed_ = Vec2::Zero();       // its foothold [m]
  bool touchdown_requested_ = false;  // touch_down() since the phase began
};

}  // namespace dcmpc
