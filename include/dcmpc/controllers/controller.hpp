#pragma once
// The controller interface every push-recovery controller implements (none, ankle, nmpc,
// baseline). Plain input/output structs; all memory is sized at construction; compute() is
// noexcept, never allocates, and always returns a finite command inside the limits it was given.
//
// Axis conventions: x forward, y left. Hip (body angular) accelerations are ordered
// (roll, pitch): roll moves the CMP in y, pitch moves it in x.
#include "dcmpc/model/vec2.hpp"
#include "dcmpc/pattern/dcm_reference.hpp"

#include <cstddef>
#include <string>

namespace dcmpc {

/// Status of one controller call.
enum class Status : int {
  kOk = 0,             ///< converged / solved
  kIterationCap = 1,   ///< SQP or QP iteration cap reached; the command is the last feasible iterate
                       ///< (NMPC: expected on a cold start -- first call, reset(), phase change --
                       ///< with a DCM error, where the SQP needs more than max_sqp_iterations from
                       ///< the zero plan; NmpcController::last_step() tells how far from converged)
  kQpFailure = 2,      ///< the QP failed; a safe fallback command was returned
  kInvalidInput = 3,   ///< NaN/inf or out-of-range input; a safe fallback command was returned
  kTimeBudgetExceeded = 4,  ///< the wall-clock budget (NmpcParameters::time_budget) was spent
                            ///< before the SQP converged; the command is the last feasible
                            ///< iterate (bounded, finite; stage 0 projected onto its bounds)
};
/// Number of Status values (they are 0 .. kStatusCount - 1; size of per-status counters).
constexpr int kStatusCount = 5;
const char* to_string(Status s);

/// Everything a controller may read in one tick.
struct ControllerInput {
  double time = 0.0;                 ///< time since the walk started [s]
  int phase = 0;                     ///< current gait phase (see footstep_plan.hpp)
  int phase_count = 0;               ///< number of phases of the walk
  bool double_support = true;        ///< the current phase is a double-support phase
  bool step_adjustable = false;      ///< the next foothold may still be moved (single support,
                                     ///< not the final phase); the loop ignores delta u otherwise
  double time_in_phase = 0.0;        ///< t_s, time since the current phase began [s]
  double step_duration_ref = 0.7;    ///< nominal duration of the current phase T_ref [s]
  Vec2 dcm_error = Vec2::Zero();     ///< xi_err = xi - xi_ref [m]
  Vec2 dcm = Vec2::Zero();           ///< measured DCM xi [m, world]
  Vec2 dcm_ref = Vec2::Zero();       ///< reference DCM now [m, world]
  Vec2 support_foot = Vec2::Zero();  ///< reference ZMP of the current phase (support foot) [m, world]
  Vec2 next_foothold = Vec2::Zero(); ///< nominal next foothold (before this step's adaptation) [m, world]
  Vec2 zmp_offset_min = Vec2::Zero();///< support region relative to support_foot [m] (lower corner)
  Vec2 zmp_offset_max = Vec2::Zero();///< support region relative to support_foot [m] (upper corner)
  Vec2 torso_angle = Vec2::Zero();   ///< (roll, pitch) [rad]
  Vec2 torso_velocity = Vec2::Zero();///< (roll, pitch) [rad/s]
  /// The robot's limit on the torso's total angular acceleration this tick (roll, pitch)
  /// [rad/s^2], |value| <= 1e7, min <= max: what it can execute given its angle, rate and
  /// acceleration limits over one tick (e.g. torso_accel_interval() in model/torso.hpp). The
  /// return-to-upright PD the loop adds to the hip command (-return_kp theta - return_kd theta',
  /// the controller's NmpcParameters/BaselineParameters return_kp/kd) is handled inside the
  /// controller: its hip command stays in this interval minus that term
  /// (hip_command_interval()). Default +-1e7: no limit.
  Vec2 torso_accel_min = Vec2::Constant(-1e7);
  Vec2 torso_accel_max = Vec2::Constant(1e7);
  /// Compatible path of the interface before torso_accel_min/max: an interval on the hip command
  /// itself (roll, pitch) [rad/s^2], |value| <= 1e7, min <= max -- "the limits minus the loop's
  /// return PD" computed by the caller. Intersected with the torso interval minus the return
  /// PD (hip_command_interval()). Default +-1e7: none. New code sets torso_accel_min/max.
  Vec2 hip_accel_min = Vec2::Constant(-1e7);
  Vec2 hip_accel_max = Vec2::Constant(1e7);
  Vec2 previous_step_position_change = Vec2::Zero();  ///< delta u applied on the previous tick [m]
  double previous_step_time_change = 0.0;             ///< delta T applied on the previous tick [s]
  /// The delta u interval the loop allows for the next foothold (besides the controller's own
  /// step range and foot speed), in the controller's axes (the stance foot's in a turning walk, like
  /// zmp_offset_min/max) [m]; default -10 / +10 m (no limit);
  /// min in [-10, 0] m, max in [0, 10] m (the nominal foothold, delta u = 0, is always allowed). The Walker narrows it in y
  /// so that the landing foot stays RobotParameters::min_foot_distance from the stance foot on
  /// the swing side (the legs do not cross). Only the current step's delta u is bounded by it.
  Vec2 step_position_change_min = Vec2::Constant(-10.0);
  Vec2 step_position_change_max = Vec2::Constant(10.0);
  double swing_yaw = 0.0;  ///< heading of the swing foot's landing (the next foothold's yaw) in the axes
                           ///< of this input [rad], [-1e3, 1e3]; the NMPC's delta u box lies in the
                           ///< landing foot's axes (0 on a straight walk: the input's axes)
  double control_period = 0.001;     ///< time until the next controller call [s]
  const HorizonReference* horizon = nullptr;  ///< reference over the horizon (may be null)
};

/// Everything a controller commands in one tick.
struct ControllerOutput {
  Vec2 zmp_offset = Vec2::Zero();            ///< control ZMP p_c relative to the support foot [m]
  Vec2 hip_acceleration = Vec2::Zero();      ///< body angular acceleration (roll, pitch) [rad/s^2]
  Vec2 step_position_change = Vec2::Zero();  ///< delta u of the next foothold [m]
  double step_time_change = 0.0;             ///< delta T of the current step [s]
  Vec2 dcm_offset_change = Vec2::Zero();     ///< delta b (slack, not applied) [m]
  Status status = Status::kOk;
  int sqp_iterations = 0;
  int qp_iterations = 0;
  int qp_iterations_max = 0;  ///< the most QP iterations of one sub-QP in this call (nmpc) [-]
  int qp_capped = 0;          ///< sub-QPs of this call stopped by their iteration budget
                              ///< (max_qp_iterations; their last feasible iterate is used) [-]
  int qp_fallback = 0;        ///< sub-QPs of this call that reached max_qp_iterations and were
                              ///< finished by the fallback (nmpc, riccati; docs/solver.md): those
                              ///< verified optimal are not in qp_capped, the others are [-]
  // Internal signals a controller may report (logged as-is; zero where a controller has none):
  Vec2 unsaturated_zmp_offset = Vec2::Zero();  ///< the ankle law's p_c before saturation (ankle;
                                               ///< baseline stage 1) [m]
  double planned_step_duration = 0.0;  ///< T, the current step's total duration the controller
                                       ///< planned with (baseline) [s]
  double step_time_factor = 0.0;       ///< tau = e^{omega T} of that plan (baseline) [-]
};

/// Which rule of the input contract (docs/input-contract.md) an input broke.
enum class InputRule : int {
  kNone = 0,   ///< the input is valid
  kRange,      ///< value outside the closed interval [lo, hi]
  kOpenRange,  ///< value outside the half-open interval (lo, hi]
  kOrder,      ///< an interval's lower end above its upper end: value = the lower end, hi = `other`
  kMissing,    ///< a required reference is null (the NMPC's horizon); lo = the stages needed
  kMismatch,   ///< value must equal lo, the controller's own setting named by `other`
};

/// What validate() found: the first rule an input breaks, or ok(). Plain data (static strings),
/// so that the real-time path can fill it without allocating; message()/format() explain it.
struct InputCheck {
  InputRule rule = InputRule::kNone;
  const char* field = "";  ///< the field, e.g. "dcm_error.x", "torso_angle.pitch", "horizon.dcm.y"
  int stage = -1;          ///< the horizon stage for the horizon's per-stage arrays, else -1
  const char* unit = "";   ///< the field's unit ("m", "s", "rad/s^2", "" for counts)
  double value = 0.0;      ///< the value given
  double lo = 0.0;         ///< the allowed range (kRange, kOpenRange), the required value (kMismatch)
  double hi = 0.0;
  const char* other = "";  ///< kOrder: the upper end's field; kMismatch: the setting compared with

