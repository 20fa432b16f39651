#pragma once
// The controller boundary of a turning walk: every controller (none, ankle, baseline, nmpc) works
// in the axes of the stance foot, so that a walk in any heading looks to it like a walk along +x.
// With the stance heading psi and R = [[cos psi, -sin psi], [sin psi, cos psi]]:
//   positions and vectors of the input are mapped p' = R^T p (a rotation about the world origin,
//   which the translation-invariant controllers do not see), the support region
//   zmp_offset_min/max is given in these axes by the caller (the rotated sole), and the commands
//   are rotated back: p_c = R p_c', delta u = R delta u', delta b = R delta b'; the delta u interval
//   step_position_change_min/max is, like the support region, given in these axes by the caller; the
//   swing foot's landing heading becomes swing_yaw' = swing_yaw - psi. Body-frame
//   quantities (torso roll/pitch, hip accelerations and their bounds) and times are unchanged.
// psi = 0 is the identity (the input is copied unchanged). No allocation (the rotated horizon is
// written into a caller-owned HorizonReference).
#include "dcmpc/controllers/controller.hpp"

namespace dcmpc {

/// v in axes rotated by yaw: R(yaw)^T v.
Vec2 to_yawed_axes(const Vec2& v, double yaw) noexcept;
/// v back from axes rotated by yaw: R(yaw) v.
Vec2 from_yawed_axes(const Vec2& v, double yaw) noexcept;

/// local = world expressed in axes rotated by yaw (see above); local.horizon points to
/// local_horizon (filled from world.horizon) or is null when world.horizon is. The support region
/// is copied unchanged (the caller gives it in the rotated axes).
void input_in_yawed_axes(const ControllerInput& world, double yaw, ControllerInput& local,
                         HorizonReference& local_horizon) noexcept;
/// Rotates the command's world-frame vectors back from axes rotated by yaw, in place.
void output_from_yawed_axes(double yaw, ControllerOutput& out) noexcept;

}  // namespace dcmpc
