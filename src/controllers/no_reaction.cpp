#include "dcmpc/controllers/no_reaction.hpp"

namespace dcmpc {

Status NoReactionController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  out = ControllerOutput{};
  out.status = validate_input(in).ok() ? Status::kOk : Status::kInvalidInput;
  return out.status;
}

}  // namespace dcmpc
