#include "dcmpc/controllers/controller.hpp"

#include <cmath>

namespace dcmpc {

const char* to_string(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kIterationCap: return "iteration_cap";
    case Status::kQpFailure: return "qp_failure";
    case Status::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

bool input_is_valid(const ControllerInput& in) noexcept {
  namespace r = input_range;
  // every comparison is written so that NaN fails it
  auto in2 = [](const Vec2& v, double m) { return std::abs(v.x()) <= m && std::abs(v.y()) <= m; };
  auto within = [](double v, double lo, double hi) { return v >= lo && v <= hi; };
  if (!within(in.time, -r::kMaxTime, r::kMaxTime) || !within(in.time_in_phase, 0.0, r::kMaxTimeInStep)) return false;
  if (!(in.step_duration_ref > 0.0 && in.step_duration_ref <= r::kMaxStepDuration)) return false;
  if (!(in.control_period > 0.0 && in.control_period <= r::kMaxPeriod)) return false;
  if (!in2(in.dcm, r::kMaxPosition) || !in2(in.dcm_ref, r::kMaxPosition) || !in2(in.support_foot, r::kMaxPosition) ||
      !in2(in.next_foothold, r::kMaxPosition) || !in2(in.dcm_error, r::kMaxDcmError) ||
      !in2(in.zmp_offset_min, r::kMaxRegion) || !in2(in.zmp_offset_max, r::kMaxRegion) ||
      !in2(in.torso_angle, r::kMaxAngle) || !in2(in.torso_velocity, r::kMaxRate) ||
      !in2(in.hip_accel_min, r::kMaxAccel) || !in2(in.hip_accel_max, r::kMaxAccel) ||
      !in2(in.previous_step_position_change, r::kMaxStepChange) ||
      !within(in.previous_step_time_change, -r::kMaxTimeChange, r::kMaxTimeChange))
    return false;
  if ((in.zmp_offset_min.array() > in.zmp_offset_max.array()).any()) return false;
  if ((in.hip_accel_min.array() > in.hip_accel_max.array()).any()) return false;
  if (in.phase < 0 || in.phase_count < 0 || (in.phase_count > 0 && in.phase >= in.phase_count)) return false;
  if (in.horizon) {
    const HorizonReference& h = *in.horizon;
    if (h.length < 0 || h.length > kMaxHorizon) return false;
    if (h.length > 0 && !(h.stage_time > 0.0 && h.stage_time <= r::kMaxPeriod)) return false;
    for (int j = 0; j < h.length; ++j) {
      const size_t i = static_cast<size_t>(j);
      if (!in2(h.dcm[i], r::kMaxPosition) || !in2(h.foothold[i], r::kMaxPosition) ||
          !within(h.time_in_phase[i], 0.0, r::kMaxTimeInStep) ||
          !(h.step_duration[i] > 0.0 && h.step_duration[i] <= r::kMaxStepDuration) || h.phase[i] < 0)
        return false;
    }
  }
  return true;
}

}  // namespace dcmpc
