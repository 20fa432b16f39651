#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/zmp_range.hpp"
#include "sub_qp.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dcmpc {

using namespace nmpc;

namespace {
const NmpcParameters& checked(const NmpcParameters& p) {
  const std::string msg = validate(p);
  if (!msg.empty()) throw std::invalid_argument(msg);
  return p;
}

/// The default time source of the budget: std::chrono::steady_clock in seconds.
double steady_seconds(void*) noexcept {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

QpSettings qp_settings(const NmpcParameters& p) {
  QpSettings s;
  s.max_iterations = p.max_qp_iterations;
  s.tolerance = p.qp_tolerance;
  // The QP solver may always reuse its previous working set: the sub-QP's solution is unique,
  // so this changes time, not results (the reference variant still cold-starts the SQP at 0).
  s.warm_start = true;
  return s;
}
}  // namespace

/// Everything the controller owns: the problem, the backend, the iterate and the plan memory.
struct NmpcController::Workspace {
  Workspace(const NmpcParameters& params, QpBackend qp_backend)
      : p(checked(params)), backend(qp_backend), formulation(p),
        sub_qp(make_sub_qp(qp_backend, formulation, qp_settings(p))),
        v(Eigen::VectorXd::Zero(formulation.variables())),
        v_next(Eigen::VectorXd::Zero(formulation.variables())),
        residual(Eigen::VectorXd::Zero(formulation.equalities())) {
    ankle.omega = p.omega;
    sub_qp->set_deadline(budget_on() ? &deadline : nullptr);
    sub_qp->set_fallback_iterations(p.qp_fallback_iterations);
  }

  bool budget_on() const noexcept { return p.time_budget > 0.0; }
  /// A call's budget starts now (one clock read; nothing when the budget is off).
  void start_budget() noexcept {
    if (!budget_on()) return;
    deadline.clock = clock;
    deadline.context = clock_context;
    deadline.at = clock(clock_context) + p.time_budget;
  }
  Status feedback(const Vec2& dcm_error, ControllerOutput& out) noexcept;
  /// What sqp() did: the status, whether a QP gave a usable iterate, the SQP and QP iterations.
  struct SqpRun {
    Status status = Status::kIterationCap;
    bool solved_once = false;
    int sqp_iterations = 0;
    int qp_iterations = 0;
    int qp_iterations_max = 0;  ///< the largest sub-QP's
    int qp_capped = 0;          ///< sub-QPs stopped by max_qp_iterations
    int qp_fallback = 0;        ///< sub-QPs finished by the fallback after max_qp_iterations
  };
  /// SQP iterations from the iterate v at the formulation's current xi_0, the first sub-QP
  /// already prepared (sub_qp->prepare()); v holds the last usable iterate afterwards.
  SqpRun sqp(int sqp_cap, int qp_cap) noexcept;

  void fallback(const ControllerInput& in, ControllerOutput& out, Status status) const noexcept;
  /// Disturbance feedforward (NmpcParameters::disturbance_stages): the mismatch between this call's
  /// measured DCM (reference + error) and the previous call's one-period prediction, as a CMP shift;
  /// then this call's prediction of the next DCM under its command.
  void update_disturbance(const Vec2& dcm_error, const ControllerOutput& out) noexcept {
    // on the DCM itself (reference + error), not the error: the reference's own motion is no disturbance
    const Vec2 dcm = in.dcm_ref + dcm_error;
    const double g = std::exp(p.omega * in.control_period) - 1.0;  // d xi per unit CMP shift over a period
    if (estimate_valid && g > 0.0) {
      // xi_meas - xi_pred = -(shift_true - shift_used) g  =>  shift = shift_used - mismatch / g
      Vec2 est = prediction_shift - (dcm - prediction) / g;
      // optional first-order low-pass (NmpcParameters::disturbance_filter_time)
      if (p.disturbance_filter_time > 0.0)
        est = disturbance + (1.0 - std::exp(-in.control_period / p.disturbance_filter_time)) * (est - disturbance);
      const double lim = 10.0;  // [m]: a bounded shift
      disturbance = est.cwiseMax(Vec2::Constant(-lim)).cwiseMin(Vec2::Constant(lim));
    }
    // this call's prediction of the next DCM: the CMP (foothold + command + known shift, incl. the
    // disturbance) held over one control period
    const Vec2 k = p.cmp_per_hip_accel;
    const Vec2 c0 = in.support_foot + out.zmp_offset +
                    Vec2(k[1] * out.hip_acceleration[1], k[0] * out.hip_acceleration[0]) + formulation.known_cmp_shift(0) +
                    formulation.disturbance_shift();
    prediction = c0 + (dcm - c0) * (g + 1.0);
    prediction_shift = formulation.disturbance_shift();
    have_prediction = std::isfinite(prediction.x()) && std::isfinite(prediction.y());
  }
  void write_output(ControllerOutput& out) const noexcept;

