#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"

#include "dcmpc/controllers/zmp_range.hpp"

#include "dcmpc/solvers/box_qp.hpp"
#include "dcmpc/solvers/proxqp_backend.hpp"

#include <algorithm>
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
}  // namespace

NmpcController::NmpcController(const NmpcParameters& p, QpBackend backend)
    : p_(checked(p)), backend_(backend), formulation_(p_),
      qp_(backend == QpBackend::kProxQp ? formulation_.variables() : formulation_.reduced_variables(),
          backend == QpBackend::kProxQp ? formulation_.equalities() : 0, 0),
      qp_solution_(qp_.n, qp_.n_eq, 0),
      v_(Eigen::VectorXd::Zero(formulation_.variables())),
      v_next_(Eigen::VectorXd::Zero(formulation_.variables())),
      z_(Eigen::VectorXd::Zero(formulation_.reduced_variables())),
      residual_(Eigen::VectorXd::Zero(formulation_.equalities())) {
  switch (backend) {
    case QpBackend::kProxQp:
      solver_ = std::make_unique<ProxQpBackend>(qp_.n, qp_.n_eq, qp_.n_in);
      formulation_.fill_cost(qp_);
      break;
    case QpBackend::kActiveSet:
      solver_ = std::make_unique<BoxQpSolver>(qp_.n);
      break;
    case QpBackend::kRiccati:
      stage_qp_ = std::make_unique<NmpcStageQp>();
      riccati_ = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();
      break;
    default:
      throw std::invalid_argument("controller.qp_backend: unknown backend");
  }
  ankle_.omega = p_.omega;
  qp_settings_.max_iterations = p_.max_qp_iterations;
  qp_settings_.tolerance = p_.qp_tolerance;
  // The QP solver may always reuse its previous working set: the sub-QP's solution is unique,
  // so this changes time, not results (the reference variant still cold-starts the SQP at 0).
  qp_settings_.warm_start = true;
}

NmpcController::~NmpcController() = default;

void NmpcController::reset() noexcept {
  v_.setZero();
  have_plan_ = false;
  plan_phase_ = -1;
  have_last_good_ = false;
  qp_solution_.valid = false;
  if (solver_) solver_->reset();
  if (riccati_) riccati_->reset();
  qp_.hessian_changed = true;
}

void NmpcController::set_solver_fault(SolverFault fault) noexcept {
  fault_ = fault;
  qp_settings_.max_iterations = fault == SolverFault::kIterationCap ? 1 : p_.max_qp_iterations;
}

void NmpcController::write_output(const ControllerInput& in, ControllerOutput& out) const noexcept {
  (void)in;
  const Eigen::VectorXd& lb = formulation_.lower();
  const Eigen::VectorXd& ub = formulation_.upper();
  auto proj = [&](int k) { return std::clamp(v_[k], lb[k], ub[k]); };
  out.zmp_offset = Vec2(proj(kZmpX), proj(kZmpY));
  out.step_position_change = Vec2(proj(kStepX), proj(kStepY));
  out.dcm_offset_change = Vec2(v_[kOffsetX], v_[kOffsetY]);
  out.step_time_change = proj(kTime);
  out.hip_acceleration = Vec2(proj(kHipRoll), proj(kHipPitch));
}

void NmpcController::fallback(const ControllerInput& in, ControllerOutput& out, Status status) noexcept {
  const int sqp = out.sqp_iterations, qpi = out.qp_iterations;
  out = ControllerOutput{};
  out.sqp_iterations = sqp;
  out.qp_iterations = qpi;
  out.status = status;
  const Eigen::VectorXd& lb = formulation_.lower();
  const Eigen::VectorXd& ub = formulation_.upper();
  const bool bounds_ok = status != Status::kInvalidInput;
  auto clamp_k = [&](double v, int k) { return bounds_ok ? std::clamp(v, lb[k], ub[k]) : v; };
  if (have_last_good_ && bounds_ok) {
    // the previous feasible plan's first stage, projected onto the current bounds
    out.zmp_offset = Vec2(clamp_k(last_good_.zmp_offset.x(), kZmpX), clamp_k(last_good_.zmp_offset.y(), kZmpY));
    out.step_position_change = Vec2(clamp_k(last_good_.step_position_change.x(), kStepX),
                                    clamp_k(last_good_.step_position_change.y(), kStepY));
    out.step_time_change = clamp_k(last_good_.step_time_change, kTime);
    out.hip_acceleration = Vec2(clamp_k(last_good_.hip_acceleration.x(), kHipRoll),
                                clamp_k(last_good_.hip_acceleration.y(), kHipPitch));
    return;
  }
  // ankle-only feedback; everything else holds still
  const bool finite_in = std::isfinite(in.dcm_error.x()) && std::isfinite(in.dcm_error.y()) &&
                         std::isfinite(in.time_in_step) && std::isfinite(in.step_duration_ref) &&
                         in.step_duration_ref > 0.0;
  if (finite_in) {
    const Vec2 raw = ankle_zmp_offset(ankle_, in);
    Vec2 lo, hi;  // the range of this tick (the support region only when it is a valid one)
    control_zmp_range(in, p_.limits.zmp_offset_max, p_.disable_ankle, lo, hi);
    out.zmp_offset = raw.cwiseMax(lo).cwiseMin(hi);
    if (!std::isfinite(out.zmp_offset.x()) || !std::isfinite(out.zmp_offset.y())) out.zmp_offset.setZero();
  }
  const Vec2& prev = in.previous_step_position_change;
  if (std::isfinite(prev.x()) && std::isfinite(prev.y()))
    out.step_position_change = prev.cwiseMax(-p_.limits.step_position_change_max).cwiseMin(p_.limits.step_position_change_max);
  if (!in.step_adjustable) out.step_position_change.setZero();
}

