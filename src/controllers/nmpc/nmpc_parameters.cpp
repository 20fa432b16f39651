#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"

#include <cmath>
#include <sstream>
#include <utility>

namespace dcmpc {

NmpcParameters NmpcParameters::reference_defaults() {
  NmpcParameters p;
  p.variant = NmpcVariant::kReference;
  p.horizon = 20;
  p.max_sqp_iterations = 101;
  p.sqp_tolerance = 1.0;
  p.warm_start = false;
  return p;
}

namespace {
bool ok(double v, double lo, double hi, bool lo_open = false) {
  return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
}
}  // namespace

std::string validate(const NmpcParameters& p) {
  std::ostringstream s;
  auto check = [&](const char* name, double v, double lo, double hi, bool lo_open, const char* unit) {
    if (!s.str().empty() || ok(v, lo, hi, lo_open)) return;
    s << "controller." << name << ": must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] " << unit
      << ", got " << v;
  };
  if (p.horizon < 1 || p.horizon > 64) s << "controller.horizon: must be in [1, 64], got " << p.horizon;
  check("stage_time", p.stage_time, 1e-3, 0.2, false, "s");
  const NmpcWeights& w = p.weights;
  for (int a = 0; a < 2; ++a) {
    check("weights.dcm_error", w.dcm_error[a], 0, 1e8, true, "");
    check("weights.zmp_offset", w.zmp_offset[a], 0, 1e8, true, "");
    check("weights.step_position", w.step_position[a], 0, 1e8, true, "");
    check("weights.dcm_offset", w.dcm_offset[a], 0, 1e8, true, "");
    check("weights.hip", w.hip[a], 0, 1e8, true, "");
    check("limits.zmp_offset_max", p.limits.zmp_offset_max[a], 0, 1, false, "m");
    check("limits.step_position_change_max", p.limits.step_position_change_max[a], 0, 2, false, "m");
    check("limits.hip_accel_max", p.limits.hip_accel_max[a], 0, 1000, false, "rad/s^2");
    check("limits.foot_speed_max", p.limits.foot_speed_max[a], 0, 100, false, "m/s");
    check("cmp_per_hip_accel", p.cmp_per_hip_accel[a], 0, 1, false, "m s^2/rad");
  }
  check("weights.step_time", w.step_time, 0, 1e8, true, "");
  check("limits.step_time_change_min", p.limits.step_time_change_min, -5, 0, false, "s");
  check("limits.step_time_change_max", p.limits.step_time_change_max, 0, 5, false, "s");
  if (s.str().empty() && (p.max_sqp_iterations < 1 || p.max_sqp_iterations > 200))
    s << "controller.max_sqp_iterations: must be in [1, 200], got " << p.max_sqp_iterations;
  check("sqp_tolerance", p.sqp_tolerance, 0, 10, true, "");
  if (s.str().empty() && (p.max_qp_iterations < 1 || p.max_qp_iterations > 100000))
    s << "controller.max_qp_iterations: must be in [1, 100000], got " << p.max_qp_iterations;
  check("qp_tolerance", p.qp_tolerance, 0, 1e-2, true, "");
  if (s.str().empty() && (p.qp_fallback_iterations < 0 || p.qp_fallback_iterations > 100))
    s << "controller.qp_fallback_iterations: must be in [0, 100], got " << p.qp_fallback_iterations;
  check("time_budget", p.time_budget, 0, 1, false, "s");
  check("omega", p.omega, 0, 100, true, "1/s");
  check("return_kp", p.return_kp, 0, 1e4, false, "1/s^2");
  check("return_kd", p.return_kd, 0, 1e3, false, "1/s");
  check("terminal_capture_weight", p.terminal_capture_weight, 0, 1e8, true, "1/m^2");
  if (s.str().empty() && (p.terminal_capture_steps < 0 || p.terminal_capture_steps > 100))
    s << "controller.terminal_capture_steps: must be in [0, 100], got " << p.terminal_capture_steps;
  if (s.str().empty() && (p.terminal_capture_stages < 1 || p.terminal_capture_stages > 64))
    s << "controller.terminal_capture_stages: must be in [1, 64], got " << p.terminal_capture_stages;
  if (s.str().empty() && (p.lookahead_steps < 0 || p.lookahead_steps > kMaxLookaheadSteps))
    s << "controller.lookahead_steps: must be in [0, " << kMaxLookaheadSteps << "], got " << p.lookahead_steps;
  if (s.str().empty() && p.lookahead_steps > 0 && p.variant != NmpcVariant::kConsistent)
    s << "controller.lookahead_steps: must be 0 with variant \"reference\" (the multi-step lookahead is an option of "
         "the consistent variant), got " << p.lookahead_steps;
  const std::pair<const char*, bool> needs_lookahead[] = {{"lookahead_slack_at_end", p.lookahead_slack_at_end},
                                                          {"lookahead_slack_normalised", p.lookahead_slack_normalised},
                                                          {"lookahead_capture", p.lookahead_capture}};
  for (const auto& [name, on] : needs_lookahead)
    if (s.str().empty() && on && p.lookahead_steps == 0)
      s << "controller." << name << ": needs lookahead_steps in [1, " << kMaxLookaheadSteps
        << "] (an option of the multi-step lookahead), got lookahead_steps = 0";
  if (s.str().empty() && (p.disturbance_stages < 0 || p.disturbance_stages > 64))
    s << "controller.disturbance_stages: must be in [0, 64], got " << p.disturbance_stages;
  if (s.str().empty() && !(p.disturbance_filter_time >= 0.0 && p.disturbance_filter_time <= 1.0))
    s << "controller.disturbance_filter_time: must be in [0, 1] s, got " << p.disturbance_filter_time;
  if (s.str().empty() && (p.adapted_offset < 0 || p.adapted_offset > 2))
    s << "controller.adapted_offset: must be in [0, 2] (0 = off, 1 = nominal stride, 2 = nominal speed), got "
      << p.adapted_offset;
  if (s.str().empty() && p.adapted_offset != 0 && p.lookahead_steps != 0)
    s << "controller.adapted_offset: needs lookahead_steps = 0 (the lookahead's chain starts from the stage's "
         "own delta b), got lookahead_steps = " << p.lookahead_steps;
  if (s.str().empty() && p.adapted_offset != 0 && p.variant != NmpcVariant::kConsistent)
    s << "controller.adapted_offset: must be 0 with variant \"reference\" (an option of the consistent variant), got "
      << p.adapted_offset;
  return s.str();
}

}  // namespace dcmpc
