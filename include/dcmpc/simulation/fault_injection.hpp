#pragma once
// Fault injection for the simulation layer: a Controller decorator that corrupts what the
// wrapped controller measures, makes its solver fail, or makes its solve arrive too late, each
// over a time window of the walk, and checks every command the wrapped controller returns.
// No heap allocation per tick (fixed-size state, own RNG); deterministic for a given seed.
//
// Per call (window = [start, start + duration) in ControllerInput::time):
//  1. sensor: Gaussian noise (per-axis std) and a constant bias added to the measured DCM
//     while the noise window is active;
//  2. measurement fault while its window is active: nan / inf (both DCM components), stale
//     (the last measurement before the window, repeated), out_of_range (x = out_of_range_value);
//     dcm_error is recomputed from the corrupted measurement (dcm_error = dcm - dcm_ref);
//  3. solver fault while its window is active: qp_failure / iteration_cap are forwarded to the
//     wrapped controller (SolverFaultTarget, controllers/solver_fault.hpp: nmpc and baseline);
//     overrun: the solve runs but its result is too late, so the previous command is held,
//     projected onto this tick's intervals (support region, hip interval; delta u = the applied
//     one, delta T = the applied one), and reported as Status::kIterationCap (the real-time
//     answer to a spent budget: the last feasible command);
//  4. monitor: a command of the wrapped controller that is non-finite or outside this tick's
//     intervals (control ZMP in the support region, hip command in its interval; tolerance
//     1e-9) is counted in FaultStats::unsafe_commands and replaced by the safe command (the
//     same projection as for an overrun, from the held command or zero) with the status
//     Status::kInvalidInput, so it is never applied and tests see it.
//
// | setting              | unit | default | allowed range | meaning                                   |
// |----------------------|------|---------|---------------|-------------------------------------------|
// | measurement          | -    | none    | enum          | none, nan, inf, stale, out_of_range       |
// | measurement_start    | s    | 0       | [0, 1e4]      | start of the measurement-fault window     |
// | measurement_duration | s    | 0       | [0, 1e4]      | its length                                |
// | out_of_range_value   | m    | 1e9     | finite, |v| > 1e7 | DCM x during an out_of_range fault     |
// | noise_std (x, y)     | m    | (0, 0)  | [0, 1]        | std of Gaussian noise on the measured DCM |
// | bias (x, y)          | m    | (0, 0)  | [-1, 1]       | constant offset of the measured DCM       |
// | noise_start          | s    | 0       | [0, 1e4]      | start of the noise/bias window            |
// | noise_duration       | s    | 1e4     | [0, 1e4]      | its length (default: the whole walk)      |
// | solver               | -    | none    | enum          | none, qp_failure, iteration_cap, overrun  |
// | solver_start         | s    | 0       | [0, 1e4]      | start of the solver-fault window          |
// | solver_duration      | s    | 0       | [0, 1e4]      | its length                                |
// | seed                 | -    | 1       | [0, 2^63)     | noise RNG seed                            |
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/solver_fault.hpp"

#include <cstdint>
#include <string>

namespace dcmpc {

enum class MeasurementFault : int { kNone = 0, kNan = 1, kInf = 2, kStale = 3, kOutOfRange = 4 };
enum class InjectedSolverFault : int { kNone = 0, kQpFailure = 1, kIterationCap = 2, kOverrun = 3 };

struct FaultSettings {
  MeasurementFault measurement = MeasurementFault::kNone;
  double measurement_start = 0.0;
  double measurement_duration = 0.0;
  double out_of_range_value = 1e9;
  Vec2 noise_std = Vec2::Zero();
  Vec2 bias = Vec2::Zero();
  double noise_start = 0.0;
  double noise_duration = 1e4;
  InjectedSolverFault solver = InjectedSolverFault::kNone;
  double solver_start = 0.0;
  double solver_duration = 0.0;
  std::uint64_t seed = 1;
};

/// Empty when valid, else a one-line message naming the field (prefix "faults.").
std::string validate(const FaultSettings& f);

/// What the injector did and saw over the calls since the last reset().
struct FaultStats {
  long calls = 0;
  long noisy_calls = 0;            ///< calls with noise or bias added
  long measurement_faults = 0;     ///< calls with a corrupted measurement
  long solver_faults = 0;          ///< calls with qp_failure / iteration_cap forwarded
  long overruns = 0;               ///< calls whose (late) result was replaced by the held command
  long unsafe_commands = 0;        ///< commands of the wrapped controller that were non-finite or out of bounds
};

class FaultInjectingController final : public Controller {
 public:
  /// Throws std::invalid_argument on invalid settings, or when a qp_failure / iteration_cap fault
  /// is asked of a controller without a QP. `inner` must outlive this object.
  FaultInjectingController(Controller& inner, const FaultSettings& settings);
  const char* name() const noexcept override { return inner_.name(); }
  void reset() noexcept override;
  int horizon_length() const noexcept override { return inner_.horizon_length(); }
  InputCheck validate_input(const ControllerInput& in) const noexcept override { return inner_.validate_input(in); }
  void hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept override { inner_.hip_interval(in, lo, hi); }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;

  const FaultStats& stats() const noexcept { return stats_; }
  const FaultSettings& settings() const noexcept { return s_; }

 private:
  double gaussian() noexcept;

  Controller& inner_;
  SolverFaultTarget* solver_ = nullptr;  ///< inner_'s solver-fault face (null: it solves no QP)
  FaultSettings s_;
  FaultStats stats_;
  std::uint64_t rng_ = 0;
  bool have_spare_ = false;
  double spare_ = 0.0;
  Vec2 last_dcm_ = Vec2::Zero();
  bool have_last_dcm_ = false;
  bool solver_fault_on_ = false;
  ControllerOutput held_{};
  bool have_held_ = false;
};

}  // namespace dcmpc
