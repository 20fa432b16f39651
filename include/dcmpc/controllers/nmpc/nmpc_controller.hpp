#pragma once
// The seamless-reaction NMPC controller: a Gauss-Newton (cost-Hessian) SQP over
// NmpcFormulation, each sub-QP solved by a QpSolver backend. All memory (QP data, solutions,
// warm start) is allocated at construction; with the riccati and active-set backends compute()
// does not allocate (tested with a counting allocator); the ProxQP backend allocates inside
// proxsuite (tens of allocations per call). compute() never throws.
//
// Per call: (1) validate the input (invalid -> ankle-only fallback, Status::kInvalidInput);
// (2) warm start: the previous solution shifted by one control period along the horizon
//     (linear interpolation between stages), reset at a phase change; the reference variant
//     cold-starts at zero as the released code; (3) up to max_sqp_iterations QPs, each
//     linearising eq. (7) at the current iterate and solved for the new iterate; stop when the
//     step is small (scaled inf-norm < sqp_tolerance; reference: raw 2-norm < 1);
// (4) output stage 0, projected onto its bounds (removes QP tolerance-level violations).
// On a QP failure: the previous plan's stage-0 command projected onto the current bounds, or,
// without a previous plan, ankle-only feedback (dead-beat control ZMP, saturated), with
// Status::kQpFailure.
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"
#include "dcmpc/solvers/qp.hpp"

#include <array>
#include <memory>

namespace dcmpc {

/// kRiccati (default): our stage-wise active-set solver with Riccati subproblems
/// (solvers/riccati_box_qp.hpp, O(H) per iteration); kActiveSet: our active-set solver on the
/// dense condensed box QP (solvers/box_qp.hpp, O(H^3)); kProxQp: ProxQP on the full
/// (multiple-shooting) sub-QP. All three solve the same sub-QP.
enum class QpBackend : int { kActiveSet = 0, kProxQp = 1, kRiccati = 2 };

class NmpcController final : public Controller {
 public:
  /// Throws std::invalid_argument on invalid parameters.
  explicit NmpcController(const NmpcParameters& p, QpBackend backend = QpBackend::kRiccati);
  ~NmpcController() override;
  const char* name() const noexcept override { return "nmpc"; }
  void reset() noexcept override;
  int horizon_length() const noexcept override { return formulation_.horizon(); }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;
  bool supports_solver_faults() const noexcept override { return true; }
  void set_solver_fault(SolverFault fault) noexcept override;

  /// The last iterate (all stages) and the formulation it belongs to (for tests and analysis).
  const Eigen::VectorXd& solution() const { return v_; }
  const NmpcFormulation& formulation() const { return formulation_; }
  /// Max |equality residual| and the scaled size of the last SQP step of the last call.
  double last_residual() const { return last_residual_; }
  double last_step() const { return last_step_; }
  const NmpcParameters& parameters() const { return p_; }
  QpBackend backend() const { return backend_; }
  /// The last sub-QP and its solution (full layout for ProxQP, condensed for the active set).
  const DenseQp& last_qp() const { return qp_; }
  const QpSolution& last_qp_solution() const { return qp_solution_; }

 private:
  void fallback(const ControllerInput& in, ControllerOutput& out, Status status) noexcept;
  void write_output(const ControllerInput& in, ControllerOutput& out) const noexcept;

  NmpcParameters p_;
  QpBackend backend_;
  NmpcFormulation formulation_;
  AnkleParameters ankle_;
  DenseQp qp_;
  QpSolution qp_solution_;
  std::unique_ptr<QpSolver> solver_;
  std::unique_ptr<NmpcStageQp> stage_qp_;
  std::unique_ptr<RiccatiBoxQpSolver<2, nmpc::kReducedStageSize, kMaxHorizon>> riccati_;
  QpSettings qp_settings_;
  Eigen::VectorXd v_, v_next_, z_, residual_;
  bool have_plan_ = false;
  std::array<int, kMaxHorizon> stage_phase_{};  ///< phase of every stage at the previous call
  int plan_phase_ = -1;
  ControllerOutput last_good_{};
  bool have_last_good_ = false;
  double last_residual_ = 0.0;
  double last_step_ = 0.0;
  SolverFault fault_ = SolverFault::kNone;
};

}  // namespace dcmpc
