#pragma once
// A controller wrapper that records the inputs (and outputs) of every `every`-th call into
// storage sized at construction, for regression tests, solver comparisons and benchmarks.
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"

#include <vector>

namespace dcmpc {

struct RecordedProblem {
  ControllerInput input;
  HorizonReference horizon;  ///< copy of *input.horizon (input.horizon is null in the record)
  bool has_horizon = false;
  ControllerOutput output;
  /// An NmpcController with disturbance feedforward (NmpcParameters::disturbance_stages > 0): the
  /// disturbance estimate (CMP shift [m]) its plan of this call held, which comes from the call one
  /// control period before (not recorded when every > 1). A replay gives it back with
  /// NmpcController::set_disturbance_estimate(), so that the replayed problem is the one solved.
  Vec2 disturbance_estimate = Vec2::Zero();
  bool has_disturbance_estimate = false;
};

class RecordingController final : public Controller {
 public:
  RecordingController(Controller& inner, int capacity, int every = 1);
  const char* name() const noexcept override { return inner_.name(); }
  void reset() noexcept override { inner_.reset(); calls_ = 0; }  // records are kept
  int horizon_length() const noexcept override { return inner_.horizon_length(); }
  InputCheck validate_input(const ControllerInput& in) const noexcept override { return inner_.validate_input(in); }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;
  const std::vector<RecordedProblem>& records() const { return records_; }
  void clear() { records_.clear(); }

 private:
  Controller& inner_;
  const NmpcController* nmpc_ = nullptr;  ///< inner_ when it is an NMPC with disturbance feedforward
  int every_;
  long calls_ = 0;
  std::vector<RecordedProblem> records_;
};

}  // namespace dcmpc
