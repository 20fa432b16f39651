#pragma once
// The fault face of controllers that solve a QP (nmpc, baseline). Fault injection
// (simulation/fault_injection.hpp, the scenario's [faults] solver setting) uses it to make their
// solver fail on purpose; it is not part of the Controller interface, because a controller
// without a QP (none, ankle) has no solver to fail.

namespace dcmpc {

/// A solver fault a controller can be told to simulate.
enum class SolverFault : int {
  kNone = 0,
  kQpFailure = 1,     ///< every QP reports failure (the controller's QP-failure fallback runs)
  kIterationCap = 2,  ///< QP and SQP iteration caps of 1 (the cap bites whenever 1 iteration is not enough)
};

class SolverFaultTarget {
 public:
  virtual ~SolverFaultTarget() = default;
  /// Simulate `fault` from the next compute() on (kNone: normal operation). Never allocates.
  virtual void set_solver_fault(SolverFault fault) noexcept = 0;
};

}  // namespace dcmpc
