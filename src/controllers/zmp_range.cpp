#include "dcmpc/controllers/zmp_range.hpp"

namespace dcmpc {

void control_zmp_range(const ControllerInput& in, const Vec2& foot_limit, bool ankle_off, Vec2& lo, Vec2& hi) noexcept {
  lo = hi = Vec2::Zero();
  if (ankle_off) return;
  // a valid region: finite, inside the contract's range (|component| <= kMaxRegion; an invalid
  // input's fallback also comes here, so the range is checked again), min <= max
  const double r = input_range::kMaxRegion;
  const bool region = in.zmp_offset_min.allFinite() && in.zmp_offset_max.allFinite() &&
                      (in.zmp_offset_min.cwiseAbs().array() <= r).all() &&
                      (in.zmp_offset_max.cwiseAbs().array() <= r).all() &&
                      (in.zmp_offset_min.array() <= in.zmp_offset_max.array()).all();
  if (region && in.double_support) {
    lo = in.zmp_offset_min;
    hi = in.zmp_offset_max;
    return;
  }
  lo = -foot_limit;
  hi = foot_limit;
  if (!region) return;
  lo = lo.cwiseMax(in.zmp_offset_min);
  hi = hi.cwiseMin(in.zmp_offset_max).cwiseMax(lo);
  lo = lo.cwiseMin(foot_limit);  // a region that misses the foot: the foot's nearest edge
  hi = hi.cwiseMin(foot_limit);
}

}  // namespace dcmpc
