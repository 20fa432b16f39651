#pragma once
// "ankle": DCM feedback through the control ZMP only, saturated inside the support region.
//
// Laws (AnkleLaw):
//  - kDeadbeat (default): p_c = sat( xi_err e^{omega dt} / (e^{omega dt} - 1) ), dt = T_ref - t_s
//    (floored at min_remaining_time): the constant control ZMP that brings the DCM error to zero
//    exactly at the planned end of the step, from xi_err(T) = (xi_err - p_c) e^{omega dt} + p_c = 0
//    (Englsberger 2011 capture-point control; the baseline's stage 1, docs/baseline.md).
//  - kProportional: p_c = sat( gain * xi_err ).
//
// | parameter           | unit | default   | allowed range | meaning                              |
// |---------------------|------|-----------|---------------|--------------------------------------|
// | law                 | -    | deadbeat  | enum          | see above                            |
// | gain                | -    | 3.0       | [0, 100]      | proportional law gain                |
// | min_remaining_time  | s    | 0.025     | [1e-3, 1]     | floor of T_ref - t_s in the dead-beat|
// | omega               | 1/s  | robot     | (0, 100]      | LIPM natural frequency               |
#include "dcmpc/controllers/controller.hpp"

namespace dcmpc {

enum class AnkleLaw : int { kDeadbeat = 0, kProportional = 1 };

struct AnkleParameters {
  AnkleLaw law = AnkleLaw::kDeadbeat;
  double gain = 3.0;
  double min_remaining_time = 0.025;
  double omega = 3.6410;
};

/// The unsaturated ankle law (exposed so that the sequential baseline reuses it).
Vec2 ankle_zmp_offset(const AnkleParameters& p, const ControllerInput& in) noexcept;

class AnkleController final : public Controller {
 public:
  explicit AnkleController(const AnkleParameters& p);
  const char* name() const noexcept override { return "ankle"; }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;

 private:
  AnkleParameters p_;
};

}  // namespace dcmpc
