#include "dcmpc/simulation/fault_injection.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace dcmpc {

namespace {
bool in_window(double t, double start, double duration) { return t >= start && t < start + duration; }

bool finite2(const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

// The safe command for this tick from a previous command: projected onto the input's intervals.
ControllerOutput safe_command(const ControllerInput& in, const Controller& inner, const ControllerOutput* previous) {
  ControllerOutput c;
  if (previous && finite2(previous->zmp_offset) && finite2(previous->hip_acceleration)) {
    c.zmp_offset = previous->zmp_offset;
    c.hip_acceleration = previous->hip_acceleration;
  }
  if (finite2(in.zmp_offset_min) && finite2(in.zmp_offset_max))
    c.zmp_offset = c.zmp_offset.cwiseMax(in.zmp_offset_min).cwiseMin(in.zmp_offset_max);
  if (finite2(in.torso_accel_min) && finite2(in.torso_accel_max) && finite2(in.hip_accel_min) &&
      finite2(in.hip_accel_max) && finite2(in.torso_angle) && finite2(in.torso_velocity)) {
    Vec2 lo, hi;  // the inner controller's hip command interval
    inner.hip_interval(in, lo, hi);
    c.hip_acceleration = c.hip_acceleration.cwiseMax(lo).cwiseMin(hi);
  }
  if (!finite2(c.zmp_offset)) c.zmp_offset.setZero();
  if (!finite2(c.hip_acceleration)) c.hip_acceleration.setZero();
  // stepping: keep what is applied (the loop ignores delta u when the step is not adjustable)
  if (in.step_adjustable && finite2(in.previous_step_position_change))
    c.step_position_change = in.previous_step_position_change;
  if (std::isfinite(in.previous_step_time_change)) c.step_time_change = in.previous_step_time_change;
  return c;
}

bool command_is_safe(const ControllerInput& in, const Controller& inner, const ControllerOutput& o) {
  const double tol = 1e-9;
  if (!finite2(o.zmp_offset) || !finite2(o.hip_acceleration) || !finite2(o.step_position_change) ||
      !std::isfinite(o.step_time_change) || !finite2(o.dcm_offset_change))
    return false;
  const int st = static_cast<int>(o.status);
  if (st < 0 || st >= kStatusCount) return false;
  if (!input_is_valid(in)) return true;  // no intervals to check against: finite is all we can ask
  Vec2 lo, hi;  // the inner controller's hip command interval
  inner.hip_interval(in, lo, hi);
  return (o.zmp_offset.array() >= in.zmp_offset_min.array() - tol).all() &&
         (o.zmp_offset.array() <= in.zmp_offset_max.array() + tol).all() &&
         (o.hip_acceleration.array() >= lo.array() - tol).all() &&
         (o.hip_acceleration.array() <= hi.array() + tol).all();
}

void window_check(std::ostringstream& m, const char* name, double start, double duration) {
  if (!m.str().empty()) return;
  if (!(start >= 0.0 && start <= 1e4)) m << "faults." << name << "_start: must be in [0, 1e4] s, got " << start;
  else if (!(duration >= 0.0 && duration <= 1e4))
    m << "faults." << name << "_duration: must be in [0, 1e4] s, got " << duration;
}
}  // namespace

std::string validate(const FaultSettings& f) {
  std::ostringstream m;
  const int mk = static_cast<int>(f.measurement), sk = static_cast<int>(f.solver);
  if (mk < 0 || mk > 4) m << "faults.measurement: unknown fault " << mk;
  else if (sk < 0 || sk > 3) m << "faults.solver: unknown fault " << sk;
  window_check(m, "measurement", f.measurement_start, f.measurement_duration);
  window_check(m, "noise", f.noise_start, f.noise_duration);
  window_check(m, "solver", f.solver_start, f.solver_duration);
  if (m.str().empty() && !(std::isfinite(f.out_of_range_value) && std::abs(f.out_of_range_value) > input_range::kMaxPosition))
    m << "faults.out_of_range_value: must be finite with |value| > " << input_range::kMaxPosition << " m, got "
      << f.out_of_range_value;
  for (int a = 0; a < 2 && m.str().empty(); ++a) {
    if (!(f.noise_std[a] >= 0.0 && f.noise_std[a] <= 1.0))
      m << "faults.noise_std: each must be in [0, 1] m, got " << f.noise_std[a];
    else if (!(f.bias[a] >= -1.0 && f.bias[a] <= 1.0))
      m << "faults.bias: each must be in [-1, 1] m, got " << f.bias[a];
  }
  if (m.str().empty() && f.seed >= (std::uint64_t{1} << 63)) m << "faults.seed: must be in [0, 2^63), got " << f.seed;
  return m.str();
}

namespace {
const FaultSettings& checked(const FaultSettings& f, const Controller& inner, const SolverFaultTarget* solver) {
  const std::string msg = validate(f);
  if (!msg.empty()) throw std::invalid_argument(msg);
  if ((f.solver == InjectedSolverFault::kQpFailure || f.solver == InjectedSolverFault::kIterationCap) && !solver)
    throw std::invalid_argument(std::string("faults.solver: controller '") + inner.name() +
                                "' solves no QP; qp_failure and iteration_cap need nmpc or baseline");
  return f;
}
}  // namespace

FaultInjectingController::FaultInjectingController(Controller& inner, const FaultSettings& settings)
    : inner_(inner), solver_(dynamic_cast<SolverFaultTarget*>(&inner)), s_(checked(settings, inner, solver_)) {
  reset();
}

void FaultInjectingController::reset() noexcept {
  inner_.reset();
  if (solver_) solver_->set_solver_fault(SolverFault::kNone);
  stats_ = FaultStats{};
  rng_ = s_.seed;
  have_spare_ = false;
  have_last_dcm_ = false;
  solver_fault_on_ = false;
  have_held_ = false;
  held_ = ControllerOutput{};
}

double FaultInjectingController::gaussian() noexcept {
  // splitmix64 -> two uniforms in (0, 1) -> Box-Muller (portable and deterministic)
  auto next = [this]() {
    std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  const double u1 = next(), u2 = next();
  const double r = std::sqrt(-2.0 * std::log(u1)), a = 6.283185307179586 * u2;
  spare_ = r * std::sin(a);
  have_spare_ = true;
  return r * std::cos(a);
}

Status FaultInjectingController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  ++stats_.calls;
  const double t = in.time;
  ControllerInput m = in;
  bool corrupted = false;
  // 1. sensor noise and bias
  if ((s_.noise_std.array() > 0.0).any() || (s_.bias.array() != 0.0).any()) {
    if (in_window(t, s_.noise_start, s_.noise_duration)) {
      m.dcm += s_.bias + Vec2(s_.noise_std.x() * gaussian(), s_.noise_std.y() * gaussian());
      ++stats_.noisy_calls;
      corrupted = true;
    }
  }
  // 2. measurement faults
  if (s_.measurement != MeasurementFault::kNone && in_window(t, s_.measurement_start, s_.measurement_duration)) {
    ++stats_.measurement_faults;
    corrupted = true;
    switch (s_.measurement) {
      case MeasurementFault::kNan: m.dcm.setConstant(std::numeric_limits<double>::quiet_NaN()); break;
      case MeasurementFault::kInf: m.dcm.setConstant(std::numeric_limits<double>::infinity()); break;
      case MeasurementFault::kStale:
        if (have_last_dcm_) m.dcm = last_dcm_;
        break;
      case MeasurementFault::kOutOfRange: m.dcm.x() = s_.out_of_range_value; break;
      case MeasurementFault::kNone: break;
    }
  } else {
    last_dcm_ = m.dcm;
    have_last_dcm_ = true;
  }
  if (corrupted) m.dcm_error = m.dcm - m.dcm_ref;  // the error the controller sees follows the measurement
  // 3. solver faults
  const bool solver_window = s_.solver != InjectedSolverFault::kNone && in_window(t, s_.solver_start, s_.solver_duration);
  const bool forward = solver_window && s_.solver != InjectedSolverFault::kOverrun;
  if (forward != solver_fault_on_ && solver_) {
    solver_->set_solver_fault(!forward ? SolverFault::kNone
                              : s_.solver == InjectedSolverFault::kQpFailure ? SolverFault::kQpFailure
                                                                             : SolverFault::kIterationCap);
    solver_fault_on_ = forward;
  }
  if (forward) ++stats_.solver_faults;
  inner_.compute(m, out);
  if (solver_window && s_.solver == InjectedSolverFault::kOverrun) {
    ++stats_.overruns;
    const int sqp = out.sqp_iterations, qpi = out.qp_iterations;
    out = safe_command(in, inner_, have_held_ ? &held_ : nullptr);
    out.sqp_iterations = sqp;
    out.qp_iterations = qpi;
    out.status = Status::kIterationCap;
  }
  // 4. monitor (against the true intervals: only the DCM measurement was corrupted)
  if (!command_is_safe(in, inner_, out)) {
    ++stats_.unsafe_commands;
    out = safe_command(in, inner_, have_held_ ? &held_ : nullptr);
    out.status = Status::kInvalidInput;
  }
  held_ = out;
  have_held_ = true;
  return out.status;
}

}  // namespace dcmpc