  NmpcParameters p;
  QpBackend backend;
  NmpcFormulation formulation;
  std::unique_ptr<SubQp> sub_qp;
  AnkleParameters ankle;
  Eigen::VectorXd v, v_next;
  mutable Eigen::VectorXd residual;
  bool have_plan = false;
  std::array<int, kMaxHorizon> stage_phase{};  ///< phase of every stage at the previous call
  int plan_phase = -1;
  double plan_time = 0.0;  ///< in.time of the plan's call [s]
  ControllerOutput last_good{};
  bool have_last_good = false;
  mutable double last_residual = 0.0;
  mutable bool residual_pending = false;  ///< last_residual is computed when asked (not per tick)
  double last_step = 0.0;
  int prepared_sqp_iterations = 0;  ///< predictive_prepare: prepare()'s SQP, counted in the output
  int prepared_qp_iterations = 0;
  int prepared_qp_iterations_max = 0;
  int prepared_qp_capped = 0;
  int prepared_qp_fallback = 0;
  SolverFault fault = SolverFault::kNone;
  // disturbance feedforward (NmpcParameters::disturbance_stages)
  Vec2 disturbance = Vec2::Zero();       ///< the estimated CMP shift [m]
  Vec2 prediction = Vec2::Zero();        ///< the last call's prediction of this call's DCM [m]
  Vec2 prediction_shift = Vec2::Zero();  ///< the disturbance shift that prediction assumed [m]
  bool have_prediction = false;
  bool estimate_valid = false;           ///< this call continues the last one's phase and plan
  bool estimate_given = false;           ///< set_disturbance_estimate(): the next prepare() uses it as is
  // wall-clock budget (NmpcParameters::time_budget)
  NmpcController::Clock clock = steady_seconds;
  void* clock_context = nullptr;
  Deadline deadline{};
  // real-time iteration split (prepare / feedback)
  ControllerInput in{};              ///< the prepared input (its horizon is not kept)
  ControllerOutput prepared_output{};///< prepare()'s fallback on an invalid input
  bool prepared = false;             ///< prepare() succeeded and feedback() has not run since
};

NmpcController::NmpcController(const NmpcParameters& p, QpBackend backend)
    : w_(std::make_unique<Workspace>(p, backend)) {}

NmpcController::~NmpcController() = default;

int NmpcController::horizon_length() const noexcept { return w_->formulation.horizon(); }
const Eigen::VectorXd& NmpcController::solution() const { return w_->v; }
const NmpcFormulation& NmpcController::formulation() const { return w_->formulation; }
double NmpcController::last_residual() const {
  const Workspace& w = *w_;
  if (w.residual_pending) {  // the plan and its problem are still those of the last feedback()
    w.formulation.residual(w.v, w.residual);
    w.last_residual = w.residual.cwiseAbs().maxCoeff();
    w.residual_pending = false;
  }
  return w.last_residual;
}
double NmpcController::last_step() const { return w_->last_step; }
const Vec2& NmpcController::disturbance_estimate() const { return w_->disturbance; }
void NmpcController::set_disturbance_estimate(const Vec2& shift) noexcept {
  Workspace& w = *w_;
  const double lim = 10.0;  // [m], as the estimate (update_disturbance)
  const bool finite = std::isfinite(shift.x()) && std::isfinite(shift.y());
  w.disturbance = finite ? shift.cwiseMax(Vec2::Constant(-lim)).cwiseMin(Vec2::Constant(lim)).eval() : Vec2::Zero().eval();
  w.estimate_given = true;
}
const NmpcParameters& NmpcController::parameters() const { return w_->p; }
QpBackend NmpcController::backend() const { return w_->backend; }

void NmpcController::reset() noexcept {
  Workspace& w = *w_;
  w.v.setZero();
  w.have_plan = false;
  w.disturbance.setZero();
  w.have_prediction = false;
  w.estimate_given = false;
  w.plan_phase = -1;
  w.have_last_good = false;
  w.sub_qp->reset();
}

void NmpcController::set_solver_fault(SolverFault fault) noexcept {
  w_->fault = fault;
  // an injected iteration cap is the capped path itself: no fallback behind it
  w_->sub_qp->set_fallback_iterations(fault == SolverFault::kIterationCap ? 0 : w_->p.qp_fallback_iterations);
}

void NmpcController::set_sub_qp_observer(SubQpObserver observer, void* context) noexcept {
  w_->sub_qp->set_observer(observer, context);
}

void NmpcController::set_clock(Clock clock, void* context) noexcept {
  w_->clock = clock ? clock : steady_seconds;
  w_->clock_context = clock ? context : nullptr;
}

void NmpcController::Workspace::write_output(ControllerOutput& out) const noexcept {
  const Eigen::VectorXd& lb = formulation.lower();
  const Eigen::VectorXd& ub = formulation.upper();
  auto proj = [&](int k) { return std::clamp(v[k], lb[k], ub[k]); };
  out.zmp_offset = Vec2(proj(kZmpX), proj(kZmpY));
  // delta u of stage 0 is in the landing foot's axes (formulation.hpp): back to the input's axes
  out.step_position_change = formulation.step_in_input_axes(0, Vec2(proj(kStepX), proj(kStepY)));
  out.dcm_offset_change = Vec2(v[kOffsetX], v[kOffsetY]);
  out.step_time_change = proj(kTime);
  out.hip_acceleration = Vec2(proj(kHipRoll), proj(kHipPitch));
}

void NmpcController::Workspace::fallback(const ControllerInput& in, ControllerOutput& out, Status status) const noexcept {
  const int sqp = out.sqp_iterations, qpi = out.qp_iterations, qpm = out.qp_iterations_max, qpc = out.qp_capped,
            qpf = out.qp_fallback;
  out = ControllerOutput{};
  out.qp_fallback = qpf;
  out.sqp_iterations = sqp;
  out.qp_iterations = qpi;
  out.qp_iterations_max = qpm;
  out.qp_capped = qpc;
  out.status = status;
  const Eigen::VectorXd& lb = formulation.lower();
  const Eigen::VectorXd& ub = formulation.upper();
  const bool bounds_ok = status != Status::kInvalidInput;
  auto clamp_k = [&](double x, int k) { return bounds_ok ? std::clamp(x, lb[k], ub[k]) : x; };
  if (have_last_good && bounds_ok) {
    // the previous feasible plan's first stage, projected onto the current bounds
    out.zmp_offset = Vec2(clamp_k(last_good.zmp_offset.x(), kZmpX), clamp_k(last_good.zmp_offset.y(), kZmpY));
    const Vec2 du = formulation.step_in_swing_axes(0, last_good.step_position_change);  // the box's axes
    out.step_position_change = formulation.step_in_input_axes(0, Vec2(clamp_k(du.x(), kStepX), clamp_k(du.y(), kStepY)));
    out.step_time_change = clamp_k(last_good.step_time_change, kTime);
    out.hip_acceleration = Vec2(clamp_k(last_good.hip_acceleration.x(), kHipRoll),
                                clamp_k(last_good.hip_acceleration.y(), kHipPitch));
    return;
  }
  // ankle-only feedback; everything else holds still
  const bool finite_in = std::isfinite(in.dcm_error.x()) && std::isfinite(in.dcm_error.y()) &&
                         std::isfinite(in.time_in_phase) && std::isfinite(in.step_duration_ref) &&
                         in.step_duration_ref > 0.0;
  if (finite_in) {
    const Vec2 raw = ankle_zmp_offset(ankle, in);
    Vec2 lo, hi;  // the range of this tick (the support region only when it is a valid one)
    control_zmp_range(in, p.limits.zmp_offset_max, p.disable_ankle, lo, hi);
    out.zmp_offset = raw.cwiseMax(lo).cwiseMin(hi);
    if (!std::isfinite(out.zmp_offset.x()) || !std::isfinite(out.zmp_offset.y())) out.zmp_offset.setZero();
  }
  const Vec2& prev = in.previous_step_position_change;
  if (std::isfinite(prev.x()) && std::isfinite(prev.y()))
    out.step_position_change = prev.cwiseMax(-p.limits.step_position_change_max).cwiseMin(p.limits.step_position_change_max);
  if (bounds_ok)  // the loop's interval (valid input: it contains 0)
    out.step_position_change = out.step_position_change.cwiseMax(in.step_position_change_min).cwiseMin(in.step_position_change_max);
  if (!in.step_adjustable) out.step_position_change.setZero();
}

InputCheck NmpcController::validate_input(const ControllerInput& in) const noexcept {
  InputCheck c = dcmpc::validate(in);
  if (!c.ok()) return c;
  const int H = w_->formulation.horizon();
  if (!in.horizon) {
    c.rule = InputRule::kMissing;
    c.field = "horizon";
    c.lo = H;
    return c;
  }
  if (in.horizon->length < H) {
    c.rule = InputRule::kRange;
    c.field = "horizon.length";
    c.value = in.horizon->length;
    c.lo = H;
    c.hi = kMaxHorizon;
    return c;
  }
  // The stage data (eq. (7): E_i, the references r_i) and the foot-speed reach i Delta assume
  // stage i is i Delta ahead: a window sampled otherwise is a different problem.
  const double delta = w_->p.stage_time;
  if (!(std::abs(in.horizon->stage_time - delta) <= kStageTimeTolerance * delta)) {
    c.rule = InputRule::kMismatch;
    c.field = "horizon.stage_time";
    c.unit = "s";
    c.value = in.horizon->stage_time;
    c.lo = delta;
    c.other = "NmpcParameters::stage_time";
    return c;
  }
  return c;
}

void NmpcController::hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept {
  hip_command_interval(in, w_->p.return_kp, w_->p.return_kd, lo, hi);
}

Status NmpcController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  w_->start_budget();  // the budget covers both phases
  const Status prepared = prepare_phase(in);
  if (prepared != Status::kOk) {
    out = w_->prepared_output;
    return out.status;
  }
  return w_->feedback(in.dcm_error, out);
}

