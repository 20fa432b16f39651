#include "dcmpc/controllers/ankle.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dcmpc {

Vec2 ankle_zmp_offset(const AnkleParameters& p, const ControllerInput& in) noexcept {
  if (p.law == AnkleLaw::kProportional) return p.gain * in.dcm_error;
  const double remaining = std::max(in.step_duration_ref - in.time_in_phase, p.min_remaining_time);
  const double e = std::exp(p.omega * remaining);
  return in.dcm_error * (e / (e - 1.0));
}

AnkleController::AnkleController(const AnkleParameters& p) : p_(p) {
  if (!(p.gain >= 0.0 && p.gain <= 100.0)) throw std::invalid_argument("controller.gain: must be in [0, 100]");
  if (!(p.min_remaining_time >= 1e-3 && p.min_remaining_time <= 1.0))
    throw std::invalid_argument("controller.min_remaining_time: must be in [0.001, 1] s");
  if (!(p.omega > 0.0 && p.omega <= 100.0)) throw std::invalid_argument("controller.omega: must be in (0, 100] 1/s");
}

Status AnkleController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  out = ControllerOutput{};
  if (!validate_input(in).ok()) {
    out.status = Status::kInvalidInput;  // zero command: the plant CMP stays on the foothold
    return out.status;
  }
  const Vec2 raw = ankle_zmp_offset(p_, in);
  out.zmp_offset = raw.cwiseMax(in.zmp_offset_min).cwiseMin(in.zmp_offset_max);
  out.unsaturated_zmp_offset = raw;
  out.status = Status::kOk;
  return out.status;
}

}  // namespace dcmpc
