#pragma once
// Footstep plan and gait phases of the pattern-based walker (released code: zmpTotal.m,
// stepTimeTotal.m, checkStepEnd.m), built from a plan given as data: the initial stance and a
// list of footsteps (FootstepPlanData). The straight walk of GaitParameters is one generator of
// such a list (straight_walk()).
//
// Phases (0-based here; the released code counts from 1), for a plan of n footsteps without
// intermediate double support (the released walk: the support switches at touchdown):
//   phase 0            initial double support, reference ZMP at the walk's origin (the centre
//                      between the feet);
//   phase k+1          step k (k = 0 .. n-1): single support on the foot opposite steps[k].foot,
//                      which swings to steps[k].position in steps[k].duration; reference ZMP =
//                      the support foot;
//   phase n+1          final double support, reference ZMP at the centre between the feet.
// A step k >= 1 with a double-support time d > 0 (Footstep::double_support, default the plan's
// FootstepPlanData::double_support, default 0) gets a double-support phase of duration d before
// its single support: both feet stand (after step k-1 landed), reference ZMP at the centre
// between them, heading their mean. Every later phase index then moves by one: phase_of_step(k)
// maps a step to its single-support phase (k + 1 without intermediate double support),
// push_phase() maps a phase back to the step numbering pushes use. At touchdown the walker
// shifts the footholds of all later phases by the applied delta u, the double-support centre
// included (as the final double support's), which is what the NMPC's horizon predicts.
// Step 0 of the straight walk is the half step; "the 2nd step" of the paper (starts about 2.1 s
// into the default walk) is step 2 = phase 3. The yaw of a phase (yaw()) is its support foot's
// heading; in double support the mean heading of both feet.
//
// GaitParameters (the straight-walk generator):
// | parameter          | unit | default | allowed range | meaning                                  |
// |--------------------|------|---------|---------------|------------------------------------------|
// | number_of_steps    | -    | 8       | [2, 200]      | N, steps after the initial half step     |
// | step_length        | m    | 0.15    | [-1, 1]       | forward stride L (full steps)            |
// | step_width         | m    | 0.22    | (0, 1]        | lateral distance between footholds W     |
// | step_duration      | s    | 0.7     | [0.2, 5]      | nominal duration T of every phase        |
// | first_swing_left   | -    | true    | bool          | the first swing foot is the left foot    |
// | origin             | m    | (0, 0)  | finite        | world position of the walk's start centre|
// | pelvis_width       | m    | robot   | (0, 2]        | foot spacing at rest (from the robot)    |
//
// Footstep (one entry of FootstepPlanData::steps), checked by validate(FootstepPlanData):
// | field     | unit | allowed range                                                               |
// |-----------|------|-----------------------------------------------------------------------------|
// | foot      | -    | left/right, alternating (steps[k].foot != steps[k-1].foot)                  |
// | position  | m    | |x|, |y| <= 1e6; in the support foot's frame (the foot it steps from):      |
// |           |      | forward |dx| <= kMaxStepLength = 1 m, lateral to the swing foot's own side  |
// |           |      | 0 < dy <= kMaxStepWidth = 2 m (no crossing; pelvis_width range)              |
// | yaw       | rad  | finite; |yaw - support foot's yaw| <= kMaxStepYaw = pi/2 (wrapped)         |
// | duration  | s    | [0.2, 5] (gait.step_duration's range, which the controllers' limits assume) |
// | double_support | s | NaN (default: the plan's double_support), 0 (none) or [0.05, 5]; step 0:   |
// |           |      | NaN or 0 (it follows the initial double support)                            |
// FootstepPlanData: left/right_foot finite (|.| <= 1e6 m), left foot on the left of the right foot
// (in the right foot's frame, lateral gap in (0, 2] m), yaws finite,
// initial/final double support in [0.2, 5] s, double_support (the steps' default) 0 or [0.05, 5] s,
// 1 .. kMaxPlanSteps steps.
#include "dcmpc/model/vec2.hpp"

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

