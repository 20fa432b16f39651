#include "dcmpc/simulation/loop_settings.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace dcmpc {

std::string validate(const LoopSettings& s) {
  std::ostringstream m;
  if (!(s.tick >= 1e-4 && s.tick <= 0.01)) m << "simulation.tick: must be in [0.0001, 0.01] s, got " << s.tick;
  else if (!(s.control_period >= s.tick - 1e-12 && s.control_period <= 0.05))
    m << "simulation.control_period: must be in [tick, 0.05] s, got " << s.control_period;
  else if (std::abs(s.control_period / s.tick - std::round(s.control_period / s.tick)) > 1e-6)
    m << "simulation.control_period: must be a whole multiple of tick (" << s.tick << " s), got " << s.control_period;
  else if (!(s.horizon_stage_time >= 1e-3 && s.horizon_stage_time <= 0.2))
    m << "simulation.horizon_stage_time: must be in [0.001, 0.2] s, got " << s.horizon_stage_time;
  else if (!(s.horizon_stage_time <= 0.1))
    m << "simulation.horizon_stage_time: must be in [0.001, 0.1] s, got " << s.horizon_stage_time;
  else if (!(s.preview_time >= std::max(s.tick, s.horizon_stage_time) && s.preview_time <= 10.0))
    m << "simulation.preview_time: must be in [max(tick, horizon_stage_time), 10] s, got " << s.preview_time;
  else if (!(s.preview_error_weight > 0.0 && s.preview_error_weight <= 1e6))
    m << "simulation.preview_error_weight: must be in (0, 1e6], got " << s.preview_error_weight;
  else if (!(s.preview_jerk_weight > 0.0 && s.preview_jerk_weight <= 1e6))
    m << "simulation.preview_jerk_weight: must be in (0, 1e6], got " << s.preview_jerk_weight;
  else if (!(s.integrator_scale == -1.0 || (s.integrator_scale >= 0.0 && s.integrator_scale <= 1.0)))
    m << "simulation.integrator_scale: must be -1 (automatic) or in [0, 1], got " << s.integrator_scale;
  else if (!(s.fall_dcm_error > 0.0 && s.fall_dcm_error <= 100.0))
    m << "simulation.fall_dcm_error: must be in (0, 100] m, got " << s.fall_dcm_error;
  else if (!(s.standing_time_max >= 0.0 && s.standing_time_max <= 10.0))
    m << "simulation.standing_time_max: must be in [0, 10] s, got " << s.standing_time_max;
  else if (!(s.rest_dcm_error >= 1e-4 && s.rest_dcm_error <= 0.1))
    m << "simulation.rest_dcm_error: must be in [0.0001, 0.1] m, got " << s.rest_dcm_error;
  return m.str();
}

}  // namespace dcmpc