  bool ok() const noexcept { return rule == InputRule::kNone; }
  explicit operator bool() const noexcept { return ok(); }
  /// Writes the one-line explanation ("dcm_error.x: must be in [-100, 100] m, got nan";
  /// "" when ok) into buf, truncated to size - 1 characters; no allocation. Returns the length
  /// of the full message (as snprintf).
  int format(char* buf, std::size_t size) const noexcept;
  /// The same line as a string (allocates: for set-up code, logs and the Python binding).
  std::string message() const;
};

class Controller {
 public:
  virtual ~Controller() = default;
  /// Short name used in logs and summaries ("none", "ankle", ...).
  virtual const char* name() const noexcept = 0;
  /// Forget all internal state (warm starts, previous plans).
  virtual void reset() noexcept {}
  /// Horizon length the controller wants in ControllerInput::horizon (0 = none needed).
  virtual int horizon_length() const noexcept { return 0; }
  /// One control tick. Never allocates, never throws, always writes a finite, bounded command.
  /// An input for which validate_input() is not ok() gives Status::kInvalidInput.
  virtual Status compute(const ControllerInput& in, ControllerOutput& out) noexcept = 0;
  /// The input contract of this controller: dcmpc::validate(in) plus what the controller itself
  /// needs (the NMPC: a horizon of at least H stages sampled at its stage_time). Never allocates.
  virtual InputCheck validate_input(const ControllerInput& in) const noexcept;
  /// The interval of this controller's hip command this tick [rad/s^2] (roll, pitch):
  /// hip_command_interval(in, return_kp, return_kd) with the controller's own return PD gains
  /// (default: none, 0 and 0). For a valid input. Never allocates.
  virtual void hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept;
};

/// The hip-command interval [lo, hi] (roll, pitch) [rad/s^2] of a tick for a controller whose
/// command the loop adds the return PD to: the robot's torso interval minus that term,
///   [torso_accel_min - pd, torso_accel_max - pd],  pd = -return_kp torso_angle - return_kd torso_velocity
/// (return_kp [1/s^2], return_kd [1/s]), intersected with the compatible hip_accel_min/max; where
/// the two do not overlap, the torso's interval (the robot's limit) is kept. Never allocates.
void hip_command_interval(const ControllerInput& in, double return_kp, double return_kd, Vec2& lo, Vec2& hi) noexcept;

/// The ranges input_is_valid() accepts (docs/input-contract.md). They are wide: their purpose is
/// to reject garbage (corrupted measurements, unit mistakes) before it reaches a solver, not to
/// judge whether a state is recoverable.
namespace input_range {
constexpr double kMaxTime = 1e6;          ///< time [s]
constexpr double kMaxStepDuration = 10.0; ///< step_duration_ref, horizon step_duration: (0, 10] s
constexpr double kMaxTimeInStep = 20.0;   ///< time_in_phase, horizon time_in_phase: [0, 20] s
constexpr double kMaxPeriod = 1.0;        ///< control_period: (0, 1] s; horizon stage_time: (0, 1] s
constexpr double kMaxPosition = 1e7;      ///< |component| of a world position [m]
constexpr double kMaxDcmError = 100.0;    ///< |component| of dcm_error [m]
constexpr double kMaxRegion = 10.0;       ///< |component| of zmp_offset_min/max [m]
constexpr double kMaxAngle = 3.141592653589793;  ///< |torso_angle| [rad]
constexpr double kMaxRate = 1e3;          ///< |torso_velocity| [rad/s]
constexpr double kMaxAccel = 1e7;         ///< |torso_accel_min/max|, |hip_accel_min/max| [rad/s^2]
constexpr double kMaxStepChange = 10.0;   ///< |previous_step_position_change| [m]
constexpr double kMaxTimeChange = 10.0;   ///< |previous_step_time_change| [s]
constexpr double kMaxYaw = 1e3;           ///< |swing_yaw| [rad]
}  // namespace input_range

/// The controller-independent input contract: the first field (in declaration order, then the
/// horizon) that is not finite and inside input_range, an interval whose min > max, or a phase
/// outside [0, phase_count). ok() when none. Never allocates (the real-time path calls it).
InputCheck validate(const ControllerInput& in) noexcept;

/// validate(in).ok().
bool input_is_valid(const ControllerInput& in) noexcept;

}  // namespace dcmpc
