#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/zmp_range.hpp"
#include "sub_qp.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace dcmpc {

using namespace nmpc;

namespace {
const NmpcParameters& checked(const NmpcParameters& p) {
  const std::string msg = validate(p);
  if (!msg.empty()) throw std::invalid_argument(msg);
  return p;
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
  }

  void fallback(const ControllerInput& in, ControllerOutput& out, Status status) const noexcept;
  void write_output(ControllerOutput& out) const noexcept;

  NmpcParameters p;
  QpBackend backend;
  NmpcFormulation formulation;
  std::unique_ptr<SubQp> sub_qp;
  AnkleParameters ankle;
  Eigen::VectorXd v, v_next, residual;
  bool have_plan = false;
  std::array<int, kMaxHorizon> stage_phase{};  ///< phase of every stage at the previous call
  int plan_phase = -1;
  ControllerOutput last_good{};
  bool have_last_good = false;
  double last_residual = 0.0;
  double last_step = 0.0;
  SolverFault fault = SolverFault::kNone;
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
double NmpcController::last_residual() const { return w_->last_residual; }
double NmpcController::last_step() const { return w_->last_step; }
const NmpcParameters& NmpcController::parameters() const { return w_->p; }
QpBackend NmpcController::backend() const { return w_->backend; }

void NmpcController::reset() noexcept {
  Workspace& w = *w_;
  w.v.setZero();
  w.have_plan = false;
  w.plan_phase = -1;
  w.have_last_good = false;
  w.sub_qp->reset();
}

void NmpcController::set_solver_fault(SolverFault fault) noexcept { w_->fault = fault; }

void NmpcController::Workspace::write_output(ControllerOutput& out) const noexcept {
  const Eigen::VectorXd& lb = formulation.lower();
  const Eigen::VectorXd& ub = formulation.upper();
  auto proj = [&](int k) { return std::clamp(v[k], lb[k], ub[k]); };
  out.zmp_offset = Vec2(proj(kZmpX), proj(kZmpY));
  out.step_position_change = Vec2(proj(kStepX), proj(kStepY));
  out.dcm_offset_change = Vec2(v[kOffsetX], v[kOffsetY]);
  out.step_time_change = proj(kTime);
  out.hip_acceleration = Vec2(proj(kHipRoll), proj(kHipPitch));
}

void NmpcController::Workspace::fallback(const ControllerInput& in, ControllerOutput& out, Status status) const noexcept {
  const int sqp = out.sqp_iterations, qpi = out.qp_iterations;
  out = ControllerOutput{};
  out.sqp_iterations = sqp;
  out.qp_iterations = qpi;
  out.status = status;
  const Eigen::VectorXd& lb = formulation.lower();
  const Eigen::VectorXd& ub = formulation.upper();
  const bool bounds_ok = status != Status::kInvalidInput;
  auto clamp_k = [&](double x, int k) { return bounds_ok ? std::clamp(x, lb[k], ub[k]) : x; };
  if (have_last_good && bounds_ok) {
    // the previous feasible plan's first stage, projected onto the current bounds
    out.zmp_offset = Vec2(clamp_k(last_good.zmp_offset.x(), kZmpX), clamp_k(last_good.zmp_offset.y(), kZmpY));
    out.step_position_change = Vec2(clamp_k(last_good.step_position_change.x(), kStepX),
                                    clamp_k(last_good.step_position_change.y(), kStepY));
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

Status NmpcController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  const Status prepared = prepare(in);
  if (prepared != Status::kOk) {
    out = w_->prepared_output;
    return out.status;
  }
  return feedback(in.dcm_error, out);
}

Status NmpcController::prepare(const ControllerInput& in) noexcept {
  Workspace& w = *w_;
  NmpcFormulation& f = w.formulation;
  w.prepared = false;
  w.in = in;
  w.in.horizon = nullptr;  // read here only (the fallback does not need it)
  if (!validate_input(in).ok()) {
    w.prepared_output = ControllerOutput{};
    w.fallback(in, w.prepared_output, Status::kInvalidInput);
    return Status::kInvalidInput;
  }
  f.set_input(in);
  const int H = f.horizon();
  const bool continuing = w.have_plan && w.plan_phase == in.phase;
  // Warm start: shift the previous solution by one control period (or cold start).
  if (w.p.warm_start && continuing) {
    const double s = std::clamp(in.control_period / w.p.stage_time, 0.0, 1.0);
    for (int i = 0; i + 1 < H; ++i)
      w.v.segment<kStageSize>(kStageSize * i) =
          (1.0 - s) * w.v.segment<kStageSize>(kStageSize * i) + s * w.v.segment<kStageSize>(kStageSize * (i + 1));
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

  // the first sub-QP, as far as it does not need the measured DCM error (riccati: every stage
  // but stage 0 and their backward Riccati recursion); its outcome is solve_prepared()'s
  (void)w.sub_qp->prepare(f, w.v);
  w.prepared = true;
  return Status::kOk;
}

Status NmpcController::feedback(const Vec2& dcm_error, ControllerOutput& out) noexcept {
  Workspace& w = *w_;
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
  const bool consistent = w.p.variant == NmpcVariant::kConsistent;
  Status status = Status::kIterationCap;
  int qp_iters = 0;
  bool solved_once = false;
  w.last_step = 0.0;
  const bool capped = w.fault == SolverFault::kIterationCap;
  const int sqp_cap = capped ? 1 : w.p.max_sqp_iterations;
  const int qp_cap = capped ? 1 : w.p.max_qp_iterations;
  for (int it = 0; it < sqp_cap; ++it) {
    QpStatus qs = it == 0 ? w.sub_qp->solve_prepared(f, w.v, w.v_next, qp_cap) : w.sub_qp->solve(f, w.v, w.v_next, qp_cap);
    if (w.fault == SolverFault::kQpFailure) qs = QpStatus::kFailed;
    qp_iters += w.sub_qp->iterations();
    out.sqp_iterations = it + 1;
    if (qs != QpStatus::kSolved && qs != QpStatus::kIterationCap) {
      status = Status::kQpFailure;
      break;
    }
    // step size (scaled inf-norm; reference: raw 2-norm as the released code)
    const double step = consistent ? ((w.v_next - w.v).array() / f.scale().array()).abs().maxCoeff()
                                   : (w.v_next - w.v).norm();
    w.v.swap(w.v_next);
    solved_once = true;
    w.last_step = step;
    if (step < w.p.sqp_tolerance) {
      status = Status::kOk;
      break;
    }
  }
  out.qp_iterations = qp_iters;
  if (!solved_once || status == Status::kQpFailure) {
    w.have_plan = false;
    w.fallback(in, out, Status::kQpFailure);
    return out.status;
  }
  f.residual(w.v, w.residual);
  w.last_residual = w.residual.cwiseAbs().maxCoeff();
  w.write_output(out);
  out.status = status;
  w.have_plan = true;
  w.plan_phase = in.phase;
  w.last_good = out;
  w.have_last_good = true;
  return out.status;
}

}  // namespace dcmpc
