#include "dcmpc/controllers/no_reaction.hpp"

namespace dcmpc {

Status NoReactionController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  out = ControllerOutput{};
  out.status = input_is_valid(in) ? Status::kOk : Status::kInvalidInput;
  return out.status;
}

}  // namespace dcmpc
