#pragma once
// The seamless-reaction NMPC controller: a Gauss-Newton (cost-Hessian) SQP over
// NmpcFormulation, each sub-QP solved by a QP backend. All memory (the formulation's stage data,
// the backend's QP and its workspace, the iterate, the warm start) is allocated at construction
// and only what the chosen backend needs; with the riccati and active-set backends compute()
// does not allocate (tested with a counting allocator); the ProxQP backend allocates inside
// proxsuite (tens of allocations per call). compute() never throws.
//
// Per call: (1) validate the input (validate_input(); invalid -> ankle-only fallback,
//     Status::kInvalidInput);
// (2) warm start: the previous solution shifted by one control period along the horizon
//     (linear interpolation between stages), reset at a phase change; the reference variant
//     cold-starts at zero as the released code; (3) up to max_sqp_iterations QPs, each
//     linearising eq. (7) at the current iterate and solved for the new iterate; stop when the
//     step is small (scaled inf-norm < sqp_tolerance; reference: raw 2-norm < 1), or, consistent
//     variant with NmpcParameters::kkt_stop, as soon as the sub-QP relinearised at the new
//     iterate provably has that iterate as its solution (the next step would be 0; docs/solver.md),
//     or, with NmpcParameters::predicted_stop, when the step is below 3 sqp_tolerance and shrinks
//     so fast that the next one is predicted below sqp_tolerance (an empirical rate test);
//     a QP stopped by its iteration cap makes the call's status kIterationCap;
// (4) output stage 0, projected onto its bounds (removes QP tolerance-level violations).
// On a QP failure: the previous plan's stage-0 command projected onto the current bounds, or,
// without a previous plan, ankle-only feedback (dead-beat control ZMP, saturated), with
// Status::kQpFailure.
//
// Predictive preparation (NmpcParameters::predictive_prepare, off by default): when the call
// continues the previous plan (same phase), prepare() also runs the SQP (up to
// max_sqp_iterations) at that plan's predicted DCM error for this call's time (linear between
// its states xi_i, which are Delta apart; never the error prepare() is given), then prepares the
// first sub-QP at the resulting plan; feedback() runs its SQP from there, and when the prediction
// was good it needs fewer SQP iterations (its first step is only the prediction's error). The
// commands differ from the default mode (another SQP start point, the same tolerance);
// ControllerOutput's sqp/qp_iterations count both phases.
//
// Wall-clock budget (NmpcParameters::time_budget [s], 0 = off): a compute() call's budget starts
// when it is entered (prepare() included), a feedback() call's when feedback() is entered
// (prepare() is not counted). The clock (steady_clock, or set_clock()) is read once at the
// start, once per SQP iteration before another one would start, and (riccati, active-set
// backends) once per active-set iteration of a QP after its first; ProxQP's QP is not
// interrupted. When the budget is spent before the SQP converged, the SQP stops and the last
// iterate -- feasible: each active-set iterate keeps the sub-QP's bounds, and the dynamics are
// eliminated -- is output as usual (stage 0 projected onto its bounds) with
// Status::kTimeBudgetExceeded. At least one active-set iteration of the first sub-QP always
// runs, so the shortest call is prepare() + one Riccati pass (or one dense factorisation).
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"
#include "dcmpc/controllers/solver_fault.hpp"

#include <Eigen/Core>
#include <memory>

namespace dcmpc {

class NmpcFormulation;

#define DCMPC_HAVE_SUB_QP_OBSERVER 1
/// One sub-QP as the Riccati backend solved it (NmpcController::set_sub_qp_observer; diagnostics
/// for benchmarks and agreement runs, not for the real-time path).
struct SubQpReport {
  const void* qp = nullptr;         ///< the stage-wise sub-QP (NmpcStageQp, formulation.hpp); null for the lookahead form
  const Eigen::VectorXd* z = nullptr;  ///< its solution (the reduced inputs, 7 per stage)
  int status = 0;                   ///< QpStatus of the solve
  int iterations = 0;               ///< active-set iterations
  int path = 0;                     ///< StagewisePath (0 active set, 1 crossover, 2 interior point)
  int projected_steps = 0;          ///< active-set iterations that added several bounds (the projected step)
  int projected_rejected = 0;       ///< iterations whose projected-step candidates were all rejected
  int cost_evaluations = 0;         ///< cost evaluations of the projected step (each O(H NU^2))
  double solve_us = 0.0;            ///< steady_clock time of the solver calls (prepare + solve, not filling or expanding) [us]
};

/// kRiccati (default): our stage-wise active-set solver with Riccati subproblems (O(H) per
/// iteration; docs/solver.md); kActiveSet: our active-set solver on the dense condensed box QP
/// (O(H^3)); kProxQp: ProxQP on the full (multiple-shooting) sub-QP. All three solve the same
/// sub-QP.
enum class QpBackend : int { kActiveSet = 0, kProxQp = 1, kRiccati = 2 };

class NmpcController final : public Controller, public SolverFaultTarget {
 public:
  /// Throws std::invalid_argument on invalid parameters (the message names the field).
  explicit NmpcController(const NmpcParameters& p, QpBackend backend = QpBackend::kRiccati);
  ~NmpcController() override;
  NmpcController(const NmpcController&) = delete;
  NmpcController& operator=(const NmpcController&) = delete;

