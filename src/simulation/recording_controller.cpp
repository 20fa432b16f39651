#include "dcmpc/simulation/recording_controller.hpp"

namespace dcmpc {

RecordingController::RecordingController(Controller& inner, int capacity, int every)
    : inner_(inner), every_(every < 1 ? 1 : every) {
  records_.reserve(static_cast<size_t>(capacity < 0 ? 0 : capacity));
}

Status RecordingController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  const Status s = inner_.compute(in, out);
  if (calls_++ % every_ == 0 && records_.size() < records_.capacity()) {
    RecordedProblem r;
    r.input = in;
    r.input.horizon = nullptr;
    if (in.horizon) {
      r.horizon = *in.horizon;
      r.has_horizon = true;
    }
    r.output = out;
    records_.push_back(r);  // within the reserved capacity: no allocation
  }
  return s;
}

}  // namespace dcmpc
