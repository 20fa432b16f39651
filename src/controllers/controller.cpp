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
  auto finite2 = [](const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); };
  if (!std::isfinite(in.time) || !std::isfinite(in.time_in_step) || in.time_in_step < 0.0) return false;
  if (!std::isfinite(in.step_duration_ref) || in.step_duration_ref <= 0.0) return false;
  if (!std::isfinite(in.tick) || in.tick <= 0.0) return false;
  if (!finite2(in.dcm_error) || !finite2(in.dcm) || !finite2(in.dcm_ref) || !finite2(in.support_foot) ||
      !finite2(in.next_foothold) || !finite2(in.zmp_offset_min) || !finite2(in.zmp_offset_max) ||
      !finite2(in.torso_angle) || !finite2(in.torso_velocity) || !finite2(in.hip_accel_min) ||
      !finite2(in.hip_accel_max) || !finite2(in.previous_step_position_change) ||
      !std::isfinite(in.previous_step_time_change))
    return false;
  if ((in.zmp_offset_min.array() > in.zmp_offset_max.array()).any()) return false;
  if ((in.hip_accel_min.array() > in.hip_accel_max.array()).any()) return false;
  if (in.phase < 0 || (in.phase_count > 0 && in.phase >= in.phase_count)) return false;
  if (in.horizon) {
    if (in.horizon->length < 0 || in.horizon->length > kMaxHorizon) return false;
    for (int j = 0; j < in.horizon->length; ++j)
      if (!finite2(in.horizon->dcm[static_cast<size_t>(j)]) || !finite2(in.horizon->foothold[static_cast<size_t>(j)]) ||
          !std::isfinite(in.horizon->time_in_phase[static_cast<size_t>(j)]) ||
          !std::isfinite(in.horizon->step_duration[static_cast<size_t>(j)]))
        return false;
  }
  return true;
}

}  // namespace dcmpc