  const char* name() const noexcept override { return "nmpc"; }
  void reset() noexcept override;
  int horizon_length() const noexcept override;
  /// One control tick: prepare(in), then feedback(in.dcm_error, out).
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override;
  /// Real-time iteration split (as acados' preparation / feedback phases): prepare() does what
  /// does not need the measured DCM error -- validate_input(in) (with in.dcm_error as given, e.g.
  /// the last measurement), the stage data and bounds of every stage, the warm start, and of the
  /// first sub-QP everything but stage 0 (riccati backend: stages 1 .. H-1 and their backward
  /// Riccati recursion; the stage-0 relation depends on xi_0 through its linearisation). Returns
  /// kOk, or kInvalidInput (then feedback() returns the fallback for the new error). `in.horizon`
  /// is read during prepare() only.
  Status prepare(const ControllerInput& in) noexcept;
  /// The rest of the tick for the measured DCM error xi_err = xi - xi_ref [m] (each component
  /// in [-100, 100] m, else kInvalidInput): stage 0 of the first sub-QP, its solve and the
  /// remaining SQP iterations. The command equals compute() with in.dcm_error = dcm_error (the
  /// same operations). Without a successful prepare() since the last feedback(): kInvalidInput
  /// and the ankle-only fallback. Never allocates (riccati, active-set backends).
  Status feedback(const Vec2& dcm_error, ControllerOutput& out) noexcept;
  /// dcmpc::validate(in), then: in.horizon not null, horizon->length >= H (NmpcParameters::
  /// horizon), horizon->stage_time equal to NmpcParameters::stage_time (relative tolerance
  /// kStageTimeTolerance). compute() returns Status::kInvalidInput (ankle-only fallback) otherwise.
  InputCheck validate_input(const ControllerInput& in) const noexcept override;
  /// Relative tolerance of the horizon's stage_time against NmpcParameters::stage_time [-].
  static constexpr double kStageTimeTolerance = 1e-9;
  /// hip_command_interval() with NmpcParameters::return_kp/kd (stage 0's hip bounds, consistent
  /// variant, are this interval intersected with +-limits.hip_accel_max).
  void hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept override;
  void set_solver_fault(SolverFault fault) noexcept override;
  /// Time source of the budget: returns seconds on a monotonic time base; must not allocate or
  /// throw. Default (and with clock = nullptr): std::chrono::steady_clock. For tests (a fake
  /// clock) and for integrators with their own clock (e.g. simulated time).
  using Clock = double (*)(void* context) noexcept;
  void set_clock(Clock clock, void* context = nullptr) noexcept;
  /// Diagnostics: `observer(context, report)` after every sub-QP (riccati backend only; null: off,
  /// the default). With an observer two clock reads per sub-QP are added; the observer runs inside
  /// compute() and may do anything (benchmarks copy the sub-QP), so it is not for the real-time path.
  using SubQpObserver = void (*)(void* context, const SubQpReport& report);
  void set_sub_qp_observer(SubQpObserver observer, void* context = nullptr) noexcept;

  /// The last iterate, all stages in the formulation's full layout (formulation.hpp).
  const Eigen::VectorXd& solution() const;
  /// The problem of the last call (stage data, bounds) the solution belongs to.
  const NmpcFormulation& formulation() const;
  /// Max |equality residual| and the scaled size of the last SQP step of the last call (0 when
  /// the KKT stop ended the SQP: the next step would have been 0; the predicted next step,
  /// 30 s_k^2 / s_{k-1} < sqp_tolerance, when the predicted stop ended it). The
  /// residual is computed when asked (not in the real-time path), from the plan of the last
  /// feedback()/compute(); NaN once a later prepare() has replaced that problem.
  double last_residual() const;
  double last_step() const;
  /// The disturbance feedforward's current estimate (NmpcParameters::disturbance_stages > 0): the CMP
  /// shift [m] (x, y) that explains the last call's DCM against the call before's one-period prediction;
  /// the next call's plan holds it over its first disturbance_stages stages. Zero when off.
  const Vec2& disturbance_estimate() const;
  /// For replaying recorded problems that are not consecutive control periods (dcmpc bench,
  /// benchmarks/nmpc_replay_profile.cpp): the next prepare()/compute() plans with shift [m] (x, y)
  /// as the disturbance estimate, as the recording controller did at that call
  /// (RecordedProblem::disturbance_estimate), in place of the estimator's own value, and its
  /// feedback phase does not compare the DCM with the previous call's prediction (that call was not
  /// one control period earlier); the estimator continues from this call's prediction. Any finite
  /// value, clamped to +-10 m like the estimate; no effect when disturbance_stages = 0. Real-time
  /// safe (no allocation).
  void set_disturbance_estimate(const Vec2& shift) noexcept;
  const NmpcParameters& parameters() const;
  QpBackend backend() const;

 private:
  Status prepare_phase(const ControllerInput& in) noexcept;  // prepare() without resetting the budget
  struct Workspace;  // src/controllers/nmpc/nmpc_controller.cpp
  std::unique_ptr<Workspace> w_;
};

}  // namespace dcmpc