Status NmpcController::prepare(const ControllerInput& in) noexcept {
  w_->deadline.clock = nullptr;  // prepare() alone is not budgeted
  return prepare_phase(in);
}

Status NmpcController::prepare_phase(const ControllerInput& in) noexcept {
  Workspace& w = *w_;
  NmpcFormulation& f = w.formulation;
  w.prepared = false;
  w.prepared_sqp_iterations = w.prepared_qp_iterations = w.prepared_qp_iterations_max = w.prepared_qp_capped = w.prepared_qp_fallback = 0;
  if (w.residual_pending) {  // the problem changes now: the last plan's residual is no longer asked for
    w.residual_pending = false;
    w.last_residual = std::numeric_limits<double>::quiet_NaN();
  }
  w.in = in;
  w.in.horizon = nullptr;  // read here only (the fallback does not need it)
  if (!validate_input(in).ok()) {
    w.prepared_output = ControllerOutput{};
    w.fallback(in, w.prepared_output, Status::kInvalidInput);
    return Status::kInvalidInput;
  }
  const bool continuing = w.have_plan && w.plan_phase == in.phase;
  const double s = std::clamp(in.control_period / w.p.stage_time, 0.0, 1.0);
  // predictive_prepare: the previous plan's DCM error at this call's time (linear between the
  // plan's states xi_0 .. xi_H, which are Delta apart), read before set_input() replaces xi_0;
  // not in.dcm_error, so that prepare() does not depend on the error it is given
  // (compute() == prepare() + feedback())
  const bool predict = w.p.predictive_prepare && continuing && w.fault == SolverFault::kNone;
  Vec2 predicted = Vec2::Zero();
  if (predict) {
    const int Hp = f.horizon();
    const double ahead = std::clamp((in.time - w.plan_time) / w.p.stage_time, 0.0, static_cast<double>(Hp));
    const int j = std::min(static_cast<int>(ahead), Hp - 1);
    const double frac = ahead - j;
    auto state = [&](int i) -> Vec2 {  // xi_i of the previous plan (xi_0: its initial error)
      return i == 0 ? Vec2(f.initial_error()) : Vec2(w.v.segment<2>(kStageSize * (i - 1) + kStateX));
    };
    predicted = (1.0 - frac) * state(j) + frac * state(j + 1);
  }
  // disturbance feedforward: the estimate of the last feedback() within a phase (a touchdown restarts it:
  // the reference and the footholds change there); set_disturbance_estimate() gives it for this call
  // (a replayed problem: the previous call was not one control period earlier)
  if (!continuing && !w.estimate_given) w.disturbance.setZero();
  f.set_disturbance_shift(w.p.disturbance_stages > 0 ? w.disturbance : Vec2::Zero());
  w.estimate_valid = w.p.disturbance_stages > 0 && continuing && w.have_prediction && !w.estimate_given;
  w.estimate_given = false;
  f.set_input(in);
  const int H = f.horizon();
  // Warm start: shift the previous solution by one control period (or cold start).
  if (w.p.warm_start && continuing) {
    for (int i = 0; i + 1 < H; ++i)
      w.v.segment<kStageSize>(kStageSize * i) =
          (1.0 - s) * w.v.segment<kStageSize>(kStageSize * i) + s * w.v.segment<kStageSize>(kStageSize * (i + 1));
    // the later steps' blocks (multi-step lookahead) shift with their stages
    const int N = f.lookahead();
    for (int i = 0; i + 1 < H; ++i)
      for (int k = 0; k < kLookaheadSize * N; ++k) {
        const int a = f.lookahead_index(i, 0, k), b = f.lookahead_index(i + 1, 0, k);
        w.v[a] = (1.0 - s) * w.v[a] + s * w.v[b];
      }
  } else {
    w.v.setZero();
    w.sub_qp->cold_start();
  }
  w.v = w.v.cwiseMax(f.lower()).cwiseMin(f.upper());
  // A stage that has just moved into the next phase gets its bounds from that phase: warm-start
  // its working set from the following stage, which was already there (fewer QP iterations).
  if (in.horizon && continuing)
    for (int i = 0; i + 1 < H; ++i)
      if (in.horizon->phase[static_cast<size_t>(i)] != w.stage_phase[static_cast<size_t>(i)] &&
          in.horizon->phase[static_cast<size_t>(i)] == w.stage_phase[static_cast<size_t>(i + 1)])
        w.sub_qp->stage_entered_next_phase(i);
  if (in.horizon)
    for (int i = 0; i < H && i < in.horizon->length; ++i)
      w.stage_phase[static_cast<size_t>(i)] = in.horizon->phase[static_cast<size_t>(i)];

  if (predict) {
    // the SQP at the predicted error: feedback() then starts from its plan
    f.set_initial_error(predicted);
    (void)w.sub_qp->prepare(f, w.v);
    const Workspace::SqpRun run = w.sqp(w.p.max_sqp_iterations, w.p.max_qp_iterations);
    w.prepared_sqp_iterations = run.sqp_iterations;
    w.prepared_qp_iterations = run.qp_iterations;
    w.prepared_qp_iterations_max = run.qp_iterations_max;
    w.prepared_qp_capped = run.qp_capped;
    w.prepared_qp_fallback = run.qp_fallback;
    f.set_initial_error(in.dcm_error);
  }
  // the first sub-QP, as far as it does not need the measured DCM error (riccati: every stage
  // but stage 0 and their backward Riccati recursion); its outcome is solve_prepared()'s
  (void)w.sub_qp->prepare(f, w.v);
  w.prepared = true;
  return Status::kOk;
}

