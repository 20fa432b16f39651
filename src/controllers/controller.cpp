#include "dcmpc/controllers/controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace dcmpc {

const char* to_string(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kIterationCap: return "iteration_cap";
    case Status::kQpFailure: return "qp_failure";
    case Status::kInvalidInput: return "invalid_input";
    case Status::kTimeBudgetExceeded: return "time_budget_exceeded";
  }
  return "unknown";
}

namespace {

// The check that `field` (unit, stage) broke `rule` with value v and the allowed lo .. hi.
InputCheck broken(InputRule rule, const char* field, const char* unit, double v, double lo, double hi,
                  int stage) noexcept {
  InputCheck c;
  c.rule = rule;
  c.field = field;
  c.unit = unit;
  c.value = v;
  c.lo = lo;
  c.hi = hi;
  c.stage = stage;
  return c;
}

// Every comparison is written so that NaN fails it.
InputCheck range(const char* field, const char* unit, double v, double lo, double hi, int stage = -1) noexcept {
  if (v >= lo && v <= hi) return InputCheck{};
  return broken(InputRule::kRange, field, unit, v, lo, hi, stage);
}

InputCheck open_range(const char* field, const char* unit, double v, double lo, double hi, int stage = -1) noexcept {
  if (v > lo && v <= hi) return InputCheck{};
  return broken(InputRule::kOpenRange, field, unit, v, lo, hi, stage);
}

// Both components of a vector within [-m, m]; names[0], names[1] are the components' fields.
InputCheck range2(const char* const names[2], const char* unit, const Vec2& v, double m, int stage = -1) noexcept {
  for (int a = 0; a < 2; ++a) {
    const InputCheck c = range(names[a], unit, v[a], -m, m, stage);
    if (!c.ok()) return c;
  }
  return {};
}

InputCheck ordered(const char* const lo_names[2], const char* const hi_names[2], const char* unit, const Vec2& lo,
                   const Vec2& hi) noexcept {
  for (int a = 0; a < 2; ++a)
    if (lo[a] > hi[a]) {
      InputCheck c = broken(InputRule::kOrder, lo_names[a], unit, lo[a], 0.0, hi[a], -1);
      c.other = hi_names[a];
      return c;
    }
  return {};
}

#define DCMPC_XY(name) {name ".x", name ".y"}
#define DCMPC_RP(name) {name ".roll", name ".pitch"}
constexpr const char* kDcmError[2] = DCMPC_XY("dcm_error");
constexpr const char* kDcm[2] = DCMPC_XY("dcm");
constexpr const char* kDcmRef[2] = DCMPC_XY("dcm_ref");
constexpr const char* kSupportFoot[2] = DCMPC_XY("support_foot");
constexpr const char* kNextFoothold[2] = DCMPC_XY("next_foothold");
constexpr const char* kZmpMin[2] = DCMPC_XY("zmp_offset_min");
constexpr const char* kZmpMax[2] = DCMPC_XY("zmp_offset_max");
constexpr const char* kTorsoAngle[2] = DCMPC_RP("torso_angle");
constexpr const char* kTorsoVelocity[2] = DCMPC_RP("torso_velocity");
constexpr const char* kTorsoAccelMin[2] = DCMPC_RP("torso_accel_min");
constexpr const char* kTorsoAccelMax[2] = DCMPC_RP("torso_accel_max");
constexpr const char* kHipMin[2] = DCMPC_RP("hip_accel_min");
constexpr const char* kHipMax[2] = DCMPC_RP("hip_accel_max");
constexpr const char* kPrevStep[2] = DCMPC_XY("previous_step_position_change");
constexpr const char* kStepMin[2] = DCMPC_XY("step_position_change_min");
constexpr const char* kStepMax[2] = DCMPC_XY("step_position_change_max");
constexpr const char* kHorizonDcm[2] = DCMPC_XY("horizon.dcm");
constexpr const char* kHorizonFoothold[2] = DCMPC_XY("horizon.foothold");
constexpr const char* kPhaseFoothold[2] = DCMPC_XY("horizon.phase_foothold");
#undef DCMPC_XY
#undef DCMPC_RP

// The field's name with the stage index inserted after the array name: "horizon.dcm[3].x".
int field_name(const InputCheck& c, char* buf, std::size_t size) noexcept {
  if (c.stage < 0) return std::snprintf(buf, size, "%s", c.field);
  const char* dot = nullptr;  // the component suffix after "horizon.<array>"
  int dots = 0;
  for (const char* q = c.field; *q; ++q)
    if (*q == '.' && ++dots == 2) dot = q;
  if (!dot) return std::snprintf(buf, size, "%s[%d]", c.field, c.stage);
  return std::snprintf(buf, size, "%.*s[%d]%s", static_cast<int>(dot - c.field), c.field, c.stage, dot);
}

}  // namespace