namespace dcmpc {

struct GaitParameters {
  int number_of_steps = 8;
  double step_length = 0.15;
  double step_width = 0.22;
  double step_duration = 0.7;
  bool first_swing_left = true;
  Vec2 origin{0.0, 0.0};
};

std::string validate(const GaitParameters& g);

enum class Support : int { kDouble = 0, kLeft = 1, kRight = 2 };
/// A foot (same values as the single-support Support of that foot).
enum class Foot : int { kLeft = 1, kRight = 2 };

constexpr int kMaxPlanSteps = 10000;   ///< footsteps of one plan (capacity limit)
constexpr double kMaxStepLength = 1.0; ///< |forward| distance from the support foot [m]
constexpr double kMinStepWidth = 0.0;  ///< lateral distance from the support foot, exclusive min [m]
constexpr double kMaxStepWidth = 2.0;  ///< lateral distance from the support foot, max [m] (pelvis_width range)
constexpr double kMaxStepYaw = 1.5707963267948966;  ///< |yaw change| over one step [rad]
constexpr double kMinPhaseDuration = 0.2;  ///< [s]
constexpr double kMaxPhaseDuration = 5.0;  ///< [s]
constexpr double kMinDoubleSupport = 0.05; ///< shortest intermediate double support (0: none) [s]

/// One footstep: the swing foot `foot` lands at `position` with heading `yaw` at the end of a
/// single-support phase of `duration`, which follows a double support of `double_support`.
struct Footstep {
  Foot foot = Foot::kLeft;
  Vec2 position = Vec2::Zero();  ///< [m, world]
  double yaw = 0.0;              ///< heading of the landed foot, from +x towards +y [rad]
  double duration = 0.7;         ///< single-support duration of this step [s], [0.2, 5]
  /// Both feet on the ground before this step lifts off [s]: NaN (default) = the plan's
  /// FootstepPlanData::double_support; 0 = none; else [kMinDoubleSupport, 5]. Step 0: NaN or 0.
  double double_support = std::nan("");
};

/// A footstep plan as data.
struct FootstepPlanData {
  Vec2 left_foot{0.0, 0.11};    ///< initial left foot [m, world]
  Vec2 right_foot{0.0, -0.11};  ///< initial right foot [m, world]
  double left_yaw = 0.0;        ///< [rad]
  double right_yaw = 0.0;       ///< [rad]
  double initial_double_support = 0.7;  ///< phase 0 duration [s]
  double final_double_support = 0.7;    ///< last phase's nominal duration [s] (then standing)
  /// Double support before each step k >= 1 that gives none of its own [s]: 0 (default: the
  /// support switches at touchdown, the released walk) or [kMinDoubleSupport, 5].
  double double_support = 0.0;
  /// The walk's frame origin and the initial double support's reference ZMP [m, world];
  /// non-finite (default): the midpoint of the initial feet.
  Vec2 origin{std::nan(""), std::nan("")};
  std::vector<Footstep> steps;
  Vec2 resolved_origin() const;
};

/// The straight walk of GaitParameters as a plan (the walk of the released code).
FootstepPlanData straight_walk(const GaitParameters& g, double pelvis_width);

/// Empty when valid, else one line naming the field ("gait.steps[3].duration: ...").
std::string validate(const FootstepPlanData& p);
/// Checks `count` steps that would follow feet at (left, right) with yaws, the first of them
/// named steps[first_index]. Empty when valid.
std::string validate_steps(const Footstep* steps, int count, int first_index, const Vec2& left, double left_yaw,
                           const Vec2& right, double right_yaw, Foot previous_swing, bool has_previous);

/// Heading midway between two headings [rad] (atan2 of the summed unit vectors).
double mean_yaw(double a, double b);
/// a - b wrapped into (-pi, pi] [rad].
double yaw_difference(double a, double b);

/// The phase table of a plan and the nominal phase durations. Memory is allocated at
/// construction only (capacity: max(steps, step_capacity) footsteps); shifting the footholds
/// (step adaptation) and replacing or appending steps within the capacity do not allocate.
class FootstepPlan {
 public:
  FootstepPlan(const GaitParameters& gait, double pelvis_width);
  /// Throws std::invalid_argument (validate()) on an invalid plan.
  explicit FootstepPlan(const FootstepPlanData& data, int step_capacity = 0);

  int phase_count() const { return phase_count_; }
  int step_count() const { return step_count_; }
  int step_capacity() const { return static_cast<int>(step_phase_.size()); }
  /// The single-support phase of step k (k + 1 without intermediate double support); k clamped
  /// to [0, step_count() - 1].
  int phase_of_step(int step) const;
  /// The first phase of step k: its double support if it has one, else its single support;
  /// step_count() gives the final double support.
  int first_phase_of_step(int step) const;
  /// The phase number pushes and logs count in (PushParameters::step + 1 = the step's single
  /// support): step k's single support -> k + 1, the initial double support -> 0, the final one ->
  /// step_count() + 1, an intermediate double support -> -1 (no push starts there).
  int push_phase(int phase) const;
  /// The double support before step k's single support [s] (0: none; step 0: the initial one).
  double double_support_before(int step) const;