NmpcController::Workspace::SqpRun NmpcController::Workspace::sqp(int sqp_cap, int qp_cap) noexcept {
  Workspace& w = *this;
  const NmpcFormulation& f = w.formulation;
  const bool consistent = w.p.variant == NmpcVariant::kConsistent;
  SqpRun run;
  double prev_step = 0.0;  // the previous SQP iteration's step (0: none yet)
  for (int it = 0; it < sqp_cap; ++it) {
    QpStatus qs = it == 0 ? w.sub_qp->solve_prepared(f, w.v, w.v_next, qp_cap) : w.sub_qp->solve(f, w.v, w.v_next, qp_cap);
    if (w.fault == SolverFault::kQpFailure) qs = QpStatus::kFailed;
    run.qp_iterations += w.sub_qp->iterations();
    run.qp_iterations_max = std::max(run.qp_iterations_max, w.sub_qp->iterations());
    if (qs == QpStatus::kIterationCap) ++run.qp_capped;
    if (w.sub_qp->answered_by_fallback()) ++run.qp_fallback;
    run.sqp_iterations = it + 1;
    if (qs != QpStatus::kSolved && qs != QpStatus::kIterationCap && qs != QpStatus::kTimeLimit) {
      run.status = Status::kQpFailure;
      break;
    }
    // step size (scaled inf-norm; reference: raw 2-norm as the released code)
    const double step = consistent ? ((w.v_next - w.v).array() / f.scale().array()).abs().maxCoeff()
                                   : (w.v_next - w.v).norm();
    w.v.swap(w.v_next);
    run.solved_once = true;
    w.last_step = step;
    if (qs == QpStatus::kTimeLimit) {  // the QP stopped at its last feasible iterate
      run.status = Status::kTimeBudgetExceeded;
      break;
    }
    if (step < w.p.sqp_tolerance) {
      // a QP stopped by its iteration cap returned a feasible but not an optimal point: the
      // plan is not the NMPC's solution even when the SQP step is small
      run.status = qs == QpStatus::kSolved ? Status::kOk : Status::kIterationCap;
      break;
    }
    // Stop without the extra iteration (docs/solver.md): when the sub-QP relinearised at the
    // new iterate provably has it as its solution, the next iteration would return it again
    // (a step of 0, to round-off) and stop; stop now. Consistent variant (the reference variant
    // keeps the released code's test).
    if (w.p.kkt_stop && consistent && qs == QpStatus::kSolved && it + 1 < sqp_cap &&
        f.relinearised_optimum_unchanged(w.v_next, w.v)) {  // (after the swap: v_next is the old iterate)
      w.last_step = 0.0;
      run.status = Status::kOk;
      break;
    }
    // Predicted stop (NmpcParameters::predicted_stop, docs/solver.md): from the second iteration
    // on, a step below 3 tol that shrank so fast that the next one, extrapolated at the rate
    // s_k / s_{k-1} with a margin of 30, is below tol: the next iteration would move the plan by
    // less than the tolerance and then stop; stop now (an empirical test, measured on the replay
    // set: the step not taken stays below tol). Only after a solved QP, as the KKT stop.
    if (w.p.predicted_stop && consistent && qs == QpStatus::kSolved && it + 1 < sqp_cap && prev_step > 0.0 &&
        step < 3.0 * w.p.sqp_tolerance && 30.0 * step * step < w.p.sqp_tolerance * prev_step) {
      w.last_step = 30.0 * step * step / prev_step;  // the predicted next step (< sqp_tolerance)
      run.status = Status::kOk;
      break;
    }
    prev_step = step;
    // one clock read per SQP iteration, before starting another one
    if (w.budget_on() && it + 1 < sqp_cap && w.deadline.passed()) {
      run.status = Status::kTimeBudgetExceeded;
      break;
    }
  }
  return run;
}