InputCheck validate(const ControllerInput& in) noexcept {
  namespace r = input_range;
  InputCheck c;
  auto fail = [&c](const InputCheck& k) { return !(c = k).ok(); };
  if (fail(range("time", "s", in.time, -r::kMaxTime, r::kMaxTime))) return c;
  if (in.phase_count < 0) return range("phase_count", "", in.phase_count, 0.0, 2147483647.0);
  if (in.phase < 0 || (in.phase_count > 0 && in.phase >= in.phase_count))
    return range("phase", "", in.phase, 0.0, in.phase_count > 0 ? in.phase_count - 1.0 : 2147483647.0);
  if (fail(range("time_in_phase", "s", in.time_in_phase, 0.0, r::kMaxTimeInStep))) return c;
  if (fail(open_range("step_duration_ref", "s", in.step_duration_ref, 0.0, r::kMaxStepDuration))) return c;
  if (fail(range2(kDcmError, "m", in.dcm_error, r::kMaxDcmError))) return c;
  if (fail(range2(kDcm, "m", in.dcm, r::kMaxPosition))) return c;
  if (fail(range2(kDcmRef, "m", in.dcm_ref, r::kMaxPosition))) return c;
  if (fail(range2(kSupportFoot, "m", in.support_foot, r::kMaxPosition))) return c;
  if (fail(range2(kNextFoothold, "m", in.next_foothold, r::kMaxPosition))) return c;
  if (fail(range2(kZmpMin, "m", in.zmp_offset_min, r::kMaxRegion))) return c;
  if (fail(range2(kZmpMax, "m", in.zmp_offset_max, r::kMaxRegion))) return c;
  if (fail(ordered(kZmpMin, kZmpMax, "m", in.zmp_offset_min, in.zmp_offset_max))) return c;
  if (fail(range2(kTorsoAngle, "rad", in.torso_angle, r::kMaxAngle))) return c;
  if (fail(range2(kTorsoVelocity, "rad/s", in.torso_velocity, r::kMaxRate))) return c;
  if (fail(range2(kTorsoAccelMin, "rad/s^2", in.torso_accel_min, r::kMaxAccel))) return c;
  if (fail(range2(kTorsoAccelMax, "rad/s^2", in.torso_accel_max, r::kMaxAccel))) return c;
  if (fail(ordered(kTorsoAccelMin, kTorsoAccelMax, "rad/s^2", in.torso_accel_min, in.torso_accel_max))) return c;
  if (fail(range2(kHipMin, "rad/s^2", in.hip_accel_min, r::kMaxAccel))) return c;
  if (fail(range2(kHipMax, "rad/s^2", in.hip_accel_max, r::kMaxAccel))) return c;
  if (fail(ordered(kHipMin, kHipMax, "rad/s^2", in.hip_accel_min, in.hip_accel_max))) return c;
  if (fail(range2(kPrevStep, "m", in.previous_step_position_change, r::kMaxStepChange))) return c;
  if (fail(range("previous_step_time_change", "s", in.previous_step_time_change, -r::kMaxTimeChange, r::kMaxTimeChange)))
    return c;
  for (int a = 0; a < 2; ++a) {  // the nominal foothold (delta u = 0) is always allowed
    if (fail(range(kStepMin[a], "m", in.step_position_change_min[a], -r::kMaxStepChange, 0.0))) return c;
    if (fail(range(kStepMax[a], "m", in.step_position_change_max[a], 0.0, r::kMaxStepChange))) return c;
  }
  if (fail(range("swing_yaw", "rad", in.swing_yaw, -r::kMaxYaw, r::kMaxYaw))) return c;
  if (fail(open_range("control_period", "s", in.control_period, 0.0, r::kMaxPeriod))) return c;
  if (!in.horizon) return c;
  const HorizonReference& h = *in.horizon;
  if (fail(range("horizon.length", "", h.length, 0.0, kMaxHorizon))) return c;
  if (h.length > 0 && fail(open_range("horizon.stage_time", "s", h.stage_time, 0.0, r::kMaxPeriod))) return c;
  for (int j = 0; j < h.length; ++j) {
    const size_t i = static_cast<size_t>(j);
    if (fail(range2(kHorizonDcm, "m", h.dcm[i], r::kMaxPosition, j))) return c;
    if (fail(range2(kHorizonFoothold, "m", h.foothold[i], r::kMaxPosition, j))) return c;
    if (h.phase[i] < 0) return range("horizon.phase", "", h.phase[i], 0.0, 2147483647.0, j);
    if (fail(range("horizon.time_in_phase", "s", h.time_in_phase[i], 0.0, r::kMaxTimeInStep, j))) return c;
    if (fail(open_range("horizon.step_duration", "s", h.step_duration[i], 0.0, r::kMaxStepDuration, j))) return c;
  }
  if (fail(range("horizon.phase_table_length", "", h.phase_table_length, 0.0, kMaxPhaseTable))) return c;
  for (int k = 0; k < h.phase_table_length; ++k) {
    const size_t i = static_cast<size_t>(k);
    if (fail(range2(kPhaseFoothold, "m", h.phase_foothold[i], r::kMaxPosition, k))) return c;
    if (fail(open_range("horizon.phase_duration", "s", h.phase_duration[i], 0.0, r::kMaxStepDuration, k))) return c;
  }
  return c;
}

