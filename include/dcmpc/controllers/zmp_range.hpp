#pragma once
// The range of the control ZMP p_c (relative to the phase's reference ZMP) on this tick, shared by
// the NMPC, its fallback and the baseline:
//   double support: the support region (in.zmp_offset_min .. in.zmp_offset_max, the box spanned by
//                   both feet): the centre of pressure can be anywhere between the feet, also for a
//                   point foot (foot size 0);
//   single support: the foot limit +-foot_limit intersected with the support region; a region that
//                   misses the foot gives the foot's nearest edge (the foot limit always holds).
// foot_limit [m] >= 0 per axis; ankle_off: the range is {0} (the ankle-strategy ablation).
// A support region that is not a valid interval (non-finite, a component beyond
// input_range::kMaxRegion, min > max) is ignored.
#include "dcmpc/controllers/controller.hpp"

namespace dcmpc {

void control_zmp_range(const ControllerInput& in, const Vec2& foot_limit, bool ankle_off, Vec2& lo, Vec2& hi) noexcept;

}  // namespace dcmpc
