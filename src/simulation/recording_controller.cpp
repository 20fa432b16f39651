#include "dcmpc/simulation/recording_controller.hpp"

#include "dcmpc/controllers/nmpc/formulation.hpp"

namespace dcmpc {

RecordingController::RecordingController(Controller& inner, int capacity, int every)
    : inner_(inner), every_(every < 1 ? 1 : every) {
  records_.reserve(static_cast<size_t>(capacity < 0 ? 0 : capacity));
  const auto* nmpc = dynamic_cast<const NmpcController*>(&inner);
  if (nmpc && nmpc->parameters().disturbance_stages > 0) nmpc_ = nmpc;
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
    if (nmpc_) {  // the estimate this call's plan held (set in its prepare phase)
      r.disturbance_estimate = nmpc_->formulation().disturbance_shift();
      r.has_disturbance_estimate = true;
    }
    records_.push_back(r);  // within the reserved capacity: no allocation
  }
  return s;
}

}  // namespace dcmpc
