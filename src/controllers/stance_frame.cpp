#include "dcmpc/controllers/stance_frame.hpp"

#include <cmath>

namespace dcmpc {

Vec2 to_yawed_axes(const Vec2& v, double yaw) noexcept {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Vec2(c * v.x() + s * v.y(), -s * v.x() + c * v.y());
}

Vec2 from_yawed_axes(const Vec2& v, double yaw) noexcept {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Vec2(c * v.x() - s * v.y(), s * v.x() + c * v.y());
}

void input_in_yawed_axes(const ControllerInput& world, double yaw, ControllerInput& local,
                         HorizonReference& local_horizon) noexcept {
  local = world;
  if (yaw == 0.0) return;
  local.dcm_error = to_yawed_axes(world.dcm_error, yaw);
  local.dcm = to_yawed_axes(world.dcm, yaw);
  local.dcm_ref = to_yawed_axes(world.dcm_ref, yaw);
  local.support_foot = to_yawed_axes(world.support_foot, yaw);
  local.next_foothold = to_yawed_axes(world.next_foothold, yaw);
  local.previous_step_position_change = to_yawed_axes(world.previous_step_position_change, yaw);
  local.swing_yaw = world.swing_yaw - yaw;
  if (world.horizon != nullptr) {
    const HorizonReference& h = *world.horizon;
    local_horizon.length = h.length;
    local_horizon.stage_time = h.stage_time;
    const int n = h.length < 0 ? 0 : (h.length > kMaxHorizon ? kMaxHorizon : h.length);
    for (int j = 0; j < n; ++j) {
      const size_t i = static_cast<size_t>(j);
      local_horizon.dcm[i] = to_yawed_axes(h.dcm[i], yaw);
      local_horizon.foothold[i] = to_yawed_axes(h.foothold[i], yaw);
      local_horizon.phase[i] = h.phase[i];
      local_horizon.time_in_phase[i] = h.time_in_phase[i];
      local_horizon.step_duration[i] = h.step_duration[i];
      local_horizon.double_support[i] = h.double_support[i];
    }
    local_horizon.phase_table_length = h.phase_table_length;
    for (int k = 0; k < kMaxPhaseTable; ++k) {
      const size_t i = static_cast<size_t>(k);
      local_horizon.phase_foothold[i] = to_yawed_axes(h.phase_foothold[i], yaw);
      local_horizon.phase_duration[i] = h.phase_duration[i];
      local_horizon.phase_double_support[i] = h.phase_double_support[i];
    }
    local.horizon = &local_horizon;
  }
}

void output_from_yawed_axes(double yaw, ControllerOutput& out) noexcept {
  if (yaw == 0.0) return;
  out.zmp_offset = from_yawed_axes(out.zmp_offset, yaw);
  out.step_position_change = from_yawed_axes(out.step_position_change, yaw);
  out.dcm_offset_change = from_yawed_axes(out.dcm_offset_change, yaw);
  out.unsaturated_zmp_offset = from_yawed_axes(out.unsaturated_zmp_offset, yaw);
}

}  // namespace dcmpc