  /// Reference ZMP of a phase: the support foot in single support, the centre in double support.
  const Vec2& foothold(int phase) const { return foothold_[static_cast<size_t>(clamp_phase(phase))]; }
  double duration(int phase) const { return duration_[static_cast<size_t>(clamp_phase(phase))]; }
  Support support(int phase) const { return support_[static_cast<size_t>(clamp_phase(phase))]; }
  /// Heading of the phase's support foot (double support: of both feet) [rad].
  double yaw(int phase) const { return yaw_[static_cast<size_t>(clamp_phase(phase))]; }
  /// Where the swing foot of single-support phase `phase` lands (nominal, after the shifts so far).
  Vec2 swing_target(int phase) const;
  /// Heading the swing foot of single-support phase `phase` lands with [rad].
  double swing_target_yaw(int phase) const { return landing_yaw_[static_cast<size_t>(clamp_phase(phase))]; }
  /// Nominal start time of a phase in an unadapted walk [s].
  double nominal_start_time(int phase) const;
  /// Total nominal duration of the walk [s].
  double nominal_total_time() const { return nominal_start_time(phase_count()); }

  /// Add delta to the footholds of all phases >= first_phase (touchdown pattern shift).
  void shift_from(int first_phase, const Vec2& delta);
  /// Put the reference ZMP of double-support phase `phase` at `centre` [m, world] (the centre between
  /// the feet as they were placed; LoopSettings::final_stance_over_feet). Ignored for a single-support phase.
  void set_double_support_centre(int phase, const Vec2& centre);
  /// Replace the steps first_step.. by `count` new ones (count >= 1; first_step <= step_count()
  /// appends). The feet before first_step stay where the plan (with its shifts) has them. Empty
  /// when done, else the reason (validation, capacity) and the plan is unchanged. No allocation.
  std::string replace_steps(int first_step, const Footstep* steps, int count);

  /// Positions of the left and right foot at rest before the walk starts.
  Vec2 initial_left_foot() const { return initial_left_; }
  Vec2 initial_right_foot() const { return initial_right_; }
  double initial_left_yaw() const { return initial_left_yaw_; }
  double initial_right_yaw() const { return initial_right_yaw_; }
  /// Where the swing foot of the last single-support phase lands.
  Vec2 final_swing_target() const { return swing_target(phase_count_ - 2); }
  /// The walk's frame origin (the initial reference ZMP) [m, world].
  const Vec2& origin() const { return origin_; }
  /// Feet after the first `steps` steps (with the shifts so far): positions and headings.
  void feet_after(int steps, Vec2& left, double& left_yaw, Vec2& right, double& right_yaw) const {
    feet_before(steps, left, left_yaw, right, right_yaw);
  }
  /// The foot of the last step (the other foot supports the last single-support phase).
  Foot last_swing_foot() const { return support(phase_count_ - 2) == Support::kLeft ? Foot::kRight : Foot::kLeft; }

 private:
  int clamp_phase(int phase) const;
  /// Feet after the first `first_step` steps (current shifts): positions, yaws, last swing.
  void feet_before(int first_step, Vec2& left, double& left_yaw, Vec2& right, double& right_yaw) const;
  void write_steps(int first_step, const Footstep* steps, int count, Vec2 left, double left_yaw, Vec2 right,
                   double right_yaw);
  int phase_count_ = 0;
  int step_count_ = 0;
  double final_double_support_ = 0.7;
  double default_double_support_ = 0.0;
  std::vector<int> step_phase_;  // per step: its single-support phase (capacity: the step capacity)
  std::vector<Vec2> foothold_;
  std::vector<double> duration_;
  std::vector<Support> support_;
  std::vector<double> yaw_;
  std::vector<double> landing_yaw_;
  std::vector<Vec2> landing_;  // single support: where its swing foot lands (shifted with the footholds)
  Vec2 initial_left_, initial_right_;
  double initial_left_yaw_ = 0.0, initial_right_yaw_ = 0.0;
  Vec2 origin_;
};

}  // namespace dcmpc
