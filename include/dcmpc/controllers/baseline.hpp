#pragma once
// "baseline": the sequential controller of Jeong et al. 2019 (the paper's ref. [9], Fig. 4
// comparison), reconstructed in docs/baseline.md:
//
//  stage 1, ankle first: p*_c = sat(ankle law), the control ZMP is fixed before anything else;
//  stage 2, one single-step QP in y = (du_x, du_y, db_x, db_y, tau, hip_roll, hip_pitch), with
//  tau = e^{omega T} (T = the current step's total duration), per axis (relative to the support foot)
//     du + db = r a (tau - tau_ref) + (xi_err - p*_c) a tau + p*_c + k hip (1 - a tau_prev)
//  where r = xi_ref - u, a = e^{-omega t_s}, k = J/(m g), tau_prev = e^{omega T_prev}: the exact
//  end-of-step relation with the bilinear hip x time term linearised by freezing tau at the
//  previous tick's value. Cost (y - y_ref)' W (y - y_ref), y_ref = (0, 0, 0, 0, tau_ref, hip_ret),
//  hip_ret = -kp theta - kd theta' (the optimised hip is the total torso acceleration; the command
//  sent to the loop, which adds the return PD itself, is hip - hip_ret). delta_b is free and only
//  penalised, so it is eliminated exactly and the QP is a 5-variable box QP (solvers/box_qp.hpp).
//  Logged internals: unsaturated_zmp_offset = the stage-1 control ZMP before saturation,
//  planned_step_duration = T and step_time_factor = tau of the QP.
//  The dead-beat gain e/(e-1) grows without bound as the step ends (floored at 25 ms remaining),
//  so the stage-1 control ZMP saturates near every touchdown even in nominal walking, and the QP
//  then makes small nominal corrections (|du| ~ 2 mm, |dT| ~ 3 ms in the default walk).
//
// | parameter            | unit      | default                | range      | meaning                    |
// |----------------------|-----------|------------------------|------------|----------------------------|
// | ankle_law            | -         | deadbeat_ref           | enum       | stage-1 law: dead-beat to the planned touchdown (tau_ref), dead-beat with tau_prev, or proportional (gain) |
// | ankle_gain           | -         | 3.0                    | [0, 100]   | proportional law gain      |
// | weights.step_position| 1/m^2     | (1, 100)               | (0, 1e8]   | w_du (Table I flat foot)   |
// | weights.dcm_offset   | 1/m^2     | (1000, 1000)           | (0, 1e8]   | w_db                       |
// | weights.step_time    | 1/s^2     | 100                    | (0, 1e8]   | w_dT; w_tau = w_dT / (omega tau_ref)^2 |
// | weights.hip          | s^4/rad^2 | (0.1, 0.01)            | (0, 1e8]   | (roll, pitch)              |
// | limits               | NmpcLimits| Table I "Simulation"   |            | same limits as the NMPC    |
// | omega                | 1/s       | 3.641                  | (0, 100]   |                            |
// | cmp_per_hip_accel    | m s^2/rad | 4.629e-3 (both)        | [0, 1]     | (roll -> y, pitch -> x)    |
// | return_kp, return_kd | 1/s^2, 1/s| 6, 4                   | >= 0       | the loop's torso return PD |
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"
#include "dcmpc/controllers/solver_fault.hpp"
#include "dcmpc/solvers/box_qp.hpp"

namespace dcmpc {

enum class BaselineAnkleLaw : int { kDeadbeatRef = 0, kDeadbeatPrev = 1, kProportional = 2 };

struct BaselineParameters {
  BaselineAnkleLaw ankle_law = BaselineAnkleLaw::kDeadbeatRef;
  double ankle_gain = 3.0;
  NmpcWeights weights{};  ///< step_position, dcm_offset, step_time, hip are used
  NmpcLimits limits{};
  double omega = 3.6410;
  Vec2 cmp_per_hip_accel{2.0 / (44.04 * 9.81), 2.0 / (44.04 * 9.81)};
  double return_kp = 6.0;
  double return_kd = 4.0;
  int max_qp_iterations = 100;
};

std::string validate(const BaselineParameters& p);

class BaselineController final : public Controller, public SolverFaultTarget {
 public:
  explicit BaselineController(const BaselineParameters& p);
  const char* name() const noexcept override { return "baseline"; }
  void reset() noexcept override;
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;
  /// hip_command_interval() with BaselineParameters::return_kp/kd.
  void hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept override;
  void set_solver_fault(SolverFault fault) noexcept override;
  /// Residual of the (linearised) step relation of the last solve, per axis [m].
  const Vec2& last_relation_residual() const { return residual_; }

 private:
  BaselineParameters p_;
  DenseQp qp_;
  QpSolution solution_;
  BoxQpSolver solver_;
  QpSettings settings_;
  Vec2 residual_ = Vec2::Zero();
  int phase_ = -1;
  double tau_prev_ = 0.0;
  SolverFault fault_ = SolverFault::kNone;
};

}  // namespace dcmpc
