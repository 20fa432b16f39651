#pragma once
// A controller wrapper that records the inputs (and outputs) of every `every`-th call into
// storage sized at construction, for regression tests, solver comparisons and benchmarks.
#include "dcmpc/controllers/controller.hpp"

#include <vector>

namespace dcmpc {

struct RecordedProblem {
  ControllerInput input;
  HorizonReference horizon;  ///< copy of *input.horizon (input.horizon is null in the record)
  bool has_horizon = false;
  ControllerOutput output;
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
  int every_;
  long calls_ = 0;
  std::vector<RecordedProblem> records_;
};

}  // namespace dcmpc
