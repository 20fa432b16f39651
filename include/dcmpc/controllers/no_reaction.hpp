#pragma once
// "none": no reaction. The plant CMP is the planned foothold; every command is zero.
#include "dcmpc/controllers/controller.hpp"

namespace dcmpc {

class NoReactionController final : public Controller {
 public:
  const char* name() const noexcept override { return "none"; }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;
};

}  // namespace dcmpc