bool input_is_valid(const ControllerInput& in) noexcept { return validate(in).ok(); }

InputCheck Controller::validate_input(const ControllerInput& in) const noexcept { return dcmpc::validate(in); }

void Controller::hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept {
  hip_command_interval(in, 0.0, 0.0, lo, hi);
}

void hip_command_interval(const ControllerInput& in, double return_kp, double return_kd, Vec2& lo, Vec2& hi) noexcept {
  for (int a = 0; a < 2; ++a) {
    // the same operations as the loop's return PD (walker.cpp), so that a loop which used to pass
    // "limits minus PD" in hip_accel_min/max gets bit-identical bounds
    const double pd = -return_kp * in.torso_angle[a] - return_kd * in.torso_velocity[a];
    const double tlo = in.torso_accel_min[a] - pd, thi = in.torso_accel_max[a] - pd;
    const double l = std::max(tlo, in.hip_accel_min[a]), h = std::min(thi, in.hip_accel_max[a]);
    if (l <= h) {
      lo[a] = l;
      hi[a] = h;
    } else {  // no overlap (or NaN): the robot's limit
      lo[a] = tlo;
      hi[a] = thi;
    }
  }
}

int InputCheck::format(char* buf, std::size_t size) const noexcept {
  char name[96];
  field_name(*this, name, sizeof name);
  const char* sp = *unit ? " " : "";
  switch (rule) {
    case InputRule::kNone:
      return std::snprintf(buf, size, "%s", "");
    case InputRule::kRange:
      return std::snprintf(buf, size, "%s: must be in [%.12g, %.12g]%s%s, got %.12g", name, lo, hi, sp, unit, value);
    case InputRule::kOpenRange:
      return std::snprintf(buf, size, "%s: must be in (%.12g, %.12g]%s%s, got %.12g", name, lo, hi, sp, unit, value);
    case InputRule::kOrder:
      return std::snprintf(buf, size, "%s: must be <= %s = %.12g%s%s, got %.12g", name, other, hi, sp, unit, value);
    case InputRule::kMissing:
      return std::snprintf(buf, size, "%s: required (%.12g stages), got null", name, lo);
    case InputRule::kMismatch:
      return std::snprintf(buf, size, "%s: must equal %s = %.12g%s%s, got %.12g", name, other, lo, sp, unit, value);
  }
  return std::snprintf(buf, size, "%s: invalid", name);
}

std::string InputCheck::message() const {
  char buf[256];
  const int n = format(buf, sizeof buf);
  return std::string(buf, n > 0 ? std::min<std::size_t>(static_cast<std::size_t>(n), sizeof buf - 1) : 0);
}

}  // namespace dcmpc