Status NmpcController::feedback(const Vec2& dcm_error, ControllerOutput& out) noexcept {
  w_->start_budget();  // the budget covers this phase only
  return w_->feedback(dcm_error, out);
}

Status NmpcController::Workspace::feedback(const Vec2& dcm_error, ControllerOutput& out) noexcept {
  Workspace& w = *this;
  NmpcFormulation& f = w.formulation;
  out = ControllerOutput{};
  w.in.dcm_error = dcm_error;
  const double e = input_range::kMaxDcmError;
  if (!w.prepared || !(std::abs(dcm_error.x()) <= e && std::abs(dcm_error.y()) <= e)) {
    w.prepared = false;
    w.fallback(w.in, out, Status::kInvalidInput);
    return out.status;
  }
  w.prepared = false;  // one feedback per prepare
  const ControllerInput& in = w.in;
  f.set_initial_error(dcm_error);
  w.last_step = 0.0;
  const bool capped = w.fault == SolverFault::kIterationCap;
  const SqpRun run = w.sqp(capped ? 1 : w.p.max_sqp_iterations, capped ? 1 : w.p.max_qp_iterations);
  const Status status = run.status;
  out.sqp_iterations = w.prepared_sqp_iterations + run.sqp_iterations;
  out.qp_iterations = w.prepared_qp_iterations + run.qp_iterations;
  out.qp_iterations_max = std::max(w.prepared_qp_iterations_max, run.qp_iterations_max);
  out.qp_capped = w.prepared_qp_capped + run.qp_capped;
  out.qp_fallback = w.prepared_qp_fallback + run.qp_fallback;
  if (!run.solved_once || status == Status::kQpFailure) {
    w.have_plan = false;
    w.fallback(in, out, Status::kQpFailure);
    return out.status;
  }
  w.residual_pending = true;  // last_residual() computes it when asked
  w.write_output(out);
  if (w.p.disturbance_stages > 0 && w.p.variant == NmpcVariant::kConsistent) w.update_disturbance(dcm_error, out);
  out.status = status;
  w.have_plan = true;
  w.plan_phase = in.phase;
  w.plan_time = in.time;
  w.last_good = out;
  w.have_last_good = true;
  return out.status;
}

}  // namespace dcmpc