Status NmpcController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  out = ControllerOutput{};
  if (!input_is_valid(in) || (in.horizon && in.horizon->length < formulation_.horizon())) {
    fallback(in, out, Status::kInvalidInput);
    return out.status;
  }
  formulation_.set_input(in);
  const bool consistent = p_.variant == NmpcVariant::kConsistent;

  // Warm start: shift the previous solution by one control period (or cold start).
  if (p_.warm_start && have_plan_ && plan_phase_ == in.phase) {
    const double f = std::clamp(in.tick / p_.stage_time, 0.0, 1.0);
    const int H = formulation_.horizon();
    for (int i = 0; i + 1 < H; ++i)
      v_.segment<kStageSize>(kStageSize * i) =
          (1.0 - f) * v_.segment<kStageSize>(kStageSize * i) + f * v_.segment<kStageSize>(kStageSize * (i + 1));
  } else {
    v_.setZero();
    qp_solution_.valid = false;
  }
  v_ = v_.cwiseMax(formulation_.lower()).cwiseMin(formulation_.upper());
  // A stage that has just moved into the next phase gets its bounds from that phase: warm-start
  // its working set from the following stage, which was already there (fewer QP iterations).
  if (riccati_ && in.horizon && have_plan_ && plan_phase_ == in.phase) {
    const int H = formulation_.horizon();
    for (int i = 0; i + 1 < H; ++i)
      if (in.horizon->phase[static_cast<size_t>(i)] != stage_phase_[static_cast<size_t>(i)] &&
          in.horizon->phase[static_cast<size_t>(i)] == stage_phase_[static_cast<size_t>(i + 1)])
        riccati_->copy_stage_working_set(i, i + 1);
  }
  if (in.horizon)
    for (int i = 0; i < formulation_.horizon() && i < in.horizon->length; ++i)
      stage_phase_[static_cast<size_t>(i)] = in.horizon->phase[static_cast<size_t>(i)];
  const bool condensed = backend_ == QpBackend::kActiveSet;
  const bool stagewise = backend_ == QpBackend::kRiccati;
  if (backend_ == QpBackend::kProxQp) formulation_.fill_bounds(qp_);

  Status status = Status::kIterationCap;
  int qp_iters = 0;
  bool solved_once = false;
  last_step_ = 0.0;
  const bool capped = fault_ == SolverFault::kIterationCap;
  const int sqp_cap = capped ? 1 : p_.max_sqp_iterations;
  for (int it = 0; it < sqp_cap; ++it) {
    QpStatus qs;
    if (stagewise) {
      formulation_.fill_stagewise(v_, *stage_qp_);
      const StagewiseStatus ss = riccati_->solve(*stage_qp_, capped ? 1 : p_.max_qp_iterations, true);
      qs = ss == StagewiseStatus::kSolved ? QpStatus::kSolved
           : ss == StagewiseStatus::kIterationCap ? QpStatus::kIterationCap
           : ss == StagewiseStatus::kInfeasible ? QpStatus::kInfeasible : QpStatus::kFailed;
      qp_solution_.iterations = riccati_->iterations();
      for (int i = 0; i < formulation_.horizon(); ++i) z_.segment<kReducedStageSize>(kReducedStageSize * i) = riccati_->u(i);
      if (!z_.allFinite()) qs = QpStatus::kFailed;
    } else if (condensed) {
      formulation_.fill_condensed(v_, qp_);
      if (!qp_.H.allFinite() || !qp_.g.allFinite()) {
        status = Status::kQpFailure;
        break;
      }
      qs = solver_->solve(qp_, qp_solution_, qp_settings_);
    } else {
      formulation_.fill_equalities(v_, qp_);
      if (!qp_.A.allFinite() || !qp_.b.allFinite()) {
        status = Status::kQpFailure;
        break;
      }
      qp_solution_.x = v_;
      qs = solver_->solve(qp_, qp_solution_, qp_settings_);
    }
    if (fault_ == SolverFault::kQpFailure) qs = QpStatus::kFailed;
    qp_iters += qp_solution_.iterations;
    out.sqp_iterations = it + 1;
    if (qs != QpStatus::kSolved && qs != QpStatus::kIterationCap) {
      status = Status::kQpFailure;
      break;
    }
    // step size (scaled inf-norm; reference: raw 2-norm as the released code)
    if (stagewise) formulation_.expand(z_, v_, v_next_);
    else if (condensed) formulation_.expand(qp_solution_.x, v_, v_next_);
    else v_next_ = qp_solution_.x;
    double step = 0.0;
    if (consistent) {
      step = ((v_next_ - v_).array() / formulation_.scale().array()).abs().maxCoeff();
    } else {
      step = (v_next_ - v_).norm();
    }
    v_.swap(v_next_);
    solved_once = true;
    last_step_ = step;
    if (step < p_.sqp_tolerance) {
      status = Status::kOk;
      break;
    }
  }
  out.qp_iterations = qp_iters;
  if (!solved_once || status == Status::kQpFailure) {
    have_plan_ = false;
    fallback(in, out, Status::kQpFailure);
    return out.status;
  }
  formulation_.residual(v_, residual_);
  last_residual_ = residual_.cwiseAbs().maxCoeff();
  write_output(in, out);
  out.status = status;
  have_plan_ = true;
  plan_phase_ = in.phase;
  last_good_ = out;
  have_last_good_ = true;
  return out.status;
}

}  // namespace dcmpc
